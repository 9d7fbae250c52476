"""Simulator node: the HV3 plant at a fixed step, closed over DDS with any controller node.

    ros2 run hunting_sim simulator --ros-args --params-file config/lockstep-deceleration.yaml
    simulator --ros-args -p clock_mode:=realtime -p rate_hz:=1000.0        # project venv

Per step k (t_k = k / rate_hz; docs/graph.md has the full contract):

1. publish ``/clock`` = t_k (lockstep only) and ``vehicle_state`` with ``seq = k``;
2. collect ``actuator_command`` messages: every one goes through ``CommandGuard`` (validity,
   staleness); lockstep waits (bounded by ``lockstep_timeout_s``) for the answer with
   ``seq == k``; real time waits for it only until the cycle's command budget runs out and
   otherwise keeps the newest valid command (zero-order hold);
3. hand the command to the plant's actuator model (transport delay, lag, saturation) or, in
   fallback, the passive damper force of the fail-safe;
4. advance the plant one step (RK4 sub-steps), measure step k + 1 and pre-build its message.

The real-time loop paces itself on absolute ``perf_counter`` deadlines (sleep to ~500 us before
the deadline, poll to ~300 us, then busy-wait) and polls the executor it is given; it never
relies on an executor timer. ``SimulatorNode.step(executor)`` runs one cycle, so a test can put
this node and a controller node in one executor and drive both; ``main`` runs the node alone with an
``EventsExecutor``. Diagnostics (``diagnostic_msgs``) go out at ``diagnostics_rate_hz``.
"""

from __future__ import annotations

import copy
import dataclasses
import gc
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from hunting_control.qos import CONTROL_PUB_QOS, CONTROL_QOS
from hunting_msgs.msg import ActuatorCommand, BogieState, VehicleState

from .actuator import ActuatorModel
from .command_guard import CommandGuard, passive_damper_force
from .conicity import Conicity
from .hv3 import HV3Model
from .loop_stats import LoopStats
from .params import STAGES, HV3Params, ParameterError, load_params
from .plant import Measurement, Plant
from .speed_profile import ConstantSpeed, DecelerationProfile, RampSpeed, SpeedProfile

__all__ = ['SimulatorNode', 'SimConfig', 'ConfigError', 'CONTROL_QOS', 'CONTROL_PUB_QOS',
           'build_setup', 'main']

# The control loop's QoS (CONTROL_QOS, CONTROL_PUB_QOS) is hunting_control.qos: one definition
# for both nodes. /clock and /diagnostics:
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)
DIAG_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)

# name -> (default, description). Names are a contract with launch scripts: keep them.
PARAMETERS: dict[str, tuple[object, str]] = {
    'model': ('hv3', "vehicle model: 'hv3' (the full vehicle once it exists: 'full')"),
    'params_file': ('', "vehicle parameter YAML; '' = packaged default (data/params-hv3.yaml)"),
    'wear': ('end-worn', "wear stage 'new' | 'mid-worn' | 'end-worn', or a conicity CSV path"),
    'bogie': ('active', "'active' (actuators replace one yaw damper per side) or 'passive'"),
    'rate_hz': (1000.0, 'plant step = state publication = control rate [Hz]'),
    'substeps': (4, 'RK4 sub-steps per plant step'),
    'clock_mode': ('lockstep', "'lockstep' (wait for each answer, publish /clock) or 'realtime'"),
    'profile': ('constant', "speed profile: 'constant' | 'ramp' | 'deceleration'"),
    'speed_kmh': (350.0, 'constant speed, and start speed of the ramp [km/h]'),
    'ramp_end_kmh': (400.0, 'ramp end speed [km/h]'),
    'ramp_duration_s': (60.0, 'ramp duration [s]'),
    'decel_start_kmh': (400.0, 'deceleration method: start speed [km/h]'),
    'decel_rate_kmh_per_s': (1.0, 'deceleration method: rate [km/h per s]'),
    'decel_end_kmh': (200.0, 'deceleration method: end speed [km/h]'),
    'duration_s': (0.0, 'run length [s]; 0 = until the profile ends (constant: forever)'),
    'initial_y_lead_mm': (3.0, 'initial leading-wheelset lateral displacement [mm] (frame '
                               'shifted laterally, no yaw)'),
    'actuator_delay_s': (0.0, 'actuator transport delay tau [s]'),
    'actuator_lag_s': (0.0, 'actuator first-order lag T_a [s]'),
    'actuator_force_max_n': (50000.0, 'actuator saturation F_max [N]'),
    'command_limit_n': (500000.0, 'largest accepted |command| [N]; larger = rejected'),
    'watchdog_s': (0.01, 'largest accepted command age [s] (wall clock in real time, sim time '
                         'in lockstep)'),
    'lockstep_timeout_s': (0.5, 'lockstep: wall-clock wait for the answer to a step [s]'),
    'wait_for_subscribers': (1, 'subscribers on vehicle_state to wait for before step 0'),
    'exit_on_end': (True, 'exit (code 0) when the run ends, after the last state'),
    'fallback_mode': ('damper', "fail-safe: 'damper' (the replaced yaw damper's force-velocity "
                                "law on the stroke rate) or 'idle' (zero force)"),
    'diagnostics_rate_hz': (1.0, 'rate of /diagnostics [Hz]'),
    'report_file': ('', "JSON file for the end-of-run figures (report()); '' = none"),
    'realtime_priority': (0, 'SCHED_FIFO priority 1-99 for this process (needs CAP_SYS_NICE '
                             'or root); 0 = normal scheduling'),
}

MODELS = ('hv3',)
PROFILES = ('constant', 'ramp', 'deceleration')
CLOCK_MODES = ('lockstep', 'realtime')
FALLBACK_MODES = ('damper', 'idle')
# After a lockstep timeout the simulator stops waiting the full timeout on every step: it waits
# this long (or the timeout, if shorter) until the controller answers again.
LOST_PROBE_S = 0.002
# A progress line on the log this often (wall clock), so a long run is visibly alive.
PROGRESS_PERIOD_S = 10.0
# EventsExecutor.spin_once(timeout) returns ~70-90 us after the timeout (and costs ~70 us
# even with timeout 0) in this rclpy build: the loop budgets for it.
SPIN_OVERSHOOT_S = 1e-4
RING = 8192  # publish times kept per seq (round trips and real-time staleness)


class ConfigError(ValueError):
    """A simulator parameter is invalid; the message names it and says why."""


@dataclass(frozen=True)
class SimConfig:
    """The simulator's parameters, validated (see PARAMETERS for meanings and defaults)."""

    model: str = 'hv3'
    params_file: str = ''
    wear: str = 'end-worn'
    bogie: str = 'active'
    rate_hz: float = 1000.0
    substeps: int = 4
    clock_mode: str = 'lockstep'
    profile: str = 'constant'
    speed_kmh: float = 350.0
    ramp_end_kmh: float = 400.0
    ramp_duration_s: float = 60.0
    decel_start_kmh: float = 400.0
    decel_rate_kmh_per_s: float = 1.0
    decel_end_kmh: float = 200.0
    duration_s: float = 0.0
    initial_y_lead_mm: float = 3.0
    actuator_delay_s: float = 0.0
    actuator_lag_s: float = 0.0
    actuator_force_max_n: float = 50000.0
    command_limit_n: float = 500000.0
    watchdog_s: float = 0.01
    lockstep_timeout_s: float = 0.5
    wait_for_subscribers: int = 1
    exit_on_end: bool = True
    fallback_mode: str = 'damper'
    diagnostics_rate_hz: float = 1.0
    report_file: str = ''
    realtime_priority: int = 0

    @classmethod
    def from_mapping(cls, values: dict) -> SimConfig:
        """Validate raw parameter values (numbers may come as int or float)."""
        v = {k: PARAMETERS[k][0] for k in PARAMETERS}
        for k, x in values.items():
            if k not in PARAMETERS:
                raise ConfigError(f'{k}: unknown simulator parameter')
            v[k] = x
        out = {}
        for k in ('model', 'params_file', 'wear', 'bogie', 'clock_mode', 'profile',
                  'fallback_mode', 'report_file'):
            if not isinstance(v[k], str):
                raise ConfigError(f'{k}: must be a string, got {v[k]!r}')
            out[k] = v[k]
        for k, choices in (('model', MODELS), ('bogie', ('active', 'passive')),
                           ('clock_mode', CLOCK_MODES), ('profile', PROFILES),
                           ('fallback_mode', FALLBACK_MODES)):
            if out[k] not in choices:
                extra = " ('full' is not available yet)" if k == 'model' else ''
                raise ConfigError(f'{k}: must be one of {", ".join(choices)}, got '
                                  f'{out[k]!r}{extra}')
        for k in ('substeps', 'wait_for_subscribers', 'realtime_priority'):
            x = v[k]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or \
                    (isinstance(x, float) and not x.is_integer()):
                raise ConfigError(f'{k}: must be an integer, got {x!r}')
            out[k] = int(x)
        if out['substeps'] < 1:
            raise ConfigError(f'substeps: must be >= 1, got {out["substeps"]}')
        if out['wait_for_subscribers'] < 0:
            raise ConfigError('wait_for_subscribers: must be >= 0')
        if not 0 <= out['realtime_priority'] <= 99:
            raise ConfigError('realtime_priority: must be 0 (off) or a SCHED_FIFO priority 1-99')
        if not isinstance(v['exit_on_end'], bool):
            raise ConfigError(f'exit_on_end: must be true or false, got {v["exit_on_end"]!r}')
        out['exit_on_end'] = v['exit_on_end']
        floats = [k for k, (d, _) in PARAMETERS.items() if isinstance(d, float)]
        for k in floats:
            x = v[k]
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ConfigError(f'{k}: must be a number, got {x!r}')
            x = float(x)
            if math.isnan(x) or (math.isinf(x) and k not in ('actuator_force_max_n',
                                                              'command_limit_n')):
                raise ConfigError(f'{k}: must be finite, got {x!r}')
            out[k] = x
        positive = ('rate_hz', 'speed_kmh', 'ramp_end_kmh', 'ramp_duration_s',
                    'decel_start_kmh', 'decel_rate_kmh_per_s', 'decel_end_kmh',
                    'actuator_force_max_n', 'command_limit_n', 'watchdog_s',
                    'lockstep_timeout_s', 'diagnostics_rate_hz')
        for k in positive:
            if not out[k] > 0.0:
                raise ConfigError(f'{k}: must be > 0, got {out[k]!r}')
        for k in ('duration_s', 'actuator_delay_s', 'actuator_lag_s'):
            if out[k] < 0.0:
                raise ConfigError(f'{k}: must be >= 0, got {out[k]!r}')
        if out['profile'] == 'deceleration' and not out['decel_end_kmh'] < out['decel_start_kmh']:
            raise ConfigError('decel_end_kmh: must be below decel_start_kmh')
        return cls(**out)


@dataclass
class Setup:
    """The core objects one configuration builds (shared by the node and by tests)."""

    params: HV3Params
    conicity: Conicity
    model: HV3Model
    profile: SpeedProfile
    x0: np.ndarray
    dt: float
    n_steps: int | None  # None: forever
    actuator: ActuatorModel | None
    n_actuators: int


def _conicity(wear: str, params: HV3Params) -> Conicity:
    if wear in params.conicity_tables or wear in STAGES:
        return Conicity.from_stage(wear, params)
    path = Path(wear).expanduser()
    if path.is_file():
        return Conicity.from_csv(path)
    raise ConfigError(f"wear: {wear!r} is neither a wear stage ({', '.join(STAGES)}) nor a "
                      f"readable CSV file")


def build_setup(cfg: SimConfig) -> Setup:
    """Parameters -> model, profile, initial state, actuator (raises ConfigError)."""
    try:
        params = load_params(cfg.params_file or None)
        conicity = _conicity(cfg.wear, params)
        model = HV3Model(params, conicity, cfg.bogie)
        if cfg.profile == 'constant':
            profile: SpeedProfile = ConstantSpeed(cfg.speed_kmh)
            t_end = None
        elif cfg.profile == 'ramp':
            profile = RampSpeed(cfg.speed_kmh, cfg.ramp_end_kmh, cfg.ramp_duration_s)
            t_end = cfg.ramp_duration_s
        else:
            profile = DecelerationProfile(cfg.decel_start_kmh, cfg.decel_rate_kmh_per_s,
                                          cfg.decel_end_kmh)
            t_end = profile.duration
        dt = 1.0 / cfg.rate_hz
        if cfg.duration_s > 0.0:
            t_end = cfg.duration_s
        n_steps = None if t_end is None else max(1, int(round(t_end / dt)))
        x0 = np.zeros(7)
        x0[0] = cfg.initial_y_lead_mm * 1e-3  # y_lead = y + a psi with psi = 0
        active = cfg.bogie == 'active'
        actuator = ActuatorModel(cfg.actuator_delay_s, cfg.actuator_lag_s,
                                 cfg.actuator_force_max_n, n_actuators=2,
                                 dt_hint=dt) if active else None
    except ConfigError:
        raise
    except (ParameterError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    return Setup(params, conicity, model, profile, x0, dt, n_steps, actuator,
                 2 if active else 0)


def set_realtime_priority(priority: int) -> str:
    """SCHED_FIFO at ``priority`` and locked memory for this process; '' on success, else why
    not (the node then runs with normal scheduling and says so)."""
    if priority <= 0:
        return ''
    try:  # every thread of the process: the DDS receive threads deliver the commands
        for tid in [0] + [int(t) for t in os.listdir('/proc/self/task')]:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return f'SCHED_FIFO {priority} refused ({exc})'
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(3) != 0:  # MCL_CURRENT | MCL_FUTURE
            return f'SCHED_FIFO {priority} set; mlockall failed (errno {ctypes.get_errno()})'
    except OSError as exc:
        return f'SCHED_FIFO {priority} set; mlockall unavailable ({exc})'
    return ''


def _stamp(msg_time, t_ns: int) -> None:
    msg_time.sec, msg_time.nanosec = divmod(t_ns, 1_000_000_000)


class SimulatorNode(Node):
    """The plant as a ROS node (see module docstring). Construct with ``parameter_overrides``
    (or a parameter file on the command line); ``run(executor)`` or ``step(executor)``."""

    def __init__(self, node_name: str = 'simulator', **kwargs):
        super().__init__(node_name, **kwargs)
        raw = {}
        for name, (default, desc) in PARAMETERS.items():
            descriptor = ParameterDescriptor(description=desc, read_only=True,
                                             dynamic_typing=True)
            raw[name] = self.declare_parameter(name, default, descriptor).value
        self.cfg = SimConfig.from_mapping(raw)
        self.setup = build_setup(self.cfg)
        s = self.setup
        self.dt = s.dt
        self.dt_ns = int(round(s.dt * 1e9))
        self.realtime = self.cfg.clock_mode == 'realtime'
        self.plant = Plant(s.model, s.profile, s.x0, s.dt, self.cfg.substeps, s.actuator)
        self.n_act = s.n_actuators
        self.n_steps = s.n_steps
        self.guard = CommandGuard(self.n_act, self.cfg.command_limit_n, self.cfg.watchdog_s)
        self.stats = LoopStats(self.cfg.rate_hz)
        yd = s.params.yaw_damper
        self._damper = (yd.c_y1, yd.c_y2, yd.v_y0, yd.h_y)
        self.saturation_steps = 0
        self.fallback_steps_total = 0
        self.lost = False  # lockstep: a timeout happened and no answer came since
        self.wait_commands = True
        self.done = False
        self.finished = False
        self.k = 0
        self._answered = -1  # newest seq any command (valid or not) answered
        self._published = -1  # newest seq published
        self._pub_time = np.full(RING, np.nan)
        self._pub_seq = np.full(RING, -1, dtype=np.int64)
        self._t0 = None
        self._next_diag = 0.0
        self._next_progress = 0.0
        self._work_est = 1e-4
        self._cpu0 = None
        self._wall0 = None
        self.slips = 0
        self._t_run_end = None
        self._cpu_run_end = None

        self.state_pub = self.create_publisher(VehicleState, 'vehicle_state', CONTROL_PUB_QOS)
        self.clock_pub = (self.create_publisher(Clock, '/clock', CLOCK_QOS)
                          if not self.realtime else None)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', DIAG_QOS)
        self.cmd_sub = self.create_subscription(ActuatorCommand, 'actuator_command',
                                                self._on_command, CONTROL_QOS)
        self._msg = VehicleState()
        self._msg.header.frame_id = self.cfg.model
        self._bogie = BogieState()
        self._msg.bogies = [self._bogie]
        self._clock_msg = Clock()
        why = set_realtime_priority(self.cfg.realtime_priority)
        if why:
            self.get_logger().warning(why)
        self._m: Measurement = self.plant.measure()
        self._build(self._m)
        self._warm_up()
        n = 'forever' if self.n_steps is None else f'{self.n_steps} steps'
        self.get_logger().info(
            f'simulator ready: {self.cfg.model} {self.cfg.bogie} bogie, wear {self.cfg.wear}, '
            f'{self.cfg.profile} profile, {self.cfg.rate_hz:g} Hz {self.cfg.clock_mode}, {n}; '
            f'actuator {s.actuator!r}')

    def _warm_up(self) -> None:
        """Run every code path of a step once on a copy (numba loads its cached kernels on the
        first call: ~5 ms that must not land in the first control period)."""
        twin = copy.deepcopy(self.plant)
        if self.n_act:
            f = passive_damper_force([0.0, 0.0], *self._damper)
            twin.apply_command(f, twin.t)
            twin.actuator.input_at(twin.t)
        twin.advance()
        twin.measure()
        g = CommandGuard(self.n_act, self.cfg.command_limit_n, self.cfg.watchdog_s)
        g.offer(0, [0.0] * self.n_act, 0.0, 0.0, 0)
        g.select(0.0)
        self.stats.summary()
        LoopStats(self.cfg.rate_hz).summary()

    # --- messages -------------------------------------------------------------------------------
    def _build(self, m: Measurement) -> None:
        msg = self._msg
        msg.seq = m.k
        _stamp(msg.header.stamp, m.k * self.dt_ns)
        msg.speed = m.speed
        b = self._bogie
        b.frame_yaw = m.psi
        b.frame_yaw_rate = m.psi_rate
        b.frame_lateral_acc_centre = m.frame_acc_centre
        b.frame_lateral_acc_sensor = m.frame_acc_sensor
        b.wheelset_lateral = [m.y_lead, m.y_trail]
        msg.carbody_lateral_acc = m.carbody_acc
        if self.n_act:
            msg.actuator_stroke = [m.stroke, -m.stroke]
            msg.actuator_stroke_rate = [m.stroke_rate, -m.stroke_rate]
            msg.actuator_force = [m.actuator_force, -m.actuator_force]
        msg.fallback = self.guard.in_fallback

    def _publish_state(self) -> float:
        k = self.k
        if self.clock_pub is not None:
            _stamp(self._clock_msg.clock, k * self.dt_ns)
            self.clock_pub.publish(self._clock_msg)
        t = time.perf_counter()
        self.state_pub.publish(self._msg)
        self._published = k
        i = k % RING
        self._pub_time[i] = t
        self._pub_seq[i] = k
        return t

    def _on_command(self, msg: ActuatorCommand) -> None:
        if self.finished:  # the run is over: an answer to the last state is neither applied
            return         # nor counted (the end-of-run report is already written)
        now = time.perf_counter()
        seq = int(msg.seq)
        if self._answered < seq <= self._published:
            self._answered = seq
        i = seq % RING
        t_pub = self._pub_time[i] if self._pub_seq[i] == seq else math.nan
        if not math.isnan(t_pub):
            self.stats.round_trip(now - t_pub)
        if self.realtime:
            t_origin = t_pub if not math.isnan(t_pub) else -math.inf
            verdict = self.guard.offer(seq, msg.force, t_origin, now, self._published)
        else:
            verdict = self.guard.offer(seq, msg.force, seq * self.dt, self.k * self.dt,
                                       self._published)
            if self.lost:  # the controller is back: wait for it again
                self.lost = False
        if verdict.rejected:
            self.get_logger().warning(f'command seq {seq} rejected ({verdict.status}): '
                                      f'{verdict.detail}', throttle_duration_sec=1.0)

    # --- the loop -------------------------------------------------------------------------------
    def wait_for_graph(self, executor, timeout_s: float | None = None) -> bool:
        """Wait for ``wait_for_subscribers`` subscribers on vehicle_state, then (up to 2 s) for
        a command publisher. Returns False on shutdown or timeout."""
        want = self.cfg.wait_for_subscribers
        t_start = time.monotonic()
        if want > 0:
            self.get_logger().info(f'waiting for {want} subscriber(s) on vehicle_state')
        while self.state_pub.get_subscription_count() < want:
            if not self.context.ok():
                return False
            if timeout_s is not None and time.monotonic() - t_start > timeout_s:
                return False
            self._spin(executor, 0.02)
        if want > 0 or self.n_act:
            t1 = time.monotonic()
            while self.cmd_sub.get_publisher_count() < 1 and time.monotonic() - t1 < 2.0:
                if not self.context.ok():
                    return False
                self._spin(executor, 0.02)
        if want > 0:
            t1 = time.monotonic()
            while time.monotonic() - t1 < 0.2:  # let both ends finish matching
                self._spin(executor, 0.02)
        # lockstep waits for answers when there are actuators to command or a controller
        self.wait_commands = self.n_act > 0 or self.cmd_sub.get_publisher_count() > 0
        return True

    def start(self) -> None:
        # everything allocated so far (numpy, scipy, numba, rclpy) leaves the cyclic GC's
        # generations: no multi-millisecond full collections inside the loop
        gc.collect()
        gc.freeze()
        self._t0 = time.perf_counter()
        self._wall0 = self._t0
        self._cpu0 = time.process_time()
        self._next_diag = self._t0 + 1.0 / self.cfg.diagnostics_rate_hz
        self._next_progress = self._t0 + PROGRESS_PERIOD_S

    def _spin(self, executor, timeout: float) -> None:
        executor.spin_once(timeout_sec=max(0.0, timeout))

    def step(self, executor) -> bool:
        """One cycle (publish state k, collect the answer, apply, advance). False when done."""
        if self.done:
            return False
        if self._t0 is None:
            self.start()
        if self.n_steps is not None and self.k >= self.n_steps:
            self._finish_run()
            return False
        if self.realtime:
            self._cycle_realtime(executor)
        else:
            self._cycle_lockstep(executor)
        return not self.done

    def _cycle_lockstep(self, executor) -> None:
        k = self.k
        t_pub = self._publish_state()
        if self.wait_commands:
            limit = min(self.cfg.lockstep_timeout_s, LOST_PROBE_S) if self.lost \
                else self.cfg.lockstep_timeout_s
            t_lim = t_pub + limit
            while self._answered < k:
                now = time.perf_counter()
                if now >= t_lim or not self.context.ok():
                    break
                self._spin(executor, t_lim - now)
            if self._answered < k:
                if not self.lost:
                    self.get_logger().warning(
                        f'lockstep: no answer for step {k} within {limit:g} s; fallback')
                self.guard.note_timeout()
                self.stats.missed()
                self.lost = True
        self._apply_and_advance(self.k * self.dt)
        t_end = time.perf_counter()
        self.stats.unpaced_cycle(t_pub, t_end)
        if t_end >= self._next_diag:
            self.publish_diagnostics()

    def _cycle_realtime(self, executor) -> None:
        k = self.k
        period = self.dt
        deadline = self._t0 + k * period
        now = time.perf_counter()
        if now - deadline > 10 * period:  # a long stall: re-anchor instead of a burst
            self.slips += 1
            self._t0 += (now - deadline)
            deadline = now
            self.stats.break_chain()
        # idle in the executor until ~500 us before the deadline (serving late commands), poll
        # it to ~300 us, then busy-wait: a spin_once can overshoot by 100 us or more, and an
        # idle margin of 200 us left 0.5 % of the 1 kHz cycles late (0.1-0.2 % with 500/300)
        while True:
            now = time.perf_counter()
            rest = deadline - now
            if rest <= 0.0:
                break
            if rest > 6e-4:
                self._spin(executor, rest - 5e-4 - SPIN_OVERSHOOT_S)
            elif rest > 3e-4:
                self._spin(executor, 0.0)
        t_pub = self._publish_state()
        # wait for the answer to k while the cycle's budget lasts
        budget_end = (deadline + period - self._work_est - min(1e-4, 0.1 * period)
                      - SPIN_OVERSHOOT_S)
        if self.n_act:
            while self._answered < k:
                now = time.perf_counter()
                if now >= budget_end:
                    self.stats.missed()
                    break
                self._spin(executor, budget_end - now)
        t_sel = time.perf_counter()
        self._apply_and_advance(t_sel)
        t_end = time.perf_counter()
        work = t_end - t_sel
        # decaying maximum of the step's own work, capped so that one preempted cycle does
        # not shrink the command budget of the following hundreds of cycles
        self._work_est = min(max(0.99 * self._work_est, work), 0.3 * period)
        self.stats.cycle(deadline, t_pub, t_end)
        nxt = deadline + period
        if t_end >= self._next_diag and nxt - t_end > 0.4 * period:
            self.publish_diagnostics()

    def _apply_and_advance(self, t_now: float) -> None:
        """Fail-safe selection, actuator, one plant step, next measurement and message."""
        plant = self.plant
        if self.n_act:
            sel = self.guard.select(t_now)
            if sel.fallback:
                m = self._m
                if self.cfg.fallback_mode == 'damper':
                    f = passive_damper_force([m.stroke_rate, -m.stroke_rate], *self._damper)
                else:
                    f = np.zeros(self.n_act)
                plant.apply_command(f, plant.t)
            elif sel.fresh:
                plant.apply_command(sel.forces, plant.t)
            u = plant.actuator.input_at(plant.t)
            if np.any(np.abs(u) >= plant.actuator.F_max):
                self.saturation_steps += 1
        plant.advance()
        self.k = plant.k
        self._m = plant.measure()
        self._build(self._m)

    def _finish_run(self) -> None:
        """Publish the last state (seq = n_steps) and mark the run done."""
        if self.finished:
            return
        self._publish_state()
        self._t_run_end = time.perf_counter()
        self._cpu_run_end = time.process_time()
        self.finished = True
        self.done = True
        self.state_pub.wait_for_all_acked(Duration(seconds=2.0))
        self.publish_diagnostics()
        if self.cfg.report_file:
            rep = self.report()
            rep['config'] = dataclasses.asdict(self.cfg)
            Path(self.cfg.report_file).write_text(json.dumps(rep, indent=1, default=str))
        s = self.stats.summary()
        g = self.guard.counters
        self.get_logger().info(
            f'run ended at step {self.k} (t = {self.plant.t:.3f} s): '
            f'{s["cycles"]} cycles, on time {100 * s["on_time_share"]:.2f} %, '
            f'overruns {s["overruns"]}, round trip p50/p99 '
            f'{1e3 * s["round_trip_s"]["p50"]:.3f}/{1e3 * s["round_trip_s"]["p99"]:.3f} ms, '
            f'fallback entries {g.fallback_entries} ({g.fallback_steps} steps), '
            f'rejected {g.rejected_total}, timeouts {g.timeouts}')

    def run(self, executor) -> None:
        """Wait for the graph, run to the end (or shutdown), then linger unless exit_on_end."""
        if not self.wait_for_graph(executor):
            return
        self.start()
        try:
            while self.context.ok() and self.step(executor):
                pass
            while self.context.ok() and not self.cfg.exit_on_end:
                self._spin(executor, 0.1)
                if time.perf_counter() >= self._next_diag:
                    self.publish_diagnostics()
        except ExternalShutdownException:
            pass

    # --- diagnostics ----------------------------------------------------------------------------
    def report(self, newest: int | None = None) -> dict:
        """Loop, fail-safe and actuator figures (the content of /diagnostics, as numbers)."""
        s = self.stats.summary(newest)
        t1 = self._t_run_end if self._t_run_end is not None else time.perf_counter()
        c1 = self._cpu_run_end if self._cpu_run_end is not None else time.process_time()
        wall = t1 - self._wall0 if self._wall0 else math.nan
        cpu = c1 - self._cpu0 if self._cpu0 is not None else math.nan
        s.update({
            'clock_mode': self.cfg.clock_mode,
            'step': self.k,
            'sim_time_s': self.plant.t,
            'wall_time_s': wall,
            'loop_rate_hz': self.k / wall if wall and wall > 0 else math.nan,
            'cpu_share': cpu / wall if wall and wall > 0 else math.nan,
            'fallback': self.guard.in_fallback,
            'fallback_reason': self.guard.fallback_reason if self.guard.in_fallback else '',
            'saturation_time_s': self.saturation_steps * self.dt,
            'slips': self.slips,
            'guard': self.guard.counters.as_dict(),
        })
        return s

    def publish_diagnostics(self) -> None:
        now = time.perf_counter()
        self._next_diag = now + 1.0 / self.cfg.diagnostics_rate_hz
        window = int(self.cfg.rate_hz / self.cfg.diagnostics_rate_hz)
        r = self.report(newest=window)
        g = r['guard']
        if now >= self._next_progress and self._t0 is not None and not self.done:
            self._next_progress = now + PROGRESS_PERIOD_S
            of = f'/{self.n_steps} ({100.0 * self.k / self.n_steps:.0f} %)' if self.n_steps else ''
            self.get_logger().info(
                f'step {self.k}{of}: t = {self.plant.t:.1f} s, '
                f'V = {3.6 * self.plant.speed():.1f} km/h, '
                f'y_lead = {1e3 * self.plant.measure().y_lead:+.2f} mm, '
                f'{r["loop_rate_hz"]:.0f} steps/s, fallback steps {g["fallback_steps"]}')
        st = DiagnosticStatus()
        st.name = f'{self.get_name()}: control loop'
        st.hardware_id = self.cfg.model
        if r['fallback']:
            st.level = DiagnosticStatus.WARN
            st.message = f'fallback ({r["fallback_reason"]})'
        elif self.realtime and r['on_time_share'] < 0.999:
            st.level = DiagnosticStatus.WARN
            st.message = 'cycles late'
        else:
            st.level = DiagnosticStatus.OK
            st.message = 'ok'

        def us(x):
            return f'{1e6 * x:.1f}'

        vals = [
            ('clock_mode', r['clock_mode']), ('step', str(r['step'])),
            ('sim_time_s', f'{r["sim_time_s"]:.6f}'),
            ('loop_rate_hz', f'{r["loop_rate_hz"]:.1f}'),
            ('cycles_window', str(r['cycles'])),
            ('on_time_share', f'{r["on_time_share"]:.5f}'),
            ('overruns', str(r['overruns'])), ('slips', str(r['slips'])),
            ('missed_answers', str(r['missed_answers'])),
            ('period_jitter_p50_us', us(r['period_jitter_s']['p50'])),
            ('period_jitter_p99_us', us(r['period_jitter_s']['p99'])),
            ('period_jitter_max_us', us(r['period_jitter_s']['max'])),
            ('command_latency_p50_us', us(r['round_trip_s']['p50'])),
            ('command_latency_p99_us', us(r['round_trip_s']['p99'])),
            ('command_latency_max_us', us(r['round_trip_s']['max'])),
            ('fallback', str(r['fallback']).lower()), ('fallback_reason', r['fallback_reason']),
            ('fallback_entries', str(g['fallback_entries'])),
            ('fallback_steps', str(g['fallback_steps'])),
            ('commands_accepted', str(g['accepted'])),
            ('commands_rejected', str(g['rejected_total'])),
            ('lockstep_timeouts', str(g['timeouts'])),
            ('saturation_time_s', f'{r["saturation_time_s"]:.4f}'),
            ('cpu_share', f'{r["cpu_share"]:.3f}'),
        ]
        vals += [(f'rejected_{k}', str(v)) for k, v in g['rejected'].items()]
        st.values = [KeyValue(key=k, value=v) for k, v in vals]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.diag_pub.publish(arr)


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    rc = 0
    try:
        node = SimulatorNode()
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
        executor.add_node(node)
        node.run(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f'simulator: invalid parameter: {exc}', file=sys.stderr)
        rc = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())

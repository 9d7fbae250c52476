"""Shared helpers of the node-graph tests (no tests here): an rclpy context, a recorder node,
a scripted fake controller, node processes, and the offline reference run."""

from __future__ import annotations

import contextlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hunting_control.qos import CONTROL_PUB_QOS
from hunting_msgs.msg import ActuatorCommand, VehicleState

QOS = 100
# The test's recorder reads like the project's recorder: transient-local, so samples sent while
# DDS discovery was still completing on its side are delivered once it matches. Its own queue
# holds a whole test run: in one SingleThreadedExecutor with the nodes, its callbacks can wait
# until the run ends, and a 1000-deep queue then dropped state 0 of 1001.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


@contextlib.contextmanager
def ros_context():
    """A fresh rclpy context (its own DDS participant set) for one test."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


def params(**kw) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


def executor_with(ctx, *nodes):
    # SingleThreadedExecutor, not EventsExecutor: the latter occasionally lost samples (2 states
    # of 3000 in the killed-controller test, ~1 run in 4) while the DDS reader still held them;
    # the tests' recorder must lose nothing, and the reader's depth absorbs its slower pace.
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    return ex


def spin_until(ex, cond, timeout: float) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return True
        ex.spin_once(timeout_sec=0.02)
    return cond()


class Recorder(Node):
    """Keeps every VehicleState and ActuatorCommand it hears (as numbers)."""

    def __init__(self, context, name: str = 'test_recorder'):
        super().__init__(name, context=context)
        self.states: list[tuple] = []
        self.vectors: list[dict] = []  # every bogie and every actuator, per state
        self.commands: dict[int, list[float]] = {}
        self.command_order: list[int] = []
        # seq -> DDS source timestamp (the simulator's write time, system clock, ns): when each
        # state went out, whatever this process's own scheduling delays
        self.state_source_ns: dict[int, int] = {}
        self.create_subscription(VehicleState, 'vehicle_state', self._on_state, RECORD_QOS)
        self.cmd_sub = self.create_subscription(ActuatorCommand, 'actuator_command',
                                                self._on_cmd, RECORD_QOS)
        self.diagnostics: list[dict] = []
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)

    def _on_diag(self, m: DiagnosticArray) -> None:
        for st in m.status:
            d = {kv.key: kv.value for kv in st.values}
            d['_level'] = int.from_bytes(st.level, 'little') if isinstance(st.level, bytes) \
                else int(st.level)
            d['_name'], d['_message'] = st.name, st.message
            self.diagnostics.append(d)

    def _on_state(self, m: VehicleState, info) -> None:
        self.state_source_ns[int(m.seq)] = int(info['source_timestamp'])
        b = m.bogies[0]
        f = list(m.actuator_force)
        self.states.append((m.seq, m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.speed,
                            b.frame_yaw, b.frame_yaw_rate, b.wheelset_lateral[0],
                            b.wheelset_lateral[1], f[0] if f else 0.0, float(m.fallback),
                            time.perf_counter(), b.frame_lateral_acc_centre,
                            b.frame_lateral_acc_sensor, m.carbody_lateral_acc))
        self.vectors.append({
            'frame_id': m.header.frame_id,
            'wheelset_lateral': [w for bb in m.bogies for w in bb.wheelset_lateral],
            'frame_yaw': [bb.frame_yaw for bb in m.bogies],
            'frame_yaw_rate': [bb.frame_yaw_rate for bb in m.bogies],
            'acc_sensor': [bb.frame_lateral_acc_sensor for bb in m.bogies],
            'stroke': list(m.actuator_stroke), 'stroke_rate': list(m.actuator_stroke_rate),
            'force': f})

    def _on_cmd(self, m: ActuatorCommand) -> None:
        self.commands[m.seq] = list(m.force)
        self.command_order.append(m.seq)

    def array(self) -> dict[str, np.ndarray]:
        keys = ('seq', 't', 'speed', 'psi', 'psi_rate', 'y_lead', 'y_trail', 'force', 'fallback',
                'arrival', 'acc_centre', 'acc_sensor', 'carbody_acc')
        a = np.array(self.states, dtype=float).reshape(-1, len(keys))
        return {k: a[:, i] for i, k in enumerate(keys)}


class ScriptedController(Node):
    """Answers state k with ``script(k, msg)`` -> list of forces, or None for no answer."""

    def __init__(self, context, script, name: str = 'scripted_controller'):
        super().__init__(name, context=context)
        self.script = script
        # the writer QoS of the real controller (transient-local: the recorder reads that way)
        self.pub = self.create_publisher(ActuatorCommand, 'actuator_command', CONTROL_PUB_QOS)
        self.create_subscription(VehicleState, 'vehicle_state', self._on_state, QOS)

    def _on_state(self, m: VehicleState) -> None:
        forces = self.script(m.seq, m)
        if forces is None:
            return
        c = ActuatorCommand(seq=m.seq, force=[float(f) for f in forces])
        c.header.stamp = m.header.stamp
        self.pub.publish(c)


def run_to_end(ex, rec, sim, n: int, timeout: float = 60.0, commands: bool = False) -> int:
    """Spin ``ex`` (the recorder's executor) until the simulator process ``sim`` exits (at most
    ``timeout`` s), then until ``rec`` holds all n + 1 states (state n is the end-of-run state)
    and, with ``commands`` (lockstep: every state 0..n-1 was answered), every command 0..n-1;
    the controller's last commands can come after the simulator's last state (CI, loaded:
    command 1998 of 2000 not yet heard). Returns the simulator's exit code."""
    t0 = time.monotonic()
    while sim.poll() is None and time.monotonic() - t0 < timeout:
        ex.spin_once(timeout_sec=0.05)
    spin_until(ex, lambda: len(rec.states) >= n + 1
               and (not commands or all(k in rec.commands for k in range(n))), 10.0)
    return sim.wait(timeout=5.0)


def _exe(name: str, module: str) -> list[str]:
    path = shutil.which(name)
    return [path] if path else [sys.executable, '-m', module]


def start_node(kind: str, env: dict, log: Path, **ros_params) -> subprocess.Popen:
    """Start the 'simulator' or 'controller' console script with -p name:=value overrides."""
    module = {'simulator': 'hunting_sim.simulator_node',
              'controller': 'hunting_control.controller_node'}[kind]
    args = _exe(kind, module) + ['--ros-args']
    for k, v in ros_params.items():
        if k == 'params_file_ros':
            args += ['--params-file', str(v)]
            continue
        if k == 'remap':  # ['from:=to', ...]
            for r in v:
                args += ['-r', r]
            continue
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        args += ['-p', f'{k}:={v}']
    fh = open(log, 'w')  # noqa: SIM115 - closed with the process by the caller's stop()
    return subprocess.Popen(args, env=env, stdout=fh, stderr=subprocess.STDOUT)


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def read_report(path: Path) -> dict:
    return json.loads(path.read_text())


def offline_run(*, model='hv3', wear='end-worn', bogie='active', gains=None, profile=None,
                duration_s=1.0, rate_hz=1000.0, substeps=4, y_lead_mm=3.0, tau=0.0, T_a=0.0,
                F_max=50000.0, conicity=None, track=None):
    """The offline closed loop (hunting_sim.closed_loop) of a simulator configuration, built
    from the physics API directly (not through the node's own builder). conicity: a Conicity
    instead of the wear stage; track: (spec, seed) of a lateral alignment
    (track_input.TrackInput.from_spec, generated over the run distance)."""
    from hunting_control.control_law import ControlGains
    from hunting_sim.actuator import ActuatorModel
    from hunting_sim.closed_loop import simulate_closed_loop
    from hunting_sim.conicity import Conicity
    from hunting_sim.full_vehicle import FullVehicleModel
    from hunting_sim.hv3 import HV3Model

    cls = {'hv3': HV3Model, 'full': FullVehicleModel}[model]
    p = cls.load_params(None)
    g = ControlGains(**(gains or {}))
    m = cls(p, conicity or Conicity.from_stage(wear, p), bogie,
            g if bogie == 'active' else None)
    x0 = m.equilibrium()
    x0[0] = y_lead_mm * 1e-3  # the guiding wheelset (HV3: the bogie) shifted
    act = ActuatorModel(tau, T_a, F_max, n_actuators=m.n_actuators, dt_hint=1.0 / rate_hz) \
        if bogie == 'active' else None
    trk = None
    if track is not None:
        from hunting_sim.track_input import TrackInput
        trk = TrackInput.from_spec(track[0], m, seed=track[1],
                                   length_m=TrackInput.run_distance(profile, duration_s))
    return simulate_closed_loop(m, profile, x0, duration_s, controller_rate=rate_hz,
                                gains=g if bogie == 'active' else None, actuator=act,
                                substeps=substeps, track=trk)


def max_rel_diff(a, b) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a - b)))


def compare_with_offline(rec: dict, res, n_steps: int) -> dict[str, float]:
    """Max relative difference per signal between recorded states 0..n_steps and the offline
    SimResult: state-derived signals and the accelerations (SimResult.outputs are evaluated with
    the input in effect at the sample instant, as Plant.measure does)."""
    seq = rec['seq'].astype(int)
    assert seq.tolist() == list(range(n_steps + 1)), 'states missing or out of order'
    o = res.outputs
    return {
        't': max_rel_diff(rec['t'], res.t[:n_steps + 1]),
        'speed': max_rel_diff(rec['speed'], res.speed[:n_steps + 1]),
        'psi': max_rel_diff(rec['psi'], o['psi'][:n_steps + 1]),
        'psi_rate': max_rel_diff(rec['psi_rate'], o['psi_rate'][:n_steps + 1]),
        'y_lead': max_rel_diff(rec['y_lead'], o['y_lead'][:n_steps + 1]),
        'y_trail': max_rel_diff(rec['y_trail'], o['y_trail'][:n_steps + 1]),
        'frame_acc_centre': max_rel_diff(rec['acc_centre'], o['frame_acc_centre'][:n_steps + 1]),
        'frame_acc_sensor': max_rel_diff(rec['acc_sensor'], o['frame_acc_sensor'][:n_steps + 1]),
        'carbody_acc': max_rel_diff(rec['carbody_acc'], o['carbody_acc'][:n_steps + 1]),
    }

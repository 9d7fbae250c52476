"""Simulator node: a vehicle plant (HV3 or the full vehicle) at a fixed step, closed over DDS
with any controller node. A thin shell: the configuration is ``sim_config``, the stepping loop
and its figures ``sim_loop``; this file declares the parameters and moves messages.

    ros2 run hunting_sim simulator --ros-args --params-file config/deceleration-lockstep.yaml
    simulator --ros-args -p model:=full -p clock_mode:=realtime      # project venv

``SimulatorNode.step(executor)`` runs one cycle, so a test can put this node and a controller
node in one executor and drive both; ``main`` runs the node alone with an ``EventsExecutor``.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.type_support import check_for_type_support
from rosgraph_msgs.msg import Clock

from hunting_control.node_cli import run_node
from hunting_control.parameter_snapshot import SNAPSHOT_QOS, SNAPSHOT_TOPIC, snapshot_message
from hunting_control.qos import CONTROL_PUB_QOS, CONTROL_QOS
from hunting_control.realtime import set_realtime_priority
from hunting_msgs.msg import ActuatorCommand, BogieState, ParameterSnapshot, VehicleState

from .command_sources import gid_key, graph_node_name, name_matches
from .plant import Measurement
from .sim_config import PARAMETERS, ConfigError, SimConfig, build_setup
from .sim_loop import SimulationLoop, report_json

__all__ = ['SimulatorNode', 'SimConfig', 'ConfigError', 'CONTROL_QOS', 'CONTROL_PUB_QOS',
           'PARAMETERS', 'build_setup', 'main']

CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)
DIAG_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)
# The executor (parameter services, graph events) is served every SERVICE_PERIOD_S, from a
# command wait of at least SERVICE_MIN_WAIT_S (spin_once(0) costs ~70 us)
SERVICE_PERIOD_S = 0.02
SERVICE_MIN_WAIT_S = 3e-4
_LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
           'ERROR': DiagnosticStatus.ERROR}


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
        self._executor = None
        realtime = self.cfg.clock_mode == 'realtime'
        self.state_pub = self.create_publisher(VehicleState, 'vehicle_state', CONTROL_PUB_QOS)
        self.clock_pub = (self.create_publisher(Clock, '/clock', CLOCK_QOS)
                          if not realtime else None)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', DIAG_QOS)
        # The commands are taken straight from their reader, each with its writer's GID (one
        # controller obeyed: fault 'stranger', docs/reliability.md), and waited for on a wait
        # set of that reader alone, not through the executor: an executor's spin_once costs
        # ~70 us and returned 0.1-3.6 ms after its timeout in 12 % of the 1 kHz cycles' answer
        # waits, the main source of late cycles (docs/reliability.md, 'The idle 1 kHz loop').
        # (This rclpy's EventsExecutor cannot call a subscription callback that takes the
        # message info either: "SystemError: null argument".) Depth 10: a stranger's flood
        # must not push the controller's command out of the queue.
        check_for_type_support(ActuatorCommand)  # what create_subscription does first
        self._cmd_reader = _rclpy.Subscription(
            self.handle, ActuatorCommand, 'actuator_command',
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE).get_c_qos_profile(), None)
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self.context.handle)
        self._shares_executor = False
        self._next_service = 0.0
        self._msg = VehicleState()
        self._msg.header.frame_id = self.cfg.model
        self._clock_msg = Clock()
        self.dt_ns = int(round(1e9 / self.cfg.rate_hz))
        self.loop = SimulationLoop(self.cfg, self)  # builds the plant; calls prepare()
        s = self.loop.setup
        self.dt = s.dt
        self.n_act = self.loop.n_act
        # the configuration on the record: every parameter, once (all are read-only)
        self._snapshot_pub = self.create_publisher(ParameterSnapshot, SNAPSHOT_TOPIC,
                                                   SNAPSHOT_QOS)
        self._snapshot_pub.publish(snapshot_message(self, dataclasses.asdict(self.cfg), -1))
        why = set_realtime_priority(self.cfg.realtime_priority)
        if why:
            self.get_logger().warning(why)
        n = 'forever' if s.n_steps is None else f'{s.n_steps} steps'
        self.get_logger().info(
            f'simulator ready: {self.cfg.model} {self.cfg.bogie} bogie, wear {s.conicity.name}, '
            f'{self.cfg.profile} profile, {self.cfg.rate_hz:g} Hz {self.cfg.clock_mode}, {n}; '
            f'actuator {s.actuator!r}; track '
            + ('perfect' if s.track is None else f'{s.track.source}, '
               f'{s.track.describe()["rms_mm"]:.2f} mm rms'))

    # --- what the loop needs from its transport -------------------------------------------------
    def prepare(self, m: Measurement, fallback: bool) -> None:
        """Build the VehicleState of step m.k (published by ``publish``)."""
        msg = self._msg
        msg.seq = m.k
        _stamp(msg.header.stamp, m.k * self.dt_ns)
        msg.speed = m.speed
        if len(msg.bogies) != len(m.frame_yaw):  # once: one BogieState per bogie, reused
            msg.bogies = [BogieState() for _ in m.frame_yaw]
        for j, b in enumerate(msg.bogies):
            b.frame_yaw = float(m.frame_yaw[j])
            b.frame_yaw_rate = float(m.frame_yaw_rate[j])
            b.frame_lateral_acc_centre = float(m.frame_acc_centre[j])
            b.frame_lateral_acc_sensor = float(m.frame_acc_sensor[j])
            b.wheelset_lateral = m.wheelset_lateral[j].tolist()
        msg.carbody_lateral_acc = m.carbody_acc
        if self.cfg.bogie == 'active':
            msg.actuator_stroke = m.stroke.tolist()
            msg.actuator_stroke_rate = m.stroke_rate.tolist()
            msg.actuator_force = m.actuator_force.tolist()
        msg.fallback = fallback

    def publish(self, k: int) -> None:
        if self.clock_pub is not None:
            _stamp(self._clock_msg.clock, k * self.dt_ns)
            self.clock_pub.publish(self._clock_msg)
        self.state_pub.publish(self._msg)

    def spin(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for commands and hand every one to the loop. The executor
        (parameter services, other callbacks) is served without waiting every
        SERVICE_PERIOD_S, when the wait leaves time for it."""
        ex = self._executor
        if self._shares_executor:
            # another node in this executor (a test driving simulator and controller in one
            # process): it must run for the answer to come, so spin it in short slices
            ex.spin_once(timeout_sec=min(max(0.0, timeout), 2e-4))
            self._take_commands()
            return
        now = time.perf_counter()
        if timeout >= SERVICE_MIN_WAIT_S and now >= self._next_service:
            ex.spin_once(timeout_sec=0.0)
            self._next_service = now + SERVICE_PERIOD_S
            timeout -= time.perf_counter() - now
        if self._take_commands() == 0 and timeout > 0.0:
            ws = self._wait_set
            ws.clear_entities()
            ws.add_subscription(self._cmd_reader)
            # in slices of at most 50 ms, so that a shutdown is seen (the caller checks ok())
            ws.wait(int(min(timeout, 0.05) * 1e9))
            self._take_commands()

    def _use_executor(self, executor) -> None:
        self._executor = executor
        self._shares_executor = len(executor.get_nodes()) > 1

    def ok(self) -> bool:
        return self.context.ok()

    def log(self, level: str, text: str) -> None:
        logger = self.get_logger()
        if level == 'error':
            logger.error(text)
        elif level == 'warning':
            logger.warning(text, throttle_duration_sec=1.0)
        elif level == 'event':  # frequent state changes (fallback episodes): at most 1/s
            logger.info(text, throttle_duration_sec=1.0)
        else:
            logger.info(text)

    def diagnostics(self) -> None:
        level, message, vals = self.loop.diagnostic_status()
        st = DiagnosticStatus()
        st.name = f'{self.get_name()}: control loop'
        st.hardware_id = self.cfg.model
        st.level = _LEVELS[level]
        st.message = message
        st.values = [KeyValue(key=k, value=v) for k, v in vals]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.diag_pub.publish(arr)

    def _take_commands(self) -> int:
        take = self._cmd_reader.take_message
        n = 0
        while (got := take(ActuatorCommand, False)) is not None:
            msg, info = got
            self.loop.on_command(msg.seq, msg.force, source=info.get('publisher_gid'),
                                 sender=msg.sender)
            n += 1
        return n

    def lookup_publisher(self, key: bytes) -> tuple[str | None, bool]:
        """(fully qualified node name or None, still in the graph) of the actuator_command
        writer with GID ``key`` (CommandSources' view of the ROS graph)."""
        for info in self.get_publishers_info_by_topic(self._cmd_reader.get_topic_name()):
            if gid_key(info.endpoint_gid) == key:
                return graph_node_name(info.node_namespace, info.node_name), True
        return None, False

    def destroy_node(self):
        self._wait_set.destroy_when_not_in_use()
        self._cmd_reader.destroy_when_not_in_use()
        return super().destroy_node()

    @property
    def exit_code(self) -> int:
        """0, or the divergence's code (3 derailment, 4 non-finite state)."""
        d = self.loop.divergence
        return 0 if d is None else d.exit_code

    # --- running --------------------------------------------------------------------------------
    def wait_for_graph(self, executor, timeout_s: float | None = None) -> bool:
        """Wait for ``wait_for_subscribers`` subscribers on vehicle_state, then (up to 2 s) for
        a command publisher. Returns False on shutdown or timeout."""
        self._use_executor(executor)
        want = self.cfg.wait_for_subscribers
        t_start = time.monotonic()
        if want > 0:
            self.get_logger().info(f'waiting for {want} subscriber(s) on vehicle_state')
        while self.state_pub.get_subscription_count() < want:
            if not self.context.ok():
                return False
            if timeout_s is not None and time.monotonic() - t_start > timeout_s:
                return False
            self.spin(0.02)
        if want > 0 or self.n_act:
            t1 = time.monotonic()
            while self._cmd_reader.get_publisher_count() < 1 and time.monotonic() - t1 < 2.0:
                if not self.context.ok():
                    return False
                self.spin(0.02)
        if want > 0:
            t1 = time.monotonic()
            while time.monotonic() - t1 < 0.2:  # let both ends finish matching
                self.spin(0.02)
        self._preset_controller()
        # lockstep waits for answers when there are actuators to command or a controller
        self.loop.wait_commands = self.n_act > 0 or self._cmd_reader.get_publisher_count() > 0
        return True

    def _preset_controller(self) -> None:
        """The first matched publisher is the controller: when one writer (of the named node)
        is matched before step 0, it is the one obeyed (CommandSources.preset)."""
        want = self.cfg.controller_node_name
        infos = []
        for i in self.get_publishers_info_by_topic(self._cmd_reader.get_topic_name()):
            name = graph_node_name(i.node_namespace, i.node_name)
            if not want or name_matches(want, name):
                infos.append((i.endpoint_gid, name))
        if len(infos) == 1 and self.loop.sources.preset(*infos[0]):
            self.get_logger().info(f'obeying actuator_command from {infos[0][1]} only')
        elif len(infos) > 1:
            self.get_logger().warning(
                f'{len(infos)} publishers on actuator_command at start '
                f'({", ".join(str(n) for _, n in infos)}): the first to answer is obeyed; '
                f'set controller_node_name')

    def step(self, executor) -> bool:
        """One cycle (publish state k, collect the answer, apply, advance). False when done."""
        if executor is not self._executor:
            self._use_executor(executor)
        more = self.loop.step()
        if not more and self.loop.finished and not getattr(self, '_reported', False):
            self._end_of_run()
        return more

    def _end_of_run(self) -> None:
        self._reported = True
        self.state_pub.wait_for_all_acked(Duration(seconds=2.0))
        self.diagnostics()
        if self.cfg.report_file:
            rep = self.report()
            rep['config'] = dataclasses.asdict(self.cfg)
            Path(self.cfg.report_file).write_text(report_json(rep))
        self.get_logger().info(self.loop.summary_line())

    def report(self, newest: int | None = None) -> dict:
        return self.loop.report(newest)

    @property
    def plant(self):
        return self.loop.plant

    @property
    def guard(self):
        return self.loop.guard

    @property
    def done(self) -> bool:
        return self.loop.done

    @property
    def k(self) -> int:
        """The current step (the next state to publish)."""
        return self.loop.k

    @property
    def saturation_steps(self) -> int:
        return self.loop.saturation_steps

    def start(self) -> None:
        self.loop.start()

    def run(self, executor) -> int:
        """Wait for the graph, run to the end (or shutdown), then linger unless exit_on_end
        (not after a divergence). Returns the exit code (``exit_code``)."""
        if not self.wait_for_graph(executor):
            return 0
        self.loop.start()
        try:
            while self.context.ok() and self.step(executor):
                pass
            while self.context.ok() and not self.cfg.exit_on_end and \
                    self.loop.divergence is None:
                self.spin(0.1)
                if self.loop.diagnostics_due(time.perf_counter()):
                    self.diagnostics()
        except ExternalShutdownException:
            pass
        return self.exit_code


SUMMARY = ('simulator: the vehicle plant (HV3 or the full vehicle) stepped at rate_hz, '
           'publishing vehicle_state and applying actuator_command through the actuator model '
           'and the fail-safe; lockstep (waits for each answer, publishes /clock) or real time.')
EXAMPLES = [
    'simulator --ros-args --params-file hunting_sim/config/deceleration-lockstep.yaml',
    'simulator --ros-args -p model:=full -p clock_mode:=realtime -p speed_kmh:=350.0',
    'simulator --ros-args -p bogie:=passive -p profile:=deceleration -p wait_for_subscribers:=1',
]


def main(args=None) -> int:
    return run_node(list(sys.argv if args is None else args), 'simulator', PARAMETERS, SUMMARY,
                    EXAMPLES, SimulatorNode, lambda node, ex: node.run(ex))


if __name__ == '__main__':
    sys.exit(main())

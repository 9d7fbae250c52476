"""Controller node: answers every VehicleState with an ActuatorCommand (docs/graph.md).

    ros2 run hunting_control controller --ros-args --params-file config/controller.yaml
    controller --ros-args -p k1:=2e6 -p c1:=1e5 -p use_sim_time:=true      # project venv

A thin shell around ``hunting_control.control_law``: for each actuator i of the state message,

    force[i] = control_force(gains, actuator_stroke[i], actuator_stroke_rate[i])

(the same function the offline closed loop calls, so a lockstep run reproduces it bit for bit);
``seq`` is copied from the state; the header stamp is the state's stamp under sim time (the
clock the simulator publishes is at that instant when the state goes out), the node's clock
otherwise.

Parameters: k1 [N/m], c1 [N s/m], k2 [N/m^2], k3 [N/m^3], c3 [N s^3/m^3] (SI; any real finite
number, negative values allowed: a negative stiffness or damping is a legitimate experiment;
the simulator's command limit and saturation bound the force), mode 'active' | 'passive'
(passive: zero force on every actuator, still answering every state so lockstep keeps going),
control_signal 'own' | 'front' (full vehicle: each bogie's own frame yaw, or the front frame's
for all four actuators), force_limit_n [N] (the demand is clipped to it; 0 = no limit).
All can change while running; a change is validated in the parameter callback (a non-finite or
non-numeric gain or an unknown mode is refused with a reason and the old value kept) and takes
effect on the next command.

Parameter snapshot: the gains and the mode are published complete on ``/controller/parameters``
(``hunting_msgs/ParameterSnapshot``, transient-local) at start and after every accepted change,
with the last state answered before the change (``hunting_control.parameter_snapshot``): every
recording holds what the controller ran with.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from hunting_control.control_law import ControlGains
from hunting_control.node_cli import run_node
from hunting_control.parameter_snapshot import SNAPSHOT_QOS, SNAPSHOT_TOPIC, snapshot_message
from hunting_control.qos import CONTROL_PUB_QOS, CONTROL_QOS
from hunting_control.realtime import set_realtime_priority, validate_realtime_priority
from hunting_control.state_watch import StateWatch
from hunting_control.stroke_controller import SIGNALS, StrokeController, validate_force_limit
from hunting_msgs.msg import ActuatorCommand, ParameterSnapshot, VehicleState

__all__ = ['ControllerNode', 'CONTROL_QOS', 'CONTROL_PUB_QOS', 'main', 'validate_gain',
           'validate_mode']

GAIN_NAMES = ('k1', 'c1', 'k2', 'k3', 'c3')
GAIN_UNITS = {'k1': 'N/m', 'c1': 'N s/m', 'k2': 'N/m^2', 'k3': 'N/m^3', 'c3': 'N s^3/m^3'}
MODES = ('active', 'passive')
# name -> (default, description): what --help prints and what the node declares
PARAMETERS: dict[str, tuple[object, str]] = {
    **{n: (0.0, f'control gain {n} [{GAIN_UNITS[n]}] of F = k1 s + c1 sdot + k2 s|s| + k3 s^3 '
                f'+ c3 sdot^3 (any finite real, negative allowed)' if n == 'k1' else
           f'control gain {n} [{GAIN_UNITS[n]}]') for n in GAIN_NAMES},
    'mode': ('active', "'active' (the control law) or 'passive' (zero force on every "
                       "actuator, still answering every state)"),
    'control_signal': ('own', "'own' (each bogie's frame yaw relative to the car body) or "
                              "'front' (the front frame's for every actuator; full vehicle)"),
    'force_limit_n': (0.0, 'the demand is clipped to +-force_limit_n [N]; 0 = no limit'),
    'realtime_priority': (0, 'SCHED_FIFO priority 1-99 for this process (needs CAP_SYS_NICE or '
                             'root); 0 = normal scheduling (read-only)'),
    'state_timeout_s': (1.0, 'no vehicle_state for longer than this [s] (wall clock): the '
                             'simulator is reported gone; the controller keeps running and '
                             'serves the next one (read-only)'),
}
SUMMARY = ('controller: answers every VehicleState on vehicle_state with an ActuatorCommand on '
           'actuator_command (same seq): the stroke-feedback law per actuator. Gains, mode, '
           'control_signal and force_limit_n can change while running.')
EXAMPLES = ['controller --ros-args -p k1:=4.0e6 -p c1:=1.0e5 -p use_sim_time:=true',
            'controller --ros-args --params-file hunting_control/config/paper-cubic.yaml',
            'hunting param set /controller k1 6e6        # while it runs']


def _number(value):
    """A numeric parameter value: numbers, and numeric strings such as '6e6' (the ros2 CLI and
    YAML 1.1 read 6e6 as a string); None when it is not one."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def validate_gain(name: str, value) -> str:
    """'' when ``value`` is acceptable for gain ``name``, else the reason it is refused."""
    v = _number(value)
    if v is None:
        return f'{name}: must be a real number ({GAIN_UNITS[name]}), got {value!r}'
    if not math.isfinite(v):
        return f'{name}: must be finite, got {value!r}'
    return ''


def validate_mode(value) -> str:
    if value not in MODES:
        return f"mode: must be 'active' or 'passive', got {value!r}"
    return ''


class ControllerNode(Node):
    """The stroke-feedback controller of model.md on the messages of hunting_msgs."""

    def __init__(self, node_name: str = 'controller', **kwargs):
        super().__init__(node_name, **kwargs)
        self._values = {n: 0.0 for n in GAIN_NAMES}
        self._mode = 'active'
        self._signal = 'own'
        self._force_limit = 0.0
        self.gains = ControlGains()
        self.core = StrokeController()
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        values = {}
        for name, (default, desc) in PARAMETERS.items():
            values[name] = self.declare_parameter(name, default, ParameterDescriptor(
                description=desc, dynamic_typing=True,
                read_only=name in ('realtime_priority', 'state_timeout_s'))).value
        reason = validate_realtime_priority(values['realtime_priority'])
        if reason:
            raise ValueError(reason)  # run_node: one line, exit 2
        prio = int(values['realtime_priority'])
        why = set_realtime_priority(int(prio), lock_memory=False)
        if why:
            self.get_logger().warning(why)
        # raises ValueError with the rule: run_node prints it as an invalid parameter (exit 2)
        self.state_watch = StateWatch(values['state_timeout_s'])
        self.commands_sent = 0
        self.states_received = 0
        self._last_seq = -1
        self._snapshot_pub = self.create_publisher(ParameterSnapshot, SNAPSHOT_TOPIC,
                                                   SNAPSHOT_QOS)
        self._publish_snapshot()
        self.add_post_set_parameters_callback(lambda _params: self._publish_snapshot())
        self._pub = self.create_publisher(ActuatorCommand, 'actuator_command',
                                          CONTROL_PUB_QOS)
        # who computed each command: the simulator obeys a restarted controller on it before
        # the DDS graph names the new writer (hunting_sim/command_sources.py)
        self._sender = self.get_fully_qualified_name()
        self._sub = self.create_subscription(VehicleState, 'vehicle_state', self._on_state,
                                             CONTROL_QOS)
        # warm-up: the first law evaluation and message conversion are slow (lazy imports,
        # type support); do them now, not in the first control period
        warm = ActuatorCommand(seq=0, force=self.compute([0.0, 0.0], [0.0, 0.0]).tolist())
        del warm
        self.get_logger().info(f'controller ready: mode={self._mode} gains={self.gains}')

    # --- parameters -----------------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = dict(self._values)
        mode = self._mode
        signal = self._signal
        limit = self._force_limit
        sim_time = self._sim_time
        for p in params:
            if p.name in GAIN_NAMES:
                reason = validate_gain(p.name, p.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                values[p.name] = _number(p.value)
            elif p.name == 'mode':
                reason = validate_mode(p.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                mode = p.value
            elif p.name == 'control_signal':
                if p.value not in SIGNALS:
                    return SetParametersResult(
                        successful=False,
                        reason=f"control_signal: must be 'own' or 'front', got {p.value!r}")
                signal = p.value
            elif p.name == 'force_limit_n':
                v = _number(p.value)
                reason = validate_force_limit(v if v is not None else p.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                limit = v
            elif p.name == 'use_sim_time':
                sim_time = p.value is True
        try:
            gains = ControlGains(**values)
        except ValueError as exc:  # pragma: no cover - validate_gain already refuses these
            return SetParametersResult(successful=False, reason=str(exc))
        # one reference swap: the next state callback sees the new law as a whole
        self._values, self._mode, self.gains = values, mode, gains
        self._signal, self._force_limit = signal, limit
        self.core = StrokeController(gains, mode, signal, limit)
        self._sim_time = sim_time
        return SetParametersResult(successful=True)

    def _publish_snapshot(self) -> None:
        self._snapshot_pub.publish(snapshot_message(
            self, {**self._values, 'mode': self._mode, 'control_signal': self._signal,
                   'force_limit_n': self._force_limit}, self._last_seq))

    @property
    def mode(self) -> str:
        return self._mode

    # --- the loop -------------------------------------------------------------------------------
    def compute(self, stroke, stroke_rate) -> np.ndarray:
        """Force per actuator [N] for the given strokes [m] and stroke rates [m/s]."""
        return self.core.compute(stroke, stroke_rate)

    def _on_state(self, msg: VehicleState) -> None:
        self.states_received += 1
        line = self.state_watch.note_state(time.monotonic())
        if line:
            self.get_logger().info(line)
        self._last_seq = msg.seq
        cmd = ActuatorCommand()
        cmd.seq = msg.seq
        if self._sim_time:
            cmd.header.stamp = msg.header.stamp
        else:
            cmd.header.stamp = self.get_clock().now().to_msg()
        cmd.header.frame_id = msg.header.frame_id
        cmd.force = self.compute(msg.actuator_stroke, msg.actuator_stroke_rate).tolist()
        cmd.sender = self._sender
        self._pub.publish(cmd)
        self.commands_sent += 1


def _spin(node, executor) -> None:
    # spin_once in a loop, not executor.spin(): in this rclpy build EventsExecutor.spin()
    # busy-waits at 100 % CPU and ignores SIGINT (docs/graph.md, 'Executors').
    watch = node.state_watch
    period = min(0.5, watch.timeout_s / 4)
    while node.context.ok():
        executor.spin_once(timeout_sec=period)
        line = watch.check(time.monotonic())
        if line:
            node.get_logger().warning(line)


def main(args=None) -> int:
    return run_node(list(sys.argv if args is None else args), 'controller', PARAMETERS, SUMMARY,
                    EXAMPLES, ControllerNode, _spin)


if __name__ == '__main__':
    sys.exit(main())

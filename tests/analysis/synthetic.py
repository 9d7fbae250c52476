"""Synthetic recordings with known content, written as real MCAP bags through the project's
recorder core (hunting_analysis.recorder.BagRecorder); messages serialized by rosbags from the
installed .msg definitions (not by the project's reader). No tests here.

    rec = Record.deceleration(...)        # arrays with known answers
    write_bag(tmp_path / "bag", rec)      # /vehicle_state, /actuator_command, /clock, ...
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hunting_analysis import msg_definitions as md
from hunting_analysis.recorder import BagRecorder

VS = "hunting_msgs/msg/VehicleState"
AC = "hunting_msgs/msg/ActuatorCommand"
CLOCK = "rosgraph_msgs/msg/Clock"
ALARM = "hunting_msgs/msg/HuntingAlarm"
SNAP = "hunting_msgs/msg/ParameterSnapshot"
DIAG = "diagnostic_msgs/msg/DiagnosticArray"
T0_NS = 1_700_000_000_000_000_000
QOS = [{"history": 1, "depth": 1000, "reliability": 1, "durability": 1}]


def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.EMPTY)
    for t in (VS, AC, CLOCK, ALARM, SNAP, DIAG):
        ts.register(get_types_from_msg(md.full_definition(t), t))
    return ts


@dataclass
class Record:
    """Time histories of one run, SI units; n samples, nb bogies, 2 nb actuators."""

    t: np.ndarray
    speed: np.ndarray
    wheelsets: np.ndarray        # n x (2 nb): bogie 0 lead, trail, bogie 1 lead, trail
    acc_sensor: np.ndarray       # n x nb
    stroke: np.ndarray           # n x (2 nb)
    stroke_rate: np.ndarray
    force: np.ndarray            # applied (VehicleState.actuator_force)
    command: np.ndarray | None   # demanded (ActuatorCommand.force), None: no commands
    fallback: np.ndarray
    frame_id: str = "hv3"
    latency_ns: int = 300_000    # command receive time after its state's
    wall_per_step_ns: int = 400_000  # receive-time spacing of the states (lockstep: < 1 ms)
    extra: dict = field(default_factory=dict)

    @property
    def n_bogies(self) -> int:
        return self.acc_sensor.shape[1]

    @classmethod
    def deceleration(cls, *, f=6.0, amp=5e-3, t_decay=20.0, tau=0.3, T=30.0, dt=1e-3,
                     acc_amp=12.0, n_bogies=1, v0_kmh=400.0, rate_kmh_s=2.0, gains=None,
                     f_max=None):
        """Hunting at f Hz, amplitude amp, until t_decay, then y ~ exp(-(t - t_decay)/tau);
        speed falls linearly from v0 at rate_kmh_s. Frame acceleration at the sensor in phase,
        acc_amp m/s^2 while hunting. Strokes follow y (1e-2 y), forces = the law of ``gains``
        on them (demanded = applied; saturated at f_max when given)."""
        t = np.arange(0.0, T, dt)
        v = (v0_kmh - rate_kmh_s * t) / 3.6
        a = np.where(t < t_decay, amp, amp * np.exp(-(t - t_decay) / tau))
        y = a * np.sin(2 * np.pi * f * t)
        acc = (acc_amp / amp) * y
        n = t.size
        wheelsets = np.column_stack([y if k % 2 == 0 else 0.8 * y for k in range(2 * n_bogies)])
        accs = np.column_stack([acc * (1.0 if b == 0 else 0.5) for b in range(n_bogies)])
        s = 1e-2 * y
        sd = np.gradient(s, t)
        strokes = np.column_stack([s if k % 2 == 0 else -s for k in range(2 * n_bogies)])
        rates = np.column_stack([sd if k % 2 == 0 else -sd for k in range(2 * n_bogies)])
        from hunting_control.control_law import ControlGains, control_force

        g = ControlGains(**(gains or {"k1": 6e6, "c1": 2e5}))
        force = control_force(g, strokes, rates)
        applied = np.clip(force, -f_max, f_max) if f_max else force
        return cls(t, v, wheelsets, accs, strokes, rates, applied, force,
                   np.zeros(n, dtype=bool), frame_id="full" if n_bogies == 2 else "hv3")


def _state(ts, rec: Record, k: int):
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Bogie = T["hunting_msgs/msg/BogieState"]
    ns = int(round(rec.t[k] * 1e9))
    sec, nsec = divmod(ns, 1_000_000_000)
    bogies = [Bogie(frame_yaw=0.0, frame_yaw_rate=0.0, frame_lateral_acc_centre=0.0,
                    frame_lateral_acc_sensor=float(rec.acc_sensor[k, b]),
                    wheelset_lateral=np.array(rec.wheelsets[k, 2 * b:2 * b + 2], float))
              for b in range(rec.n_bogies)]
    return T[VS](header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=rec.frame_id),
                 seq=k, speed=float(rec.speed[k]), bogies=bogies, carbody_lateral_acc=0.0,
                 actuator_stroke=np.array(rec.stroke[k], float),
                 actuator_stroke_rate=np.array(rec.stroke_rate[k], float),
                 actuator_force=np.array(rec.force[k], float), fallback=bool(rec.fallback[k]))


def snapshot(ts, node: str, values: dict, last_seq: int = -1, stamp_ns: int = 0):
    """A ParameterSnapshot as the nodes publish it (rcl_interfaces/Parameter entries)."""
    T = ts.types
    PV, P = T["rcl_interfaces/msg/ParameterValue"], T["rcl_interfaces/msg/Parameter"]

    def value(v):
        kw = dict(type=0, bool_value=False, integer_value=0, double_value=0.0, string_value="",
                  byte_array_value=np.array([], np.uint8), bool_array_value=np.array([], bool),
                  integer_array_value=np.array([], np.int64),
                  double_array_value=np.array([], np.float64), string_array_value=[])
        if isinstance(v, bool):
            kw.update(type=1, bool_value=v)
        elif isinstance(v, int):
            kw.update(type=2, integer_value=v)
        elif isinstance(v, float):
            kw.update(type=3, double_value=v)
        else:
            kw.update(type=4, string_value=str(v))
        return PV(**kw)

    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return T[SNAP](header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=node), node=node,
                   last_seq_before=last_seq,
                   parameters=[P(name=k, value=value(v)) for k, v in values.items()])


def write_bag(path: Path, rec: Record, *, clock: bool = False, chunk_size: int = 256 * 1024,
              snapshots: list[tuple[str, object]] | None = None, skip_states=(),
              extra_messages: list[tuple[str, str, int, object]] | None = None) -> Path:
    """Write ``rec`` as a rosbag2/MCAP bag; ``snapshots``: (topic, ParameterSnapshot) written
    first; ``extra_messages``: (topic, type, log_time_ns, message). Returns the bag dir."""
    ts = typestore()
    w = BagRecorder(path, chunk_size=chunk_size, expect_seq_from=0)
    w.add_topic("/vehicle_state", VS, QOS)
    if rec.command is not None:
        w.add_topic("/actuator_command", AC, QOS)
    if clock:
        w.add_topic("/clock", CLOCK, QOS)
    for topic, msg in snapshots or []:
        if not w.has_topic(topic):
            w.add_topic(topic, SNAP, QOS)
        w.write(topic, bytes(ts.serialize_cdr(msg, SNAP)), T0_NS - 1000)
    extras = sorted(extra_messages or [], key=lambda e: e[2])
    T = ts.types
    Header = T["std_msgs/msg/Header"]
    j = 0
    for k in range(rec.t.size):
        lt = T0_NS + k * rec.wall_per_step_ns
        while j < len(extras) and extras[j][2] <= lt:
            topic, mtype, elt, m = extras[j]
            if not w.has_topic(topic):
                w.add_topic(topic, mtype, QOS)
            w.write(topic, bytes(ts.serialize_cdr(m, mtype)), elt)
            j += 1
        if k in skip_states:
            continue
        st = _state(ts, rec, k)
        if clock:
            w.write("/clock", bytes(ts.serialize_cdr(T[CLOCK](clock=st.header.stamp), CLOCK)),
                    lt - 1000)
        w.write("/vehicle_state", bytes(ts.serialize_cdr(st, VS)), lt, lt - 50_000)
        if rec.command is not None:
            cmd = T[AC](header=Header(stamp=st.header.stamp, frame_id=rec.frame_id), seq=k,
                        force=np.array(rec.command[k], float), sender="/controller")
            w.write("/actuator_command", bytes(ts.serialize_cdr(cmd, AC)),
                    lt + rec.latency_ns, lt + rec.latency_ns - 20_000)
    for topic, mtype, elt, m in extras[j:]:
        if not w.has_topic(topic):
            w.add_topic(topic, mtype, QOS)
        w.write(topic, bytes(ts.serialize_cdr(m, mtype)), elt)
    w.close()
    return path

"""A stand-in publisher for recorder tests and the recorder benchmark (real rclpy, real DDS).

    python tests/e2e/graph_peers.py --count 3000 --rate 1000 --out pub.json [--wait-subs 1]

Publishes, like the simulator and controller do, ``vehicle_state`` (VehicleState, seq 0..N-1)
and ``actuator_command`` (ActuatorCommand answering each seq), ``/clock`` every step and
``/diagnostics`` every 100 steps, all reliable with depth 1000. Before step 0 it waits until
``--wait-subs`` subscribers are matched on vehicle_state (the simulator's wait_for_subscribers)
and on actuator_command. Message k carries a known function of k, so tests can check content.
Writes {topic: published count} and timing to --out. ``--forever`` publishes until SIGINT/TERM.
"""

from __future__ import annotations

import argparse
import json
import signal
import time

QOS_DEPTH = 1000


def state_for(k: int, VehicleState, BogieState):
    m = VehicleState()
    m.seq = k
    m.header.frame_id = "hv3"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
    m.speed = 400.0 / 3.6 - 1e-4 * k
    m.bogies = [BogieState(frame_yaw=1e-6 * k, frame_yaw_rate=-1e-5 * k,
                           frame_lateral_acc_centre=0.01 * k, frame_lateral_acc_sensor=0.02 * k,
                           wheelset_lateral=[1e-7 * k, -1e-7 * k])]
    m.carbody_lateral_acc = 1e-3 * k
    m.actuator_stroke = [1.35e-6 * k, -1.35e-6 * k]
    m.actuator_stroke_rate = [1e-5 * k, -1e-5 * k]
    m.actuator_force = [10.0 * k, -10.0 * k]
    m.fallback = (k % 7 == 0)
    return m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--count", type=int, default=3000)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--wait-subs", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--linger", type=float, default=1.0, help="s to stay alive after the last")
    ap.add_argument("--depth", type=int, default=QOS_DEPTH, help="publisher history depth")
    ap.add_argument("--settle", type=float, default=0.3, help="s between matching and step 0")
    ap.add_argument("--forever", action="store_true")
    ap.add_argument("--no-command", action="store_true", help="no actuator_command")
    ap.add_argument("--state-only", action="store_true",
                    help="publish vehicle_state only (no command, /clock, /diagnostics)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    import rclpy
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from hunting_msgs.msg import ActuatorCommand, BogieState, VehicleState

    stop = [False]

    def on_signal(*_):
        stop[0] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth,
                     reliability=ReliabilityPolicy.RELIABLE)
    node = rclpy.create_node("graph_peer_publisher")
    pub_state = node.create_publisher(VehicleState, "vehicle_state", qos)
    pub_cmd = None
    if not (args.no_command or args.state_only):
        pub_cmd = node.create_publisher(ActuatorCommand, "actuator_command", qos)
    pub_clock = node.create_publisher(Clock, "/clock", qos)
    pub_diag = node.create_publisher(DiagnosticArray, "/diagnostics", qos)
    published = {"/vehicle_state": 0} if args.state_only else {
        "/vehicle_state": 0, "/clock": 0, "/diagnostics": 0}
    if pub_cmd is not None:
        published["/actuator_command"] = 0
    result: dict = {"published": published}
    t0 = time.monotonic()
    waited = [pub_state] if args.state_only else [p for p in (pub_state, pub_cmd, pub_clock,
                                                                  pub_diag) if p is not None]
    while any(p.get_subscription_count() < args.wait_subs for p in waited):
        if time.monotonic() - t0 > args.timeout or stop[0]:
            result["error"] = "subscribers never matched"
            break
        time.sleep(0.005)
    if "error" not in result:
        # Matching is asymmetric: our writer can see a reader before that reader has matched
        # it, and Fast DDS drops to a volatile reader what it sent before. Settle first, as the
        # simulator must (dds_peer.py does the same).
        time.sleep(args.settle)
        period = 1.0 / args.rate
        fixed = state_for(1, VehicleState, BogieState)
        start = time.perf_counter()
        k = 0
        while (args.forever or k < args.count) and not stop[0]:
            target = start + k * period
            while (delay := target - time.perf_counter()) > 0:
                time.sleep(min(delay, 2e-4))
            if args.state_only:  # one message, only seq and stamp change: the fastest publisher
                m = fixed
                m.seq = k
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
                pub_state.publish(m)
                published["/vehicle_state"] += 1
                k += 1
                continue
            m = state_for(k, VehicleState, BogieState)
            pub_clock.publish(Clock(clock=Time(sec=m.header.stamp.sec,
                                               nanosec=m.header.stamp.nanosec)))
            published["/clock"] += 1
            pub_state.publish(m)
            published["/vehicle_state"] += 1
            if pub_cmd is not None:
                cmd = ActuatorCommand(seq=k, force=[1e3 * k, -1e3 * k])
                cmd.header.stamp = m.header.stamp
                pub_cmd.publish(cmd)
                published["/actuator_command"] += 1
            if k % 100 == 0:
                st = DiagnosticStatus(level=DiagnosticStatus.OK, name="graph_peer",
                                      message="ok", values=[KeyValue(key="seq", value=str(k))])
                d = DiagnosticArray(status=[st])
                d.header.stamp = m.header.stamp
                pub_diag.publish(d)
                published["/diagnostics"] += 1
            k += 1
        result["elapsed_s"] = time.perf_counter() - start
        result["last_seq"] = k - 1
        t_end = time.monotonic() + args.linger
        while time.monotonic() < t_end and not stop[0]:
            time.sleep(0.01)
    node.destroy_node()
    rclpy.try_shutdown()
    with open(args.out, "w") as fh:
        json.dump(result, fh)


if __name__ == "__main__":
    main()

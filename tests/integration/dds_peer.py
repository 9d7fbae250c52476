"""A peer process for the middleware test: real rclpy nodes over Fast DDS, no mocks.

Roles:
  source  publishes N VehicleState messages at RATE Hz (absolute-deadline pacing) and collects
          the ActuatorCommand answers;
  echo    answers every VehicleState with an ActuatorCommand for the same seq.
Each role writes a JSON summary to --out. The payload of message k is a known function of k,
so the test can check content, not just counts.
"""

from __future__ import annotations

import argparse
import json
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from hunting_msgs.msg import ActuatorCommand, BogieState, VehicleState

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE)


def state_for(k: int) -> VehicleState:
    m = VehicleState()
    m.seq = k
    m.header.frame_id = "hv3"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
    m.speed = 100.0 + 1e-3 * k
    m.bogies = [BogieState(frame_yaw=1e-6 * k, frame_yaw_rate=-1e-5 * k,
                           wheelset_lateral=[1e-7 * k, -1e-7 * k])]
    m.actuator_stroke = [1.35e-6 * k, -1.35e-6 * k]
    return m


def force_for(k: int) -> list[float]:
    return [1e3 * k, -1e3 * k]


def run_echo(args) -> dict:
    node = rclpy.create_node("dds_peer_echo")
    pub = node.create_publisher(ActuatorCommand, "actuator_command", QOS)
    seqs: list[int] = []
    bad: list[int] = []
    last = [time.monotonic()]

    def on_state(msg: VehicleState) -> None:
        k = msg.seq
        expect = state_for(k)
        if (msg.speed != expect.speed or list(msg.actuator_stroke) != list(expect.actuator_stroke)
                or list(msg.bogies[0].wheelset_lateral) != list(expect.bogies[0].wheelset_lateral)):
            bad.append(k)
        seqs.append(k)
        cmd = ActuatorCommand(seq=k, force=force_for(k))
        cmd.header.stamp = msg.header.stamp
        pub.publish(cmd)
        last[0] = time.monotonic()

    node.create_subscription(VehicleState, "vehicle_state", on_state, QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + args.timeout
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
        if len(seqs) >= args.count or (seqs and time.monotonic() - last[0] > args.idle):
            break
    # Let the last answers drain to the source before the process exits.
    t_end = time.monotonic() + 1.0
    while time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
    node.destroy_node()
    return {"received": seqs, "bad_content": bad}


def run_source(args) -> dict:
    node = rclpy.create_node("dds_peer_source")
    pub = node.create_publisher(VehicleState, "vehicle_state", QOS)
    answers: list[int] = []
    bad: list[int] = []
    rtt: list[float] = []
    sent_at: dict[int, float] = {}
    lock = threading.Lock()

    def on_cmd(msg: ActuatorCommand) -> None:
        now = time.perf_counter()
        with lock:
            answers.append(msg.seq)
            if list(msg.force) != force_for(msg.seq):
                bad.append(msg.seq)
            if msg.seq in sent_at:
                rtt.append(now - sent_at[msg.seq])

    node.create_subscription(ActuatorCommand, "actuator_command", on_cmd, QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    # Wait for discovery both ways before the timed run.
    t0 = time.monotonic()
    while pub.get_subscription_count() < 1 or node.count_publishers("actuator_command") < 1:
        if time.monotonic() - t0 > args.timeout:
            stop.set()
            spinner.join()
            return {"sent": 0, "answers": [], "bad_content": [], "rtt_s": [],
                    "error": "peer never discovered"}
        time.sleep(0.01)
    time.sleep(0.2)
    period = 1.0 / args.rate
    start = time.perf_counter()
    for k in range(args.count):
        target = start + k * period
        while (delay := target - time.perf_counter()) > 0:
            time.sleep(min(delay, 2e-4))
        with lock:
            sent_at[k] = time.perf_counter()
        pub.publish(state_for(k))
    elapsed = time.perf_counter() - start
    t_end = time.monotonic() + 3.0
    while time.monotonic() < t_end and len(answers) < args.count:
        time.sleep(0.01)
    stop.set()
    spinner.join()
    node.destroy_node()
    with lock:
        return {"sent": args.count, "elapsed_s": elapsed, "answers": list(answers),
                "bad_content": list(bad), "rtt_s": list(rtt)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("role", choices=["source", "echo"])
    ap.add_argument("--count", type=int, default=3000)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--idle", type=float, default=3.0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    rclpy.init()
    try:
        result = run_source(args) if args.role == "source" else run_echo(args)
    finally:
        rclpy.try_shutdown()
    with open(args.out, "w") as fh:
        json.dump(result, fh)


if __name__ == "__main__":
    main()

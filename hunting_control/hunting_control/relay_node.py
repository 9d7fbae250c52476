"""``relay``: a lossy, late link between the simulator and the controller (fault injection,
docs/reliability.md). A thin rclpy shell over :mod:`hunting_control.link_faults`.

    python -m hunting_control.relay_node --drop 0.05 --burst-every 1000 --burst-len 30 \\
        --delay-ms 4 --seed 1
    controller --ros-args -r vehicle_state:=relayed/vehicle_state \\
        -r actuator_command:=relayed/actuator_command

States go ``vehicle_state`` -> ``relayed/vehicle_state``, commands ``relayed/actuator_command``
-> ``actuator_command``, each direction through its own LinkFaults (seeds ``seed`` and
``seed + 1``). At exit (SIGINT/SIGTERM) it prints ``relay: summary {json}`` with both links'
counts.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from hunting_control.link_faults import LinkFaults


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='relay', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--drop', type=float, default=0.0, help='random loss probability per message')
    ap.add_argument('--burst-every', type=int, default=0, help='a burst every N messages')
    ap.add_argument('--burst-len', type=int, default=0, help='messages lost per burst')
    ap.add_argument('--delay-ms', type=float, default=0.0, help='added one-way delay [ms]')
    ap.add_argument('--jitter-ms', type=float, default=0.0, help='+ uniform 0..jitter [ms]')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--directions', choices=['both', 'states', 'commands'], default='both',
                    help='which direction gets the faults (the other is passed through)')
    return ap


def main(argv: list[str] | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.utilities import remove_ros_args

    from hunting_control.qos import CONTROL_PUB_QOS, CONTROL_QOS
    from hunting_msgs.msg import ActuatorCommand, VehicleState

    argv = sys.argv if argv is None else argv
    args = build_parser().parse_args(remove_ros_args(args=argv)[1:])
    faults = dict(drop=args.drop, burst_every=args.burst_every, burst_len=args.burst_len,
                  delay_s=1e-3 * args.delay_ms, jitter_s=1e-3 * args.jitter_ms)
    try:
        links = {
            'states': LinkFaults(**(faults if args.directions in ('both', 'states') else {}),
                                 seed=args.seed),
            'commands': LinkFaults(**(faults if args.directions in ('both', 'commands')
                                      else {}), seed=args.seed + 1)}
    except ValueError as exc:
        print(f'relay: {exc}', file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    node = rclpy.create_node('relay')
    state_out = node.create_publisher(VehicleState, 'relayed/vehicle_state', CONTROL_PUB_QOS)
    cmd_out = node.create_publisher(ActuatorCommand, 'actuator_command', CONTROL_PUB_QOS)
    clock = time.perf_counter
    node.create_subscription(VehicleState, 'vehicle_state',
                             lambda m: links['states'].offer(m, clock(), m.seq), CONTROL_QOS)
    node.create_subscription(ActuatorCommand, 'relayed/actuator_command',
                             lambda m: links['commands'].offer(m, clock(), m.seq), CONTROL_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print('relay: ready', flush=True)
    try:
        while rclpy.ok():
            nxt = [t for t in (lk.next_due() for lk in links.values()) if t is not None]
            wait = 0.05 if not nxt else max(0.0, min(nxt) - clock())
            ex.spin_once(timeout_sec=min(wait, 0.05))
            now = clock()
            for m in links['states'].due(now):
                state_out.publish(m)
            for m in links['commands'].due(now):
                cmd_out.publish(m)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    summary = {k: lk.stats.as_dict() for k, lk in links.items()}
    print('relay: summary ' + json.dumps(summary, separators=(',', ':')), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())

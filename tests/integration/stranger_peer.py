"""A stranger on the command topic (fault 1, docs/reliability.md): a real rclpy node, in its own
process, that answers every VehicleState with +-FORCE N on every actuator, as a stray or hostile
process on the same domain would. Runs until SIGINT/SIGTERM; prints 'stranger: sent N' at exit.
"""

from __future__ import annotations

import argparse

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from hunting_control.qos import CONTROL_PUB_QOS, CONTROL_QOS
from hunting_msgs.msg import ActuatorCommand, VehicleState


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--force', type=float, default=30000.0)
    ap.add_argument('--name', default='stranger')
    ap.add_argument('--after-seq', type=int, default=-1,
                    help='create the publisher only on the first state with seq >= this (a '
                         'stranger that joins mid-run, discovery already done)')
    ap.add_argument('--claim', default='',
                    help="the commands' sender field: a stranger may claim to be the controller")
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node(args.name)
    pubs = []
    sent = [0]

    def publisher():
        if not pubs:
            pubs.append(node.create_publisher(ActuatorCommand, 'actuator_command',
                                              CONTROL_PUB_QOS))
        return pubs[0]

    if args.after_seq < 0:
        publisher()

    def on_state(m: VehicleState) -> None:
        if m.seq < args.after_seq:
            return
        pub = publisher()
        s = 1.0 if m.seq % 2 == 0 else -1.0
        c = ActuatorCommand(seq=m.seq, force=[s * args.force * (-1) ** i
                                              for i in range(len(m.actuator_stroke))])
        c.header.stamp = m.header.stamp
        c.sender = args.claim
        pub.publish(c)
        sent[0] += 1

    node.create_subscription(VehicleState, 'vehicle_state', on_state, CONTROL_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print('stranger: ready', flush=True)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print(f'stranger: sent {sent[0]}', flush=True)
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()

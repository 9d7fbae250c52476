"""The QoS of the control loop's topics (vehicle_state, actuator_command), one definition for
both nodes and for any node of a user's that joins the loop (docs/graph.md, 'QoS').

Reliable, keep-last 1000 (1 s at 1 kHz): a subscriber stalled for hundreds of milliseconds still
gets every sample, with bounded memory. Writers are transient-local: DDS discovery can complete
on the writer's side before the reader's, and a volatile reader silently drops what was sent in
that window; a late-matching transient-local reader (a recorder) gets the last 1000 samples.
Readers in the loop (the simulator's command subscription, the controller's state subscription)
are volatile: they must never act on old samples.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['CONTROL_QOS', 'CONTROL_PUB_QOS']

CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE)
CONTROL_PUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)

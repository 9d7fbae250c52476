# Force demand for every actuator, answering one VehicleState.

# stamp: time at which the controller computed the command (sim time under use_sim_time).
std_msgs/Header header
# The VehicleState.seq this command answers (lockstep pairing, latency and staleness checks).
uint64 seq
# Demanded force per actuator, N, in VehicleState.actuator_stroke order. Finite, |force| <= the
# simulator's command limit, or the command is rejected and the actuators fall back to passive.
float64[] force
# The node that computed this command, fully qualified ("/controller"). The simulator obeys a
# restarted controller from its first command on this claim instead of waiting until the DDS
# graph names the new writer's node (milliseconds to seconds); once the graph does, the graph's
# name must agree or the writer is a stranger. A claim, like a node name, without DDS-Security.
# Empty: the simulator asks the graph only.
string sender

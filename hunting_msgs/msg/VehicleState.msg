# What the simulator publishes once per control period: the controller's input and the
# analyst's record. SI units inside; km/h only at user interfaces.

# stamp: simulation time of this sample; frame_id: the vehicle model ("hv3" or "full").
std_msgs/Header header
# Step index k. In lockstep the simulator waits for the ActuatorCommand whose seq == k.
uint64 seq
# Running speed, m/s.
float64 speed
# One entry per bogie, leading bogie first (HV3: one bogie; full vehicle: two).
BogieState[] bogies
# Carbody lateral acceleration (HV3: front half carbody; full vehicle: at the carbody centre), m/s^2.
float64 carbody_lateral_acc
# Per actuator, in the order [bogie 0 left, bogie 0 right, bogie 1 left, ...]:
# stroke s = b_d * theta for left, -s for right (rearward displacement of the frame attachment), m.
float64[] actuator_stroke
# Stroke rate, m/s.
float64[] actuator_stroke_rate
# Force the actuator applies now (after delay, lag and saturation), N; positive resists positive stroke.
float64[] actuator_force
# True while the fail-safe has the actuators in passive fallback (stale, non-finite or out-of-range commands).
bool fallback

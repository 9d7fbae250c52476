# Measured state of one bogie, as its sensors see it. SI units.

# Frame yaw relative to the carbody (theta), rad; positive counter-clockwise seen from above.
float64 frame_yaw
# Rate of frame_yaw, rad/s.
float64 frame_yaw_rate
# Frame lateral acceleration at the frame centre, m/s^2 (left positive).
float64 frame_lateral_acc_centre
# Frame lateral acceleration at the sensor over the leading axle, m/s^2.
float64 frame_lateral_acc_sensor
# Lateral displacement of each wheelset of this bogie, leading first, m.
float64[] wheelset_lateral

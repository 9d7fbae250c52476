# Real time at 1 kHz, constant 350 km/h on end-worn wheels, realistic actuator; runs until
# stopped (Ctrl-C). Fail-safe: a command older than 10 ms, non-finite or above 500 kN never
# reaches the plant; the actuators fall back to the replaced yaw damper's characteristic.
simulator:
  ros__parameters:
    clock_mode: realtime
    rate_hz: 1000.0
    bogie: active
    wear: end-worn
    profile: constant
    speed_kmh: 350.0
    duration_s: 0.0
    actuator_delay_s: 0.002
    actuator_lag_s: 0.005
    actuator_force_max_n: 40000.0
    watchdog_s: 0.01
    wait_for_subscribers: 1
    exit_on_end: true

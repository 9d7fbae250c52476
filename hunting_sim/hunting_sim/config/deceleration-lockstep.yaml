# Deceleration method (model.md section 3) in lockstep: 400 -> 200 km/h at 1 km/h/s, leading
# wheelset displaced 3 mm, end-worn wheels, realistic actuator (2 ms delay, 5 ms lag, 40 kN).
# Waits for a controller and a recorder. Reproduces hunting_sim.closed_loop offline exactly.
simulator:
  ros__parameters:
    clock_mode: lockstep
    bogie: active
    wear: end-worn
    profile: deceleration
    decel_start_kmh: 400.0
    decel_rate_kmh_per_s: 1.0
    decel_end_kmh: 200.0
    initial_y_lead_mm: 3.0
    actuator_delay_s: 0.002
    actuator_lag_s: 0.005
    actuator_force_max_n: 40000.0
    wait_for_subscribers: 2
    exit_on_end: true

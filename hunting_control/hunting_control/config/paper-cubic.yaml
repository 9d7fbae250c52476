# Linear stiffness + linear damping + cubic stiffness (the paper's full-vehicle law), lockstep.
controller:
  ros__parameters:
    mode: active
    k1: 4.0e+6          # N/m
    c1: 1.0e+5          # N s/m
    k2: 0.0
    k3: 1.0e+12         # N/m^3
    c3: 0.0
    use_sim_time: true

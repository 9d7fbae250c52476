# Linear stiffness + linear damping (paper-style gains from params-hv3.yaml study_gains),
# lockstep (sim time).
controller:
  ros__parameters:
    mode: active
    k1: 4.0e+6          # N/m
    c1: 1.0e+5          # N s/m
    k2: 0.0
    k3: 0.0
    c3: 0.0
    use_sim_time: true

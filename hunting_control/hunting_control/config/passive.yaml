# Passive mode: zero force on every actuator (the "active bogie, zero gains" baseline), lockstep.
controller:
  ros__parameters:
    mode: passive
    use_sim_time: true

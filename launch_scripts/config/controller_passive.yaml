# Passive run: the controller still answers every state (lockstep pairing) with zero force.
controller:
  ros__parameters:
    mode: passive

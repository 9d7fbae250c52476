# The paper's full-vehicle experiment as a design map: the deceleration method (400 -> 240 km/h
# at 2.5 km/h/s, guiding wheelset 3 mm out, as `make demo`) beside V_H for every (k1, c1) of
# the k1 + c1 + k3 law on the four actuators, end-worn wheels. The demo's point is k1 2e6,
# c1 1e5: 331.9 km/h by deceleration, V_H 334.3 km/h.
model: full
wear: end-worn
bogie: active
compute: [hopf, deceleration]
fixed: {k3: 1.0e12}
axes:
  k1: [0.0, 1.0e6, 2.0e6, 4.0e6]
  c1: [0.0, 5.0e4, 1.0e5, 2.0e5]
speed_range_kmh: [100, 600]
deceleration: {start_kmh: 400, rate_kmh_per_s: 2.5, end_kmh: 240, y0_mm: 3}

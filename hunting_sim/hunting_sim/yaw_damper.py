"""Maxwell yaw damper with blow-off (model.md section 1, 'Yaw dampers').

n_d dampers per side in parallel, each a series stiffness k_d and a nonlinear dashpot with
characteristic f_c. Stroke of the left group s = b_d psi (right: -s). State: F_d, the left group
force (right: -F_d):

    dF_d/dt = n_d k_d (sdot - v_d),   v_d solves F_d / n_d = f_c(v_d).

Dashpot characteristic per damper, odd in v, C1 (a = |v|, h = h_y v_y0):

    f_c = c_y1 a                                      a <= v_y0 - h
        = c_y1 a - (c_y1 - c_y2)(a - v_y0 + h)^2/(4h)  v_y0 - h < a < v_y0 + h
        = c_y1 v_y0 + c_y2 (a - v_y0)                 a >= v_y0 + h

The inverse is explicit: on the blend, with z = a - v_y0 + h in [0, 2h], A = (c_y1 - c_y2)/(4h)
and C = G - c_y1 (v_y0 - h) for G = |F|, the root of A z^2 - c_y1 z + C = 0 in [0, 2h] is
z = 2 C / (c_y1 + sqrt(c_y1^2 - 4 A C)) (cancellation-free form; the discriminant is >= c_y2^2).
The inverse is C1 since f_c' >= c_y2 > 0; its slope is 1/f_c'(v).

Limit k_d -> infinity: F_d -> n_d f_c(sdot), the pure viscous damper (tests/sim/test_yaw_damper).
n_d = 0 means no dampers: F_d stays 0.
"""

import math

import numpy as np
from numba import njit


@njit(cache=True, inline='always')
def damper_characteristic(v, c1, c2, v0, hy):
    """f_c(v) [N] and df_c/dv for one damper."""
    h = hy * v0
    a = abs(v)
    if a <= v0 - h:
        f = c1 * a
        d = c1
    elif a >= v0 + h:
        f = c1 * v0 + c2 * (a - v0)
        d = c2
    else:
        z = a - v0 + h
        f = c1 * a - (c1 - c2) * z * z / (4.0 * h)
        d = c1 - (c1 - c2) * z / (2.0 * h)
    if v < 0.0:
        return -f, d
    return f, d


@njit(cache=True)
def _damper_forces(v, c1, c2, v0, hy, out):
    for i in range(v.size):
        out[i] = damper_characteristic(v[i], c1, c2, v0, hy)[0]


def damper_force(v, c1: float, c2: float, v0: float, hy: float) -> np.ndarray:
    """f_c(v) [N] for an array of velocities [m/s] (one damper; the same kernel as the model)."""
    v = np.asarray(v, dtype=np.float64)
    out = np.empty(v.size)
    _damper_forces(np.ascontiguousarray(v.reshape(-1)), float(c1), float(c2), float(v0),
                   float(hy), out)
    return out.reshape(v.shape)


@njit(cache=True, inline='always')
def damper_velocity(F, c1, c2, v0, hy):
    """Explicit inverse: v_d with f_c(v_d) = F (one damper), and dv_d/dF = 1/f_c'(v_d)."""
    h = hy * v0
    G = abs(F)
    g_lo = c1 * (v0 - h)
    g_hi = c1 * v0 + c2 * h
    if G <= g_lo:
        a = G / c1
        d = 1.0 / c1
    elif G >= g_hi:
        a = v0 + (G - c1 * v0) / c2
        d = 1.0 / c2
    else:
        A = (c1 - c2) / (4.0 * h)
        C = G - g_lo
        disc = c1 * c1 - 4.0 * A * C
        if disc < 0.0:  # only by rounding at the upper end, where the exact value is c2^2
            disc = 0.0
        z = 2.0 * C / (c1 + math.sqrt(disc))
        a = z + v0 - h
        d = 1.0 / (c1 - (c1 - c2) * z / (2.0 * h))
    if F < 0.0:
        return -a, d
    return a, d


@njit(cache=True, inline='always')
def maxwell_rate(F_d, sdot, n_d, k_d, c1, c2, v0, hy):
    """dF_d/dt of the left damper group and its partials (d/dF_d, d/dsdot)."""
    if n_d <= 0.0:
        return 0.0, 0.0, 0.0
    v, dv = damper_velocity(F_d / n_d, c1, c2, v0, hy)
    return n_d * k_d * (sdot - v), -k_d * dv, n_d * k_d

"""Exponential flange-contact force, per wheelset (model.md section 1, 'Flange force').

    F_fl(y) = sign(y) k_fl eps (exp((|y| - delta)/eps) - exp(-delta/eps))

Odd and C1 (F_fl(0) = 0, F_fl'(0+) = F_fl'(0-) = k_fl exp(-delta/eps)); negligible inside the
clearance delta and stiffening with local stiffness k_fl exp((|y| - delta)/eps) beyond it.

Overflow guard (choice, docs/physics.md): for |y| > delta + Z_MAX eps (Z_MAX = 40, i.e. 48 mm
with the defaults, a force of ~1e21 N: far outside any physical state) the exponential is
continued by its tangent, so the function stays C1 and finite and an integrator that strays
there sees a huge but finite restoring force instead of inf/NaN.
"""

import math

from numba import njit

Z_MAX = 40.0


@njit(cache=True, inline='always')
def flange_force(y, k_fl, delta, eps):
    """F_fl(y) [N] and dF_fl/dy [N/m]."""
    u = abs(y)
    z = (u - delta) / eps
    if z <= Z_MAX:
        e = math.exp(z)
        mag = k_fl * eps * (e - math.exp(-delta / eps))
        slope = k_fl * e
    else:
        e = math.exp(Z_MAX)
        mag = k_fl * eps * (e - math.exp(-delta / eps)) + k_fl * e * (u - delta - Z_MAX * eps)
        slope = k_fl * e
    if y < 0.0:
        return -mag, slope
    return mag, slope

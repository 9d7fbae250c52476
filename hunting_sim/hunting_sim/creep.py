"""Kalker linear creep forces, spin neglected (model.md section 1, 'Creep forces').

Per wheelset i (two wheels; yaw angle = frame yaw psi, rigid primary suspension):

    F_y,i = -2 f22 (ydot_i / V - psi)
    M_z,i = -2 f11 b (b psidot / V + Delta_r(y_i) / (2 r0))

f11, f22 [N] are the longitudinal and lateral Kalker coefficients (G a b C11, G a b C22) per
wheel, b [m] half the contact-point spacing, r0 [m] the nominal rolling radius, V [m/s] > 0.
Each function returns the force and its partial derivatives (for the analytic Jacobian).
"""

from numba import njit


@njit(cache=True, inline='always')
def lateral_creep(f22, yd_i, psi, V):
    """F_y,i and (dF/dydot_i, dF/dpsi, dF/dV)."""
    F = -2.0 * f22 * (yd_i / V - psi)
    return F, -2.0 * f22 / V, 2.0 * f22, 2.0 * f22 * yd_i / (V * V)


@njit(cache=True, inline='always')
def creep_yaw_moment(f11, b, r0, psid, dr, V):
    """M_z,i for rolling-radius difference dr = Delta_r(y_i); returns
    (M, dM/dpsidot, dM/d(Delta_r), dM/dV)."""
    M = -2.0 * f11 * b * (b * psid / V + dr / (2.0 * r0))
    return M, -2.0 * f11 * b * b / V, -f11 * b / r0, 2.0 * f11 * b * b * psid / (V * V)

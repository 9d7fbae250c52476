"""Secondary suspension between frame and carbody (model.md section 1, 'Secondary suspension').

Lateral: F_s = k_sy (y - y_c) + c_sy (ydot - ydot_c) [N] (bogie totals), acting -F_s on the frame
and +F_s on the half carbody. Yaw: air-spring stiffness K_spsi = 2 k_sx b_s^2 [N m/rad] on the
frame yaw psi (carbody yaw is absent in HV3), moment -K_spsi psi on the frame.
"""

from numba import njit


@njit(cache=True, inline='always')
def lateral_force(k_sy, c_sy, y, y_c, yd, yd_c):
    """F_s, the lateral force of the secondary suspension pulling the frame towards the carbody."""
    return k_sy * (y - y_c) + c_sy * (yd - yd_c)


@njit(cache=True, inline='always')
def yaw_moment(K_spsi, psi):
    """Air-spring yaw moment on the frame: -K_spsi psi."""
    return -K_spsi * psi

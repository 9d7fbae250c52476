"""HV3 model: symmetry, equilibrium, analytic Jacobian vs finite differences, kinematic limit."""

import numpy as np
import pytest

from hunting_control.control_law import ControlGains
from hunting_sim.conicity import Conicity
from hunting_sim.hv3 import OUTPUT_NAMES, HV3Model
from hunting_sim.params import STAGES, load_params

P = load_params()
END = Conicity.from_stage('end-worn', P)
G_ALL = ControlGains(k1=4e6, c1=1e5, k2=1e9, k3=1e12, c3=3e6)
# state scales: y, psi, y_c, ydot, psidot, ydot_c, F_d, F_a -- cover the flange zone (|y_i| up to
# ~11 mm), the blow-off blend and beyond (F_d up to ~60 kN)
SCALE = np.array([5e-3, 2e-3, 5e-3, 0.3, 0.15, 0.05, 3e4, 2e4])


def random_states(n_states, m, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n_states, m)) * SCALE[:n_states, None]


def models():
    return {
        'passive': HV3Model(P, END),
        'active-all-gains': HV3Model(P, END, 'active', G_ALL),
        'active-lag': HV3Model(P, END, 'active', G_ALL, actuator_lag=5e-3),
        'active-idle-midworn': HV3Model(P, Conicity.from_stage('mid-worn', P), 'active'),
    }


def test_state_layout():
    m = HV3Model(P, END)
    assert m.n_states == 7 and m.state_names == ('y', 'psi', 'y_c', 'ydot', 'psidot', 'ydot_c',
                                                 'F_d')
    ml = HV3Model(P, END, 'active', actuator_lag=0.01)
    assert ml.n_states == 8 and ml.state_names[-1] == 'F_a'
    assert m.n_d == 2 and HV3Model(P, END, 'active').n_d == 1
    with pytest.raises(ValueError):
        HV3Model(P, END, 'passive', G_ALL)
    with pytest.raises(ValueError):
        HV3Model(P, END, 'semi')
    with pytest.raises(ValueError, match='V'):
        m.rhs(np.zeros(7), 0.0)


@pytest.mark.parametrize('stage', STAGES)
def test_odd_symmetry_and_equilibrium(stage):
    for bogie, g in (('passive', None), ('active', G_ALL)):
        m = HV3Model(P, Conicity.from_stage(stage, P), bogie, g)
        X = random_states(7, 50, 3)
        V = 97.0
        np.testing.assert_allclose(m.rhs(-X, V), -m.rhs(X, V), rtol=1e-13, atol=1e-12)
        assert np.all(m.rhs(m.equilibrium(), V) == 0.0)


def test_vectorised_equals_single():
    m = HV3Model(P, END, 'active', G_ALL, actuator_lag=0.01)
    X = random_states(8, 6, 4)
    V = np.linspace(50, 120, 6)
    DX, JJ = m.rhs(X, V), m.jacobian(X, V)
    assert DX.shape == (8, 6) and JJ.shape == (6, 8, 8)
    for j in range(6):
        np.testing.assert_array_equal(DX[:, j], m.rhs(X[:, j], V[j]))
        np.testing.assert_array_equal(JJ[j], m.jacobian(X[:, j], V[j]))
    out = m.outputs(X, V)
    assert set(OUTPUT_NAMES) <= set(out) and out['y'].shape == (6,)


def test_rhs_by_hand_at_one_state():
    """The equations of model.md written out independently (linear conicity, inside the clearance
    so the flange is evaluated by its formula too)."""
    lam = 0.3
    m = HV3Model(P, Conicity.linear(lam))
    v, d, f = P.vehicle, P.yaw_damper, P.flange
    x = np.array([2e-3, -1e-3, 1e-3, 0.02, -0.05, 0.01, 500.0])
    V = 80.0
    y, psi, yc, yd, psid, ydc, Fd = x
    Fy = Mz = 0.0
    Mzx = 0.0
    for xi in (v.a, -v.a):
        yi, ydi = y + xi * psi, yd + xi * psid
        fy = -2 * v.f22 * (ydi / V - psi)
        mz = -2 * v.f11 * v.b * (v.b * psid / V + 2 * lam * yi / (2 * v.r0))
        ffl = np.sign(yi) * f.k_fl * f.eps * (np.exp((abs(yi) - f.delta) / f.eps)
                                             - np.exp(-f.delta / f.eps))
        Fy += fy - ffl
        Mz += mz
        Mzx += xi * (fy - ffl)
    Fs = v.k_sy * (y - yc) + v.c_sy * (yd - ydc)
    vd = Fd / 2 / d.c_y1  # 250 N per damper: first stage
    expect = [yd, psid, ydc, (Fy - Fs) / v.m_b,
              (Mz + Mzx - 2 * v.k_sx * v.b_s ** 2 * psi - 2 * d.b_d * Fd) / v.J_b,
              Fs / v.m_c, 2 * d.k_d * (d.b_d * psid - vd)]
    np.testing.assert_allclose(m.rhs(x, V), expect, rtol=1e-12)


def _fd_jacobian(m, x, V, h):
    n = x.size
    J = np.empty((n, n))
    for c in range(n):
        e = np.zeros(n)
        e[c] = h[c]
        J[:, c] = (m.rhs(x + e, V) - m.rhs(x - e, V)) / (2 * h[c])
    return J


@pytest.mark.parametrize('name', list(models()))
def test_jacobian_against_central_differences(name):
    m = models()[name]
    n = m.n_states
    X = random_states(n, 30, 7)
    V = 350 / 3.6
    JJ = m.jacobian(X, V)
    h = SCALE[:n] * 1e-6
    worst = 0.0
    for j in range(X.shape[1]):
        Jfd = _fd_jacobian(m, X[:, j], V, h)
        # column-scaled error: each column's entries relative to that column's largest entry
        col = np.maximum(np.max(np.abs(Jfd), axis=0), 1e-300)
        err = np.max(np.abs(JJ[j] - Jfd) / col)
        worst = max(worst, err)
    print(f'\n{name}: worst column-scaled |J - J_fd| = {worst:.2e}')
    assert worst < 1e-6


def test_dfdV_against_central_differences():
    for m in models().values():
        X = random_states(m.n_states, 10, 11)
        for j in range(10):
            V = 90.0
            fd = (m.rhs(X[:, j], V + 1e-4) - m.rhs(X[:, j], V - 1e-4)) / 2e-4
            np.testing.assert_allclose(m.dfdV(X[:, j], V), fd, rtol=1e-6,
                                       atol=1e-9 * np.max(np.abs(fd)))


def test_kinematic_limit_is_klingel():
    """No suspension, no dampers, f22 = f11 and creep >> inertia: the hunting eigenvalue tends to
    the rigid-bogie Klingel frequency V sqrt(lambda b / (r0 (a^2 + b^2))) with zero damping."""
    lam, V = 0.2, 50.0
    v = P.vehicle
    omega_k = V * np.sqrt(lam * v.b / (v.r0 * (v.a ** 2 + v.b ** 2)))
    errs = []
    for scale in (1e2, 1e4, 1e6):
        p = P.replace(vehicle={'k_sy': 0.0, 'c_sy': 0.0, 'k_sx': 0.0, 'f11': 1e7 * scale,
                               'f22': 1e7 * scale}, yaw_damper={'n_d_passive': 0})
        m = HV3Model(p, Conicity.linear(lam))
        ev = np.linalg.eigvals(m.jacobian(m.equilibrium(), V))
        osc = ev[np.abs(ev.imag) > 1e-6 * omega_k]
        lam_h = osc[np.argmin(np.abs(np.abs(osc.imag) - omega_k))]
        errs.append((abs(abs(lam_h.imag) / omega_k - 1.0), abs(lam_h.real) / omega_k))
    print(f'\nKlingel omega_K = {omega_k:.4f} rad/s; (|Im/omega_K - 1|, |Re|/omega_K) for creep x'
          f'1e2, 1e4, 1e6: {errs}')
    assert errs[-1][0] < 1e-3 and errs[-1][1] < 1e-3
    assert errs[0][0] > errs[1][0] > errs[2][0]


def test_outputs_consistency():
    m = HV3Model(P, END, 'active', G_ALL)
    X = random_states(7, 5, 2)
    V = 80.0
    o = m.outputs(X, V)
    DX = m.rhs(X, V)
    a = P.vehicle.a
    np.testing.assert_allclose(o['frame_acc_centre'], DX[3])
    np.testing.assert_allclose(o['frame_acc_sensor'], DX[3] + a * DX[4])
    np.testing.assert_allclose(o['carbody_acc'], DX[5])
    np.testing.assert_allclose(o['y_lead'], X[0] + a * X[1])
    np.testing.assert_allclose(o['y_trail'], X[0] - a * X[1])
    np.testing.assert_allclose(o['stroke'], P.yaw_damper.b_d * X[1])
    s, sd = P.yaw_damper.b_d * X[1], P.yaw_damper.b_d * X[4]
    np.testing.assert_allclose(o['control_force'], 4e6 * s + 1e5 * sd + 1e9 * s * np.abs(s)
                               + 1e12 * s ** 3 + 3e6 * sd ** 3)
    one = m.outputs(X[:, 0], V)
    assert one['y'] == X[0, 0]


def test_with_helpers():
    m = HV3Model(P, END, 'active')
    m2 = m.with_gains(G_ALL)
    assert m2.gains == G_ALL and m.gains.is_zero
    m3 = m.with_conicity(Conicity.linear(0.1))
    assert m3.conicity.lam0 == 0.1 and m3.bogie == 'active'

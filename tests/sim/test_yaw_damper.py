"""Maxwell yaw damper with blow-off (model.md section 1)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hunting_sim.params import load_params
from hunting_sim.yaw_damper import damper_characteristic, damper_velocity, maxwell_rate

D = load_params().yaw_damper
ARGS = (D.c_y1, D.c_y2, D.v_y0, D.h_y)
H = D.h_y * D.v_y0


def fc(v):
    return damper_characteristic(v, *ARGS)[0]


def test_characteristic_pieces_by_hand():
    c1, c2, v0 = D.c_y1, D.c_y2, D.v_y0
    assert fc(0.5 * (v0 - H)) == pytest.approx(c1 * 0.5 * (v0 - H))
    assert fc(0.1) == pytest.approx(c1 * v0 + c2 * (0.1 - v0))
    assert fc(-0.1) == -fc(0.1)
    a = v0
    assert fc(a) == pytest.approx(c1 * a - (c1 - c2) * H ** 2 / (4 * H))


def test_blow_off_continuous_and_c1():
    eps = 1e-12
    for a in (D.v_y0 - H, D.v_y0 + H, 0.0):
        for sgn in (1.0, -1.0):
            v = sgn * a
            f_m, d_m = damper_characteristic(v - eps, *ARGS)
            f_p, d_p = damper_characteristic(v + eps, *ARGS)
            assert f_p - f_m == pytest.approx(2 * eps * d_m, abs=1e-6)
            assert d_p == pytest.approx(d_m, rel=1e-6)
    v = np.linspace(-0.08, 0.08, 3201)
    f = np.array([fc(x) for x in v])
    d = np.array([damper_characteristic(x, *ARGS)[1] for x in v])
    assert np.all(np.diff(f) > 0)  # monotone -> invertible
    np.testing.assert_allclose(np.gradient(f, v), d, rtol=2e-2, atol=D.c_y1 * 2e-3)


def test_explicit_inverse():
    for v in np.concatenate([np.linspace(-0.1, 0.1, 2001),
                             [D.v_y0 - H, D.v_y0 + H, -(D.v_y0 + H)]]):
        F, dF = damper_characteristic(v, *ARGS)
        vi, dvi = damper_velocity(F, *ARGS)
        assert vi == pytest.approx(v, abs=1e-12)
        assert dvi == pytest.approx(1.0 / dF, rel=1e-9)


def test_maxwell_no_dampers():
    assert maxwell_rate(123.0, 0.1, 0.0, D.k_d, *ARGS) == (0.0, 0.0, 0.0)


def _maxwell_response(k_d, amp, freq, n_d=2, t_end=1.0, t_from=0.5):
    w = 2 * np.pi * freq

    def f(t, F):
        return [maxwell_rate(F[0], amp * w * np.cos(w * t), n_d, k_d, *ARGS)[0]]

    def jac(t, F):
        return [[maxwell_rate(F[0], amp * w * np.cos(w * t), n_d, k_d, *ARGS)[1]]]

    t = np.linspace(t_from, t_end, 400)
    # start on the viscous solution so that the transient is only the O(1/k_d) adjustment
    sol = solve_ivp(f, (0.0, t_end), [n_d * fc(amp * w)], method='Radau', jac=jac, rtol=1e-10,
                    atol=1e-6, t_eval=t)
    viscous = np.array([n_d * fc(amp * w * np.cos(w * tt)) for tt in t])
    return sol.y[0], viscous


@pytest.mark.parametrize('amp', [2e-4, 2e-3])  # below and beyond blow-off at 5 Hz
def test_kd_to_infinity_is_the_viscous_damper(amp):
    errs = []
    for k_d in (1e8, 1e10, 1e12):
        F, visc = _maxwell_response(k_d, amp, 5.0)
        errs.append(np.max(np.abs(F - visc)) / np.max(np.abs(visc)))
    print(f'\nMaxwell k_d -> inf, stroke amplitude {amp} m: relative error', errs)
    assert errs[-1] < 1e-3
    assert errs[0] > errs[1] > errs[2]


def test_linear_regime_transfer_function():
    # small stroke: F/s = n k c jw / (k + c jw) (linear Maxwell element); steady-state amplitude
    amp, freq, n_d = 1e-5, 7.0, 2
    F, _ = _maxwell_response(D.k_d, amp, freq, n_d, t_end=6.0, t_from=4.0)  # transient e^-24
    w = 2 * np.pi * freq
    G = n_d * D.k_d * D.c_y1 * 1j * w / (D.k_d + D.c_y1 * 1j * w)
    assert np.max(np.abs(F)) == pytest.approx(abs(G) * amp, rel=1e-3)

"""Creep, flange and secondary-suspension modules (model.md section 1), against the formulas."""

import math

import numpy as np
import pytest

from hunting_sim.creep import creep_yaw_moment, lateral_creep
from hunting_sim.flange import Z_MAX, flange_force
from hunting_sim.params import load_params
from hunting_sim.secondary_suspension import lateral_force, yaw_moment

P = load_params()
FL = P.flange


def test_lateral_creep_formula_and_partials():
    f22, yd, psi, V = 9e6, 0.05, 2e-3, 100.0
    F, dyd, dpsi, dV = lateral_creep(f22, yd, psi, V)
    assert F == pytest.approx(-2 * f22 * (yd / V - psi), rel=1e-15)
    h = 1e-7
    assert dyd == pytest.approx((lateral_creep(f22, yd + h, psi, V)[0]
                                 - lateral_creep(f22, yd - h, psi, V)[0]) / (2 * h), rel=1e-7)
    assert dpsi == pytest.approx(2 * f22)
    assert dV == pytest.approx((lateral_creep(f22, yd, psi, V + 1e-4)[0]
                                - lateral_creep(f22, yd, psi, V - 1e-4)[0]) / 2e-4, rel=1e-6)


def test_creep_yaw_moment_formula_and_partials():
    f11, b, r0, psid, dr, V = 1e7, 0.7465, 0.46, 0.1, 1e-3, 90.0
    M, dpsid, ddr, dV = creep_yaw_moment(f11, b, r0, psid, dr, V)
    assert M == pytest.approx(-2 * f11 * b * (b * psid / V + dr / (2 * r0)), rel=1e-15)
    assert dpsid == pytest.approx(-2 * f11 * b * b / V)
    assert ddr == pytest.approx(-f11 * b / r0)
    assert dV == pytest.approx(2 * f11 * b * b * psid / V ** 2)


def _fl(y):
    return flange_force(y, FL.k_fl, FL.delta, FL.eps)


def test_flange_zero_odd_and_negligible_inside_clearance():
    assert _fl(0.0) == (0.0, pytest.approx(FL.k_fl * math.exp(-FL.delta / FL.eps)))
    for y in np.linspace(-0.03, 0.03, 121):
        assert _fl(-y)[0] == -_fl(y)[0]
    # model.md/params: F(delta - 3 eps) < 1 kN; stiffening beyond: F(delta + 2 eps) ~ 108 kN
    assert abs(_fl(FL.delta - 3 * FL.eps)[0]) < 1e3
    assert abs(_fl(0.5 * FL.delta)[0]) < 300.0  # < 0.5 % of the ~70 kN wheel load
    assert _fl(FL.delta + 2 * FL.eps)[0] == pytest.approx(108e3, rel=0.02)


def test_flange_c1_everywhere():
    h = 1e-10
    pts = [0.0, 1e-4, FL.delta, FL.delta + 3 * FL.eps, FL.delta + Z_MAX * FL.eps, 0.06]
    for y0 in pts + [-p for p in pts]:
        # the value and the slope are continuous, and the slope is the derivative
        Fm, sm = _fl(y0 - h)
        Fp, sp = _fl(y0 + h)
        assert sp == pytest.approx(sm, rel=1e-6)
        assert (Fp - Fm) / (2 * h) == pytest.approx(0.5 * (sp + sm), rel=1e-4)
    assert math.isfinite(_fl(1.0)[0])


def test_secondary_suspension():
    assert lateral_force(2.0, 3.0, 1.0, 0.5, 0.2, -0.1) == pytest.approx(2.0 * 0.5 + 3.0 * 0.3)
    assert yaw_moment(P.vehicle.K_spsi, 0.01) == pytest.approx(-0.3e6 * 0.01)

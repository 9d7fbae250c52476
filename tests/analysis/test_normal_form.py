"""Generic machinery against systems with known answers (Hopf normal form, Brusselator)."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from systems import NormalFormHopf  # noqa: E402

from hunting_analysis.continuation import continue_from_hopf
from hunting_analysis.floquet import monodromy_by_integration, nontrivial_multipliers
from hunting_analysis.hopf import classify_branch, first_lyapunov
from hunting_analysis.linear_stability import find_hopf


@pytest.fixture(scope='module')
def sub():
    s = NormalFormHopf(c1=1.0 + 0.5j, c2=-1.0 + 0.2j)
    h = find_hopf(s, 0.5, 3.0)
    br = continue_from_hopf(s, h.V, h.omega, h.q, n_int=20, m=4, ds=0.02, ds_max=0.1,
                            max_points=300, v_min=0.0, v_max=3.0)
    return s, h, br


def test_hopf_point_and_frequency(sub):
    s, h, _ = sub
    assert abs(h.V - s.v0) < 1e-9
    assert abs(h.omega - s.omega) < 1e-12
    assert abs(h.dre_dV - 1.0) < 1e-8


def test_branch_matches_analytic_orbits(sub):
    s, _, br = sub
    assert len(br.points) > 50
    for p in br.points:
        r = np.mean(np.hypot(p.samples[0], p.samples[1]))
        # a circle; samples between mesh points carry the O(h^(m+1)) interpolation error
        assert np.ptp(np.hypot(p.samples[0], p.samples[1])) < 1e-6 * max(r, 1)
        assert abs(p.V - (s.v0 + s.mu_of_r(r))) < 1e-8
        assert abs(p.T - 2 * np.pi / s.omega_of_r(r)) < 1e-8
        # Floquet: radial exp(T * 2 r^2 (a1 + 2 a2 r^2)) and the slaved state exp(-k T)
        expect = np.sort([np.exp(p.T * s.radial_exponent(r)), np.exp(-s.k * p.T)])
        assert np.allclose(np.sort(p.multipliers.real), expect, rtol=1e-7, atol=1e-12)
        # at the fold the trivial and the radial multiplier form a defective double 1, whose
        # eigenvalues are only determined to ~sqrt(machine eps)
        assert p.trivial_error < (1e-6 if p.label == 'LP' else 1e-8)
        assert p.stable == (s.radial_exponent(r) < 0)


def test_fold_located_and_classified(sub):
    s, _, br = sub
    assert br.direction == 'subcritical'
    folds = br.folds()
    assert len(folds) == 1
    v_fold, r_fold = s.fold()
    lp = br.points[folds[0]['index']]
    assert abs(lp.V - v_fold) < 1e-9
    assert abs(np.mean(np.hypot(lp.samples[0], lp.samples[1])) - r_fold) < 1e-4
    # unstable before the fold (small cycles), stable after it
    st = br.array('stable')
    i = folds[0]['index']
    assert not st[:i - 1].any() and st[i + 1:].all()


@pytest.mark.parametrize('c1', [1.0 + 0.5j, -0.7 + 0.3j])
def test_lyapunov_coefficient_normal_form(c1):
    s = NormalFormHopf(c1=c1)
    r = first_lyapunov(s, s.v0)
    assert abs(r['l1'] - 2 * c1.real / s.omega) < 1e-5
    assert r['type'] == ('subcritical' if c1.real > 0 else 'supercritical')
    h = find_hopf(s, 0.5, 3.0)
    br = continue_from_hopf(s, h.V, h.omega, h.q, n_int=20, ds=0.005, max_points=2)
    cb = classify_branch(br, h)
    assert cb['type'] == r['type']


class Brusselator:
    """x' = a - (b + 1) x + x^2 y, y' = b x - x^2 y, shifted so the equilibrium is at 0; V = b."""

    n_states = 2

    def __init__(self, a=1.5):
        self.a = a

    def _full(self, x, V):
        x = np.asarray(x, float)
        e = np.array([self.a, V / self.a]).reshape((2,) + (1,) * (x.ndim - 1))
        return x + e

    def rhs(self, x, V):
        X, Y = self._full(x, V)
        return np.array([self.a - (V + 1) * X + X * X * Y, V * X - X * X * Y])

    def jacobian(self, x, V):
        x = np.asarray(x, float)
        X, Y = self._full(x, V)
        X, Y = np.atleast_1d(X), np.atleast_1d(Y)
        J = np.zeros((X.size, 2, 2))
        J[:, 0, 0] = -(V + 1) + 2 * X * Y
        J[:, 0, 1] = X * X
        J[:, 1, 0] = V - 2 * X * Y
        J[:, 1, 1] = -X * X
        return J[0] if x.ndim == 1 else J

    def dfdV(self, x, V):
        x = np.asarray(x, float)
        X, Y = self._full(x, V)
        J = self.jacobian(x, V)
        de = np.array([0.0, 1.0 / self.a])
        if x.ndim == 1:
            return np.array([-X, X]) + J @ de
        return np.array([-X, X]) + np.einsum('mij,j->im', J, de)


def test_brusselator_lyapunov_two_methods():
    """Quadratic terms present: FD projection formula vs the curvature of the computed branch."""
    b = Brusselator()
    h = find_hopf(b, 1.5, 5.0)
    assert abs(h.V - (1 + b.a ** 2)) < 1e-8  # textbook Hopf point b = 1 + a^2
    r = first_lyapunov(b, h.V)
    br = continue_from_hopf(b, h.V, h.omega, h.q, n_int=40, ds=0.003, ds_max=0.003,
                            max_points=2)
    cb = classify_branch(br, h)
    assert r['l1'] < 0 and cb['type'] == 'supercritical'
    assert abs(cb['l1_from_branch'] - r['l1']) < 2e-3 * abs(r['l1'])


def test_condensed_floquet_equals_variational_integration(sub):
    s, _, br = sub
    for p in br.points[5::40]:
        M, xe = monodromy_by_integration(s, p.samples[:, 0], p.T, p.V)
        mu, _ = nontrivial_multipliers(M)
        assert np.allclose(np.sort(mu.real), np.sort(p.multipliers.real), rtol=1e-6, atol=1e-9)
        assert np.max(np.abs(xe - p.samples[:, 0])) < 1e-7

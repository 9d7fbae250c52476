"""Harmonic-linearisation equivalent conicity: analytic limits, a second method, the inverse."""

import numpy as np
import pytest

from hunting_sim.conicity import Conicity
from hunting_sim.equivalent_conicity import equivalent_conicity, instantaneous_from_equivalent
from hunting_sim.params import STAGES, load_params

P = load_params()


def test_constant_conicity_is_its_own_equivalent():
    A = np.array([1e-4, 2e-3, 6e-3, 2e-2])
    assert equivalent_conicity(Conicity.linear(0.23), A) == pytest.approx(0.23, rel=1e-12)


@pytest.mark.parametrize("stage", STAGES)
def test_equivalent_is_below_a_rising_ratio_and_equal_at_zero(stage):
    c = Conicity.from_stage(stage, P)
    A = np.linspace(0.5e-3, 12e-3, 24)
    leq = equivalent_conicity(c, A)
    assert equivalent_conicity(c, [0.0])[0] == pytest.approx(c.lam0, rel=1e-12)
    assert np.all(leq < c.lambda_e(A)) and np.all(leq > c.lam0)
    print(f"\n{stage}: lambda_e(5 mm) = {c.lambda_e(5e-3):.4f}, "
          f"lambda_eq(5 mm) = {equivalent_conicity(c, [5e-3])[0]:.4f}")


@pytest.mark.parametrize("stage", STAGES)
def test_quadrature_equals_the_first_harmonic_by_fft(stage):
    """Second method: sample Delta_r(A sin phi)/2 over a period, take the FFT's first sine
    coefficient and divide by A."""
    c = Conicity.from_stage(stage, P)
    n = 4096
    phi = 2 * np.pi * np.arange(n) / n
    for A in (1e-3, 4e-3, 9e-3, 15e-3):
        half_dr = 0.5 * c.delta_r(A * np.sin(phi))
        b1 = -2.0 * np.fft.rfft(half_dr)[1].imag / n
        assert equivalent_conicity(c, [A])[0] == pytest.approx(b1 / A, rel=1e-9)


def test_inverse_is_exact_for_a_linear_ratio():
    # PCHIP reproduces a linear lambda_e exactly, and the inverse is exact for piecewise
    # linear lambda_e, so the round trip must return the nodes to rounding error.
    u = np.linspace(0.0, 12e-3, 25)
    c = Conicity(np.column_stack([u, 0.1 + 20.0 * u]), name="linear-ramp")
    A = np.linspace(0.0, 12e-3, 37)
    back = instantaneous_from_equivalent(A, equivalent_conicity(c, A))
    assert back.table[:, 1] == pytest.approx(c.lambda_e(A), abs=1e-12)


@pytest.mark.parametrize("stage", STAGES)
def test_round_trip_of_the_wear_stages(stage):
    c = Conicity.from_stage(stage, P)
    A = np.linspace(0.0, 12e-3, 49)
    back = instantaneous_from_equivalent(A, equivalent_conicity(c, A))
    err = np.max(np.abs(back.lambda_e(A) - c.lambda_e(A)))
    print(f"\n{stage}: round-trip max |d lambda_e| = {err:.1e}")
    assert err < 5e-4


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="amplitudes"):
        equivalent_conicity(Conicity.linear(0.1), [-1e-3])
    with pytest.raises(ValueError, match="start at 0"):
        instantaneous_from_equivalent([1e-3, 2e-3], [0.1, 0.1])
    with pytest.raises(ValueError, match="non-negative"):
        instantaneous_from_equivalent([0.0, 1e-3, 2e-3], [0.3, 0.05, 0.0])

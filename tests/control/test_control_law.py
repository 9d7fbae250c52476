"""Control law F = k1 s + c1 sd + k2 s|s| + k3 s^3 + c3 sd^3 (model.md section 1)."""

import math

import numpy as np
import pytest

from hunting_control.control_law import (
    ControlGains,
    control_force,
    control_force_partials,
    law_force_nb,
    law_partials_nb,
)

G_ALL = ControlGains(k1=2e6, c1=1e5, k2=1e9, k3=1e12, c3=3e6)


def test_values_by_hand():
    s, sd = 2e-3, -0.01
    expect = 2e6 * s + 1e5 * sd + 1e9 * s * abs(s) + 1e12 * s ** 3 + 3e6 * sd ** 3
    assert control_force(G_ALL, s, sd) == pytest.approx(expect, rel=1e-14)
    assert control_force(G_ALL, -s, sd) == pytest.approx(
        -2e6 * s + 1e5 * sd - 1e9 * s * s - 1e12 * s ** 3 + 3e6 * sd ** 3, rel=1e-14)


@pytest.mark.parametrize('term', ['k1', 'c1', 'k2', 'k3', 'c3'])
def test_each_term_alone(term):
    g = ControlGains(**{term: 1.0})
    s, sd = 0.3, -0.7
    expect = {'k1': s, 'c1': sd, 'k2': s * abs(s), 'k3': s ** 3, 'c3': sd ** 3}[term]
    assert control_force(g, s, sd) == pytest.approx(expect, rel=1e-14)


def test_vectorised_and_broadcast():
    s = np.linspace(-5e-3, 5e-3, 11)
    sd = np.linspace(-0.05, 0.05, 11)
    F = control_force(G_ALL, s, sd)
    assert F.shape == (11,)
    for i in range(11):
        assert F[i] == control_force(G_ALL, float(s[i]), float(sd[i]))
    assert control_force(G_ALL, s[:, None], sd[None, :]).shape == (11, 11)
    ds, dsd = control_force_partials(ControlGains(k1=1.0), s, 0.0)
    assert ds.shape == dsd.shape == (11,)


def test_partials_against_central_differences():
    rng = np.random.default_rng(1)
    for _ in range(20):
        s, sd = rng.normal(0, 3e-3), rng.normal(0, 0.03)
        ds, dsd = control_force_partials(G_ALL, s, sd)
        hs, hsd = 1e-7, 1e-6
        fd_s = (control_force(G_ALL, s + hs, sd) - control_force(G_ALL, s - hs, sd)) / (2 * hs)
        fd_sd = (control_force(G_ALL, s, sd + hsd) - control_force(G_ALL, s, sd - hsd)) / (2 * hsd)
        assert ds == pytest.approx(fd_s, rel=1e-6)
        assert dsd == pytest.approx(fd_sd, rel=1e-6)


def test_numba_scalar_form_equals_numpy_form():
    s, sd = 1.7e-3, 0.021
    args = G_ALL.as_tuple()
    assert law_force_nb(*args, s, sd) == control_force(G_ALL, s, sd)
    assert law_partials_nb(*args, s, sd) == control_force_partials(G_ALL, s, sd)


def test_zero_gains_idle_and_odd():
    g = ControlGains()
    assert g.is_zero and not G_ALL.is_zero
    assert control_force(g, 1e-3, 1e-2) == 0.0
    assert control_force(G_ALL, -1e-3, -1e-2) == -control_force(G_ALL, 1e-3, 1e-2)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf, 'x', True])
def test_gains_validated(bad):
    with pytest.raises(ValueError, match='k3'):
        ControlGains(k3=bad)


def test_from_mapping():
    assert ControlGains.from_mapping({'k1': 2e6}).k1 == 2e6
    with pytest.raises(ValueError, match='k4'):
        ControlGains.from_mapping({'k4': 1.0})


def test_no_ros_import():
    import hunting_control.control_law as cl
    src = open(cl.__file__, encoding='utf-8').read()
    assert 'rclpy' not in src

"""Wheel/rail geometry: PCHIP conicity tables, Delta_r, extrapolation (model.md section 1)."""

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from hunting_sim.conicity import Conicity
from hunting_sim.params import STAGES, ParameterError, load_params

P = load_params()
DATA = Path(__file__).resolve().parents[2] / 'hunting_sim' / 'hunting_sim' / 'data'


@pytest.mark.parametrize('stage', STAGES)
def test_table_interpolant_is_scipy_pchip(stage):
    c = Conicity.from_stage(stage, P)
    tab = P.conicity_tables[stage]
    ref = PchipInterpolator(tab[:, 0], tab[:, 1])
    u = np.linspace(0.0, tab[-1, 0], 997)
    assert np.max(np.abs(c.lambda_e(u) - ref(u))) < 1e-13
    assert np.max(np.abs(c.dlambda_e(u) - ref(u, 1))) < 1e-9
    assert c.lam0 == tab[0, 1] and c.name == stage


@pytest.mark.parametrize('stage', STAGES)
def test_table_matches_closed_form(stage):
    c = Conicity.from_stage(stage, P)
    u = np.linspace(0.0, 0.012, 500)
    assert np.max(np.abs(c.lambda_e(u) - P.conicity[stage].lambda_e(u))) < 3e-4


@pytest.mark.parametrize('stage', STAGES)
def test_delta_r_odd_and_definition(stage):
    c = Conicity.from_stage(stage, P)
    y = np.linspace(-0.02, 0.02, 801)
    dr = c.delta_r(y)
    np.testing.assert_array_equal(dr, -c.delta_r(-y))
    np.testing.assert_allclose(dr, 2.0 * c.lambda_e(np.abs(y)) * y, rtol=1e-15, atol=0)
    assert c.delta_r(0.0) == 0.0
    assert c.ddelta_r(0.0) == pytest.approx(2.0 * c.lam0)


@pytest.mark.parametrize('stage', STAGES)
def test_c1_at_table_end_and_zero(stage):
    c = Conicity.from_stage(stage, P)
    u_end = P.conicity_tables[stage][-1, 0]
    h = 1e-9
    # value and slope continuous across the end of the table (linear continuation)
    assert c.lambda_e(u_end + h) - c.lambda_e(u_end - h) == pytest.approx(
        2 * h * c.dlambda_e(u_end), abs=1e-12)
    assert c.dlambda_e(u_end + h) == pytest.approx(c.dlambda_e(u_end - h), rel=1e-6)
    # beyond the end: exactly linear
    s = c.dlambda_e(u_end)
    for u in (0.015, 0.03):
        assert c.lambda_e(u) == pytest.approx(c.lambda_e(u_end) + s * (u - u_end), rel=1e-13)
    # Delta_r' continuous through 0
    assert c.ddelta_r(1e-9) == pytest.approx(c.ddelta_r(-1e-9), rel=1e-6)
    # Delta_r' matches finite differences everywhere, incl. across the end of the table
    y = np.array([-0.02, -u_end, -0.004, -1e-4, 1e-4, 0.0031, u_end - 1e-6, u_end + 1e-6, 0.02])
    fd = (c.delta_r(y + 1e-8) - c.delta_r(y - 1e-8)) / 2e-8
    np.testing.assert_allclose(c.ddelta_r(y), fd, rtol=1e-5)


def test_linear_case():
    c = Conicity.linear(0.2)
    y = np.linspace(-0.02, 0.02, 41)
    np.testing.assert_allclose(c.delta_r(y), 0.4 * y, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(c.ddelta_r(y), 0.4, rtol=1e-15)
    assert c.lam0 == 0.2


@pytest.mark.parametrize('stage', STAGES)
def test_packaged_csv_equals_yaml_table(stage):
    c = Conicity.from_csv(DATA / f'conicity-{stage}.csv')
    u = np.linspace(0, 0.012, 100)
    assert np.max(np.abs(c.lambda_e(u) - Conicity.from_stage(stage, P).lambda_e(u))) < 1e-4


def test_user_csv_and_errors(tmp_path):
    f = tmp_path / 'my.csv'
    f.write_text('y_m,lambda_e\n0,0.1\n0.002,0.15\n0.004,0.3\n')
    c = Conicity.from_csv(f)
    assert c.name == 'my' and c.lambda_e(0.002) == pytest.approx(0.15)
    g = tmp_path / 'bad.csv'
    g.write_text('0,0.1\n0.002,0.15\n0.001,0.3\n')
    with pytest.raises(ParameterError, match='strictly increasing'):
        Conicity.from_csv(g)
    h = tmp_path / 'bad2.csv'
    h.write_text('0,0.1\n0.002,abc\n')
    with pytest.raises(ParameterError, match='not a number'):
        Conicity.from_csv(h)
    with pytest.raises(ParameterError, match='cannot read'):
        Conicity.from_csv(tmp_path / 'nope.csv')
    with pytest.raises(ParameterError, match='no such wear stage'):
        Conicity.from_stage('half-worn', P)

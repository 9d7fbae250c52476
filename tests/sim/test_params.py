"""Parameter loading and validation (issue 3, requirement 1)."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from hunting_sim.params import (
    STAGES,
    ParameterError,
    default_params_path,
    load_params,
    params_from_dict,
)


@pytest.fixture(scope='module')
def raw():
    return yaml.safe_load(default_params_path().read_text())


def test_default_loads_and_is_packaged():
    p = load_params()
    assert default_params_path().parent.name == 'data'
    assert 'hunting_sim' in str(default_params_path())
    assert p.vehicle.m_b == pytest.approx(2400 + 2 * 1900)
    assert p.vehicle.J_b == pytest.approx(2000 + 2 * (900 + 1900 * 1.25 ** 2))
    assert p.vehicle.K_spsi == pytest.approx(2 * 0.15e6 * 1.0 ** 2)
    assert set(STAGES) <= set(p.conicity) and set(STAGES) <= set(p.conicity_tables)
    for st in STAGES:
        tab = p.conicity_tables[st]
        assert tab.shape == (25, 2)
        # the tables are the closed forms sampled (4 decimals in the YAML)
        assert np.max(np.abs(p.conicity[st].lambda_e(tab[:, 0]) - tab[:, 1])) < 1e-4
    assert p.yaw_damper.n_d_passive == 2 and p.yaw_damper.n_d_active == 1
    assert p.study_gains['k1'][1] == 2.0e6


def _write(tmp_path, raw):
    f = tmp_path / 'p.yaml'
    f.write_text(yaml.safe_dump(raw))
    return f


@pytest.mark.parametrize('section,key,value,rule', [
    ('vehicle', 'm_c', -1.0, 'must be > 0'),
    ('vehicle', 'J_f', 0.0, 'must be > 0'),
    ('vehicle', 'f11', math.nan, 'must be finite'),
    ('vehicle', 'k_sy', -5.0, 'must be >= 0'),
    ('vehicle', 'r0', 'big', 'must be a real number'),
    ('yaw_damper', 'k_d', math.inf, 'must be finite'),
    ('yaw_damper', 'n_d_passive', 1.5, 'integer'),
    ('yaw_damper', 'c_y2', 2.0e6, 'must be <= c_y1'),
    ('yaw_damper', 'h_y', 1.5, 'must be < 1'),
    ('flange', 'eps', -1e-3, 'must be > 0'),
])
def test_bad_values_name_key_and_rule(tmp_path, raw, section, key, value, rule):
    raw = dict(raw)
    raw[section] = dict(raw[section], **{key: value})
    with pytest.raises(ParameterError) as ei:
        load_params(_write(tmp_path, raw))
    msg = str(ei.value)
    assert f'{section}.{key}' in msg and rule in msg


def test_unknown_and_missing_keys(tmp_path, raw):
    r1 = dict(raw)
    r1['vehicle'] = dict(raw['vehicle'], m_x=1.0)
    with pytest.raises(ParameterError, match=r'vehicle\.m_x: unknown key'):
        load_params(_write(tmp_path, r1))
    r2 = dict(raw)
    r2['vehicle'] = {k: v for k, v in raw['vehicle'].items() if k != 'b'}
    with pytest.raises(ParameterError, match=r'vehicle: missing key\(s\) b'):
        load_params(_write(tmp_path, r2))
    r3 = dict(raw, extra={})
    with pytest.raises(ParameterError, match='extra: unknown key'):
        load_params(_write(tmp_path, r3))
    r4 = dict(raw)
    r4['study_gains'] = dict(raw['study_gains'], k9=[1.0])
    with pytest.raises(ParameterError, match=r'study_gains\.k9: unknown key'):
        load_params(_write(tmp_path, r4))


def test_table_not_increasing(tmp_path, raw):
    r = dict(raw)
    tab = [list(row) for row in raw['conicity_tables']['end-worn']]
    tab[3][0] = tab[2][0]
    r['conicity_tables'] = dict(raw['conicity_tables'], **{'end-worn': tab})
    with pytest.raises(ParameterError, match=r'conicity_tables\.end-worn: y must be strictly '
                                             r'increasing, row 3'):
        load_params(_write(tmp_path, r))


@pytest.mark.parametrize('table,rule', [
    ([[0.0, 0.1]], 'at least 2 rows'),
    ([[0.001, 0.1], [0.002, 0.1]], 'start at 0'),
    ([[0.0, 0.1], [0.001, -0.1]], '>= 0'),
    ([[0.0, 0.1], [0.001, float('nan')]], 'finite'),
    ([[0.0, 0.1, 3.0], [0.001, 0.2, 3.0]], 'shape'),
])
def test_table_rules(raw, table, rule):
    r = dict(raw, conicity_tables={'x': table})
    with pytest.raises(ParameterError, match=rule):
        params_from_dict(r)


def test_yaml12_floats_and_errors(tmp_path, raw):
    text = default_params_path().read_text().replace('m_c: 20000.0', 'm_c: 2e4')
    f = tmp_path / 'q.yaml'
    f.write_text(text)
    assert load_params(f).vehicle.m_c == 2e4
    with pytest.raises(ParameterError, match='cannot read'):
        load_params(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('vehicle: [1, 2\n')
    with pytest.raises(ParameterError, match='invalid YAML'):
        load_params(bad)


def test_replace_revalidates():
    p = load_params()
    q = p.replace(yaw_damper={'k_d': 8e6})
    assert q.yaw_damper.k_d == 8e6 and p.yaw_damper.k_d == 6e6
    with pytest.raises(ParameterError, match=r'yaw_damper\.k_d: must be > 0'):
        p.replace(yaw_damper={'k_d': -1.0})
    with pytest.raises(ParameterError, match='unknown key'):
        p.replace(vehicle={'mass': 1.0})
    with pytest.raises(ParameterError, match=r'vehicle\.m_c'):
        dataclasses.replace(p.vehicle, m_c=float('nan'))


def test_package_reads_only_its_own_copy():
    src = Path(__file__).resolve().parents[2] / 'hunting_sim' / 'hunting_sim'
    for f in src.glob('*.py'):
        assert '/work/shared' not in f.read_text(), f

"""Sweep spec validation (docs/sweeps.md): every rule one line naming the key, table-driven."""

from __future__ import annotations

import math

import pytest

from hunting_analysis.sweep_spec import MAX_POINTS, SpecError, parse_spec

BASE = {'model': 'hv3', 'compute': ['hopf'], 'axes': {'k1': [0.0, 1e6]}}


def spec(**kw):
    return {**BASE, **kw}


CASES = [
    ([1, 2], 'the spec must be a mapping'),
    (spec(model='hv4'), "model: must be 'hv3' or 'full'"),
    (spec(compute=['hopf', 'fold']), 'compute: a non-empty list of hopf, branch'),
    (spec(compute=[]), 'compute: a non-empty list'),
    (spec(axes={}), 'axes: must be a non-empty mapping'),
    (spec(axes={'k1': []}), 'axes.k1: an empty list'),
    (spec(axes={'k1': [math.nan]}), 'axes.k1: must be a finite number'),
    (spec(axes={'k1': ['x']}), 'axes.k1: must be a number'),
    (spec(axes={'k1': [1e12]}), 'axes.k1: must be a finite number in [-1e+09, 1e+09]'),
    (spec(axes={'tau': [-0.01]}), 'axes.tau: must be a finite number in [0, 0.2] s'),
    (spec(axes={'tau': [0.5]}), 'axes.tau: must be a finite number in [0, 0.2] s'),
    (spec(axes={'lag': [math.inf]}), 'axes.lag: must be a finite number'),
    (spec(axes={'F_max': [0.0]}), 'axes.F_max: must be a finite number in (0, 1e+07] N'),
    (spec(axes={'k1': {'start': 0, 'stop': 1}}), 'axes.k1: a range is {start, stop, num}'),
    (spec(axes={'k1': {'start': 0, 'stop': 1, 'num': 0}}), 'axes.k1.num: must be an integer'),
    (spec(axes={'k1': {'start': 0, 'stop': 1, 'num': 2.5}}), 'axes.k1.num: must be an integer'),
    (spec(axes={'k1': 3.0}), 'axes.k1: must be a list of values'),
    (spec(axes={'k1': [1.0, 1.0]}), 'axes.k1: repeated values'),
    (spec(axes={'k1': {'start': 0, 'stop': 1, 'num': 2000},
                'c1': {'start': 0, 'stop': 1, 'num': 2000}}),
     f'at most {MAX_POINTS} in one sweep'),
    (spec(axes={'wear': ['worn-out']}), "axes.wear: 'worn-out' is neither a stage"),
    (spec(axes={'speed': [1.0]}), 'speed: not a sweep key'),
    (spec(axes={'primary.k_nonsense': [1.0]}), 'primary.k_nonsense: unknown parameter'),
    (spec(fixed={'k1': 1.0}), 'k1: both fixed and an axis'),
    (spec(fixed={'error': 1.0}), 'error: a result column name'),
    (spec(fixed=[1]), 'fixed: must be a mapping'),
    (spec(bogie='passive'), 'bogie: passive has no actuator, but k1 given'),
    (spec(bogie='semi'), "bogie: must be 'passive' or 'active'"),
    (spec(speed_range_kmh=[300, 200]), 'speed_range_kmh: 300 must be below 200'),
    (spec(speed_range_kmh=[0, 200]), 'speed_range_kmh[0]: must be a finite number in [1, 1000]'),
    (spec(pade_order=12), 'pade_order: an integer in [1, 8]'),
    (spec(mesh=5), 'mesh: an integer in [10, 400]'),
    (spec(fixed={'control_signal': 'front'}), 'control_signal: only the full vehicle'),
    (spec(colour='red'), 'colour: unknown key'),
    (spec(wear='new', fixed={'wear': 'new'}), 'wear: given at the top and in fixed/axes'),
    (spec(deceleration={'end_kmh': 100}), 'deceleration: given, but compute does not list'),
    (spec(compute=['deceleration'], deceleration=[300]), 'deceleration: a mapping'),
    (spec(compute=['deceleration'], deceleration={'speed': 1}), 'deceleration.speed: unknown key'),
    (spec(compute=['deceleration'], deceleration={'y0_mm': math.nan}),
     'deceleration.y0_mm: must be a finite number in [0.01, 20] mm'),
    (spec(compute=['deceleration'], deceleration={'rate_kmh_per_s': -1}),
     'deceleration.rate_kmh_per_s: must be a finite number in [0.01, 100] km/h/s'),
    (spec(compute=['deceleration'], deceleration={'start_kmh': 200}),
     'deceleration: end_kmh 240 must be below start_kmh 200'),
    (spec(compute=['deceleration'], deceleration={'rate_kmh_per_s': 0.01}),
     'deceleration: 16000 s of run a point, at most 3600 s'),
]


@pytest.mark.parametrize('raw,message', CASES, ids=[c[1][:40] for c in CASES])
def test_invalid_specs_name_the_key_and_the_rule(raw, message):
    with pytest.raises(SpecError) as exc:
        parse_spec(raw)
    text = str(exc.value)
    assert message in text, text
    assert '\n' not in text


def test_the_issue_spec_as_written():
    s = parse_spec({'model': 'hv3', 'wear': 'end-worn', 'bogie': 'active', 'compute': ['hopf'],
                    'fixed': {'tau': 0.0, 'lag': 0.0},
                    'axes': {'k1': [0.0, 2.0e6, 4.0e6],
                             'c1': {'start': 0.0, 'stop': 2.0e5, 'num': 3}}})
    assert s.n_points == 9
    pts = list(s.points())
    assert pts[0] == (0, {'k1': 0.0, 'c1': 0.0})
    assert pts[5] == (5, {'k1': 2e6, 'c1': 2e5})
    assert parse_spec(s.as_dict()).as_dict() == s.as_dict()  # the worker payload round-trips


def test_wear_and_parameters_as_axes():
    s = parse_spec({'axes': {'wear': ['new', 'end-worn'], 'yaw_damper.k_d': [8e6, 10e6]},
                    'compute': ['hopf']})
    assert s.bogie == 'passive' and s.n_points == 4
    assert parse_spec(s.as_dict()).axes == s.axes

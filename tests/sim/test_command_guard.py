"""CommandGuard: validation, watchdog, fallback state machine; the passive damper fallback law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hunting_sim.command_guard import CommandGuard, passive_damper_force
from hunting_sim.params import load_params


def guard(**kw):
    base = {'n_actuators': 2, 'command_limit': 1e5, 'watchdog_s': 0.01}
    base.update(kw)
    return CommandGuard(**base)


def test_no_command_yet_is_fallback():
    g = guard()
    sel = g.select(0.0)
    assert sel.fallback and sel.forces is None and sel.reason == 'no_command'
    assert g.counters.fallback_entries == 1 and g.counters.fallback_steps == 1


def test_valid_command_reaches_the_actuator_once_as_fresh():
    g = guard()
    v = g.offer(0, [10.0, -10.0], t_origin=0.0, t_now=0.0002, latest_seq=0)
    assert v.accepted
    s1 = g.select(0.0005)
    assert not s1.fallback and s1.fresh and s1.forces.tolist() == [10.0, -10.0]
    s2 = g.select(0.001)
    assert not s2.fallback and not s2.fresh  # held (ZOH), not re-submitted
    assert g.counters.accepted == 1


@pytest.mark.parametrize('forces, status', [
    ([math.nan, 0.0], 'non_finite'),
    ([math.inf, 0.0], 'non_finite'),
    ([0.0, -2e5], 'out_of_range'),
    ([1.0], 'wrong_size'),
    (['a', 'b'], 'non_finite'),
])
def test_invalid_commands_never_reach_the_plant_and_cause_fallback(forces, status):
    g = guard()
    assert g.offer(0, [1.0, -1.0], 0.0, 0.0, 0).accepted
    assert not g.select(0.0).fallback
    v = g.offer(1, forces, 0.001, 0.001, 1)
    assert v.rejected and v.status == status and v.detail
    sel = g.select(0.001)
    assert sel.fallback and sel.forces is None and sel.reason == 'invalid_command'
    assert g.counters.rejected[status] == 1
    # a fresh valid command ends the fallback
    assert g.offer(2, [3.0, -3.0], 0.002, 0.002, 2).accepted
    sel = g.select(0.002)
    assert not sel.fallback and sel.forces.tolist() == [3.0, -3.0]
    assert g.counters.fallback_entries == 1


def test_command_for_an_unpublished_state_is_rejected():
    g = guard()
    v = g.offer(5, [0.0, 0.0], 0.0, 0.0, latest_seq=3)
    assert v.status == 'unknown_seq'


def test_out_of_order_and_duplicates_are_ignored_not_faults():
    g = guard()
    assert g.offer(3, [1.0, -1.0], 0.003, 0.003, 3).accepted
    assert g.offer(2, [9.0, -9.0], 0.002, 0.0031, 3).status == 'out_of_order'
    assert g.offer(3, [9.0, -9.0], 0.003, 0.0031, 3).status == 'out_of_order'
    sel = g.select(0.0032)
    assert not sel.fallback and sel.forces.tolist() == [1.0, -1.0]
    assert g.counters.ignored_out_of_order == 2 and g.counters.rejected_total == 0


def test_watchdog_held_command_goes_stale():
    g = guard(watchdog_s=0.005)
    assert g.offer(0, [1.0, -1.0], 0.0, 0.0003, 0).accepted
    assert not g.select(0.004).fallback
    assert not g.select(0.005).fallback  # age == limit is still accepted
    sel = g.select(0.0051)
    assert sel.fallback and sel.reason == 'stale'
    # the controller comes back: fresh command, nominal again
    assert g.offer(6, [2.0, -2.0], 0.006, 0.0062, 6).accepted
    assert not g.select(0.0065).fallback


def test_command_stale_on_arrival_is_rejected():
    g = guard(watchdog_s=0.005)
    v = g.offer(0, [1.0, -1.0], 0.0, 0.02, 20)
    assert v.status == 'stale'
    assert g.select(0.02).fallback


def test_timeout_forces_fallback_until_next_command():
    g = guard()
    assert g.offer(0, [1.0, -1.0], 0.0, 0.0, 0).accepted
    g.select(0.0)
    g.note_timeout()
    sel = g.select(0.001)
    assert sel.fallback and sel.reason == 'timeout' and g.counters.timeouts == 1
    assert g.offer(2, [1.0, -1.0], 0.002, 0.002, 2).accepted
    assert not g.select(0.002).fallback


def test_counts_fallback_steps_and_entries():
    g = guard()
    for k in range(5):
        g.select(k * 1e-3)
    assert g.counters.fallback_steps == 5 and g.counters.fallback_entries == 1


def test_zero_actuators_accepts_empty_commands():
    g = CommandGuard(0, 1e5, 0.01)
    assert g.offer(0, [], 0.0, 0.0, 0).accepted
    assert g.offer(1, [1.0], 0.0, 0.0, 1).status == 'wrong_size'


@pytest.mark.parametrize('kw', [{'watchdog_s': 0.0}, {'watchdog_s': math.nan},
                                {'command_limit': -1.0}, {'n_actuators': -1}])
def test_bad_configuration(kw):
    with pytest.raises(ValueError):
        guard(**kw)


def test_passive_damper_force_is_the_replaced_dampers_characteristic():
    d = load_params(None).yaw_damper
    c1, c2, v0, hy = d.c_y1, d.c_y2, d.v_y0, d.h_y
    v = np.array([0.0, 0.005, -0.005, 0.05, -0.05])
    f = passive_damper_force(v, c1, c2, v0, hy)
    assert f[0] == 0.0
    assert f[1] == pytest.approx(c1 * 0.005) and f[2] == -f[1]
    assert f[3] == pytest.approx(c1 * v0 + c2 * (0.05 - v0)) and f[4] == -f[3]
    # C1 and monotone across the blow-off blend
    vv = np.linspace(0.0, 2 * v0, 2001)
    ff = passive_damper_force(vv, c1, c2, v0, hy)
    assert np.all(np.diff(ff) > 0.0)
    slope = np.diff(ff) / np.diff(vv)
    assert np.max(np.abs(np.diff(slope))) < 0.01 * c1
    # the same characteristic as the model's yaw damper kernel
    from hunting_sim.yaw_damper import damper_characteristic
    for x in (0.001, 0.017, 0.02, 0.023, 0.1, -0.019):
        assert passive_damper_force(x, c1, c2, v0, hy) == pytest.approx(
            damper_characteristic(x, c1, c2, v0, hy)[0], rel=1e-12)

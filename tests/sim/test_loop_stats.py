"""LoopStats / SampleRing: the definitions of on time, overrun, jitter and round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hunting_sim.loop_stats import LoopStats, SampleRing, percentiles


def test_ring_keeps_newest_in_order():
    r = SampleRing(4)
    for x in range(10):
        r.add(float(x))
    assert r.total == 10 and len(r) == 4
    assert r.values().tolist() == [6.0, 7.0, 8.0, 9.0]
    assert r.values(newest=2).tolist() == [8.0, 9.0]
    r.clear()
    assert r.values().size == 0


def test_percentiles_empty_is_nan():
    p = percentiles([])
    assert math.isnan(p['p50']) and math.isnan(p['max'])
    p = percentiles(np.arange(101.0))
    assert p['p50'] == 50.0 and p['p99'] == 99.0 and p['max'] == 100.0


def test_perfect_loop():
    s = LoopStats(1000.0)
    for k in range(100):
        d = k * 1e-3
        s.cycle(d, d + 1e-6, d + 2e-4)
        s.round_trip(3e-4)
    out = s.summary()
    assert out['cycles'] == 100 and out['on_time_share'] == 1.0 and out['overruns'] == 0
    assert out['period_jitter_s']['max'] == pytest.approx(0.0, abs=1e-12)
    assert out['round_trip_s']['p50'] == pytest.approx(3e-4)
    assert out['lateness_s']['max'] == pytest.approx(1e-6)


def test_late_cycle_and_overrun():
    s = LoopStats(1000.0)  # tolerance 100 us
    s.cycle(0.0, 0.0, 1e-4)
    s.cycle(1e-3, 1e-3 + 5e-4, 1e-3 + 6e-4)   # late, no overrun
    s.cycle(2e-3, 2e-3 + 1e-5, 2e-3 + 1.5e-3)  # on time, overruns into the next period
    out = s.summary()
    assert out['on_time_share'] == pytest.approx(2 / 3)
    assert out['overruns'] == 1
    # jitter: periods 1.5 ms and 0.51 ms -> |dev| 0.5 ms and 0.49 ms
    assert out['period_jitter_s']['max'] == pytest.approx(5e-4)


def test_window_summary_and_break_chain():
    s = LoopStats(1000.0)
    for k in range(10):
        s.cycle(k * 1e-3, k * 1e-3 + (3e-4 if k < 5 else 0.0), k * 1e-3 + 1e-4)
    assert s.summary()['on_time_share'] == pytest.approx(0.5)
    assert s.summary(newest=5)['on_time_share'] == 1.0
    s.break_chain()
    n = s.jitter.total
    s.cycle(1.0, 1.0, 1.0001)
    assert s.jitter.total == n


def test_unpaced_cycles_record_step_times():
    s = LoopStats(1000.0)
    for k in range(5):
        s.unpaced_cycle(k * 4e-4, k * 4e-4 + 1e-4)
    out = s.summary()
    assert out['on_time_share'] == 1.0 and out['overruns'] == 0
    assert out['period_jitter_s']['p50'] == pytest.approx(4e-4)


def test_bad_rate():
    with pytest.raises(ValueError):
        LoopStats(0.0)

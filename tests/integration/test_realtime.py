"""Real-time mode between processes: the loop keeps the set rate (loose bounds: the machine is
shared; the exact figures are in bench/bench_realtime.py), every state reaches a recorder, and
commands come back and are applied. No timing figure is asserted beyond "about the set rate".
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from test_nodes_support import (
    Recorder,
    executor_with,
    read_report,
    ros_context,
    spin_until,
    start_node,
    stop,
)

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('rate_hz', [1000.0])
def test_realtime_runs_at_the_set_rate(tmp_path, ros_env, rate_hz):
    duration = 2.0
    n = int(duration * rate_hz)
    report = tmp_path / 'report.json'
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, tmp_path / 'controller.log', k1=2.0e6,
                         c1=5.0e4)
        # the recorder must hear command 0 too: wait until it matched the controller
        assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
        sim = start_node('simulator', ros_env, tmp_path / 'simulator.log',
                         clock_mode='realtime', rate_hz=rate_hz, duration_s=duration,
                         wait_for_subscribers=2, report_file=str(report))
        try:
            t0 = time.monotonic()
            while sim.poll() is None and time.monotonic() - t0 < 40.0:
                ex.spin_once(timeout_sec=0.05)
            spin_until(ex, lambda: len(rec.states) >= n + 1, 3.0)
            sim_rc = sim.wait(timeout=5.0)
        finally:
            stop(sim)
            ctl_rc = stop(ctl)
        rec.destroy_node()
    assert sim_rc == 0 and ctl_rc == 0
    r = read_report(report)
    a = rec.array()
    print(f'\nreal time {rate_hz:g} Hz: loop {r["loop_rate_hz"]:.1f} Hz, on time '
          f'{100 * r["on_time_share"]:.2f} %, jitter p99 '
          f'{1e6 * r["period_jitter_s"]["p99"]:.0f} us, round trip p50/p99 '
          f'{1e3 * r["round_trip_s"]["p50"]:.3f}/{1e3 * r["round_trip_s"]["p99"]:.3f} ms, '
          f'missed {r["missed_answers"]}, fallback steps {r["guard"]["fallback_steps"]}')
    # every state reached the recorder, in order (reliable QoS)
    assert a['seq'].astype(int).tolist() == list(range(n + 1))
    # paced at the set rate, not in a burst and not slower (loose: shared 2-core machine)
    assert 0.9 * rate_hz < r['loop_rate_hz'] < 1.05 * rate_hz
    span = a['arrival'][-1] - a['arrival'][0]
    assert 0.9 * duration < span < 1.5 * duration
    assert r['on_time_share'] > 0.5
    # the loop was closed: commands came back and were applied (loose: under load the
    # controller process can be starved for tens of ms; the fail-safe then covers the gap)
    assert r['round_trips'] > 0.5 * n
    assert r['guard']['accepted'] > 0.5 * n
    assert np.any(a['force'] != 0.0)

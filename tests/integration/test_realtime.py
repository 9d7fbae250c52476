"""Real-time mode between processes: the loop is paced by the wall clock (not free-running as in
lockstep), every state reaches a recorder, and commands come back and are applied. No timing
figure is asserted (on-time share, round trip and the share of answered steps depend on the
load of the shared 2-core machine; they are measured in bench/bench_realtime.py and
bench/results/realtime.json): only that real time means wall-clock pacing.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_nodes_support import (
    Recorder,
    executor_with,
    read_report,
    ros_context,
    run_to_end,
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
            sim_rc = run_to_end(ex, rec, sim, n, timeout=40.0)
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
    # paced by the wall clock: the run takes its simulated duration, not a burst (a lockstep
    # run of the same 2000 steps takes well under a second); the loop re-anchors after a stall
    # instead of catching up, so it never runs fast
    assert r['loop_rate_hz'] < 1.05 * rate_hz
    span = a['arrival'][-1] - a['arrival'][0]
    assert 0.9 * duration < span
    # the loop was closed: commands came back and were applied (how many in time depends on
    # the load: when the controller is starved the fail-safe covers the gap, see bench/)
    assert r['round_trips'] > 0
    assert r['guard']['accepted'] > 0
    assert np.any(a['force'] != 0.0)

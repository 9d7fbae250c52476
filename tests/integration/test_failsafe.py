"""Fail-safe over real DDS: bad commands never reach the plant, a lost controller means
fallback to the passive damper, and the run always continues.

* in-process lockstep with a scripted controller: non-finite, out-of-range and wrong-size
  commands are rejected and counted exactly, the actuators fall back to the replaced yaw
  damper's characteristic on the stroke rate for exactly those steps, and recover;
* in-process lockstep: missing answers time out, each counted, fallback, the run continues and
  lockstep resumes when the controller answers again;
* separate processes in real time: SIGKILL the controller mid-run and start a new one; the
  fallback engages within the watchdog limit, the new controller is obeyed again, the episode
  figures are reported, the simulator runs to the end and exits 0.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_nodes_support import (
    Recorder,
    ScriptedController,
    executor_with,
    params,
    read_report,
    ros_context,
    run_to_end,
    spin_until,
    start_node,
    stop,
)

from hunting_control.control_law import ControlGains, control_force
from hunting_sim.command_guard import passive_damper_force
from hunting_sim.params import load_params
from hunting_sim.simulator_node import SimulatorNode

pytestmark = pytest.mark.ros

LAW = ControlGains(k1=2.0e6, c1=5.0e4)
F_MAX = 30000.0


def law(k, m):
    return control_force(LAW, np.array(m.actuator_stroke), np.array(m.actuator_stroke_rate))


def bad_script(k, m):
    if 100 <= k < 130:
        return [math.nan, 0.0]
    if 200 <= k < 220:
        return [1.0e9, -1.0e9]
    if 300 <= k < 310:
        return [1.0, 2.0, 3.0]
    if k == 350:
        return [math.inf, -math.inf]
    return law(k, m)


def run_scripted(script, n, **sim_params):
    with ros_context() as ctx:
        sim = SimulatorNode(context=ctx, parameter_overrides=params(
            speed_kmh=380.0, duration_s=n / 1000.0, wait_for_subscribers=2,
            actuator_force_max_n=F_MAX, command_limit_n=1.0e6, **sim_params))
        ctl = ScriptedController(ctx, script)
        rec = Recorder(ctx)
        ex = executor_with(ctx, sim, ctl, rec)
        t0 = time.perf_counter()
        sim.run(ex)
        elapsed = time.perf_counter() - t0
        # the end-of-run /diagnostics (step n) comes after the last state: wait for it, not
        # for any periodic one (a full-suite run read a periodic one a rejection too early)
        spin_until(ex, lambda: len(rec.states) >= n + 1 and rec.diagnostics
                   and rec.diagnostics[-1].get('step') == str(n), 5.0)
        out = (sim.report(), rec.array(), sim.k, elapsed, rec.diagnostics, rec.vectors)
        for node in (rec, ctl, sim):
            node.destroy_node()
    return out


def test_non_finite_and_out_of_range_commands_are_rejected():
    n = 500
    rep, a, k_end, _, diags, _ = run_scripted(bad_script, n)
    g = rep['guard']
    assert k_end == n
    assert g['rejected']['non_finite'] == 31
    assert g['rejected']['out_of_range'] == 20
    assert g['rejected']['wrong_size'] == 10
    assert g['fallback_entries'] == 4
    assert g['fallback_steps'] == 31 + 20 + 10
    bad = set(range(100, 130)) | set(range(200, 220)) | set(range(300, 310)) | {350}
    # state k+1 carries the flag of step k; the plant only ever saw finite, bounded forces
    flagged = {int(s) - 1 for s, f in zip(a['seq'], a['fallback'], strict=True) if f}
    assert flagged == bad
    assert np.all(np.isfinite(a['force'])) and np.max(np.abs(a['force'])) <= F_MAX
    # in fallback the actuator force is the passive damper law on the stroke rate
    d = load_params(None).yaw_damper
    for k in sorted(bad)[:5] + [205, 305, 350]:
        sd = d.b_d * a['psi_rate'][k]
        expect = passive_damper_force(sd, d.c_y1, d.c_y2, d.v_y0, d.h_y)
        assert a['force'][k + 1] == pytest.approx(float(np.clip(expect, -F_MAX, F_MAX)),
                                                  rel=1e-12)
    # diagnostics report the same counts (the final status, published at the end of the run)
    last = diags[-1]
    assert last['_name'] == 'simulator: control loop'
    assert last['rejected_non_finite'] == '31' and last['rejected_out_of_range'] == '20'
    assert last['fallback_entries'] == '4' and last['fallback'] == 'false'
    for key in ('loop_rate_hz', 'command_latency_p50_us', 'command_latency_p99_us',
                'period_jitter_p99_us', 'overruns', 'saturation_time_s', 'fallback_reason'):
        assert key in last
    # and outside it the controller's command again
    k = 140
    s = d.b_d * a['psi'][k]
    assert a['force'][k + 1] == pytest.approx(
        float(control_force(LAW, s, d.b_d * a['psi_rate'][k])), rel=1e-12)


def test_full_vehicle_fail_safe_per_actuator():
    """Four actuators: a two-force (half-vehicle sized) or partly non-finite command is
    rejected; in fallback each actuator gets the passive damper law on its own stroke rate."""
    n = 300

    def script(k, m):
        if 100 <= k < 120:
            return [1.0, 2.0]
        if 200 <= k < 210:
            return [0.0, 0.0, math.nan, 0.0]
        return law(k, m)

    rep, a, k_end, _, _, vec = run_scripted(script, n, model='full')
    g = rep['guard']
    assert k_end == n and rep['model'] == 'full'
    assert g['rejected']['wrong_size'] == 20 and g['rejected']['non_finite'] == 10
    assert g['fallback_steps'] == 30 and g['fallback_entries'] == 2
    F = np.array([v['force'] for v in vec])
    SD = np.array([v['stroke_rate'] for v in vec])
    assert F.shape[1] == 4
    d = load_params(None).yaw_damper
    for k in (100, 119, 200, 209):
        expect = np.clip(passive_damper_force(SD[k], d.c_y1, d.c_y2, d.v_y0, d.h_y),
                         -F_MAX, F_MAX)
        np.testing.assert_allclose(F[k + 1], expect, rtol=1e-12)
    np.testing.assert_allclose(F[151], np.clip(law(150, _Msg(vec[150])), -F_MAX, F_MAX),
                               rtol=1e-12)


class _Msg:
    """The stroke fields of a recorded state, as the law reads them from a message."""

    def __init__(self, v):
        self.actuator_stroke, self.actuator_stroke_rate = v['stroke'], v['stroke_rate']


def test_lockstep_timeout_falls_back_and_the_run_continues():
    n = 400

    def script(k, m):
        return None if 150 <= k < 250 else law(k, m)

    rep, a, k_end, elapsed, diags, _ = run_scripted(script, n, lockstep_timeout_s=0.05)
    g = rep['guard']
    assert k_end == n and a['seq'].astype(int).tolist() == list(range(n + 1))
    assert g['timeouts'] == 100 and g['fallback_steps'] == 100 and g['fallback_entries'] == 1
    assert g['accepted'] == n - 100
    flagged = [int(s) - 1 for s, f in zip(a['seq'], a['fallback'], strict=True) if f]
    assert flagged == list(range(150, 250))
    assert diags[-1]['lockstep_timeouts'] == '100'
    # one full timeout, then short probes: the lost controller does not stall the run
    assert elapsed < 0.05 + 100 * 0.004 + 3.0


def test_killed_controller_falls_back_within_watchdog_and_recovers_on_restart(tmp_path,
                                                                             ros_env):
    """SIGKILL the controller mid-run, start a new one: fallback within the watchdog, the run
    continues, the restarted controller (same node name, new DDS writer: the old one stays in
    the graph until its lease expires) is obeyed again, and the episode figures (count,
    longest, recovery) are in /diagnostics, the recorded states' fallback flags and the
    end-of-run report."""
    # 15 s: a restarted process on a loaded machine takes seconds to be discovered and to
    # answer (the graph's naming of its node, which took 1.3 s and more than 4.4 s, no longer
    # delays it: the command's sender field stands in)
    n, watchdog = 15000, 0.01
    report = tmp_path / 'report.json'
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, tmp_path / 'controller.log', k1=2.0e6,
                         c1=5.0e4)
        # the restart: a standby process, imports done, starts its controller node on SIGUSR1
        # (a fresh `controller` process took 6.6 s to answer on the loaded machine)
        log2 = open(tmp_path / 'controller2.log', 'w')  # noqa: SIM115
        ctl2 = subprocess.Popen([sys.executable, str(Path(__file__).parent /
                                                     'standby_controller.py'),
                                 '--ros-args', '-p', 'k1:=2.0e6', '-p', 'c1:=5.0e4'],
                                env=ros_env, stdout=log2, stderr=subprocess.STDOUT)
        # the recorder must hear the controller's commands: wait until it matched it
        assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
        sim = start_node('simulator', ros_env, tmp_path / 'simulator.log',
                         clock_mode='realtime', duration_s=n / 1000.0, speed_kmh=380.0,
                         watchdog_s=watchdog, wait_for_subscribers=2, report_file=str(report))
        try:
            assert spin_until(ex, lambda: len(rec.states) > 1000 and rec.commands, 30.0), \
                'run did not start'
            ctl.send_signal(signal.SIGKILL)
            ctl.wait(timeout=5.0)
            spin_until(ex, lambda: False, 0.2)  # what was in flight has arrived
            last_cmd = max(rec.commands)
            assert spin_until(ex, lambda: 'standby: ready' in
                              (tmp_path / 'controller2.log').read_text(), 30.0)
            ctl2.send_signal(signal.SIGUSR1)
            sim_rc = run_to_end(ex, rec, sim, n)
        finally:
            stop(sim)
            stop(ctl)
            stop(ctl2)
            log2.close()
        rec.destroy_node()
    print((tmp_path / 'simulator.log').read_text()[-1500:])
    assert sim_rc == 0
    a = rec.array()
    assert a['seq'].astype(int).tolist() == list(range(n + 1)), 'the run must continue'
    new_cmds = sorted(k for k in rec.commands if k > last_cmd)
    assert new_cmds, 'the restarted controller never answered (too slow a start?)'
    first_new = new_cmds[0]
    # first_new is the first answer the *recorder* heard; it matches the new DDS writer on its
    # own, and under load a few ms after the simulator did (a full-suite run saw the simulator
    # active one step before the first recorded answer): the few steps before it are not
    # "nobody answers"
    discovery = 5
    # The kill episode starts after the last step that still ran on a command of the killed
    # controller (a held command stays valid until the watchdog). Not "the first fallback
    # after last_cmd": on a loaded machine a short stale episode can come just before the
    # kill (CI saw one at step 1000, active again at 1001, the kill a few steps later).
    silent = (a['seq'] > last_cmd) & (a['seq'] <= first_new - discovery)
    still_active = a['seq'][silent & (a['fallback'] == 0)].astype(int)
    first = int(still_active.max()) + 1 if still_active.size else last_cmd + 1
    # Fallback decided at step first - 1. The watchdog is wall time (age = selection time -
    # the publish time of the state answered), and a late loop catches up with cycles back to
    # back, so steps are not milliseconds (CI: 12 steps in under 10 ms, the loop 33 % on
    # time). The states' DDS source timestamps say when they went out: the last step still
    # on the killed controller's command (first - 2) published its state before selecting,
    # so that state left less than the watchdog after state last_cmd (0.2 ms: the clocks).
    src = rec.state_source_ns
    delay = 1e-9 * (src[first - 2] - src[last_cmd]) if first - 2 > last_cmd else 0.0
    assert delay <= watchdog + 2e-4, \
        f'active control {1e3 * delay:.1f} ms after the last answer (watchdog {watchdog} s)'
    # and the simulator's own measure at the selection: nothing older reached the actuator
    assert read_report(report)['max_applied_command_age_s'] <= watchdog
    back = a['seq'][(a['seq'] > first_new) & (a['fallback'] == 0)].astype(int)
    assert back.size, 'never back to active control'
    recovery = (int(back.min()) - 1 - first_new) * 1e-3
    print(f'\nlast command answered state {last_cmd}; fallback from step {first - 1}, '
          f'{first - 1 - last_cmd} steps after it; the last active step published its state '
          f'{1e3 * delay:.1f} ms after it (watchdog {1e3 * watchdog:g} ms); restarted '
          f'controller answered state {first_new} ({1e-3 * (first_new - last_cmd):.2f} s '
          f'later); active control again {1e3 * recovery:.1f} ms after that')
    r = read_report(report)
    assert r['command_sources']['controller_switches'] == 1
    # the restarted writer is obeyed from its first command: its sender field names the node
    # while the graph does not yet (usually milliseconds, seconds when the first
    # ros_discovery_info sample was lost); recovery is one step after that by design, 0.5 s
    # is generous for a loaded machine
    wait = r['command_sources']['last_takeover_wait_s']
    print(f'the restarted controller was obeyed {1e3 * wait:.1f} ms after its first command')
    assert wait == 0.0 and r['command_sources']['false_claims'] == 0
    assert recovery <= 0.5
    assert r['command_sources']['controller'] == '/controller'
    ep = r['fallback_episodes']
    # one episode per run of fallback flags in the recording (the kill's, a start before the
    # first answer, short stale ones on a loaded machine)
    f = (a['fallback'] > 0).astype(int)
    assert ep['episodes'] == f[0] + int(np.sum(np.diff(f) == 1)) >= 1
    assert ep['longest_s'] >= 1e-3 * (first_new - first) - 0.05
    assert ep['last_recovery_s'] is not None
    last = rec.diagnostics[-1]
    assert int(last['fallback_episodes']) == ep['episodes']
    assert float(last['fallback_longest_s']) == pytest.approx(ep['longest_s'], abs=1e-3)

"""Fault campaign over real DDS (docs/reliability.md): real node processes, a real stranger
process, real files; no mocks. Lockstep where timing does not matter.

* a stranger on actuator_command is never obeyed (named controller; first matched publisher);
* divergence: a derailment and a non-finite state stop the run with a status line and exit 3/4;
* a controller killed and restarted: fallback, recovery, the episode figures everywhere;
* a simulator killed: the controller says so, keeps running and serves the next one; the
  recorder closes a valid file.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_nodes_support import (
    Recorder,
    compare_with_offline,
    executor_with,
    offline_run,
    read_report,
    ros_context,
    spin_until,
    start_node,
    stop,
)

from hunting_sim.speed_profile import ConstantSpeed

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent


def start_stranger(env: dict, log: Path, *extra: str) -> subprocess.Popen:
    fh = open(log, 'w')  # noqa: SIM115 - closed with the process
    return subprocess.Popen([sys.executable, str(HERE / 'stranger_peer.py'), *extra], env=env,
                            stdout=fh, stderr=subprocess.STDOUT)


def wait_exit(proc, ex, timeout: float) -> int | None:
    t_end = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
    return proc.poll()


def lockstep_run(tmp: Path, env: dict, tag: str, n: int, *, stranger: bool,
                 stranger_args: tuple = (), **sim):
    """Passive controller process (+ a stranger process) + simulator process, lockstep; the
    test's recorder in-process. Returns (exit code, recorded arrays, report, diagnostics)."""
    report = tmp / f'{tag}-report.json'
    procs = []
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        try:
            procs.append(start_node('controller', env, tmp / f'{tag}-controller.log',
                                    mode='passive'))
            assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
            if stranger:
                procs.append(start_stranger(env, tmp / f'{tag}-stranger.log', *stranger_args))
                assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 2, 30.0)
            sim_p = start_node('simulator', env, tmp / f'{tag}-simulator.log',
                               duration_s=n / 1000.0, speed_kmh=380.0,
                               wait_for_subscribers=2 + stranger, report_file=str(report),
                               **sim)
            procs.append(sim_p)
            rc = wait_exit(sim_p, ex, 90.0)
            spin_until(ex, lambda: len(rec.states) >= n + 1 and rec.diagnostics, 3.0)
        finally:
            for p in reversed(procs):
                stop(p)
        rec.destroy_node()
    return rc, rec.array(), read_report(report), rec.diagnostics


# --- 1. a stranger on the command topic ------------------------------------------------------

@pytest.mark.parametrize('claim', ['', '/controller'])
def test_stranger_is_not_obeyed_named_controller(tmp_path, ros_env, claim):
    """A stray process answering every state with +-30 kN, started before the simulator, while
    the real controller runs passive: the plant moves exactly as without it (bit for bit the
    offline run with zero force, which a lockstep run without the stranger reproduces:
    test_lockstep.py), and the stranger is counted and named; also when its commands claim
    to come from the controller (the sender field), a claim the graph contradicts."""
    n = 800
    rc, a, r, d = lockstep_run(tmp_path, ros_env, 'stranger', n, stranger=True,
                               stranger_args=('--claim', claim) if claim else (),
                               controller_node_name='controller')
    print((tmp_path / 'stranger-simulator.log').read_text()[-1500:])
    assert rc == 0
    ref = offline_run(gains={}, duration_s=n / 1000.0, profile=ConstantSpeed(380.0))
    diffs = compare_with_offline(a, ref, n)
    assert max(diffs.values()) <= 1e-15, diffs  # the stamps' conversion: 1 ulp
    assert np.all(a['force'] == 0.0), 'the passive controller commands zero force'
    src = r['command_sources']
    assert src['controller'] == '/controller'
    assert src['stranger_publishers'] == 1 and src['strangers'][0]['node'] == '/stranger'
    assert src['stranger_commands'] >= n // 2
    assert src['false_claims'] == (1 if claim else 0)
    assert src['strangers'][0]['false_claim'] == claim
    assert r['guard']['fallback_steps'] == 0
    last = d[-1]
    assert last['stranger_publishers'] == '1' and '/stranger' in last['strangers']


def _other_domain_env(env: dict, monkeypatch) -> dict:
    """``env`` on another free ROS domain, claimed with the sessions' lock files (held to the
    end of this session), so that the stranger there cannot disturb anyone else's run."""
    from hunting_analysis.processes import claim_domain_ids
    monkeypatch.delenv('HUNTING_TEST_DOMAIN_ID', raising=False)  # else: our own domain
    (other,) = claim_domain_ids(1, preferred=int(env['ROS_DOMAIN_ID']) + 1)
    return {**env, 'ROS_DOMAIN_ID': str(other)}


def test_late_stranger_is_not_obeyed_first_matched(tmp_path, ros_env, monkeypatch):
    """The issue's case, in real time and with the default rule (the first matched publisher):
    a stranger that joins mid-run never gets its 30 kN onto the plant; one on another ROS
    domain is not even seen."""
    n = 3000
    report = tmp_path / 'report.json'
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, tmp_path / 'controller.log', mode='passive')
        # the stranger is discovered before step 0 but has no command writer until state 300
        strg = start_stranger(ros_env, tmp_path / 'stranger.log', '--after-seq', '300')
        other_env = _other_domain_env(ros_env, monkeypatch)
        far = start_stranger(other_env, tmp_path / 'far.log', '--name', 'far_stranger')
        sim = None
        try:
            assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
            sim = start_node('simulator', ros_env, tmp_path / 'simulator.log',
                             clock_mode='realtime', duration_s=n / 1000.0, speed_kmh=380.0,
                             wait_for_subscribers=3, report_file=str(report))
            rc = wait_exit(sim, ex, 60.0)
            spin_until(ex, lambda: len(rec.states) >= n + 1, 3.0)
        finally:
            for p in (sim, strg, far, ctl):
                if p is not None:
                    stop(p)
    print((tmp_path / 'simulator.log').read_text()[-1500:])
    assert rc == 0
    r = read_report(report)
    src = r['command_sources']
    assert src['stranger_commands'] > 200, 'the stranger must have been heard'
    assert src['controller'] == '/controller' and src['strangers'][0]['node'] == '/stranger'
    assert src['stranger_publishers'] == 1, 'the stranger on another domain is not seen'
    assert 'stranger: ready' in (tmp_path / 'far.log').read_text()
    a = rec.array()
    active = a['fallback'] == 0
    # outside fallback (the passive damper) the force is the passive controller's zero; how
    # much of the run is in fallback depends on the machine's load (timing is not asserted)
    assert active.sum() > 100 and np.all(a['force'][active] == 0.0)


# --- 2. divergence ----------------------------------------------------------------------------

def start_bag_recorder(bag: Path, env: dict):
    from test_recorder import Recorder as BagRecorderProcess
    return BagRecorderProcess(bag, env)


@pytest.mark.parametrize('case, gains, sim, code, kind', [
    # a destabilising negative stiffness with a 1 MN actuator throws the wheelset onto the
    # flange, ~12.9 mm: beyond a 2 mm margin (set here; the default 6 mm spares the model's own
    # flange-contact hunting cycles, which reach 11.2 mm), exit 3 (CHECK_FAILED)
    ('derailment', {'k1': -5.0e7}, {'actuator_force_max_n': 1.0e6, 'command_limit_n': 1.0e7,
                                    'derailment_margin_mm': 2.0}, 3, 'derailment'),
    # an absurd gain with no force bound makes RK4 overflow in a few steps: exit 4 (NO_RESULT)
    ('non_finite', {'k1': 1.0e13}, {'actuator_force_max_n': '.inf', 'command_limit_n': '.inf',
                                    'derailment_hold_s': 10.0}, 4, 'non_finite'),
])
def test_divergence_stops_cleanly_and_keeps_the_recording(tmp_path, ros_env, case, gains, sim,
                                                          code, kind):
    from hunting_analysis import bag as bagmod
    bag = tmp_path / 'bag'
    report = tmp_path / 'report.json'
    rec = start_bag_recorder(bag, ros_env)
    ctl = start_node('controller', ros_env, tmp_path / 'controller.log', **gains)
    simp = start_node('simulator', ros_env, tmp_path / 'simulator.log', speed_kmh=380.0,
                      duration_s=1.0, wait_for_subscribers=2, report_file=str(report), **sim)
    try:
        rc = simp.wait(timeout=90.0)
        rec.wait_for('recorder: subscribed /diagnostics', timeout=5.0)
        time.sleep(0.5)
        rec.stop(signal.SIGINT)
    finally:
        stop(simp)
        stop(ctl)
        rec.kill_if_alive()
    log = (tmp_path / 'simulator.log').read_text()
    print(log[-800:])
    assert rc == code
    line = next(x for x in log.splitlines() if 'run stopped: ' in x)
    assert f'run stopped: {kind} at step' in line and '[ERROR]' in line
    r = read_report(report)
    assert r['divergence']['kind'] == kind and r['divergence']['exit_code'] == code
    step = r['divergence']['step']
    assert 0 < step < 1000
    # the recording is complete and holds every state up to the one that diverged
    assert (bag / 'metadata.yaml').is_file() and bagmod.has_valid_footer(bag / 'bag_0.mcap')
    b = bagmod.load(bag)
    seq = b.vehicle_state['seq']
    assert seq.tolist() == list(range(step + 1))
    last_y = b.vehicle_state['wheelset_lateral'][-1]
    if kind == 'derailment':
        assert np.max(np.abs(last_y)) > 10e-3
    diag = json.loads((bag / 'recorder_summary.json').read_text())
    assert diag['topics']['/diagnostics']['received'] >= 1


# --- 4. simulator killed ----------------------------------------------------------------------

def _log_time(line: str) -> float:
    """The wall-clock stamp of an rclpy log line ('[INFO] [1797772918.428976230] [...]')."""
    return float(line.split('] [', 1)[1].split(']', 1)[0])


def test_killed_simulator_is_noticed_and_the_next_one_is_served(tmp_path, ros_env):
    from test_recorder import read_counts_rosbags

    from hunting_analysis import bag as bagmod
    timeout_s = 0.5
    bag = tmp_path / 'bag'
    report = tmp_path / 'report2.json'
    ctl_log = tmp_path / 'controller.log'
    brec = start_bag_recorder(bag, ros_env)
    with ros_context() as ctx:
        rec = Recorder(ctx)
        ex = executor_with(ctx, rec)
        ctl = start_node('controller', ros_env, ctl_log, k1=2.0e6, c1=5.0e4,
                         state_timeout_s=timeout_s)
        sim1 = sim2 = None
        try:
            assert spin_until(ex, lambda: rec.cmd_sub.get_publisher_count() >= 1, 30.0)
            sim1 = start_node('simulator', ros_env, tmp_path / 'simulator1.log',
                              clock_mode='realtime', duration_s=60.0, speed_kmh=380.0,
                              wait_for_subscribers=3)
            assert spin_until(ex, lambda: len(rec.states) > 500, 60.0), 'run 1 did not start'
            sim1.send_signal(signal.SIGKILL)
            t_kill = time.time()
            sim1.wait(timeout=5.0)
            gone = None
            t_end = time.monotonic() + 15.0
            while gone is None and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
                gone = next((x for x in ctl_log.read_text().splitlines()
                             if 'the simulator is gone' in x), None)
            assert gone is not None, ctl_log.read_text()[-1000:]
            detection = _log_time(gone) - t_kill
            n1 = len(rec.states)
            sim2 = start_node('simulator', ros_env, tmp_path / 'simulator2.log',
                              duration_s=0.5, speed_kmh=380.0, wait_for_subscribers=3,
                              report_file=str(report))
            rc2 = wait_exit(sim2, ex, 90.0)
            spin_until(ex, lambda: False, 0.5)
            alive = ctl.poll() is None
        finally:
            for p in (sim2, sim1, ctl):
                if p is not None:
                    stop(p)
            brec.stop(signal.SIGINT)
            brec.kill_if_alive()
        rec.destroy_node()
    log = ctl_log.read_text()
    print(f'\nsimulator killed: the controller said so {detection:.3f} s later '
          f'(state_timeout_s {timeout_s:g} s)')
    assert timeout_s - 0.05 <= detection <= timeout_s + 2.0  # + the poll period, + load
    assert alive, 'the controller keeps running'
    assert rc2 == 0
    r = read_report(report)
    assert r['guard']['accepted'] == 500 and r['guard']['fallback_steps'] == 0, \
        'the next simulator is served from its first step (lockstep)'
    assert 'vehicle_state again after' in log
    # the recorder closed a valid file holding both runs
    assert (bag / 'metadata.yaml').is_file() and bagmod.has_valid_footer(bag / 'bag_0.mcap')
    counts, seqs = read_counts_rosbags(bag)
    vs = seqs['/vehicle_state']
    assert counts['/vehicle_state'] >= n1 - 50 + 501
    assert vs[-501:] == list(range(501)), 'the second run complete'


# --- 6. disk full while recording ---------------------------------------------------------------

def _limit_file_size(limit: int):
    def preexec():  # in the recorder's process only: files beyond `limit` bytes fail EFBIG
        import resource
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an error, not a killing signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return preexec


def test_disk_full_while_recording(tmp_path, ros_env):
    """The recorder's file may not grow beyond 200 KiB (RLIMIT_FSIZE, a full disk's EFBIG):
    one clear line, exit code 3, the data so far readable, the simulator and controller
    unaffected."""
    import shutil as _shutil

    from hunting_analysis import bag as bagmod
    bag = tmp_path / 'bag'
    report = tmp_path / 'report.json'
    exe = _shutil.which('recorder', path=str(Path(sys.executable).parent)) or 'recorder'
    rec = subprocess.Popen([exe, '-o', str(bag), '--chunk-size', str(32 * 1024)], env=ros_env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           preexec_fn=_limit_file_size(200 * 1024))
    ctl = start_node('controller', ros_env, tmp_path / 'controller.log', k1=2.0e6, c1=5.0e4)
    sim = start_node('simulator', ros_env, tmp_path / 'simulator.log', speed_kmh=380.0,
                     duration_s=4.0, wait_for_subscribers=2, report_file=str(report))
    try:
        sim_rc = sim.wait(timeout=120.0)
        out, err = rec.communicate(timeout=30.0)
    finally:
        stop(sim)
        stop(ctl)
        if rec.poll() is None:
            rec.kill()
    print(err)
    assert rec.returncode == 3
    # (Fast DDS also says that it could not create its shared-memory segment under the same
    # limit and falls back to UDP: its lines, not the recorder's)
    lines = [x for x in err.splitlines() if x.startswith('recorder:')]
    assert len(lines) == 1 and 'File too large' in lines[0] and 'hunting bag repair' in lines[0]
    assert sim_rc == 0
    r = read_report(report)
    assert r['step'] == 4000 and r['guard']['fallback_steps'] == 0, 'the loop is unaffected'
    # the file: at most the limit, readable up to its last complete chunk, then repairable
    mcap_file = bag / 'bag_0.mcap'
    assert mcap_file.stat().st_size <= 200 * 1024
    seqs = [m.seq for _, m in bagmod.iter_decoded(bag, ['/vehicle_state'])]
    assert len(seqs) > 100 and seqs == list(range(len(seqs)))
    summary = json.loads((bag / 'recorder_summary.json').read_text())
    assert 'File too large' in summary['write_error'] and not summary['lossless']


# --- 7. lost and late messages ------------------------------------------------------------------

def test_lossy_late_link_never_applies_a_stale_command(tmp_path, ros_env):
    """A relay process between the nodes drops (5 % at random, 40 in a row every 1000) and
    delays (1-2 ms each way) states and commands: the run continues, falls back during the
    bursts, and no command older than the watchdog ever reaches the actuator."""
    n, watchdog = 3000, 0.01
    report = tmp_path / 'report.json'
    relay = subprocess.Popen(
        [sys.executable, '-m', 'hunting_control.relay_node', '--drop', '0.05',
         '--burst-every', '1000', '--burst-len', '40', '--delay-ms', '1', '--jitter-ms', '1',
         '--seed', '7'], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    ctl = start_node('controller', ros_env, tmp_path / 'controller.log', k1=2.0e6, c1=5.0e4,
                     remap=['vehicle_state:=relayed/vehicle_state',
                            'actuator_command:=relayed/actuator_command'])
    sim = start_node('simulator', ros_env, tmp_path / 'simulator.log', clock_mode='realtime',
                     duration_s=n / 1000.0, speed_kmh=380.0, watchdog_s=watchdog,
                     wait_for_subscribers=1, report_file=str(report))
    try:
        rc = sim.wait(timeout=120.0)
    finally:
        stop(sim)
        stop(ctl)
        stop(relay)
    out = relay.stdout.read()
    print((tmp_path / 'simulator.log').read_text()[-600:])
    summary = json.loads(next(x for x in out.splitlines()
                              if x.startswith('relay: summary '))[len('relay: summary '):])
    print(summary)
    assert rc == 0
    r = read_report(report)
    assert r['step'] == n
    assert r['guard']['accepted'] > 0, 'some commands made it through'
    assert summary['states']['dropped_burst'] >= 40 and summary['states']['dropped_random'] > 0
    assert r['fallback_episodes']['episodes'] >= 2, 'the bursts are covered by the fail-safe'
    # the property: what reached the actuator was never older than the watchdog
    assert 0.0 < r['max_applied_command_age_s'] <= watchdog
    assert r['command_sources']['controller'] == '/relay'

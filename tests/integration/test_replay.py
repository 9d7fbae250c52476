"""``hunting bag replay`` over real DDS, as a user runs it (the console command in a process of
its own, the controller under test another process, this session's isolated domain).

* a real recording (launch_scripts/closed_loop.py: simulator, controller, recorder in lockstep)
  replayed into the project's controller with the gains read from the recording reproduces
  every recorded command bit for bit;
* replayed with other gains, the commands are the control law of those gains applied to the
  recorded strokes and the differences are exactly that minus the recorded commands: both
  computed here independently (rosbags reading the bags, hunting_control.control_law);
* the tolerance gate and the first parting sample; a recorded mid-run gain change re-applied
  at the same state; a controller that skips an answer or sends the wrong size; a recording
  without parameters; a controller that cannot start.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from hunting_analysis.exit_codes import GATE
from hunting_control.control_law import ControlGains, control_force

pytestmark = [pytest.mark.ros]

TOP = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(TOP / 'tests' / 'analysis'))
from synthetic import Record, snapshot, typestore, write_bag  # noqa: E402

RECORDED_GAINS = {'k1': 6e6, 'c1': 2e5, 'k3': 1e12}   # launch_scripts/config/controller_active


def hunting(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hunting_analysis.cli', 'bag', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=dict(os.environ))


def read(bag: Path) -> dict:
    """Per seq: strokes, rates (states) and forces (commands), read with rosbags alone."""
    out = {'stroke': {}, 'rate': {}, 'force': {}}
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as ar:
        for conn, _, raw in ar.messages():
            if conn.topic == '/vehicle_state':
                m = ar.deserialize(raw, conn.msgtype)
                out['stroke'][m.seq] = np.array(m.actuator_stroke, dtype=np.float64)
                out['rate'][m.seq] = np.array(m.actuator_stroke_rate, dtype=np.float64)
            elif conn.topic == '/actuator_command':
                m = ar.deserialize(raw, conn.msgtype)
                out['force'].setdefault(m.seq, np.array(m.force, dtype=np.float64))
    return out


@pytest.fixture(scope='module')
def recording(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp('replay') / 'cl'
    p = subprocess.run([sys.executable, str(TOP / 'launch_scripts' / 'closed_loop.py'),
                        '--out', str(out), '-s', 'duration_s:=1.5', '--no-monitor'],
                       capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert p.returncode == 0, p.stdout + p.stderr
    return out / 'closed_loop_bag'


def test_same_controller_with_the_recorded_gains_reproduces_every_command(recording,
                                                                          tmp_path):
    p = hunting('replay', recording, '--out', tmp_path / 'same', '--json')
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads(p.stdout)
    assert r['open_loop'] and r['passed'] and r['missing'] == 0 and r['wrong_size'] == 0
    assert r['parameter_source'].startswith('recorded (/controller/parameters')
    assert {k: r['parameters'][k] for k in RECORDED_GAINS} == RECORDED_GAINS
    rec, rep = read(recording), read(tmp_path / 'same' / 'replay_bag')
    assert sorted(rep['force']) == sorted(rec['stroke'])           # every state answered
    common = sorted(set(rec['force']) & set(rep['force']))
    assert len(common) >= 1500
    for s in common:
        assert np.array_equal(rep['force'][s], rec['force'][s]), s  # bit for bit
    assert r['max_abs_diff_n'] == [0.0, 0.0] and r['first_parting'] is None
    assert 'OPEN LOOP' in hunting('replay', recording, '--out', tmp_path / 'text').stdout


def test_other_gains_differ_by_the_control_law_on_the_recorded_strokes(recording, tmp_path):
    new = ControlGains(k1=4e6, c1=1e5)
    p = hunting('replay', recording, '-p', 'k1:=4e6', '-p', 'c1:=1e5', '--out',
                tmp_path / 'other', '--json')
    assert p.returncode == GATE, p.stdout + p.stderr   # differs, tolerance 0 N
    r = json.loads(p.stdout)
    rec, rep = read(recording), read(tmp_path / 'other' / 'replay_bag')
    seqs = sorted(set(rec['force']) & set(rec['stroke']))
    expected = {s: control_force(new, rec['stroke'][s], rec['rate'][s]) for s in seqs}
    for s in seqs:
        assert np.array_equal(rep['force'][s], expected[s]), s
    diff = np.array([expected[s] - rec['force'][s] for s in seqs])
    assert r['compared'] == len(seqs)
    assert r['max_abs_diff_n'] == pytest.approx(np.max(np.abs(diff), axis=0), rel=1e-12)
    assert r['rms_diff_n'] == pytest.approx(np.sqrt(np.mean(diff ** 2, axis=0)), rel=1e-9)
    # the gate: half the largest difference fails at the first seq beyond it
    tol = 0.5 * float(np.max(np.abs(diff)))
    first = seqs[int(np.argmax(np.any(np.abs(diff) > tol, axis=1)))]
    p = hunting('replay', recording, '-p', 'k1:=4e6', '-p', 'c1:=1e5', '--tolerance-n', tol,
                '--out', tmp_path / 'gate', '--json')
    g = json.loads(p.stdout)
    assert p.returncode == GATE and g['first_parting']['seq'] == first
    assert 'above the tolerance' in ' '.join(g['reasons'])
    p = hunting('replay', recording, '-p', 'k1:=4e6', '-p', 'c1:=1e5', '--tolerance-n',
                2 * float(np.max(np.abs(diff))), '--out', tmp_path / 'pass')
    assert p.returncode == 0 and 'gate:        PASS' in p.stdout


def test_recorded_gain_change_is_reapplied_at_the_same_state(tmp_path):
    """Synthetic recording: k1 = 6e6 until seq 999 answered, then 3e6 (two snapshots)."""
    rec = Record.deceleration(T=2.0, t_decay=1.0)
    g1, g2 = ControlGains(k1=6e6, c1=2e5), ControlGains(k1=3e6, c1=2e5)
    rec.command = np.array([control_force(g1 if k <= 999 else g2, rec.stroke[k],
                                          rec.stroke_rate[k]) for k in range(rec.t.size)])
    ts = typestore()
    base = {'k1': 6e6, 'c1': 2e5, 'k2': 0.0, 'k3': 0.0, 'c3': 0.0, 'mode': 'active'}
    snaps = [('/controller/parameters', snapshot(ts, '/controller', base, -1)),
             ('/controller/parameters', snapshot(ts, '/controller', dict(base, k1=3e6), 999))]
    bag = write_bag(tmp_path / 'changed', rec, snapshots=snaps)
    p = hunting('replay', bag, '--out', tmp_path / 'r', '--json')
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads(p.stdout)
    assert '1 change(s) re-applied' in r['parameter_source']
    assert r['max_abs_diff_n'] == [0.0, 0.0] and r['compared'] == rec.t.size


def test_contract_violations_fail_the_gate(tmp_path):
    rec = Record.deceleration(T=0.5, t_decay=0.2)
    rec.command = 1e6 * rec.stroke
    bag = write_bag(tmp_path / 'b', rec)
    peer = TOP / 'tests' / 'integration' / 'replay_peer.py'
    p = hunting('replay', bag, '--executable', f'{sys.executable} {peer} --skip 10 '
                '--wrong-size 20', '-p', 'unused:=1', '--timeout', '0.5', '--out',
                tmp_path / 'r', '--json')
    assert p.returncode == GATE, p.stdout + p.stderr
    r = json.loads(p.stdout)
    assert (r['missing'], r['missing_first'], r['wrong_size']) == (1, [10], 1)
    assert r['max_abs_diff_n'] == [0.0, 0.0]  # every other answer is the recorded one
    assert any('got no answer' in x for x in r['reasons'])


def test_recording_without_parameters_and_a_controller_that_cannot_start(tmp_path):
    rec = Record.deceleration(T=0.3, t_decay=0.1)
    bag = write_bag(tmp_path / 'b', rec)
    p = hunting('replay', bag, '--out', tmp_path / 'r1')
    assert p.returncode == 2 and 'holds no /controller/parameters' in p.stderr
    assert '-p NAME:=VALUE or --params-file FILE' in p.stderr and 'Traceback' not in p.stderr
    p = hunting('replay', bag, '-p', 'k1:=.nan', '--out', tmp_path / 'r2')
    assert p.returncode == 2 and 'exited with code' in p.stderr
    assert 'Traceback' not in p.stderr.splitlines()[0]
    p = hunting('replay', bag, '--executable', 'no-such-controller-xyz', '--out', tmp_path / 'r3')
    assert p.returncode == 2 and 'is not an executable on PATH' in p.stderr


# --- hunting bag resimulate: the same recording re-run in closed loop, offline ----------------

def _parquet(path: Path) -> dict:
    import pyarrow.parquet as pq

    return {k: np.asarray(v) for k, v in pq.read_table(path).to_pydict().items()}


def test_resimulate_reproduces_the_lockstep_recording_bit_for_bit(recording, tmp_path):
    """The recording's own configuration and gains, re-run without DDS: every published field
    equal; checked here on the strokes and the applied forces read with rosbags alone."""
    p = hunting('resimulate', recording, '--out', tmp_path / 'same', '--json')
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads(p.stdout)
    assert r['check'] and r['passed'] and r['clock_mode'] == 'lockstep'
    assert r['n_compared'] == r['n_recorded'] == r['n_resimulated'] == 1501
    assert {k: r['parameters'][k] for k in RECORDED_GAINS} == RECORDED_GAINS
    assert all(f['max_abs_diff'] == 0.0 for f in r['fields'].values()), r['fields']
    rec = read(recording)
    t = _parquet(tmp_path / 'same' / 'resimulated.parquet')
    seq = t['seq'].astype(int)
    stroke = np.column_stack([t['actuator_stroke_0'], t['actuator_stroke_1']])
    assert np.array_equal(stroke, np.array([rec['stroke'][k] for k in seq]))


def test_resimulate_what_if_gains_is_the_offline_closed_loop_of_those_gains(recording,
                                                                            tmp_path):
    """Other gains: the resimulated run equals hunting_sim.closed_loop's fused kernel (another
    code path than the simulator's stepping loop) with those gains, and differs from the
    recording."""
    from test_nodes_support import max_rel_diff, offline_run

    from hunting_sim.speed_profile import ConstantSpeed

    p = hunting('resimulate', recording, '-p', 'k1:=2e6', '-p', 'c1:=5e4', '-p', 'k3:=0',
                '--out', tmp_path / 'w', '--json')
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads(p.stdout)
    assert not r['check'] and r['what'].startswith('what-if')
    assert r['parameter_source'].startswith('given')
    t = _parquet(tmp_path / 'w' / 'resimulated.parquet')
    n = 1500
    res = offline_run(gains={'k1': 2e6, 'c1': 5e4}, profile=ConstantSpeed(350.0),
                      duration_s=n / 1000.0)
    o = res.outputs
    diffs = {'y_lead': max_rel_diff(t['wheelset_lateral_0'], o['y_lead'][:n + 1]),
             'y_trail': max_rel_diff(t['wheelset_lateral_1'], o['y_trail'][:n + 1]),
             'psi': max_rel_diff(t['frame_yaw_0'], o['psi'][:n + 1]),
             'acc': max_rel_diff(t['frame_lateral_acc_sensor_0'], o['frame_acc_sensor'][:n + 1]),
             'carbody': max_rel_diff(t['carbody_lateral_acc'], o['carbody_acc'][:n + 1])}
    print(f'\nwhat-if resimulation vs offline closed loop, max relative difference: {diffs}')
    assert max(diffs.values()) <= 1e-9
    rec = read(recording)
    assert r['fields']['actuator_stroke']['max_abs_diff'] > 1e-5  # the gains changed the run
    assert r['fields']['actuator_stroke']['first_seq'] is not None
    assert max(abs(rec['stroke'][k][0] - t['actuator_stroke_0'][k]) for k in range(n)) > 1e-5

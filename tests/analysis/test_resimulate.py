"""``hunting bag resimulate`` on synthetic recordings (real MCAP files written with the project's
recorder, tests/analysis/synthetic.py): the reproduction gate, a recorded gain change applied at
the state it took effect (checked against the control law on the resimulated strokes), and bad
input. The reproduction of a real graph recording and the what-if against the offline closed
loop are in tests/integration/test_replay.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic import Record, snapshot, typestore, write_bag

from hunting_control.control_law import ControlGains, control_force

SIM = {'model': 'hv3', 'wear': 'end-worn', 'bogie': 'active', 'clock_mode': 'lockstep',
       'rate_hz': 1000.0, 'substeps': 4, 'profile': 'constant', 'speed_kmh': 350.0,
       'duration_s': 0.3, 'initial_y_lead_mm': 3.0, 'actuator_force_max_n': 50000.0}
CTL = {'k1': 6e6, 'c1': 2e5, 'k2': 0.0, 'k3': 0.0, 'c3': 0.0, 'mode': 'active'}


def hunting(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hunting_analysis.cli', 'bag', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=dict(os.environ))


def _bag(tmp_path: Path, name: str, sim=None, ctl_snaps=None, T=0.301) -> Path:
    rec = Record.deceleration(T=T, t_decay=0.1)
    ts = typestore()
    snaps = []
    if sim is not None:
        snaps.append(('/simulator/parameters', snapshot(ts, '/simulator', sim, -1)))
    for values, last in (ctl_snaps if ctl_snaps is not None else [(CTL, -1)]):
        snaps.append(('/controller/parameters', snapshot(ts, '/controller', values, last)))
    return write_bag(tmp_path / name, rec, snapshots=snaps)


def _parquet(path: Path) -> dict:
    import pyarrow.parquet as pq

    return {k: np.asarray(v) for k, v in pq.read_table(path).to_pydict().items()}


def test_a_lockstep_recording_the_model_does_not_reproduce_fails_the_gate(tmp_path):
    """Synthetic states (a sinusoid, not the model's motion) with a lockstep configuration:
    the runs part at once; exit 3 and the parting named."""
    bag = _bag(tmp_path, 'b', SIM)
    p = hunting('resimulate', bag, '--json')
    assert p.returncode == 3, p.stdout + p.stderr
    r = json.loads(p.stdout)
    assert r['check'] and not r['passed'] and r['first_parting']['seq'] <= 1
    assert any('the runs part at seq' in x for x in r['reasons'])
    # the same file, as a real-time recording: a comparison, not a gate
    bag = _bag(tmp_path, 'rt', dict(SIM, clock_mode='realtime'))
    p = hunting('resimulate', bag, '--json')
    assert p.returncode == 0, p.stdout + p.stderr
    assert json.loads(p.stdout)['what'].startswith('comparison: a real-time recording')


def test_a_recorded_gain_change_is_applied_from_the_state_after_it(tmp_path):
    """k1 6e6 until the state 99 was answered, then 3e6: with the ideal actuator the force
    acting at state k is the command answering state k - 1, so every resimulated force is the
    control law of the gains in force at k - 1 on the resimulated strokes of k - 1."""
    change = 99
    bag = _bag(tmp_path, 'b', SIM, [(CTL, -1), (dict(CTL, k1=3e6), change)])
    p = hunting('resimulate', bag, '--out', tmp_path / 'o', '--json')
    assert p.returncode == 3, p.stdout + p.stderr  # synthetic states: not reproduced
    r = json.loads(p.stdout)
    assert r['parameter_changes'] == 1 and '1 change(s) re-applied' in r['parameter_source']
    t = _parquet(tmp_path / 'o' / 'resimulated.parquet')
    s = np.column_stack([t['actuator_stroke_0'], t['actuator_stroke_1']])
    sd = np.column_stack([t['actuator_stroke_rate_0'], t['actuator_stroke_rate_1']])
    f = np.column_stack([t['actuator_force_0'], t['actuator_force_1']])
    g1, g2 = ControlGains(k1=6e6, c1=2e5), ControlGains(k1=3e6, c1=2e5)
    n = f.shape[0]
    expect = np.array([control_force(g1 if k - 1 <= change else g2, s[k - 1], sd[k - 1])
                       for k in range(1, n)])
    assert np.array_equal(f[1:], expect)
    # and the change mattered: g1 after the change would have given other forces
    other = np.array([control_force(g1, s[k - 1], sd[k - 1]) for k in range(change + 2, n)])
    assert np.max(np.abs(other - f[change + 2:])) > 1.0


@pytest.mark.parametrize('args, word', [
    (['-p', 'k1:=.nan'], 'k1: must be a finite number'),
    (['-p', 'gain:=1'], 'controller parameter gain: the controller has no such parameter'),
    (['-p', 'mode:=off'], "mode: must be 'active' or 'passive'"),
    (['-p', 'force_limit_n:=-1'], 'force_limit_n: must be finite and >= 0'),
    (['--tolerance', '-1'], '--tolerance'),
    (['--tolerance', 'nan'], '--tolerance'),
    (['--threshold', '0'], '--threshold'),
    (['--params-file', 'no-such.yaml'], 'no-such.yaml: no such file'),
])
def test_bad_options_one_line_exit_2(tmp_path, args, word):
    bag = _bag(tmp_path, 'b', SIM)
    p = hunting('resimulate', bag, *args)
    assert p.returncode == 2, p.stdout + p.stderr
    assert word in p.stderr and 'Traceback' not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_what_cannot_be_rebuilt_exit_4(tmp_path):
    p = hunting('resimulate', _bag(tmp_path, 'nosim', None))
    assert p.returncode == 4 and 'holds no /simulator/parameters' in p.stderr
    p = hunting('resimulate', _bag(tmp_path, 'bad', dict(SIM, wear='rusty')))
    assert p.returncode == 4 and 'does not build here' in p.stderr and 'wear' in p.stderr
    p = hunting('resimulate', _bag(tmp_path, 'gone', dict(SIM, params_file='/no/such.yaml')))
    assert p.returncode == 4 and 'does not build here' in p.stderr
    p = hunting('resimulate', _bag(tmp_path, 'pas', dict(SIM, bogie='passive')), '-p', 'k1:=1')
    assert p.returncode == 2 and 'passive bogie' in p.stderr
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    p = hunting('resimulate', empty)
    assert p.returncode == 4 and 'Traceback' not in p.stderr

"""The sweep engine on real Dask clusters and real Parquet files (docs/sweeps.md).

* a sweep equals its points computed one by one (bit for bit, hopf with and without delay);
* a LocalCluster of 2 worker processes gives the same rows as one in-process worker;
* a sweep process killed mid-run and then --resume: every point exactly once;
* the CLI: one-line errors with the documented exit codes;
* compute deceleration (time integration) against compute branch (continuation): two methods,
  one critical speed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest
import yaml

from hunting_analysis.sweep import evaluate_point, read_results, run_sweep
from hunting_analysis.sweep_spec import load_spec, parse_spec
from hunting_control.exit_codes import USAGE

SMALL = {'model': 'hv3', 'wear': 'end-worn', 'bogie': 'active', 'compute': ['hopf'],
         'fixed': {'lag': 0.0},
         'axes': {'k1': [0.0, 2.0e6, 4.0e6], 'c1': {'start': 0.0, 'stop': 2.0e5, 'num': 2},
                  'tau': [0.0, 0.01]}}


def rows_of(path):
    t, _ = read_results(path)
    return [{k: v for k, v in r.items() if k != 'seconds'} for r in t.to_pylist()]


@pytest.fixture(scope='module')
def inprocess(tmp_path_factory):
    out = tmp_path_factory.mktemp('sw') / 'inproc'
    s = run_sweep(parse_spec(SMALL), str(out), workers=1, processes=False, progress=False)
    return s, rows_of(str(out)), str(out)


def test_sweep_equals_points_one_by_one(inprocess):
    s, rows, _ = inprocess
    spec = parse_spec(SMALL)
    assert s['n_points'] == len(rows) == 12 and s['failed_points'] == 0
    for r, (i, p) in zip(rows, spec.points(), strict=True):
        one = {k: v for k, v in evaluate_point(spec, p, i).items() if k != 'seconds'}
        assert r == one  # bit for bit: the same floats
    assert all(r['error'] == '' and r['v_h_kmh'] > 100 for r in rows)
    # the spec's column names as written; a delay lowers V_H of the pure stiffness law and
    # changes nothing with zero gains (the idle actuator)
    by = {(r['k1'], r['c1'], r['tau']): r['v_h_kmh'] for r in rows}
    assert by[0.0, 0.0, 0.01] == by[0.0, 0.0, 0.0]
    assert all(by[k1, 0.0, 0.01] < by[k1, 0.0, 0.0] for k1 in (2e6, 4e6))


def test_two_worker_cluster_equals_in_process(inprocess, cluster2, tmp_path):
    _, rows, _ = inprocess
    s = run_sweep(parse_spec(SMALL), str(tmp_path / 'c2'), scheduler=cluster2.scheduler_address,
                  progress=False, chunk=2)
    assert s['workers'] == 2
    assert rows_of(str(tmp_path / 'c2')) == rows
    t = pq.read_table(str(tmp_path / 'c2' / 'results.parquet'))
    meta = t.schema.metadata
    assert b'hunting.sweep.spec' in meta and b'hunting.software_version' in meta


def test_killed_sweep_resumes_with_every_point_once(cluster2, tmp_path):
    spec = {'model': 'hv3', 'compute': ['hopf'],
            'axes': {'k1': {'start': 0.0, 'stop': 4e6, 'num': 40},
                     'c1': {'start': 0.0, 'stop': 2e5, 'num': 40}}}
    path = tmp_path / 'big.yaml'
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / 'out'
    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    proc = subprocess.Popen([sys.executable, '-m', 'hunting_analysis.cli', 'sweep', str(path),
                             '--out', str(out), '--scheduler', cluster2.scheduler_address],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parts = out / 'parts'
    deadline = time.time() + 120
    while time.time() < deadline:
        if parts.is_dir() and len([f for f in os.listdir(parts) if f.endswith('.parquet')]) >= 2:
            break
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    assert proc.poll() is None, 'the sweep finished before it could be killed: grow the grid'
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = sum(pq.read_table(str(parts / f)).num_rows for f in os.listdir(parts)
               if f.endswith('.parquet'))
    assert 0 < done < 1600
    s = run_sweep(load_spec(str(path)), str(out), scheduler=cluster2.scheduler_address,
                  resume=True, progress=False)
    assert s['already_done'] == done and s['computed'] == 1600 - done
    pts = [r['point'] for r in rows_of(str(out))]
    assert pts == list(range(1600))  # every point exactly once, in order
    again = run_sweep(load_spec(str(path)), str(out), resume=True, progress=False)
    assert again['computed'] == 0


def test_cli_bad_specs_one_line_usage(tmp_path, capsys):
    from hunting_analysis.cli import main
    bad = tmp_path / 'bad.yaml'
    bad.write_text('model: hv3\naxes: {k1: [.nan]}\n')
    empty = tmp_path / 'empty.yaml'
    empty.write_text('')
    huge = tmp_path / 'huge.yaml'
    huge.write_text('axes: {k1: {start: 0, stop: 1, num: 1000}, c1: {start: 0, stop: 1, '
                    'num: 1001}}\n')
    neg = tmp_path / 'neg.yaml'
    neg.write_text('axes: {lag: [-0.1]}\n')
    for args, msg in ((['sweep', str(bad)], 'axes.k1: must be a finite number'),
                      (['sweep', str(empty)], 'the spec must be a mapping'),
                      (['sweep', str(huge)], 'at most 1000000 in one sweep'),
                      (['sweep', str(neg)], 'axes.lag: must be a finite number in [0, 0.2] s'),
                      (['sweep', str(tmp_path / 'none.yaml')], 'no such spec file'),
                      (['sweep', 'plot'], 'plot: give the result'),
                      (['sweep', 'plot', str(tmp_path)], 'no sweep result'),
                      (['sweep', str(bad), '--workers', '0'], '--workers: must be an integer'),
                      (['tune', str(empty)], 'the spec must be a mapping'),
                      (['tune', str(bad)], 'axes.k1: bounds {start, stop}')):
        try:
            rc = main(args)
        except SystemExit as exc:  # argparse errors exit through the parser
            rc = exc.code
        err = capsys.readouterr().err
        assert rc == USAGE, (args, rc, err)
        lines = [ln for ln in err.splitlines() if ln.startswith('hunting ')]
        assert len(lines) == 1 and msg in lines[0], (args, err)
        assert 'Traceback' not in err


def test_plot_writes_png_and_svg(inprocess, tmp_path):
    from hunting_analysis.sweep_plots import sweep_charts
    out = tmp_path / 'charts'
    src = inprocess[2]  # k1 x c1, one panel per tau
    files = sweep_charts(src, str(out), required_kmh=250, margin=0.1)
    assert {os.path.basename(f) for f in files} == {'sweep-v_h.png', 'sweep-v_h.svg'}
    assert all(os.path.getsize(f) > 1000 for f in files)
    with pytest.raises(ValueError, match='--x speed: not an axis'):
        sweep_charts(src, str(out), x='speed')


def test_deceleration_sweep_agrees_with_the_continuation(cluster2, tmp_path):
    """The deceleration method's critical speed on each point against the same point's branch
    (collocation continuation, another method): the run decelerates through the fold of the
    limit-cycle branch and the motion then decays, so v_dec lies below V_nl (and V_H), by the
    speed lost while the cycle decays: at 2.5 km/h/s less than 20 km/h (8 s)."""
    from hunting_analysis.sweep_plots import sweep_charts
    raw = {'model': 'hv3', 'wear': 'end-worn', 'bogie': 'active',
           'compute': ['hopf', 'branch', 'deceleration'], 'speed_range_kmh': [20.0, 450.0],
           'axes': {'k1': [0.0, 4.0e6], 'c1': [0.0, 1.0e5]},
           'deceleration': {'start_kmh': 300.0, 'rate_kmh_per_s': 2.5, 'end_kmh': 100.0}}
    out = tmp_path / 'dec'
    s = run_sweep(parse_spec(raw), str(out), scheduler=cluster2.scheduler_address,
                  progress=False, chunk=1)
    rows = rows_of(str(out))
    assert s['n_points'] == 4 and s['failed_points'] == 0
    for r in rows:
        print(f"k1 {r['k1']:.0e} c1 {r['c1']:.0e}: V_H {r['v_h_kmh']:.1f}, V_nl "
              f"{r['v_nl_kmh']:.1f}, v_dec {r['v_dec_kmh']:.1f} km/h, {r['f_dec_hz']:.2f} Hz")
        assert r['error'] == '' and r['branch_type'] == 'subcritical', r
        assert r['v_nl_kmh'] - 20.0 < r['v_dec_kmh'] < min(r['v_nl_kmh'], r['v_h_kmh']), r
        assert r['f_dec_hz'] > 0 and r['t_decay_s'] > 0 and r['acc_band_g_dec'] > 0
    # a stiffer law raises both, as the continuation says
    by = {(r['k1'], r['c1']): r for r in rows}
    for c1 in (0.0, 1.0e5):
        assert by[4.0e6, c1]['v_dec_kmh'] > by[0.0, c1]['v_dec_kmh']
    assert read_results(str(out))[1]['deceleration']['end_kmh'] == 100.0
    files = sweep_charts(str(out), str(tmp_path / 'charts'), required_kmh=200, margin=0.0)
    assert 'sweep-v_dec.png' in {os.path.basename(f) for f in files}


def test_deceleration_started_below_the_critical_speed_is_censored_not_a_speed():
    """A run that starts where the vehicle is stable only sees the initial displacement die
    out: no critical speed, a note to raise start_kmh (the branch confirms: V_nl above it)."""
    spec = parse_spec({'model': 'hv3', 'compute': ['branch', 'deceleration'],
                       'speed_range_kmh': [20.0, 450.0], 'axes': {'k1': [4.0e6]},
                       'fixed': {'c1': 1.0e5},
                       'deceleration': {'start_kmh': 230.0, 'end_kmh': 200.0}})
    r = evaluate_point(spec, {'k1': 4.0e6}, 0)
    assert r['error'] == '' and r['v_nl_kmh'] > 230.0
    assert r['v_dec_kmh'] != r['v_dec_kmh'] and r['t_decay_s'] < 2.0  # NaN: censored
    assert 'at or above start_kmh 230 km/h' in r['note']


def test_deceleration_point_is_the_studys_run():
    """A sweep point runs what `hunting study full-vehicle` and `make demo` run offline (same
    profile, start displacement, force limit, control rate): the same critical speed to the
    sample, so a map and the study can be read side by side."""
    from hunting_analysis.deceleration_experiment import DEFAULTS, experiment_models, offline_runs
    gains = {'k1': 2.0e6, 'c1': 1.0e5, 'k3': 1.0e12}
    spec = parse_spec({'model': 'full', 'compute': ['deceleration'], 'bogie': 'active',
                       'fixed': {'k3': gains['k3']}, 'axes': {'k1': [gains['k1']],
                                                                'c1': [gains['c1']]}})
    r = evaluate_point(spec, {'k1': gains['k1'], 'c1': gains['c1']}, 0)
    models = experiment_models('full', None, 'end-worn', gains)
    _, a = offline_runs({'active': models['active']}, DEFAULTS)['active']
    assert r['error'] == '' and r['note'] == ''
    assert r['v_dec_kmh'] == a.critical_speed_kmh and r['f_dec_hz'] == a.frequency_hz


def test_deceleration_whose_displacement_never_reaches_the_threshold_says_so():
    """y0_mm below the 0.5 mm threshold on a stable point: no hunting seen at all (not 'still
    hunting', which a first version said)."""
    spec = parse_spec({'model': 'hv3', 'compute': ['deceleration'], 'axes': {'k1': [4.0e6]},
                       'fixed': {'c1': 1.0e5},
                       'deceleration': {'start_kmh': 230.0, 'end_kmh': 200.0, 'y0_mm': 0.1}})
    r = evaluate_point(spec, {'k1': 4.0e6}, 0)
    assert r['error'] == '' and r['v_dec_kmh'] != r['v_dec_kmh']
    assert 'never reached the threshold' in r['note'] and 'still hunting' not in r['note']

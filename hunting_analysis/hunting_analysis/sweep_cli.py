"""``hunting sweep`` (maps of critical speed on Dask), ``hunting sweep plot`` (design charts)
and ``hunting tune`` (the best gains), docs/sweeps.md. Speeds in km/h, everything else SI."""

from __future__ import annotations

import json
import math
import os

from hunting_control.exit_codes import CHECK_FAILED, NO_RESULT, OK

from .cli_args import UsageError, integer, number, output_directory

SWEEP_DOC = """Maps of the critical speeds over a grid of gains, wear stages, actuator delay
and lag, force limit and model parameters (docs/sweeps.md). SPEC.yaml names the model, the
fixed settings, the axes (lists or {start, stop, num}) and what to compute per point: hopf
(V_H, f_H, Hopf type; 5-20 ms a point on HV3, 0.1-0.2 s with a delay: the exact
delayed equation), branch (V_nl, amplitude, frame
acceleration and actuator force at report_kmh; seconds a point) and/or deceleration (the
paper's method: a closed-loop run down from 400 km/h at 2.5 km/h/s unless the spec's
deceleration mapping says otherwise; its critical speed v_dec_kmh, frequency, convergence
time and band-limited frame acceleration; about 1 s of compute per 100 s of run on
HV3). Writes DIR/results.parquet (one row per point, a column per axis, v_h_kmh, f_h_hz,
hopf_type, v_nl_kmh, v_dec_kmh ..., error), as
points finish: an interrupted sweep keeps its finished points, --resume computes the rest.

Engine: dask.distributed. Default: a local cluster of one worker process per core; --workers
N for another count, --workers 1 --in-process for no extra process; --scheduler
tcp://HOST:8786 for a cluster started with `dask scheduler` and `dask worker HOST:8786`
(README 'Sweeps').

examples:
  hunting sweep docs/examples/sweep-k1-c1.yaml --out out/map
  hunting sweep docs/examples/sweep-k1-c1.yaml --out out/map --resume   # after an interrupt
  hunting sweep spec.yaml --scheduler tcp://10.0.0.5:8786
  hunting sweep plot out/map --required-kmh 350 --margin 0.1
"""

PLOT_DOC = """Design charts of a sweep result: V_nl and V_H contours over two axes (one panel per
value of a third axis, e.g. tau), the region stable at the required operating speed with a
margin (V >= required x (1 + margin)), and the actuator force where the result has it. PNG and
SVG in --out (default: the result's directory).

examples:
  hunting sweep plot out/map
  hunting sweep plot out/map/results.parquet --x k1 --y c1 --panel tau --required-kmh 350
"""

TUNE_DOC = """The best gains: maximise V_nl (or V_H, or the smallest over the wear stages) over
chosen gains within bounds, subject to a peak-force limit and an actuator delay and lag, with
scipy.optimize on the sweep's evaluation (one gain: a coarse scan then bounded Brent; more:
differential evolution). SPEC.yaml is a sweep spec whose axes are the gains' bounds
{start, stop} (optionally num: the coarse scan), plus `objective: v_nl | v_h` and
`force_limit_kN`. --check runs the closed-loop deceleration experiment at the best gains.

examples:
  hunting tune docs/examples/tune-k1.yaml
  hunting tune docs/examples/tune-k1.yaml --check --json
"""


def _cmd_sweep(a) -> int:
    if a.spec == 'plot':
        return _cmd_plot(a)
    if a.result is not None:
        raise UsageError(f'{a.result}: unexpected argument (hunting sweep SPEC.yaml, or hunting '
                         f'sweep plot RESULT)')
    if a.in_process and a.scheduler:
        raise UsageError('--in-process and --scheduler: the scheduler runs the work elsewhere')
    if a.scheduler and a.workers:
        raise UsageError('--workers: the cluster at --scheduler has its own workers')
    from .sweep import run_sweep
    from .sweep_spec import load_spec
    spec = load_spec(a.spec)
    out = a.out or os.path.splitext(os.path.basename(a.spec))[0] + '-sweep'
    s = run_sweep(spec, out, scheduler=a.scheduler, workers=a.workers,
                  processes=not a.in_process, resume=a.resume, progress=not a.json)
    ok = s['computed'] + s['already_done'] == s['n_points']
    if a.json:
        print(json.dumps(s))
    else:
        print(f"{s['n_points']} points ({s['already_done']} already done, {s['computed']} "
              f"computed, {s.get('failed_points', 0)} with an error) in {s['seconds']:.1f} s"
              + (f" on {s['workers']} worker(s)" if 'workers' in s else '') + f"; {s['file']}")
    return OK if ok else NO_RESULT


def _cmd_plot(a) -> int:
    if a.result is None:
        raise UsageError('plot: give the result (a sweep directory or its results.parquet)')
    from .sweep_plots import sweep_charts
    files = sweep_charts(a.result, a.plot_out or a.out, x=a.x, y=a.y, panel=a.panel,
                         required_kmh=a.required_kmh, margin=a.margin)
    print('wrote ' + ', '.join(files))
    return OK


def _cmd_tune(a) -> int:
    from .tune import load_tune_spec, tune
    spec, opts = load_tune_spec(a.spec)
    r = tune(spec, **opts, check=a.check, progress=not a.json)
    if a.json:
        print(json.dumps(r, default=lambda v: None if isinstance(v, float) and
                         not math.isfinite(v) else str(v)))
    else:
        print(r['report'])
    if r['best'] is None:
        return NO_RESULT
    if a.check and not r.get('check', {}).get('pass', False):
        return CHECK_FAILED
    return OK


def register(subparsers) -> None:
    """Add sweep (and sweep plot) and tune to the `hunting` CLI."""
    p = subparsers.add_parser('sweep', help='maps of V_H / V_nl over gains, wear, delay, '
                              'parameters on Dask; `sweep plot` for charts',
                              description=SWEEP_DOC)
    p.add_argument('spec', metavar='SPEC.yaml', help="the sweep spec (or 'plot' RESULT)")
    p.add_argument('result', nargs='?', default=None, metavar='RESULT',
                   help='plot: a sweep directory or its results.parquet%(default).0s')
    p.add_argument('--out', type=output_directory(), default=None,
                   help='output directory (default: <spec>-sweep; plot: '
                   "the result's directory%(default).0s)")
    p.add_argument('--scheduler', metavar='ADDRESS', default=None,
                   help='an existing Dask scheduler, e.g. tcp://HOST:8786 (default: a local '
                        'cluster%(default).0s)')
    p.add_argument('--workers', type=integer('--workers', 1, 256), default=None,
                   help='local worker processes (default: one per core%(default).0s)')
    p.add_argument('--in-process', action='store_true',
                   help='workers as threads of this process (with --workers 1: no extra '
                        'process)')
    p.add_argument('--resume', action='store_true',
                   help='finish a sweep in --out: compute only the points not yet written')
    p.add_argument('--json', action='store_true', help='one JSON summary on stdout, no bar')
    g = p.add_argument_group('plot')
    g.add_argument('--x', default=None,
                   help='plot: the x axis (default: the first axis%(default).0s)')
    g.add_argument('--y', default=None,
                   help='plot: the y axis (default: the second axis%(default).0s)')
    g.add_argument('--panel', default=None,
                   help='plot: one panel per value of this axis (default: the third '
                        'axis%(default).0s)')
    g.add_argument('--required-kmh', type=number('--required-kmh', 1.0, 1000.0, 'km/h'),
                   default=350.0, help='plot: the required operating speed [km/h]')
    g.add_argument('--margin', type=number('--margin', 0.0, 1.0), default=0.1,
                   help='plot: the margin on the required speed (0.1 = 10 %%)')
    p.set_defaults(func=_cmd_sweep, plot_out=None)

    p = subparsers.add_parser('tune', help='the best gains for V_nl under a force limit and a '
                              'delay (scipy.optimize)', description=TUNE_DOC)
    p.add_argument('spec', metavar='SPEC.yaml', help='the tune spec (docs/sweeps.md)')
    p.add_argument('--check', action='store_true',
                   help='check the best gains with a closed-loop deceleration run')
    p.add_argument('--json', action='store_true', help='one JSON object on stdout')
    p.set_defaults(func=_cmd_tune)

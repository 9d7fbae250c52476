"""Sweeps of critical speed over a grid on Dask (docs/sweeps.md).

* ``evaluate_point(spec, point)``: one row (dict) for one grid point: the axis values, then
  ``v_h_kmh``, ``f_h_hz``, ``hopf_type`` (compute hopf) and ``v_nl_kmh``, ``branch_type``,
  amplitude / band-limited frame acceleration / peak actuator force at ``report_kmh`` and the
  peak force on the cycle at the fold (compute branch), ``v_dec_kmh``, ``f_dec_hz``,
  ``t_decay_s``, ``acc_band_g_dec`` (compute deceleration: the paper's method, a closed-loop
  run from the spec's ``deceleration`` settings), ``error`` ('' on success), ``seconds``.
  A failing point is a row with its error, never an exception.
* ``run_sweep(spec, out_dir, ...)``: every point on a ``dask.distributed`` cluster (a
  ``LocalCluster`` of one single-threaded worker process per core by default, in-process with
  ``workers=1, processes=False``, or an existing scheduler), points batched into chunks (one
  task per chunk, so the per-point overhead stays flat), the numba kernels warmed once per
  worker (``client.run``). Finished chunks are written as they arrive, one Parquet part file
  each (``DIR/parts/part-*.parquet``, written to a temporary name and renamed, so a killed
  sweep leaves only whole parts); at the end the parts are merged into ``DIR/results.parquet``
  (rows in point order; the spec and the software version in the schema metadata).
  ``resume=True`` reads the parts and computes only the points that are missing.

Speeds in km/h in the rows, SI inside. No ROS.
"""

from __future__ import annotations

import glob
import json
import math
import os
import time
import uuid

import numpy as np

from .sweep_spec import GAIN_KEYS, SweepSpec, parse_spec

__all__ = ['onset_speed_kmh', 'evaluate_point', 'evaluate_chunk', 'run_sweep', 'read_results',
           'software_version', 'warm_up', 'RESULT_FILE']

KMH = 3.6
RESULT_FILE = 'results.parquet'
L1_CONSISTENCY = 0.05  # largest relative disagreement of l1 over two steps to trust its sign
PARTS = 'parts'
_CACHE: dict = {}


def software_version() -> str:
    try:
        from importlib.metadata import version
        return version('hunting_analysis')
    except Exception:  # noqa: BLE001 - not installed as a distribution
        return 'unknown'


# ------------------------------------------------------------------------------ one point
def _params(spec: SweepSpec, overrides: dict):
    from hunting_sim.vehicles import load_vehicle_params
    key = ('params', spec.model, spec.params, tuple(sorted(overrides.items())))
    if key not in _CACHE:
        _CACHE[key] = load_vehicle_params(spec.model, spec.params, overrides or None)
    return _CACHE[key]


def build_point_model(spec: SweepSpec, settings: dict):
    """(model with the ideal actuator and its lag, tau, lag) for one point's settings."""
    from hunting_sim.vehicles import build_vehicle
    overrides = {k: v for k, v in settings.items() if '.' in k}
    params = _params(spec, overrides)
    gains = {k: float(settings[k]) for k in GAIN_KEYS if k in settings}
    opts = {'control_signal': settings['control_signal']} if 'control_signal' in settings else {}
    model = build_vehicle(spec.model, params, wear=settings.get('wear', spec.wear),
                          bogie=spec.bogie, gains=gains if spec.bogie == 'active' else None,
                          **opts)
    if model.gains.is_zero:  # an idle actuator: its delay and lag change nothing
        return model, 0.0, 0.0
    return model, float(settings.get('tau', 0.0)), float(settings.get('lag', 0.0))


def _hopf(spec, model, tau, lag) -> dict:
    from hunting_control.control_law import ControlGains
    from hunting_sim.delayed_actuator import pade_delayed

    from .hopf import first_lyapunov
    from .linear_stability import find_hopf, find_hopf_delayed

    v_min, v_max = (v / KMH for v in spec.speed_range_kmh)
    if tau > 0 or lag > 0:
        d = find_hopf_delayed(model, model.replace(gains=ControlGains()), tau, lag, v_min,
                              v_max, order=spec.pade_order)
        if not d['found']:
            return {'v_h_kmh': math.nan, 'f_h_hz': math.nan, 'hopf_type': '',
                    'note': d['note'], 'resolved': bool(d['resolved'])}
        # the Hopf type from the Pade-augmented ODE (the exact equation has no normal form here)
        dm = pade_delayed(model.replace(actuator_lag=lag), tau, spec.pade_order)
        hp = find_hopf(dm, max(v_min, 0.8 * d['V']), min(v_max, 1.2 * d['V']))
        typ = _hopf_type(first_lyapunov(dm, hp.V)) if hp.found else ''
        return {'v_h_kmh': d['V'] * KMH, 'f_h_hz': d['f'], 'hopf_type': typ, 'note': '',
                'resolved': True}
    hp = find_hopf(model, v_min, v_max)
    if not hp.found:
        return {'v_h_kmh': math.nan, 'f_h_hz': math.nan, 'hopf_type': '', 'note': hp.note,
                'resolved': True}
    return {'v_h_kmh': hp.V * KMH, 'f_h_hz': hp.f,
            'hopf_type': _hopf_type(first_lyapunov(model, hp.V)), 'note': '', 'resolved': True}


# a displacement below the threshold this soon after the start is the initial transient dying
# out (tens of periods at 5-10 Hz), not a cycle collapsing below V_nl: the result is censored
DECEL_TRANSIENT_S = 2.0


def _deceleration(spec, model, tau, lag, F_max) -> dict:
    """The deceleration method on this point (docs/model.md section 3): the study's offline
    run (``deceleration_experiment.offline_runs``) from start_kmh to end_kmh, the guiding
    wheelset y0_mm out, the actuator with the point's delay, lag and force limit (default:
    the study's); the critical speed where the motion last exceeds 0.5 mm."""
    from .deceleration_experiment import DEFAULTS, offline_runs
    d = {**DEFAULTS, **spec.deceleration, 'tau': tau, 'lag': lag,
         'F_max': float(F_max or DEFAULTS['F_max'])}
    _, a = offline_runs({'point': model}, d)['point']
    v = a.critical_speed_kmh
    if a.found:
        note = ''
    elif a.hunting_amplitude_mm is None:  # |y_lead| never reached the threshold
        note = 'deceleration: ' + '; '.join(a.notes) + ' (raise y0_mm or start_kmh)'
    else:
        note = f'deceleration: still hunting at {d["end_kmh"]:g} km/h (lower end_kmh)'
    if a.found and a.t_decay_s < DECEL_TRANSIENT_S:
        # below the threshold within the first seconds: the initial displacement died out as
        # a transient, and the critical speed is at or above the start (censored)
        note = (f'deceleration: below the threshold {a.t_decay_s:.1f} s after the start: the '
                f'critical speed is at or above start_kmh {d["start_kmh"]:g} km/h (raise it)')
        v = None
    return {'v_dec_kmh': math.nan if v is None else float(v),
            'f_dec_hz': math.nan if a.frequency_hz is None else float(a.frequency_hz),
            't_decay_s': math.nan if a.t_decay_s is None else float(a.t_decay_s),
            'acc_band_g_dec': math.nan if a.acc_band_peak_g is None else float(a.acc_band_peak_g),
            'note': note}


def _hopf_type(l1: dict) -> str:
    """The sign of the first Lyapunov coefficient when its two difference steps agree; with the
    PCHIP conicity tables they do not (non-smooth rhs, hopf.py): 'undetermined' (compute branch
    for the direction of the computed branch)."""
    return l1['type'] if l1['consistency'] < L1_CONSISTENCY else 'undetermined'


def _branch(spec, model, tau, lag, F_max) -> dict:
    from hunting_sim.delayed_actuator import pade_delayed

    from .branch_analysis import analyse_branch, outer_cycle_at

    v_min, v_max = (v / KMH for v in spec.speed_range_kmh)
    m = pade_delayed(model.replace(actuator_lag=lag) if lag > 0 else model, tau,
                     spec.pade_order)
    res = analyse_branch(m, v_min, v_max, n_int=spec.mesh)
    out = {'v_nl_kmh': math.nan, 'branch_type': res.classification.get('type', ''),
           'branch_v_h_kmh': res.hopf['v_h_kmh'] if res.hopf['found'] else math.nan,
           'amp_mm_report': math.nan, 'acc_band_g_report': math.nan,
           'force_kN_report': math.nan, 'force_kN_fold': math.nan}
    if res.branch is None:
        return {**out, 'note': res.hopf['note']}
    v_nl = onset_speed_kmh(res)
    if not math.isfinite(v_nl):
        lo = min(p.V for p in res.branch.points) * KMH
        out['note'] = f'subcritical branch without a fold down to {lo:.0f} km/h'
    if math.isfinite(v_nl):
        out['v_nl_kmh'] = v_nl
        fold = outer_cycle_at(res.branch, v_nl / KMH + 1e-9)
        if fold:
            out['force_kN_fold'] = fold['control_force'] / 1e3
    at = res.at_report if spec.report_kmh == 350.0 else \
        (outer_cycle_at(res.branch, spec.report_kmh / KMH) or {})
    if at:
        from hunting_sim.units import G
        out.update(amp_mm_report=at['amp_y_lead'] * 1e3, acc_band_g_report=at['acc_band'] / G,
                   force_kN_report=at['control_force'] / 1e3)
    if F_max is not None and math.isfinite(out['force_kN_report']):
        out['force_ok'] = bool(out['force_kN_report'] * 1e3 <= F_max)
    return out


def onset_speed_kmh(res) -> float:
    """V_nl, the lowest speed with a limit cycle (where hunting starts): the lowest fold of
    the branch; on a supercritical branch without a fold below V_H, V_H itself (the cycle is
    born there, small and stable). NaN when a subcritical branch does not turn in the range."""
    if res.branch is None:
        return math.nan
    folds = [f['V'] * KMH for f in res.branch.folds()]
    if res.classification.get('type') == 'supercritical':
        return float(min([res.hopf['v_h_kmh'], *folds]))
    return float(min(folds)) if folds else math.nan


def evaluate_point(spec: SweepSpec | dict, point: dict, index: int = -1) -> dict:
    """The result row of one point (never raises for a point's own failure)."""
    spec = spec if isinstance(spec, SweepSpec) else _spec_of(spec)
    t0 = time.perf_counter()
    row = {'point': int(index), **point}
    settings = spec.settings(point)
    cols = _columns(spec)
    for c in cols:
        row[c] = math.nan if c not in ('hopf_type', 'branch_type', 'force_ok') else \
            ('' if c != 'force_ok' else None)
    errors, notes = [], []
    try:
        model, tau, lag = build_point_model(spec, settings)
        if 'hopf' in spec.compute:
            h = _hopf(spec, model, tau, lag)
            row.update(v_h_kmh=h['v_h_kmh'], f_h_hz=h['f_h_hz'], hopf_type=h['hopf_type'])
            if not h['resolved']:
                errors.append(h['note'])
            elif h['note']:
                notes.append(h['note'])
        if 'branch' in spec.compute:
            b = _branch(spec, model, tau, lag, settings.get('F_max'))
            note = b.pop('note', '')
            if note and note not in notes:
                notes.append(note)
            row.update(b)
            if row.get('hopf_type') == 'undetermined' and row['branch_type'] != 'none':
                row['hopf_type'] = row['branch_type']
        if 'deceleration' in spec.compute:
            dres = _deceleration(spec, model, tau, lag, settings.get('F_max'))
            note = dres.pop('note', '')
            if note:
                notes.append(note)
            row.update(dres)
    except Exception as exc:  # noqa: BLE001 - a failed point is a row, never a lost sweep
        errors.append(f'{type(exc).__name__}: {" ".join(str(exc).split())}')
    row['note'] = '; '.join(notes)
    row['error'] = '; '.join(errors)
    row['seconds'] = time.perf_counter() - t0
    return row


def _columns(spec: SweepSpec) -> list:
    cols = []
    if 'hopf' in spec.compute:
        cols += ['v_h_kmh', 'f_h_hz', 'hopf_type']
    if 'branch' in spec.compute:
        cols += ['v_nl_kmh', 'branch_type', 'branch_v_h_kmh', 'amp_mm_report',
                 'acc_band_g_report', 'force_kN_report', 'force_kN_fold']
        if 'F_max' in spec.fixed or 'F_max' in spec.axes:
            cols.append('force_ok')
    if 'deceleration' in spec.compute:
        cols += ['v_dec_kmh', 'f_dec_hz', 't_decay_s', 'acc_band_g_dec']
    return cols


def _spec_of(d: dict) -> SweepSpec:
    key = ('spec', json.dumps(d, sort_keys=True, default=str))
    if key not in _CACHE:
        _CACHE[key] = parse_spec(d)
    return _CACHE[key]


def evaluate_chunk(spec_dict: dict, items: list) -> list:
    """Rows for a chunk of (index, point) pairs (the unit of work of a Dask task)."""
    from threadpoolctl import threadpool_limits
    spec = _spec_of(spec_dict)
    with threadpool_limits(1, user_api='blas'):
        return [evaluate_point(spec, p, i) for i, p in items]


def warm_up(model: str = 'hv3', delayed: bool = False) -> float:
    """Load (or compile) the numba kernels and the solvers' imports in this process: once per
    worker, before its first chunk (``client.run``). Returns the seconds it took."""
    t0 = time.perf_counter()
    from hunting_sim.vehicles import build_vehicle

    from .linear_stability import find_hopf
    m = build_vehicle(model, gains={'k1': 1e6})
    x = np.zeros(m.n_states)
    m.rhs(x, 50.0)
    m.jacobian(x, 50.0)
    m.outputs(x, 50.0)
    find_hopf(m, 50.0, 60.0, n_bracket=2)
    if delayed:
        from hunting_sim.delayed_actuator import pade_delayed
        d = pade_delayed(m, 0.01, 2)
        d.jacobian(np.zeros(d.n_states), 50.0)
    return time.perf_counter() - t0


# ------------------------------------------------------------------------------ files
def _table(rows: list, spec: SweepSpec):
    import pyarrow as pa
    cols = ['point', *spec.axes, *_columns(spec), 'note', 'error', 'seconds']
    data = {c: [r.get(c) for r in rows] for c in cols}
    meta = {'hunting.sweep.spec': json.dumps(spec.as_dict(), default=str),
            'hunting.software_version': software_version(),
            'hunting.columns': 'speeds km/h, frequencies Hz, amplitude mm, acceleration g, '
                               'forces kN'}
    t = pa.table(data)
    return t.replace_schema_metadata(meta)


def _write_part(rows: list, spec: SweepSpec, parts_dir: str) -> str:
    import pyarrow.parquet as pq
    name = os.path.join(parts_dir, f'part-{time.time_ns()}-{uuid.uuid4().hex[:8]}.parquet')
    tmp = name + '.tmp'
    pq.write_table(_table(rows, spec), tmp)
    os.replace(tmp, name)  # atomic: a killed sweep leaves whole parts only
    return name


def _done_points(parts_dir: str) -> set:
    import pyarrow.parquet as pq
    done = set()
    for f in sorted(glob.glob(os.path.join(parts_dir, 'part-*.parquet'))):
        done.update(pq.read_table(f, columns=['point']).column('point').to_pylist())
    return done


def read_results(path: str):
    """(pyarrow Table, spec dict) of a sweep result (DIR or DIR/results.parquet)."""
    import pyarrow.parquet as pq
    if os.path.isdir(path):
        path = os.path.join(path, RESULT_FILE)
    if not os.path.isfile(path):
        raise FileNotFoundError(f'{path}: no sweep result (run hunting sweep first)')
    t = pq.read_table(path)
    meta = t.schema.metadata or {}
    raw = meta.get(b'hunting.sweep.spec')
    if raw is None:
        raise ValueError(f'{path}: not a hunting sweep result (no spec in its metadata)')
    return t, json.loads(raw)


def _merge(spec: SweepSpec, out_dir: str) -> str:
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq
    parts = sorted(glob.glob(os.path.join(out_dir, PARTS, 'part-*.parquet')))
    tables = [pq.read_table(f) for f in parts]
    t = pa.concat_tables(tables, promote_options='default') if tables else _table([], spec)
    t = t.take(pc.sort_indices(t, [('point', 'ascending')]))
    t = t.replace_schema_metadata(_table([], spec).schema.metadata)
    path = os.path.join(out_dir, RESULT_FILE)
    pq.write_table(t, path + '.tmp')
    os.replace(path + '.tmp', path)
    return path


# ------------------------------------------------------------------------------ the engine
def _client(scheduler: str | None, workers: int | None, processes: bool):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler, timeout='20s'), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def chunk_size(n_points: int, n_workers: int, compute: tuple) -> int:
    """Points per task: a few tasks per worker (balance) but not tiny (overhead), and small
    enough for branch work that a killed sweep loses little."""
    if 'branch' in compute:
        return max(1, min(4, n_points // max(1, 4 * n_workers)))
    return int(max(1, min(500, math.ceil(n_points / max(1, 8 * n_workers)))))


def run_sweep(spec: SweepSpec, out_dir: str, *, scheduler: str | None = None,
              workers: int | None = None, processes: bool = True, resume: bool = False,
              progress: bool = True, chunk: int | None = None) -> dict:
    """Compute every (missing) point of the spec; returns a summary dict."""
    from dask.distributed import as_completed
    t_start = time.perf_counter()
    parts_dir = os.path.join(out_dir, PARTS)
    spec_file = os.path.join(out_dir, 'spec.json')
    spec_json = json.dumps(spec.as_dict(), sort_keys=True, default=str)
    if os.path.isdir(parts_dir) and os.listdir(parts_dir):
        if not resume:
            raise ValueError(f'{out_dir}: holds a sweep already; add --resume to finish it or '
                             f'choose another --out')
        if os.path.isfile(spec_file) and open(spec_file).read() != spec_json:
            raise ValueError(f'{out_dir}: --resume with a different spec than the one started '
                             f'there')
    os.makedirs(parts_dir, exist_ok=True)
    for f in glob.glob(os.path.join(parts_dir, '*.tmp')):
        os.remove(f)  # half-written by a killed run
    with open(spec_file, 'w') as fh:
        fh.write(spec_json)
    done = _done_points(parts_dir) if resume else set()
    todo = [(i, p) for i, p in spec.points() if i not in done]
    summary = {'n_points': spec.n_points, 'already_done': len(done), 'computed': len(todo),
               'out': out_dir}
    if todo:
        client, cluster = _client(scheduler, workers, processes)
        try:
            n_workers = max(1, len(client.scheduler_info().get('workers', {})) or (workers or 1))
            delayed = any(k in spec.axes or spec.fixed.get(k, 0) for k in ('tau', 'lag'))
            warm = client.run(warm_up, spec.model, delayed)
            summary['warm_up_s'] = max(warm.values()) if warm else 0.0
            summary['workers'] = n_workers
            size = chunk or chunk_size(len(todo), n_workers, spec.compute)
            summary['chunk'] = size
            sd = spec.as_dict()
            spec_f = client.scatter(sd, broadcast=True)
            futs = [client.submit(evaluate_chunk, spec_f, todo[k:k + size], pure=False)
                    for k in range(0, len(todo), size)]
            bar = _bar(len(todo), progress)
            n_err = 0
            t0 = time.perf_counter()
            for fut in as_completed(futs):
                rows = fut.result()
                _write_part(rows, spec, parts_dir)
                n_err += sum(1 for r in rows if r['error'])
                bar.update(len(rows))
                fut.release()
            bar.close()
            summary['compute_s'] = time.perf_counter() - t0
            summary['failed_points'] = n_err
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    summary['file'] = _merge(spec, out_dir)
    summary['seconds'] = time.perf_counter() - t_start
    return summary


def _bar(total: int, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, unit='pt', disable=not enabled, smoothing=0.1, dynamic_ncols=True,
                desc='sweep')


def finite_or_none(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x

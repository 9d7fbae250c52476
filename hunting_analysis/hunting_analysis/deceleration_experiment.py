"""The deceleration experiment of docs/model.md section 3, passive against active, for any
vehicle model: offline (``hunting_sim.closed_loop.deceleration_run``) and through the node
graph in lockstep (simulator, controller and recorder processes over DDS, recorded to MCAP,
analysed from the bags), with the linear critical speed beside it and trend 8 (the directions
of the paper's full-vehicle result). ``make demo`` and ``hunting study full-vehicle`` run it.

The actuator of the runs: no delay or lag, saturation at ``F_max`` (50 kN); the graph's
controller clips its demand at the same force (``force_limit_n``), so the applied forces equal
the offline run's.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hunting_sim.actuator import ActuatorModel
from hunting_sim.closed_loop import deceleration_run
from hunting_sim.speed_profile import DecelerationProfile
from hunting_sim.vehicles import build_vehicle

from .branch_analysis import KMH, analyse_hopf
from .deceleration import RUN_DEFAULTS, analyse

__all__ = ['DEFAULTS', 'BOGIES', 'experiment_models', 'offline_runs', 'linear_results',
           'row_of', 'trend8', 'graph_runs', 'graph_rows']

DEFAULTS = {**RUN_DEFAULTS,
            'rate_hz': 1000.0, 'substeps': 4, 'F_max': 50000.0}
BOGIES = ('passive', 'active')


def _profile(d) -> DecelerationProfile:
    return DecelerationProfile(d['start_kmh'], d['rate_kmh_per_s'], d['end_kmh'])


def experiment_models(model: str, params, wear: str, gains: dict, **options) -> dict:
    """The passive and the active vehicle of the experiment ({'passive': ..., 'active': ...})."""
    return {'passive': build_vehicle(model, params, wear=wear, bogie='passive'),
            'active': build_vehicle(model, params, wear=wear, bogie='active', gains=gains,
                                    **options)}


def offline_runs(models: dict, d: dict) -> dict:
    """Deceleration runs of each model: {bogie: (DecelerationResult, DecelerationAnalysis)}.
    ``d``: DEFAULTS' keys, and optionally the actuator's delay ``tau`` and lag ``lag`` [s]
    (default 0: the experiment's ideal actuator; a sweep point gives its own)."""
    out = {}
    for bogie, m in models.items():
        act = ActuatorModel(tau=d.get('tau', 0.0), T_a=d.get('lag', 0.0), F_max=d['F_max'],
                            n_actuators=m.n_actuators,
                            dt_hint=1.0 / d['rate_hz']) if m.active else None
        r = deceleration_run(m, _profile(d), y0_lead=d['y0_mm'] * 1e-3, actuator=act,
                             controller_rate=d['rate_hz'], substeps=d['substeps'],
                             record_every=1)
        res = r.result
        a = analyse(res.t, res.speed, res.outputs['y_lead'], res.outputs['frame_acc_sensor'])
        out[bogie] = (r, a)
    return out


def row_of(a) -> dict:
    """The figures of one DecelerationAnalysis that the tables show."""
    return {'critical_speed_kmh': a.critical_speed_kmh, 'hunting_frequency_hz': a.frequency_hz,
            'convergence_time_s': a.t_decay_s, 'decay_duration_s': a.decay_duration_s,
            'acc_band_peak_g': a.acc_band_peak_g, 'acc_raw_peak_g': a.acc_raw_peak_g,
            'alarm_0_8g': a.alarm, 'found': a.found, 'notes': list(a.notes)}


def trend8(rows: dict) -> dict:
    """Trend 8 of model.md section 4 (the directions of the paper's full-vehicle result) on
    {'passive': row, 'active': row}."""
    p, a = rows['passive'], rows['active']
    have = all(r.get(k) is not None for r in (p, a) for k in
               ('critical_speed_kmh', 'hunting_frequency_hz', 'convergence_time_s'))
    ok = have and (a['critical_speed_kmh'] > p['critical_speed_kmh']
                   and a['hunting_frequency_hz'] < p['hunting_frequency_hz']
                   and a['convergence_time_s'] < p['convergence_time_s']
                   and a['acc_band_peak_g'] < p['acc_band_peak_g'])

    def f(r, k, fmt):
        return '-' if r.get(k) is None else fmt.format(r[k])
    numbers = (f"critical speed {f(p, 'critical_speed_kmh', '{:.1f}')} -> "
               f"{f(a, 'critical_speed_kmh', '{:.1f}')} km/h (paper 298 -> 336); hunting "
               f"frequency {f(p, 'hunting_frequency_hz', '{:.2f}')} -> "
               f"{f(a, 'hunting_frequency_hz', '{:.2f}')} Hz (paper 9.6 -> 8.4); converged "
               f"after {f(p, 'convergence_time_s', '{:.1f}')} -> "
               f"{f(a, 'convergence_time_s', '{:.1f}')} s; band-limited frame acceleration "
               f"{f(p, 'acc_band_peak_g', '{:.2f}')} -> {f(a, 'acc_band_peak_g', '{:.2f}')} g")
    return {'trend': 8, 'pass': bool(ok),
            'text': 'deceleration method: active raises the critical speed, lowers the hunting '
                    'frequency, converges sooner, lowers the frame acceleration',
            'numbers': numbers}


def _launch_scripts():
    """The repository's launch_scripts (deceleration runs over DDS), or None."""
    root = Path(__file__).resolve().parents[2] / 'launch_scripts'
    if not (root / 'deceleration.py').is_file():
        return None
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    import deceleration as dec  # launch_scripts/deceleration.py
    return dec


def graph_runs(out_dir: Path, model: str, params_file: str | None, wear: str, gains: dict,
               d: dict, controller_options: dict | None = None, parallel: bool = False,
               simulator_options: dict | None = None, domain_id: int | None = None,
               graph_options=None, log=print) -> dict:
    """Passive and active lockstep runs over DDS, recorded and analysed from the bags.
    ``simulator_options`` / ``controller_options``: further parameters of the nodes;
    ``graph_options``: the launch scripts' --monitor / --live-view (parsed arguments)."""
    dec = _launch_scripts()
    if dec is None:
        raise RuntimeError('the runs through the graph need the repository checkout '
                           '(launch_scripts/); use --no-graph elsewhere')
    sim = {'model': model, 'wear': wear, 'decel_start_kmh': d['start_kmh'],
           'decel_rate_kmh_per_s': d['rate_kmh_per_s'], 'decel_end_kmh': d['end_kmh'],
           'initial_y_lead_mm': d['y0_mm'], 'rate_hz': d['rate_hz'], 'substeps': d['substeps'],
           'actuator_force_max_n': d['F_max'], 'actuator_delay_s': 0.0, 'actuator_lag_s': 0.0,
           **(simulator_options or {})}
    if params_file:
        sim['params_file'] = str(params_file)
    # the controller clips its demand at the actuator's saturation: the applied force is the
    # offline run's, and the fail-safe's command limit never sees the cubic term's MN
    ctl = {k: float(gains.get(k, 0.0)) for k in ('k1', 'c1', 'k2', 'k3', 'c3')}
    ctl.update(force_limit_n=d['F_max'], **(controller_options or {}))
    specs = dec.specs_for(Path(out_dir), BOGIES, sim, ctl)
    if graph_options is not None:
        specs = dec.gp.apply_graph_options(specs, graph_options)
    results = dec.run_all(specs, parallel=parallel, domain_id=domain_id, log=log)
    bad = [p for r in results for p in r.problems]
    analyses = dec.analyse_results([r for r in results if r.ok])
    return {'results': {r.name: r.as_dict() for r in results}, 'analysis': analyses,
            'problems': bad}


def linear_results(models: dict) -> dict:
    """V_H and f_H (ideal actuator) of each model, 20-700 km/h."""
    out = {}
    for b, m in models.items():
        h, _ = analyse_hopf(m, 20 / KMH, 700 / KMH)
        out[b] = {'v_h_kmh': h['v_h_kmh'], 'f_h_hz': h['f_h_hz']}
    return out


def graph_rows(g: dict, offline_rows: dict) -> dict:
    """The table rows of the recorded runs, with their difference to the offline ones."""
    rows = {}
    for b in BOGIES:
        a = g['analysis'].get(b, {})
        r = {k: a.get(k) for k in ('critical_speed_kmh', 'acc_band_peak_g', 'acc_raw_peak_g',
                                   'found')}
        r.update(hunting_frequency_hz=a.get('frequency_hz'), convergence_time_s=a.get('t_decay_s'),
                 decay_duration_s=a.get('decay_duration_s'), alarm_0_8g=a.get('alarm'))
        off_v = offline_rows[b]['critical_speed_kmh']
        rec_v = r['critical_speed_kmh']
        r['difference_to_offline_kmh'] = (None if off_v is None or rec_v is None
                                          else abs(rec_v - off_v))
        rows[b] = r
    return rows

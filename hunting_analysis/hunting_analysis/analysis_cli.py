"""``hunting hopf``, ``hunting branch``, ``hunting study``: critical speeds, limit cycles and
the paper's studies from the command line (docs/analysis.md). Speeds in km/h, gains SI."""

from __future__ import annotations

import csv
import json
import math
import os
import time

from hunting_control.control_law import ControlGains
from hunting_control.exit_codes import CHECK_FAILED, NO_RESULT, OK

from .cli_args import (
    TERM_UNITS,
    TERMS,
    UsageError,
    add_model_arguments,
    configuration_of,
    describe_model,
    integer,
    key_value,
    model_from_args,
    number,
    output_directory,
    speed_range,
)

KMH = 3.6
# Pade start guesses resolve the delayed roots while omega tau stays below ~2 x order; at the
# hunting frequencies (<= 15 Hz) a 0.2 s delay is omega tau = 19 (order 6 covers 12). A longer
# delay makes the loop unstable at every useful gain anyway (about two hunting periods).
TAU_MAX_S = 0.2
LAG_MAX_S = 0.2
STATE_UNITS = {'y': 'm', 'psi': 'rad', 'phi': 'rad', 'F': 'N'}


def _unit(state: str) -> str:
    base = state.split('_')[0].replace('dot', '')
    u = STATE_UNITS.get(base, STATE_UNITS.get(base[:1], ''))
    return u + ('/s' if 'dot' in state else '')


def _fmt(x, fmt='{:.1f}'):
    return '-' if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def _json(obj) -> str:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if hasattr(v, 'item'):
            return clean(v.item())
        return v
    return json.dumps(clean(obj), default=str)


# ------------------------------------------------------------------------------------- hopf
HOPF_DOC = """Linear critical speed V_H and hunting frequency f_H of the centred equilibrium
(the lowest speed in the range where the largest real part of the eigenvalues of the exact
Jacobian crosses zero), with the mode shape. With --tau/--lag the actuator's transport delay
and first-order lag enter through the exact characteristic equation (Newton from Pade roots);
the answer for the configuration asked is V_H / f_H, the ideal actuator's is given beside it.

examples:
  hunting hopf                                    # HV3, passive bogie, end-worn: 318.0 km/h
  hunting hopf --k1 4e6 --tau 0.01 --lag 0.005    # active, with actuator delay and lag
  hunting hopf --model full --k1 2e6 --c1 1e5 --k3 1e12 --json
  hunting hopf --model full --set primary.k_px=12e6     # another primary stiffness
"""


def _cmd_hopf(a) -> int:
    from .branch_analysis import analyse_hopf
    from .linear_stability import find_hopf_delayed

    delayed = a.tau > 0 or a.lag > 0
    model = model_from_args(a, active_hint=delayed)
    if delayed and model.gains.is_zero:
        raise UsageError('--tau/--lag: with zero gains the actuator gives no force, so its delay '
                         'and lag change nothing; give a gain (--k1 ...)')
    v_min, v_max = speed_range(a)
    info, hp = analyse_hopf(model, v_min, v_max)
    out = {'found': info['found'], 'v_h_kmh': info['v_h_kmh'], 'f_h_hz': info['f_h_hz'],
           'note': info['note'],
           'configuration': configuration_of(model, actuator_delay_s=a.tau,
                                             actuator_lag_s=a.lag, range_kmh=[a.vmin, a.vmax]),
           'method': 'eigenvalues of the exact Jacobian, bracket + brentq',
           'seconds': info['seconds']}
    if hp.found:
        out['mode_shape_reference'] = f'{model.state_names[0]} = 1'
        out['mode_shape'] = [{**r, 'unit': _unit(r['state']) + f'/{_unit(model.state_names[0])}'}
                             for r in info['mode_shape']]
        out['dre_dV'] = hp.dre_dV
    if delayed:
        zero = model.replace(gains=ControlGains())
        d = find_hopf_delayed(model, zero, a.tau, a.lag, v_min, v_max, order=a.pade)
        out['ideal_actuator'] = {'found': out['found'], 'v_h_kmh': out['v_h_kmh'],
                                 'f_h_hz': out['f_h_hz'], 'note': out['note']}
        out.update(found=d['found'], v_h_kmh=d['V'] * KMH if d['found'] else None,
                   f_h_hz=d.get('f'), note=d.get('note', ''), resolved=d['resolved'],
                   method=f'exact characteristic equation with delay and lag (Newton from '
                          f'Pade({a.pade}) roots)', pade_order=a.pade,
                   pade_error=d.get('pade_error'), residual=d.get('residual'))
    rc = OK if out['found'] else NO_RESULT
    if a.json:
        print(_json(out))
        return rc
    print(describe_model(model))
    if delayed:
        print(f'actuator: transport delay {a.tau:g} s, first-order lag {a.lag:g} s')
    if out['found']:
        print(f"V_H = {out['v_h_kmh']:.2f} km/h, f_H = {out['f_h_hz']:.3f} Hz"
              + (' (with the actuator delay and lag)' if delayed else ''))
    else:
        print(f"no critical speed found in {a.vmin:g}-{a.vmax:g} km/h: {out['note']}")
    if delayed:
        ia = out['ideal_actuator']
        print('ideal actuator (no delay, no lag): '
              + (f"V_H = {ia['v_h_kmh']:.2f} km/h, f_H = {ia['f_h_hz']:.3f} Hz"
                 if ia['found'] else ia['note']))
        if out['found']:
            print(f"  (Pade({a.pade}) error of the root {out['pade_error']:.2e} 1/s)")
    if hp.found:
        print(f"mode shape at the ideal actuator's V_H (relative to "
              f"{model.state_names[0]} = 1; d Re(lambda)/dV = {hp.dre_dV:.4g} 1/s per m/s; the "
              f"rates are i omega times these, --json lists them):")
        for r in out['mode_shape']:
            if 'dot' in r['state']:
                continue
            print(f"  {r['state']:>10s}: |q| = {r['magnitude']:10.4g} {r['unit']:8s} "
                  f"phase {r['phase_deg']:7.1f} deg")
    return rc


# ----------------------------------------------------------------------------------- branch
BRANCH_DOC = """Limit-cycle branch from the Hopf point (orthogonal collocation, pseudo-arclength
continuation in speed, Floquet multipliers), its fold V_nl (the nonlinear critical speed) and
plots; writes DIR/branch.csv and DIR/branch.png/.svg. The speed range bounds the Hopf search
and the branch.

examples:
  hunting branch --out out/passive                  # HV3 passive end-worn: subcritical, fold
  hunting branch --k1 4e6 --lag 0.005 --out out/k1  # active bogie with an actuator lag
  hunting branch --k1 4e6 --tau 0.01 --pade 6 --out out/k1-delay   # and a transport delay
  hunting branch --model full --mesh 40 --out out/full --json
"""


def _cmd_branch(a) -> int:
    from hunting_sim.delayed_actuator import pade_delayed

    from . import plots as pl
    from .branch_analysis import analyse_branch
    from .continuation import stderr_progress

    model = model_from_args(a, actuator_lag=a.lag, active_hint=a.tau > 0)
    if a.tau > 0 and model.gains.is_zero:
        raise UsageError('--tau: with zero gains the actuator gives no force, so its delay '
                         'changes nothing; give a gain (--k1 ...)')
    model = pade_delayed(model, a.tau, a.pade)  # the model itself when tau = 0
    v_min, v_max = speed_range(a)
    t0 = time.perf_counter()
    res = analyse_branch(model, v_min, v_max, label=describe_model(model), n_int=a.mesh,
                         progress=None if a.json else stderr_progress('[branch]', 20))
    conf = configuration_of(model, actuator_lag_s=a.lag, range_kmh=[a.vmin, a.vmax],
                            mesh_intervals=a.mesh)
    if a.tau > 0:
        conf.update(actuator_delay_s=a.tau, pade_order=a.pade)
    if res.branch is None:
        out = {'found': False, 'note': res.hopf['note'], 'configuration': conf}
        if a.json:
            print(_json(out))
        else:
            print(describe_model(model))
            print(f"no Hopf point in {a.vmin:g}-{a.vmax:g} km/h ({res.hopf['note']}): no "
                  f"branch to continue")
        return NO_RESULT
    os.makedirs(a.out, exist_ok=True)
    rows = res.rows()
    with open(os.path.join(a.out, 'branch.csv'), 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for row in rows:
            w.writerow(row)
    files = pl.branch_figure(res, a.out, 'branch', title=describe_model(model))
    out = {'found': True, 'v_h_kmh': res.hopf['v_h_kmh'], 'f_h_hz': res.hopf['f_h_hz'],
           'hopf_type': res.classification.get('type'), 'v_nl_kmh': res.v_nl_kmh,
           'special': [{k: v for k, v in s.items() if k != 'V'} | {'V_kmh': s['V'] * KMH}
                       for s in res.branch.special],
           'n_points': len(rows), 'seconds': time.perf_counter() - t0, 'configuration': conf,
           'files': files + [os.path.join(a.out, 'branch.csv')], 'points': rows}
    if a.json:
        print(_json(out))
        return OK
    print(describe_model(model))
    if a.tau > 0:
        print(f'actuator: transport delay {a.tau:g} s as Pade({a.pade}) states, lag {a.lag:g} s')
    print(f"V_H = {out['v_h_kmh']:.2f} km/h ({out['hopf_type']} Hopf), f_H = "
          f"{out['f_h_hz']:.3f} Hz, V_nl (fold) = {_fmt(res.v_nl_kmh, '{:.2f} km/h')}; "
          f"{len(rows)} points in {out['seconds']:.1f} s")
    for s in out['special']:
        print(f"  {s['type']:4s} at {s['V_kmh']:.2f} km/h  {s.get('note', '')}")
    print('wrote ' + ', '.join(out['files']))
    return OK


# ------------------------------------------------------------------------------------ study
STUDY_DOC = """The paper's studies.

  paper          HV3: passive wear stages; the active bogie with each control term over its
                 gain list (params study_gains); figures (paper Figs. 7-12), summary.md/.csv,
                 trends 1-7 with PASS/FAIL (about 40 s on two idle cores)
  full-vehicle   the full vehicle with the deceleration method (400 km/h, 3 mm, 2.5 km/h/s),
                 passive against active, offline and through the node graph in lockstep;
                 linear V_H, the fold V_nl; trend 8 and trend 4 on the full vehicle; paper
                 Fig. 14 (a few minutes; --no-graph, --no-branches for less)

examples:
  hunting study paper --out out/study
  hunting study full-vehicle --out out/full --json
  hunting study full-vehicle --no-graph --no-branches --k1 4e6      # offline only, other k1

The exit code is 3 when a trend fails.
"""


def _cmd_study(a) -> int:
    if a.which == 'paper':
        for opt in ('set', 'k1', 'c1', 'k2', 'k3', 'c3', 'control_signal'):
            if getattr(a, opt):
                raise UsageError(f'--{opt.replace("_", "-")}: the paper study uses the gains of '
                                 f'its parameter file (study_gains); this option applies to '
                                 f'full-vehicle')
        if a.no_graph or a.no_branches:
            raise UsageError('--no-graph / --no-branches: options of the full-vehicle study')
        return _study_paper(a)
    return _study_full(a)


def _study_paper(a) -> int:
    from .paper_study import paper_study
    r = paper_study(a.out, params=a.params, n_jobs=a.jobs, plots=not a.no_plots)
    if a.json:
        print(_json({k: r[k] for k in ('rows', 'trends', 'files', 'seconds', 'delay')}))
    else:
        print(open(os.path.join(a.out, 'summary.md')).read())
        print('\n'.join(r['trend_lines']))
        print(f"\n{r['n_configurations']} configurations in {r['seconds']:.1f} s "
              f"({a.jobs} processes); outputs in {a.out}")
    return OK if all(t['pass'] for t in r['trends']) else CHECK_FAILED


def _study_full(a) -> int:
    from hunting_sim.params import dump_params_yaml
    from hunting_sim.vehicles import load_vehicle_params

    from .full_vehicle_study import full_vehicle_study

    params = a.params
    if a.set:  # the overridden set goes to a file, so the graph's simulator reads it too
        P = load_vehicle_params('full', a.params, dict(a.set))
        os.makedirs(a.out, exist_ok=True)
        params = os.path.join(a.out, 'params-full.yaml')
        dump_params_yaml(P, params)
    gains = None
    given = {t: getattr(a, t) for t in TERMS if getattr(a, t) is not None}
    if given:
        base = load_vehicle_params('full', params).deceleration_gains
        gains = {**base, **given}
    r = full_vehicle_study(a.out, params=params, gains=gains,
                           control_signal=a.control_signal or 'own', graph=not a.no_graph,
                           branches=not a.no_branches, n_jobs=a.jobs, progress=not a.json,
                           plots=not a.no_plots)
    if a.json:
        print(_json({k: v for k, v in r.items() if k != 'summary_md'}))
    else:
        print(r['summary_md'])
        print(f"{r['seconds']:.0f} s; outputs in {a.out}: " + ', '.join(r['files']))
        if r.get('graph', {}).get('problems'):
            print('graph runs: ' + '; '.join(r['graph']['problems']))
    failed = not all(t['pass'] for t in r['trends']) or bool(r.get('graph', {}).get('problems'))
    return CHECK_FAILED if failed else OK


def register(subparsers) -> None:
    """Add hopf, branch and study to the `hunting` CLI."""
    p = subparsers.add_parser('hopf', help='linear critical speed V_H and hunting frequency f_H',
                              description=HOPF_DOC)
    add_model_arguments(p, (20.0, 700.0))
    act = p.add_argument_group('actuator dynamics (active bogie)')
    act.add_argument('--tau', type=number('--tau', 0.0, TAU_MAX_S, 's'), default=0.0,
                     help=f'transport delay [s], at most {TAU_MAX_S:g} s (beyond, the Pade start '
                          f'guesses no longer resolve the roots at hunting frequencies)')
    act.add_argument('--lag', type=number('--lag', 0.0, LAG_MAX_S, 's'), default=0.0,
                     help='first-order lag time constant T_a [s]')
    act.add_argument('--pade', type=integer('--pade', 1, 20, 'higher orders are '
                                            'ill-conditioned'), default=6,
                     help='order of the Pade approximant that gives the start guesses')
    p.set_defaults(func=_cmd_hopf)

    p = subparsers.add_parser('branch', help='limit-cycle branch from the Hopf point, fold '
                              'V_nl, plots', description=BRANCH_DOC)
    add_model_arguments(p)
    p.add_argument('--lag', type=number('--lag', 0.0, LAG_MAX_S, 's'), default=0.0,
                   help='actuator first-order lag T_a [s] (a state of the model)')
    p.add_argument('--tau', type=number('--tau', 0.0, TAU_MAX_S, 's'), default=0.0,
                   help='actuator transport delay [s], as Pade states on the command (0: the '
                        'ideal actuator, bit-identical to no delay)')
    p.add_argument('--pade', type=integer('--pade', 1, 8, 'docs/sweeps.md: the V_H error '
                                          'table'), default=6,
                   help='order of the Pade approximant of the delay (--tau > 0)')
    p.add_argument('--out', type=output_directory(), default='branch-out', help='output directory')
    p.add_argument('--mesh', type=integer('--mesh', 10, 400, 'fewer cannot resolve a '
                                          'flange-limited cycle, more take minutes per point'),
                   default=60, help='collocation mesh intervals')
    p.set_defaults(func=_cmd_branch)

    p = subparsers.add_parser('study', help="the paper's studies: paper (HV3), full-vehicle",
                              description=STUDY_DOC)
    p.add_argument('which', choices=('paper', 'full-vehicle'), help='the study to run')
    p.add_argument('--out', type=output_directory(), default=None,
                   help='output directory (default study-<which>)')
    p.add_argument('--params', metavar='FILE', default=None,
                   help="the model's parameter YAML (default: the packaged set)")
    p.add_argument('--set', metavar='KEY=VALUE', action='append', type=key_value, default=[],
                   help='full-vehicle: override one parameter, section.key=value (repeatable)')
    for t in TERMS:
        p.add_argument(f'--{t}', default=None, type=number(f'--{t}', unit=TERM_UNITS[t]),
                       help=f'full-vehicle: the active run\'s {t} [{TERM_UNITS[t]}] (default: '
                            f'deceleration_gains of the parameter file)')
    p.add_argument('--control-signal', choices=('own', 'front'), default=None,
                   help="full-vehicle: the actuators' control signal (default own)")
    p.add_argument('--jobs', type=integer('--jobs', 1, 64), default=2,
                   help='worker processes for the branches')
    p.add_argument('--no-plots', action='store_true', help='tables and trends only')
    p.add_argument('--no-graph', action='store_true',
                   help='full-vehicle: offline runs only (no DDS processes)')
    p.add_argument('--no-branches', action='store_true',
                   help='full-vehicle: no limit-cycle branches (no V_nl, no trend 4)')
    p.add_argument('--json', action='store_true', help='print one JSON object on stdout')
    p.set_defaults(func=_cmd_study_entry)


def _cmd_study_entry(a) -> int:
    a.out = a.out or f'study-{a.which}'
    return _cmd_study(a)

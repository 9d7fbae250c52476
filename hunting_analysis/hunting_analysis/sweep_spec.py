"""The sweep specification (docs/sweeps.md): a YAML mapping, validated into a ``SweepSpec``.

    model: hv3                      # hv3 | full
    wear: end-worn                  # new | mid-worn | end-worn | a conicity CSV
    bogie: active                   # passive | active (default: active when a gain, tau or
                                    #   lag is given)
    compute: [hopf]                 # hopf, branch and/or deceleration
    fixed: {tau: 0.0, lag: 0.0}
    axes:
      k1: [0.0, 2.0e6, 4.0e6]       # a list ...
      c1: {start: 0.0, stop: 2.0e5, num: 3}   # ... or a range (both ends included)

Optional: ``params`` (a parameter YAML), ``speed_range_kmh: [lo, hi]``, ``pade_order`` (the
Pade order of the delay in branch and of the start guesses in hopf, default 6), ``mesh``
(branch collocation intervals, default 30), ``report_kmh`` (the speed of the branch's amplitude,
acceleration and force columns, default 350), ``deceleration`` (the run of compute
deceleration: ``{start_kmh, rate_kmh_per_s, end_kmh, y0_mm}``, defaults 400, 2.5, 240, 3 as
``hunting study full-vehicle``; at most ``DECEL_MAX_S`` simulated seconds a point).

The keys of ``fixed`` and ``axes`` (each at most once over both): the gains k1, c1, k2, k3, c3
[SI], ``tau`` and ``lag`` [s], ``F_max`` [N], ``wear`` (stage name or CSV path),
``control_signal`` (full vehicle) and any model parameter as section.key (SI, e.g.
primary.k_px). Every rule breaks with one line naming the key (``SpecError``, a ValueError:
exit 2). A grid has at most ``MAX_POINTS`` points.
"""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass, field

import numpy as np

from hunting_sim.params import STAGES, ParameterError

from .deceleration import RUN_DEFAULTS

__all__ = ['SpecError', 'SweepSpec', 'load_spec', 'parse_spec', 'MAX_POINTS', 'MAX_AXIS',
           'GAIN_KEYS', 'TAU_MAX_S', 'LAG_MAX_S', 'DECEL_MAX_S']

MAX_POINTS = 1_000_000  # a map beyond is days of branch work: split it into several sweeps
MAX_AXIS = 100_000  # values of one axis
GAIN_KEYS = ('k1', 'c1', 'k2', 'k3', 'c3')
GAIN_LIMITS = {'k1': 1e9, 'c1': 1e8, 'k2': 1e12, 'k3': 1e15, 'c3': 1e10}
TAU_MAX_S = 0.2
LAG_MAX_S = 0.2
COMPUTE = ('hopf', 'branch', 'deceleration')
TOP_KEYS = ('model', 'wear', 'bogie', 'compute', 'fixed', 'axes', 'params', 'speed_range_kmh',
            'pade_order', 'mesh', 'report_kmh', 'deceleration')
RESERVED_COLUMNS = ('point', 'note', 'error', 'seconds', 'v_h_kmh', 'f_h_hz', 'hopf_type',
                    'v_nl_kmh', 'v_dec_kmh')
# the deceleration run of one point (docs/model.md section 3); its defaults are the
# study's, deceleration.RUN_DEFAULTS
DECEL_KEYS = {'start_kmh': (1.0, 1000.0, 'km/h'), 'rate_kmh_per_s': (0.01, 100.0, 'km/h/s'),
              'end_kmh': (1.0, 1000.0, 'km/h'), 'y0_mm': (0.01, 20.0, 'mm')}
DECEL_MAX_S = 3600.0  # simulated seconds of one point's run (about a minute of work)


class SpecError(ValueError):
    """A rule of the sweep specification broken (one line naming the key; exit 2)."""


@dataclass
class SweepSpec:
    model: str
    wear: str
    bogie: str
    compute: tuple
    fixed: dict
    axes: dict  # name -> list of values (order as in the spec)
    params: str | None = None
    speed_range_kmh: tuple = (20.0, 700.0)
    pade_order: int = 6
    mesh: int = 30
    report_kmh: float = 350.0
    raw: dict = field(default_factory=dict)
    deceleration: dict = field(default_factory=lambda: dict(RUN_DEFAULTS))

    @property
    def n_points(self) -> int:
        return int(np.prod([len(v) for v in self.axes.values()])) if self.axes else 1

    def points(self):
        """(index, {axis: value}) in row-major order of the axes as written."""
        names = list(self.axes)
        for i, combo in enumerate(itertools.product(*self.axes.values())):
            yield i, dict(zip(names, combo, strict=True))

    def settings(self, point: dict) -> dict:
        """Everything one point needs: the fixed keys with the point's axis values."""
        return {**self.fixed, **point}

    def as_dict(self) -> dict:
        """The spec as plain data (the Parquet metadata and the worker payload)."""
        return {'model': self.model, 'bogie': self.bogie,
                **({} if 'wear' in self.axes else {'wear': self.wear}),
                'compute': list(self.compute), 'fixed': self.fixed,
                'axes': {k: list(v) for k, v in self.axes.items()}, 'params': self.params,
                'speed_range_kmh': list(self.speed_range_kmh), 'pade_order': self.pade_order,
                'mesh': self.mesh, 'report_kmh': self.report_kmh,
                **({'deceleration': dict(self.deceleration)}
                   if 'deceleration' in self.compute else {})}


def load_spec(path: str) -> SweepSpec:
    """Read and validate a spec file (SpecError / OSError with one line)."""
    import yaml
    if not os.path.isfile(path):
        raise SpecError(f'{path}: no such spec file')
    with open(path) as fh:
        try:
            raw = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            mark = getattr(exc, 'problem_mark', None)
            where = f' (line {mark.line + 1})' if mark else ''
            raise SpecError(f'{path}: not valid YAML{where}') from None
    spec = parse_spec(raw, base_dir=os.path.dirname(os.path.abspath(path)))
    return spec


def _num(key, v, lo=-math.inf, hi=math.inf, unit='', lo_open=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        if isinstance(v, str):
            try:
                v = float(v)
            except ValueError:
                raise SpecError(f'{key}: must be a number{" [" + unit + "]" if unit else ""}, '
                                f'got {v!r}') from None
        else:
            raise SpecError(f'{key}: must be a number, got {type(v).__name__} {v!r}')
    v = float(v)
    bad_lo = v <= lo if lo_open else v < lo
    if not math.isfinite(v) or bad_lo or v > hi:
        br = '(' if lo_open else '['
        raise SpecError(f'{key}: must be a finite number in {br}{lo:g}, {hi:g}]'
                        f'{" " + unit if unit else ""}, got {v!r}')
    return v


def _check_value(key: str, v, model: str, base_dir: str):
    """One value of a fixed key or an axis, checked and normalised."""
    if key in GAIN_KEYS:
        return _num(key, v, -GAIN_LIMITS[key], GAIN_LIMITS[key])
    if key == 'tau':
        return _num(key, v, 0.0, TAU_MAX_S, 's')
    if key == 'lag':
        return _num(key, v, 0.0, LAG_MAX_S, 's')
    if key == 'F_max':
        return _num(key, v, 0.0, 1e7, 'N', lo_open=True)
    if key == 'wear':
        if not isinstance(v, str) or not v:
            raise SpecError(f'wear: must be a stage ({", ".join(STAGES)}) or a conicity CSV, '
                            f'got {v!r}')
        if v in STAGES:
            return v
        p = v if os.path.isabs(v) else os.path.join(base_dir, v)
        if not os.path.isfile(p):
            raise SpecError(f'wear: {v!r} is neither a stage ({", ".join(STAGES)}) nor a '
                            f'readable CSV file')
        return p
    if key == 'control_signal':
        if model != 'full':
            raise SpecError('control_signal: only the full vehicle has a choice of signal')
        if v not in ('own', 'front'):
            raise SpecError(f"control_signal: must be 'own' or 'front', got {v!r}")
        return v
    if '.' in key:
        return _num(key, v)
    raise SpecError(f'{key}: not a sweep key (gains {", ".join(GAIN_KEYS)}, tau, lag, F_max, '
                    f'wear, control_signal or a model parameter section.key)')


def _axis(key, a, model, base_dir) -> list:
    if isinstance(a, dict):
        extra = set(a) - {'start', 'stop', 'num'}
        if extra or not {'start', 'stop', 'num'} <= set(a):
            raise SpecError(f'axes.{key}: a range is {{start, stop, num}}, got keys '
                            f'{sorted(a)}')
        num = a['num']
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_AXIS:
            raise SpecError(f'axes.{key}.num: must be an integer in [1, {MAX_AXIS}], got '
                            f'{num!r}')
        start = _num(f'axes.{key}.start', a['start'])
        stop = _num(f'axes.{key}.stop', a['stop'])
        values = np.linspace(start, stop, num).tolist()
    elif isinstance(a, (list, tuple)):
        if not a:
            raise SpecError(f'axes.{key}: an empty list (give at least one value)')
        if len(a) > MAX_AXIS:
            raise SpecError(f'axes.{key}: {len(a)} values, at most {MAX_AXIS}')
        values = list(a)
    else:
        raise SpecError(f'axes.{key}: must be a list of values or {{start, stop, num}}, got '
                        f'{type(a).__name__}')
    out = []
    for v in values:
        try:
            out.append(_check_value(key, v, model, base_dir))
        except SpecError as exc:
            raise SpecError(f'axes.{exc}') from None
    if len(set(map(str, out))) != len(out):
        raise SpecError(f'axes.{key}: repeated values (each point once)')
    return out


def _known_keys(d, keys, what: str, prefix: str) -> None:
    """``d`` is a mapping (else ``what``, got ...) of ``keys`` only (else the first other)."""
    if not isinstance(d, dict):
        raise SpecError(f'{what}, got {type(d).__name__}')
    for k in d:
        if k not in keys:
            raise SpecError(f'{prefix}{k}: unknown key (keys: {", ".join(keys)})')


def parse_spec(raw, base_dir: str = '.') -> SweepSpec:
    """Validate the spec mapping (see the module docstring)."""
    _known_keys(raw, TOP_KEYS, 'the spec must be a mapping (model, compute, axes ...)', '')
    model = raw.get('model', 'hv3')
    if model not in ('hv3', 'full'):
        raise SpecError(f"model: must be 'hv3' or 'full', got {model!r}")
    compute = raw.get('compute', ['hopf'])
    if isinstance(compute, str):
        compute = [compute]
    if not isinstance(compute, list) or not compute or any(c not in COMPUTE for c in compute):
        raise SpecError(f'compute: a non-empty list of {", ".join(COMPUTE)}, got {compute!r}')
    fixed = raw.get('fixed') or {}
    if not isinstance(fixed, dict):
        raise SpecError(f'fixed: must be a mapping key: value, got {type(fixed).__name__}')
    axes_raw = raw.get('axes')
    if not isinstance(axes_raw, dict) or not axes_raw:
        raise SpecError('axes: must be a non-empty mapping name: [values] or name: {start, '
                        'stop, num}')
    wear = raw.get('wear', 'end-worn')
    fixed = {str(k): v for k, v in fixed.items()}
    if 'wear' in fixed or 'wear' in axes_raw:
        if 'wear' in raw:
            raise SpecError('wear: given at the top and in fixed/axes; give it once')
    else:
        fixed['wear'] = wear
    fx = {}
    for k, v in fixed.items():
        if k in axes_raw:
            raise SpecError(f'{k}: both fixed and an axis; give it once')
        if k in RESERVED_COLUMNS:
            raise SpecError(f'{k}: a result column name, not a sweep key')
        try:
            fx[k] = _check_value(k, v, model, base_dir)
        except SpecError as exc:
            raise SpecError(f'fixed.{exc}') from None
    axes = {}
    for k, a in axes_raw.items():
        k = str(k)
        if k in RESERVED_COLUMNS:
            raise SpecError(f'axes.{k}: a result column name, not a sweep key')
        axes[k] = _axis(k, a, model, base_dir)
    n = int(np.prod([len(v) for v in axes.values()], dtype=float))
    if n > MAX_POINTS:
        raise SpecError(f'axes: {n} points, at most {MAX_POINTS} in one sweep (split it)')
    keys = set(fx) | set(axes)
    wants_active = any(k in keys for k in (*GAIN_KEYS, 'tau', 'lag', 'F_max'))
    bogie = raw.get('bogie') or ('active' if wants_active else 'passive')
    if bogie not in ('active', 'passive'):
        raise SpecError(f"bogie: must be 'passive' or 'active', got {bogie!r}")
    if bogie == 'passive' and wants_active:
        given = sorted(k for k in keys if k in (*GAIN_KEYS, 'tau', 'lag', 'F_max'))
        raise SpecError(f'bogie: passive has no actuator, but {", ".join(given)} given')
    sr = raw.get('speed_range_kmh', [20.0, 700.0] if compute == ['hopf'] else [20.0, 450.0])
    if not isinstance(sr, (list, tuple)) or len(sr) != 2:
        raise SpecError(f'speed_range_kmh: [lowest, highest] in km/h, got {sr!r}')
    lo = _num('speed_range_kmh[0]', sr[0], 1.0, 1000.0, 'km/h')
    hi = _num('speed_range_kmh[1]', sr[1], 1.0, 1000.0, 'km/h')
    if not lo < hi:
        raise SpecError(f'speed_range_kmh: {lo:g} must be below {hi:g}')
    order = raw.get('pade_order', 6)
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 8:
        raise SpecError(f'pade_order: an integer in [1, 8], got {order!r}')
    mesh = raw.get('mesh', 30)
    if isinstance(mesh, bool) or not isinstance(mesh, int) or not 10 <= mesh <= 400:
        raise SpecError(f'mesh: an integer in [10, 400] (collocation intervals), got {mesh!r}')
    rep = _num('report_kmh', raw.get('report_kmh', 350.0), 1.0, 1000.0, 'km/h')
    params = raw.get('params')
    if params is not None:
        if not isinstance(params, str):
            raise SpecError(f'params: a parameter YAML path, got {params!r}')
        params = params if os.path.isabs(params) else os.path.join(base_dir, params)
        if not os.path.isfile(params):
            raise SpecError(f'params: {params}: no such file')
    dec = _deceleration(raw.get('deceleration'), 'deceleration' in compute)
    spec = SweepSpec(model, fx.pop('wear', wear), bogie, tuple(compute), fx, axes, params,
                     (lo, hi), order, mesh, rep, raw, dec)
    _check_params(spec)
    return spec


def _deceleration(d, computed: bool) -> dict:
    """The deceleration run's settings (RUN_DEFAULTS where not given), checked."""
    if d is None:
        return dict(RUN_DEFAULTS)
    if not computed:
        raise SpecError('deceleration: given, but compute does not list deceleration')
    _known_keys(d, DECEL_KEYS, f'deceleration: a mapping {{{", ".join(DECEL_KEYS)}}}',
                'deceleration.')
    out = dict(RUN_DEFAULTS)
    for k, (lo, hi, unit) in DECEL_KEYS.items():
        if k in d:
            out[k] = _num(f'deceleration.{k}', d[k], lo, hi, unit)
    if not out['end_kmh'] < out['start_kmh']:
        raise SpecError(f'deceleration: end_kmh {out["end_kmh"]:g} must be below start_kmh '
                        f'{out["start_kmh"]:g}')
    dur = (out['start_kmh'] - out['end_kmh']) / out['rate_kmh_per_s']
    if dur > DECEL_MAX_S:
        raise SpecError(f'deceleration: {dur:.0f} s of run a point, at most {DECEL_MAX_S:.0f} s '
                        f'(raise rate_kmh_per_s or narrow start_kmh..end_kmh)')
    return out


def _check_params(spec: SweepSpec) -> None:
    """Model parameters (section.key): known keys and valid values, checked once up front."""
    keys = [k for k in [*spec.fixed, *spec.axes] if '.' in k]
    if not keys:
        return
    from hunting_sim.vehicles import load_vehicle_params
    try:
        base = load_vehicle_params(spec.model, spec.params)
        from hunting_sim.params import override_params
        for k in keys:
            values = spec.axes[k] if k in spec.axes else [spec.fixed[k]]
            for v in values:
                override_params(base, {k: v})
    except ParameterError as exc:
        raise SpecError(str(exc)) from None

"""Argument parsing shared by the ``hunting`` subcommands: validated number types, the
vehicle-model options, help formatting (docs: README 'Exit codes', docs/analysis.md).

Every number a user types is checked when it is parsed: finite, inside a stated range, with
the unit in the message (``hunting hopf --tau 5`` -> "--tau: must be a finite number in
[0, 0.2] s ..."). Negative numbers in scientific notation (``--k1 -4e6``) are values, not
options. The model options build the configuration through ``hunting_sim.vehicles`` and refuse
options the configuration would ignore (a delay on the passive bogie, a control signal on HV3).
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from hunting_control.exit_codes import USAGE, epilog
from hunting_sim.checks import number_in
from hunting_sim.params import ParameterError

__all__ = ['ArgumentParser', 'HelpFormatter', 'number', 'integer', 'key_value',
           'add_model_arguments', 'model_from_args', 'configuration_of', 'TERMS', 'TERM_UNITS',
           'TERM_NAMES', 'describe_model', 'speed_range', 'UsageError']

TERMS = ('k1', 'c1', 'k2', 'k3', 'c3')
TERM_UNITS = {'k1': 'N/m', 'c1': 'N s/m', 'k2': 'N/m^2', 'k3': 'N/m^3', 'c3': 'N s^3/m^3'}
TERM_NAMES = {'k1': 'linear stiffness', 'c1': 'linear damping', 'k2': 'quadratic stiffness',
              'k3': 'cubic stiffness', 'c3': 'cubic damping'}
# |gain| beyond these is a typing slip, not an experiment (10x the largest study gain)
GAIN_LIMITS = {'k1': 1e9, 'c1': 1e8, 'k2': 1e12, 'k3': 1e15, 'c3': 1e10}
# the model's validity: creep linear, no aerodynamics; the paper's range is 200-400 km/h
V_MAX_KMH = 1000.0

_NEG_NUMBER = re.compile(r'^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-inf$')


class UsageError(ValueError):
    """Invalid combination of options (exit code USAGE)."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter,
                    argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions and examples as written; '(default: ...)' after every option's help."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with negative numbers in scientific notation read as values (``--k1 -4e6``),
    the project's help formatter and the exit-code table at the end of --help."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault('formatter_class', HelpFormatter)
        kwargs.setdefault('epilog', epilog())
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEG_NUMBER

    def error(self, message):
        # one line naming the input and the rule, the documented exit code; the usage block
        # argparse would print first buries it, --help is one option away
        self.exit(USAGE, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def number(name: str, lo: float = -math.inf, hi: float = math.inf, unit: str = '', *,
           lo_open: bool = False, hi_open: bool = False):
    """argparse type: a finite float in the range (the message names the option and rule)."""
    def parse(text):
        try:
            return number_in(name, text, lo, hi, unit, lo_open=lo_open, hi_open=hi_open)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc).split(': ', 1)[1]) from None
    parse.__name__ = name
    return parse


def integer(name: str, lo: int, hi: int, why: str = ''):
    """argparse type: an integer in [lo, hi] (``why`` explains the bound)."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'must be an integer in [{lo}, {hi}], got '
                                             f'{text!r}') from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f'must be an integer in [{lo}, {hi}]'
                                             f'{" (" + why + ")" if why else ""}, got {v}')
        return v
    parse.__name__ = name
    return parse


def output_directory(name: str = '--out'):
    """argparse type: a directory to write results into, created when it is missing. Refused
    before anything runs (so that a refused run writes nothing): an empty path, or a path
    that is, or lies under, something other than a directory."""
    def parse(text):
        if not text.strip():
            raise argparse.ArgumentTypeError('must be a directory path, got an empty one')
        p = Path(text).expanduser()
        for q in [p, *p.parents]:
            if q.exists():
                if not q.is_dir():
                    what = 'is' if q == p else f'lies under {str(q)!r}, which is'
                    raise argparse.ArgumentTypeError(
                        f'{text!r} {what} a file, not a directory')
                break
        return text
    parse.__name__ = name
    return parse


def key_value(text: str) -> tuple[str, str]:
    """argparse type for ``--set section.key=value``."""
    if '=' not in text or text.startswith('='):
        raise argparse.ArgumentTypeError(f'expected section.key=value (e.g. '
                                         f'primary.k_px=12e6), got {text!r}')
    k, v = text.split('=', 1)
    return k.strip(), v.strip()


# ----------------------------------------------------------------------------- the model
def add_model_arguments(p, speeds=(20.0, 450.0), gains: bool = True) -> None:
    """--model, --params, --set, --wear, --conicity, --wheel/--rail/--gauge-mm/--inclination,
    --bogie, gains, --vmin/--vmax, --json."""
    g = p.add_argument_group('vehicle model')
    g.add_argument('--model', choices=('hv3', 'full'), default='hv3',
                   help='hv3: half vehicle (one bogie, rigid primary suspension); full: car '
                        'body on two bogies, finite primary suspension, four actuators')
    g.add_argument('--params', metavar='FILE', default=None,
                   help="the model's parameter YAML (default: the packaged set, "
                        'data/params-hv3.yaml or data/params-full.yaml)')
    g.add_argument('--set', metavar='KEY=VALUE', action='append', type=key_value, default=[],
                   help='override one parameter, section.key=value in SI units (repeatable), '
                        'e.g. --set primary.k_px=12e6 --set yaw_damper.k_d=8e6')
    g.add_argument('--wear', default=None,
                   help='wear stage of the parameter file: new, mid-worn, end-worn (default: '
                        'end-worn)')
    g.add_argument('--conicity', metavar='CSV', default=None,
                   help='a conicity table instead of --wear: y, lambda_e (instantaneous ratio '
                        'Delta_r/(2y)); y in metres unless --conicity-units mm or a header '
                        'y_mm')
    g.add_argument('--conicity-units', choices=('m', 'mm'), default=None,
                   help='unit of y in the --conicity CSV (default: from its header, else m)')
    g.add_argument('--wheel', metavar='S1002|FILE', default=None,
                   help='wheel profile instead of --wear/--conicity: packaged S1002 or a CSV '
                        '(y_mm,z_mm) / MiniProf file (docs/contact.md); the conicity is '
                        'built from the rigid contact with --rail (not given: S1002)')
    g.add_argument('--rail', metavar='UIC60|FILE', default=None,
                   help='rail profile with --wheel: packaged UIC60 (60E1) or a file (not '
                        'given: UIC60)')
    g.add_argument('--gauge-mm', metavar='MM', default=None,
                   help='track gauge for --wheel/--rail [mm], 1400-1470 (not given: 1435)')
    g.add_argument('--inclination', metavar='1:N', default=None,
                   help="rail inclination for --wheel/--rail: 1:40, 1:20 or 0 (not given: "
                        "1:40)")
    g.add_argument('--bogie', choices=('passive', 'active'), default=None,
                   help='passive: two yaw dampers per side; active: one damper and the '
                        'actuator per side (the default when a gain, --tau, --lag or '
                        '--control-signal is given; else passive)')
    g.add_argument('--control-signal', choices=('own', 'front'), default=None,
                   help="full vehicle: each bogie's actuators use that bogie's frame yaw "
                        "relative to the car body ('own', default) or the front frame's "
                        "('front', the paper's wording)")
    if gains:
        c = p.add_argument_group('control law (active bogie; any real number, negative '
                                 'allowed)')
        for t in TERMS:
            c.add_argument(f'--{t}', default=None, metavar='GAIN',
                           type=number(f'--{t}', -GAIN_LIMITS[t], GAIN_LIMITS[t],
                                       TERM_UNITS[t]),
                           help=f'{TERM_NAMES[t]} gain [{TERM_UNITS[t]}] (not given: 0)')
    s = p.add_argument_group('speed range')
    s.add_argument('--vmin', type=number('--vmin', 1.0, V_MAX_KMH, 'km/h'), default=speeds[0],
                   help='lowest speed [km/h]')
    s.add_argument('--vmax', type=number('--vmax', 1.0, V_MAX_KMH, 'km/h'), default=speeds[1],
                   help='highest speed [km/h]')
    p.add_argument('--json', action='store_true',
                   help='print one JSON object on stdout instead of the text report')


def speed_range(a) -> tuple[float, float]:
    """(v_min, v_max) in m/s; vmin < vmax required."""
    if not a.vmin < a.vmax:
        raise UsageError(f'--vmin {a.vmin:g} km/h must be below --vmax {a.vmax:g} km/h')
    return a.vmin / 3.6, a.vmax / 3.6


def _gains_given(a) -> dict:
    return {t: getattr(a, t) for t in TERMS if getattr(a, t, None) is not None}


def model_from_args(a, actuator_lag: float = 0.0, active_hint: bool = False):
    """The configured model of the parsed options (UsageError / ParameterError on misuse).

    ``active_hint``: an option only the active bogie has was given (e.g. --tau)."""
    from hunting_sim.vehicles import build_vehicle

    gains = _gains_given(a)
    wants_active = bool(gains) or actuator_lag > 0 or active_hint or a.control_signal
    bogie = a.bogie or ('active' if wants_active else 'passive')
    if bogie == 'passive' and wants_active:
        given = [f'--{t}' for t in gains] + (['--lag'] if actuator_lag > 0 else []) + \
            (['--tau'] if active_hint else []) + \
            (['--control-signal'] if a.control_signal else [])
        raise UsageError(f'{", ".join(given)}: the passive bogie has no actuator; drop '
                         f'--bogie passive or the option')
    options = {}
    if a.control_signal:
        if a.model != 'full':
            raise UsageError('--control-signal: only the full vehicle has two bogies to choose '
                             'a signal from (use --model full)')
        options['control_signal'] = a.control_signal
    if a.conicity and a.wear:
        raise UsageError('--wear and --conicity: give one of them')
    profiles = [o for o, v in (('--wheel', a.wheel), ('--rail', a.rail),
                               ('--gauge-mm', a.gauge_mm), ('--inclination', a.inclination))
                if v is not None]
    if profiles and (a.wear or a.conicity):
        raise UsageError(f'{", ".join(profiles)} and {"--wear" if a.wear else "--conicity"}: '
                         'the conicity comes from the profiles or from the other option, give '
                         'one of them')
    if a.conicity_units and not a.conicity:
        raise UsageError('--conicity-units: applies to a --conicity CSV only')
    overrides = dict(a.set)
    conicity = None
    params = None
    if a.conicity:
        from hunting_sim.vehicles import load_vehicle_params, table_conicity
        params = load_vehicle_params(a.model, a.params, overrides)
        conicity = table_conicity(a.conicity, params, units=a.conicity_units)
    elif profiles:
        from hunting_sim.profile_conicity import model_conicity
        from hunting_sim.vehicles import load_vehicle_params
        params = load_vehicle_params(a.model, a.params, overrides)
        conicity = model_conicity(a.wheel or 'S1002', a.rail or 'UIC60',
                                  gauge_mm=a.gauge_mm or 1435.0,
                                  inclination=a.inclination or '1:40',
                                  wheel_radius_mm=params.vehicle.r0 * 1e3,
                                  names=('--wheel', '--rail', '--gauge-mm', '--inclination'))
    return build_vehicle(a.model, params if params is not None else a.params,
                         wear=a.wear or 'end-worn', conicity=conicity, bogie=bogie,
                         gains=gains if bogie == 'active' else None,
                         actuator_lag=actuator_lag,
                         overrides=overrides if params is None else None, **options)


def describe_model(model) -> str:
    """One line: model, bogie, wear, gains (for every text output)."""
    names = {'hv3': 'HV3 half vehicle', 'full': 'full vehicle'}
    bog = ('active bogie (one yaw damper per side replaced by an actuator)'
           if model.active else 'passive bogie (two yaw dampers per side)')
    g = ', '.join(f'{k} = {v:g} {TERM_UNITS[k]}' for k, v in model.gains.as_dict().items()
                  if v) or ('zero gains (idle actuator)' if model.active else '')
    extra = ''.join(f', {k} {v}' for k, v in model.options.items() if model.active)
    return (f'{names[model.name]}, {bog}, wear {model.conicity.name}'
            + (f', {g}' if g else '') + extra)


def configuration_of(model, **extra) -> dict:
    """The configuration as JSON-ready data (every --json output carries it)."""
    return {**model.describe(), **extra}

"""Closed-loop re-run of a recording, offline, no ROS: ``hunting bag resimulate``
(docs/recording.md, 'Resimulation').

``hunting bag replay`` is open loop: the recorded states go out as they were, whatever the
controller under test answers. This closes the loop again without the graph:

* the recording's simulator parameters (``/simulator/parameters``: every parameter, once)
  rebuild the run (:func:`hunting_sim.sim_config.build_setup`: model and parameter file, wear
  or wheel/rail profiles, speed profile, initial displacement, actuator delay, lag and
  saturation, track), and the simulator's own stepping loop (:class:`hunting_sim.sim_loop.
  SimulationLoop`, lockstep, with its fail-safe) runs it with the stroke controller
  (:class:`hunting_control.stroke_controller.StrokeController`) answering every state in the
  same process: the lockstep graph without the middleware;
* without ``-p`` / ``--params-file`` the controller has the recorded gains
  (``/controller/parameters``, every recorded change re-applied before the state it took effect
  at: the rule of ``hunting bag replay``, :func:`hunting_analysis.replay.parameter_schedule`);
  with them, exactly what was given: the what-if (the same run, other gains, the loop closed).

Compared, per seq present in both: every published field (speed; per bogie frame yaw, yaw rate,
frame accelerations at the centre and the sensor, wheelset displacements; car-body
acceleration; per actuator stroke, stroke rate, applied force; the fallback flag): the largest
absolute difference and the first seq where a field parts by more than its tolerance; and the
deceleration-method figures of both runs (:func:`hunting_analysis.deceleration.analyse`).

A reproduction check (exit 3 when it fails) is made only where one is meaningful: a lockstep
recording resimulated with its recorded gains must be reproduced exactly (lockstep = offline bit
for bit, docs/graph.md). A real-time recording (commands late, missed, fallen back) or other gains
give a comparison (exit 0) whose text says which.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import bag as bagmod
from . import exit_codes
from .deceleration import analyse
from .replay import CONTROLLER_PARAMS, parameter_schedule
from .snapshots import snapshots

SIMULATOR_PARAMS = '/simulator/parameters'
KMH = 3.6
# the controller's parameters (hunting_control.controller_node.PARAMETERS) that shape its
# answer; the others (scheduling, state watch, sim time) change nothing offline
GAIN_NAMES = ('k1', 'c1', 'k2', 'k3', 'c3')
LAW_KEYS = GAIN_NAMES + ('mode', 'control_signal', 'force_limit_n')
OTHER_KEYS = ('realtime_priority', 'state_timeout_s', 'use_sim_time')
# the published fields compared: name -> (recorded array key, unit)
FIELDS = {
    'speed': ('speed', 'm/s'),
    'frame_yaw': ('frame_yaw_bogies', 'rad'),
    'frame_yaw_rate': ('frame_yaw_rate_bogies', 'rad/s'),
    'frame_lateral_acc_centre': ('acc_centre_bogies', 'm/s^2'),
    'frame_lateral_acc_sensor': ('acc_sensor_bogies', 'm/s^2'),
    'wheelset_lateral': ('wheelset_lateral', 'm'),
    'carbody_lateral_acc': ('carbody_acc', 'm/s^2'),
    'actuator_stroke': ('stroke', 'm'),
    'actuator_stroke_rate': ('stroke_rate', 'm/s'),
    'actuator_force': ('force', 'N'),
    'fallback': ('fallback', '-'),
}


class ResimulateError(bagmod.BagError):
    """A resimulation that cannot be set up (exit code 2: bad options; 4: the recording lacks
    what rebuilds the run)."""


@dataclass
class Resimulation:
    bag: str
    model: str
    bogie: str
    clock_mode: str              # of the recording
    check: bool                  # a reproduction check (lockstep recording, recorded gains)
    what: str                    # one line: what this run is
    parameters: dict             # the controller's law at the start
    parameter_source: str
    parameter_changes: int
    n_recorded: int
    n_resimulated: int
    n_compared: int
    tolerance: float             # relative, of each field's recorded range
    fields: dict                 # name -> {max_abs_diff, unit, scale, first_seq}
    first_parting: dict | None   # {seq, t_s, field} or None
    recorded: dict               # deceleration figures of the recording
    resimulated: dict            # ... and of the resimulation
    recorded_fallback_share: float
    resimulated_fallback_share: float
    rate_hz: float
    wall_s: float
    steps_per_s: float
    passed: bool
    exit_code: int
    reasons: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    # the resimulated published fields per state (seq order): not in as_dict()
    seq: np.ndarray | None = field(default=None, repr=False)
    histories: dict | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        d = asdict(dataclasses.replace(self, seq=None, histories=None))
        d.pop('seq')
        d.pop('histories')
        return d

    def write_histories(self, path: Path) -> Path:
        """The resimulated states as a Parquet table (one row per seq; SI; per-bogie and
        per-actuator fields as NAME_0, NAME_1, ...), written atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = {'seq': self.seq, 't': self.seq / self.rate_hz}
        for name, v in self.histories.items():
            if v.ndim == 1:
                cols[name] = v
            else:
                for j in range(v.shape[1]):
                    cols[f'{name}_{j}'] = v[:, j]
        t = pa.table(cols).replace_schema_metadata({
            'hunting.bag': self.bag, 'hunting.what': self.what,
            'hunting.units': ', '.join(f'{k} {u}' for k, (_, u) in FIELDS.items())})
        tmp = Path(str(path) + '.tmp')
        pq.write_table(t, tmp)
        tmp.replace(path)
        return path


def _controller(values: dict):
    """A StrokeController from controller parameter values (raises ResimulateError, exit 2)."""
    from hunting_control.control_law import ControlGains
    from hunting_control.stroke_controller import StrokeController

    unknown = sorted(set(values) - set(LAW_KEYS) - set(OTHER_KEYS))
    if unknown:
        raise ResimulateError(f'controller parameter {unknown[0]}: the controller has no such '
                              f'parameter (known: {", ".join(LAW_KEYS + OTHER_KEYS)})',
                              exit_codes.USAGE)
    gains = {}
    for k in GAIN_NAMES:
        v = values.get(k, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ResimulateError(f'controller parameter {k}: must be a finite number (SI), '
                                  f'got {v!r}', exit_codes.USAGE)
        gains[k] = float(v)
    limit = values.get('force_limit_n', 0.0)
    try:
        return StrokeController(ControlGains(**gains), values.get('mode', 'active'),
                                values.get('control_signal', 'own'), limit)
    except ValueError as exc:
        raise ResimulateError(f'controller parameter {exc}', exit_codes.USAGE) from None


class _InProcessController:
    """The transport of ``SimulationLoop`` with the controller in the same process: each state
    is answered when it is published (seq k, the forces of the law in force for k), as the
    controller node answers it; the published states are kept, field by field."""

    def __init__(self, schedule: list[tuple[int, object]]):
        self.schedule = schedule  # [(apply to states with seq > this, controller)], sorted
        self.loop = None
        self.a: dict = {}
        self.k = np.empty(0, dtype=np.int64)
        self.n = 0
        self.lines: list[str] = []
        self._m = None
        self._fallback = False
        self._answer = None

    def attach(self, loop, n_bogies: int, n_ws: int, n_act: int) -> None:
        """Serve ``loop`` (built over this transport) and keep its n_steps + 1 states."""
        self.loop = loop
        n = loop.n_steps + 1
        self.k = np.full(n, -1, dtype=np.int64)
        self.a = {'speed': np.zeros(n), 'carbody_lateral_acc': np.zeros(n),
                  'fallback': np.zeros(n, dtype=bool)}
        for f in ('frame_yaw', 'frame_yaw_rate', 'frame_lateral_acc_centre',
                  'frame_lateral_acc_sensor'):
            self.a[f] = np.zeros((n, n_bogies))
        self.a['wheelset_lateral'] = np.zeros((n, n_ws))
        for f in ('actuator_stroke', 'actuator_stroke_rate', 'actuator_force'):
            self.a[f] = np.zeros((n, n_act))

    def prepare(self, m, fallback: bool) -> None:
        self._m, self._fallback = m, fallback

    def publish(self, k: int) -> None:
        m, i, a = self._m, self.n, self.a
        self.k[i] = k
        a['speed'][i] = m.speed
        a['carbody_lateral_acc'][i] = m.carbody_acc
        a['fallback'][i] = self._fallback
        a['frame_yaw'][i] = m.frame_yaw
        a['frame_yaw_rate'][i] = m.frame_yaw_rate
        a['frame_lateral_acc_centre'][i] = m.frame_acc_centre
        a['frame_lateral_acc_sensor'][i] = m.frame_acc_sensor
        a['wheelset_lateral'][i] = np.ravel(m.wheelset_lateral)
        if a['actuator_stroke'].shape[1]:
            a['actuator_stroke'][i] = m.stroke
            a['actuator_stroke_rate'][i] = m.stroke_rate
            a['actuator_force'][i] = m.actuator_force
        self.n += 1
        if self.loop.n_act and not self.loop.finished:
            ctl = self.schedule[0][1]
            for after, c in self.schedule:
                if k > after:
                    ctl = c
            # as the node: the message's float64 strokes in, a float64 list out; delivered
            # by spin(), which the loop calls once the state counts as published
            self._answer = (k, ctl.compute(m.stroke, m.stroke_rate).tolist())

    def spin(self, timeout: float) -> None:
        if self._answer is not None:
            k, forces = self._answer
            self._answer = None
            self.loop.on_command(k, forces)

    def ok(self) -> bool:
        return True

    def log(self, level: str, text: str) -> None:
        if level in ('warning', 'error'):
            self.lines.append(text)

    def diagnostics(self) -> None:
        return None


def _simulator_config(b, bag: str, notes: list[str]):
    from hunting_sim.sim_config import PARAMETERS, ConfigError, SimConfig

    snaps = snapshots(b, SIMULATOR_PARAMS)
    if not snaps:
        raise ResimulateError(f'{bag}: the recording holds no {SIMULATOR_PARAMS} (recorded '
                              'before the simulator published its configuration): the run '
                              'cannot be rebuilt', exit_codes.NO_RESULT)
    values = dict(snaps[-1].values)
    dropped = sorted(k for k in values if k not in PARAMETERS)
    for k in dropped:
        values.pop(k)
    if dropped:
        notes.append('recorded simulator parameters this version does not have, not used: '
                     + ', '.join(dropped))
    try:
        cfg = SimConfig.from_mapping(values)
    except ConfigError as exc:
        raise ResimulateError(f'{bag}: the recorded simulator configuration does not build '
                              f'here: {exc}', exit_codes.NO_RESULT) from None
    return cfg


def _figures(t, speed, y_lead, acc, fallback, threshold: float) -> dict:
    if len(t) < 2:  # a resimulated run that diverged at once
        return {'critical_speed_kmh': None, 'hunting_frequency_hz': None,
                'convergence_time_s': None, 'acc_band_peak_g': None, 'found': False,
                'notes': [f'{len(t)} state(s): nothing to analyse']}
    a = analyse(t, speed, y_lead, acc, threshold=threshold, fallback=fallback)
    return {'critical_speed_kmh': a.critical_speed_kmh, 'hunting_frequency_hz': a.frequency_hz,
            'convergence_time_s': a.t_decay_s, 'acc_band_peak_g': a.acc_band_peak_g,
            'found': a.found, 'notes': list(a.notes)}


def resimulate(bag: Path | str, *, params_file: str | None = None,
               overrides: dict | None = None, tolerance: float = 0.0,
               threshold: float = 0.5e-3) -> Resimulation:
    """Rebuild and re-run a recording in closed loop (module docstring). ``tolerance``: the
    largest difference that counts as equal, relative to each field's recorded range (0: the
    runs must be identical); ``threshold`` [m] of the deceleration method."""
    from hunting_sim.sim_config import ConfigError
    from hunting_sim.sim_loop import SimulationLoop

    if not (0.0 <= tolerance <= 1.0):
        raise ResimulateError(f'--tolerance: must be >= 0 and <= 1, got {tolerance!r}',
                              exit_codes.USAGE)
    b = bagmod.load(bag, ['/vehicle_state', CONTROLLER_PARAMS, SIMULATOR_PARAMS])
    vs = bagmod.require_vehicle_state(b)
    notes = list(b.notes)
    cfg = _simulator_config(b, str(bag), notes)
    active = cfg.bogie == 'active'
    if not active and (params_file is not None or overrides):
        raise ResimulateError(f'{bag}: the recording is of the passive bogie (no actuators): '
                              '-p/--params-file have nothing to act on', exit_codes.USAGE)
    plan = parameter_schedule(str(bag), snapshots(b, CONTROLLER_PARAMS), int(vs['seq'][0]),
                              params_file, overrides or {}, own_executable=not active)
    if plan.params_file:
        from .processes import node_parameters
        start = {**node_parameters([Path(plan.params_file)], 'controller'), **plan.initial}
    else:
        start = dict(plan.initial)
    law = {k: v for k, v in start.items() if k in LAW_KEYS}
    schedule = [(-1, _controller(start))]
    vals = dict(start)
    for after, changed in plan.changes:
        vals.update(changed)
        schedule.append((after, _controller(vals)))
    recorded_mode = cfg.clock_mode
    # the run as the recording's configuration gives it, in lockstep; an endless recording
    # (duration 0, constant speed) is re-run over the recorded states
    n_rec_last = int(vs['seq'].max())
    run_cfg = dataclasses.replace(cfg, clock_mode='lockstep', report_file='',
                                  realtime_priority=0)
    if cfg.duration_s <= 0.0 and cfg.profile == 'constant':
        run_cfg = dataclasses.replace(run_cfg, duration_s=n_rec_last / cfg.rate_hz)
    tr = _InProcessController(schedule)
    try:  # the simulator's own builder (build_setup) runs here, once
        loop = SimulationLoop(run_cfg, tr)
    except ConfigError as exc:
        raise ResimulateError(f'{bag}: the recorded simulator configuration does not build '
                              f'here: {exc}', exit_codes.NO_RESULT) from None
    n_steps = int(loop.n_steps)
    n_act = int(vs['stroke'].shape[1]) if active else 0
    tr.attach(loop, int(vs['frame_yaw_bogies'].shape[1]), int(vs['wheelset_lateral'].shape[1]),
              n_act)
    loop.wait_commands = loop.n_act > 0
    if loop.n_act != n_act:
        raise ResimulateError(f'{bag}: the recording has {n_act} actuator(s), the rebuilt '
                              f'model {loop.n_act}: not the same vehicle', exit_codes.NO_RESULT)
    t0 = time.perf_counter()
    while loop.step():
        pass
    wall = time.perf_counter() - t0
    sim_seq = tr.k[:tr.n]
    res = {k: v[:tr.n] for k, v in tr.a.items()}
    # the states present in both, by seq
    rec_seq = vs['seq']
    common, ri, si = np.intersect1d(rec_seq, sim_seq, assume_unique=False, return_indices=True)
    fields: dict = {}
    parting = None
    for name, (key, unit) in FIELDS.items():
        r = np.asarray(vs[key], dtype=float)[ri]
        s = np.asarray(res[name], dtype=float)[si]
        if r.ndim == 1:
            r, s = r[:, None], s[:, None]
        if r.shape[1] != s.shape[1] or r.size == 0:
            fields[name] = {'max_abs_diff': None, 'unit': unit, 'scale': None,
                            'first_seq': None}
            continue
        d = np.abs(r - s)
        d[np.isnan(r) & np.isnan(s)] = 0.0
        scale = float(np.nanmax(np.abs(r))) if np.any(np.isfinite(r)) else 0.0
        lim = tolerance * scale
        bad = np.nonzero(np.any(~(d <= lim), axis=1))[0]
        first = int(common[bad[0]]) if bad.size else None
        fields[name] = {'max_abs_diff': float(np.nanmax(d)) if d.size else 0.0, 'unit': unit,
                        'scale': scale, 'first_seq': first}
        if first is not None and (parting is None or first < parting['seq']):
            parting = {'seq': first, 't_s': first / cfg.rate_hz, 'field': name}
    t_sim = sim_seq / cfg.rate_hz
    recorded = _figures(vs['t'], vs['speed'], vs['y_lead'], vs['acc_sensor'], vs['fallback'],
                        threshold)
    resim = _figures(t_sim, res['speed'], res['wheelset_lateral'][:, 0],
                     res['frame_lateral_acc_sensor'][:, 0], res['fallback'], threshold)
    given = params_file is not None or bool(overrides)
    check = recorded_mode == 'lockstep' and not given
    if check:
        what = ('reproduction check: a lockstep recording with its recorded gains must be '
                'reproduced ' + ('exactly' if tolerance == 0 else
                                 f'within {tolerance:g} of each field\'s range'))
    elif given:
        what = ('what-if: the recorded run with the given controller parameters, the loop '
                'closed (not a reproduction check)')
    else:
        what = ('comparison: a real-time recording (commands late, missed or fallen back) '
                'against the same run with every command on time (not a reproduction check)')
    reasons = []
    if check:
        if parting is not None:
            reasons.append(f"the runs part at seq {parting['seq']} "
                           f"(t = {parting['t_s']:.3f} s, {parting['field']})")
        if common.size < rec_seq.size:
            reasons.append(f'{rec_seq.size - common.size} recorded state(s) have no '
                           'resimulated counterpart')
    if common.size < rec_seq.size and not check:
        notes.append(f'{rec_seq.size - common.size} recorded state(s) beyond the resimulated '
                     'run, not compared')
    if tr.lines:
        notes.append(f'the resimulated loop said: {tr.lines[0]}'
                     + (f' (and {len(tr.lines) - 1} more)' if len(tr.lines) > 1 else ''))
    if loop.divergence is not None:
        notes.append(f'the resimulated run stopped: {loop.divergence.status_line()}')
    passed = not reasons
    n_sim = int(tr.n)
    return Resimulation(
        str(bag), cfg.model, cfg.bogie, recorded_mode, check, what, law, plan.source,
        len(plan.changes), int(rec_seq.size), n_sim, int(common.size), float(tolerance),
        fields, parting, recorded, resim, float(np.mean(vs['fallback'])) if rec_seq.size else 0.0,
        float(np.mean(res['fallback'])) if n_sim else 0.0, float(cfg.rate_hz), wall,
        n_steps / wall if wall > 0 else math.inf, passed,
        exit_codes.OK if passed else exit_codes.CHECK_FAILED, reasons, notes, sim_seq, res)


def _f(x, fmt: str, unit: str = '') -> str:
    return '-' if x is None else f'{x:{fmt}}{unit}'


def summary_text(r: Resimulation) -> str:
    """The table of ``hunting bag resimulate`` (speeds in km/h)."""
    lines = [f'bag:         {r.bag}',
             f'run:         {r.model}, {r.bogie} bogie, recorded in {r.clock_mode}; '
             f'{r.n_recorded} states recorded, {r.n_resimulated} resimulated '
             f'({r.steps_per_s:,.0f} steps/s), {r.n_compared} compared',
             f'controller:  {r.parameter_source}'
             + (f': {", ".join(f"{k}={v}" for k, v in r.parameters.items())}'
                if r.parameters else ''),
             f'this is a    {r.what}', '',
             f'{"":22s} {"recorded":>14s} {"resimulated":>14s}']
    rec, res = r.recorded, r.resimulated
    for label, key, fmt, unit in (('critical speed', 'critical_speed_kmh', '.1f', ' km/h'),
                                  ('hunting frequency', 'hunting_frequency_hz', '.2f', ' Hz'),
                                  ('converged at', 'convergence_time_s', '.2f', ' s'),
                                  ('frame acc 0.5-10 Hz', 'acc_band_peak_g', '.3f', ' g')):
        lines.append(f'{label:22s} {_f(rec.get(key), fmt, unit):>14s} '
                     f'{_f(res.get(key), fmt, unit):>14s}')
    lines.append(f'{"fallback share":22s} {100 * r.recorded_fallback_share:>12.2f} % '
                 f'{100 * r.resimulated_fallback_share:>12.2f} %')
    lines.append('')
    lines.append(f'{"field":26s} {"largest difference":>20s}  first seq beyond tolerance')
    for name, d in r.fields.items():
        if d['max_abs_diff'] is None:
            continue
        lines.append(f'{name:26s} {d["max_abs_diff"]:>14.4g} {d["unit"]:5s}  '
                     f'{"-" if d["first_seq"] is None else d["first_seq"]}')
    for who, fig in (('recorded', rec), ('resimulated', res)):
        if fig.get('critical_speed_kmh') is None:
            for n in fig.get('notes', []):
                lines.append(f'note:        {who}: {n}')
    for n in r.notes:
        lines.append(f'note:        {n}')
    if r.check:
        lines.append('PASS: reproduced' + (' exactly' if r.tolerance == 0 else '')
                     if r.passed else 'FAIL: ' + '; '.join(r.reasons))
    return '\n'.join(lines)

"""Replay of a recording into a controller under test, the core (no ROS import): what to play,
which parameters the controller gets, and the comparison of its answers with the recorded ones.

OPEN LOOP by nature: the recorded states are played back as they were; the plant does not
react to the new forces. A controller that would have changed the motion is judged on the
motion the recorded controller produced. Closing the loop again: a new run through the graph
(``make demo``, ``launch_scripts/deceleration.py``) or, offline, ``hunting bag resimulate``
(:mod:`hunting_analysis.resimulate`).

* :func:`plan_from_bag`: the recorded ``/vehicle_state`` messages (their serialized bytes, in
  seq order: the controller receives exactly what the recorded one received), the recorded
  ``/actuator_command`` forces, and the controller's parameter snapshots
  (``/controller/parameters``);
* :func:`parameter_plan`: without ``-p`` / ``--params-file`` the controller under test starts
  with the recorded controller's parameters, and every recorded change is applied again before
  the state it took effect at (so a replay of the same controller reproduces its commands bit
  for bit); with them, exactly what was given (params file, then ``-p``, later wins), no
  recorded change. A recording without parameters is refused (the gains are unknown) unless an
  own ``--executable`` is given, which then gets none;
* :func:`compare`: the answers recorded in the replay's own bag against the recorded ones, per
  seq: per actuator maximum and RMS force difference, answers missing, late, duplicated or of
  the wrong size, the first sample where the two part (a difference above ``tolerance``; with
  tolerance 0 any difference at all), and the gate.

Late: in ``timed`` mode an answer that arrived after the next state was published; in
``lockstep`` one that arrived after the replay stopped waiting for it (``timeout_s``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import bag as bagmod
from . import exit_codes
from .snapshots import Snapshot, snapshots

CONTROLLER_PARAMS = '/controller/parameters'
KMH = 3.6
MODES = ('lockstep', 'timed')


class ReplayError(bagmod.BagError):
    """A replay that cannot be set up as asked (exit code 2 or 3)."""


@dataclass
class ReplayPlan:
    bag: str
    states: list[bytes]          # serialized VehicleState, seq order
    seq: np.ndarray
    stamps: np.ndarray           # header stamps, s
    speed: np.ndarray
    n_actuators: int
    n_bogies: int
    model: str
    definition: str
    recorded_seq: np.ndarray     # first recorded answer per seq
    recorded_force: np.ndarray   # n_recorded x n_actuators
    snapshots: list[Snapshot]
    problems: list[str]
    notes: list[str]


def _first_per_seq(seq: np.ndarray, force: np.ndarray):
    order = np.argsort(seq, kind='stable')
    s, f = seq[order], force[order]
    first = np.unique(s, return_index=True)[1]
    return s[first], f[first]


def plan_from_bag(bag: Path | str) -> ReplayPlan:
    b = bagmod.load(bag, ['/vehicle_state', '/actuator_command', CONTROLLER_PARAMS],
                    keep_raw=True)
    vs = bagmod.require_vehicle_state(b, minimum=1)
    raw_seq = b.topics['/vehicle_state']['seq']
    order = np.argsort(raw_seq, kind='stable')
    raws = b.raw['/vehicle_state']
    cmd = b.actuator_command
    if cmd and 'seq' in cmd:
        rs, rf = _first_per_seq(cmd['seq'], cmd['force'])
    else:
        rs, rf = np.empty(0, np.int64), np.empty((0, vs['force'].shape[1]))
    notes = list(b.notes)
    if not cmd:
        notes.append('the recording holds no /actuator_command: nothing to compare with, only '
                     'the contract (one answer per state, same seq) is checked')
    return ReplayPlan(str(bag), [raws[i] for i in order], vs['seq'], vs['t'], vs['speed'],
                      int(vs['stroke'].shape[1]), int(vs['acc_sensor_bogies'].shape[1]),
                      b.frame_ids.get('/vehicle_state', ''), b.definitions['/vehicle_state'],
                      rs, rf, snapshots(b, CONTROLLER_PARAMS), b.problems(), notes)


@dataclass
class ParameterPlan:
    initial: dict                      # passed at start as -p NAME:=VALUE
    params_file: str | None            # passed at start as --params-file
    changes: list[tuple[int, dict]]    # (apply before the first state with seq > this, values)
    source: str
    shown: dict = field(default_factory=dict)   # what the controller starts with, for the text


def parameter_plan(plan: ReplayPlan, params_file: str | None = None,
                   overrides: dict | None = None, own_executable: bool = False
                   ) -> ParameterPlan:
    """What the controller under test of a replay gets (module docstring)."""
    return parameter_schedule(plan.bag, plan.snapshots, int(plan.seq[0]), params_file,
                              overrides, own_executable)


def parameter_schedule(bag: str, snaps: list[Snapshot], first_seq: int,
                       params_file: str | None = None, overrides: dict | None = None,
                       own_executable: bool = False) -> ParameterPlan:
    """The controller's parameters for a re-run of recording ``bag`` whose first state is
    ``first_seq``: given ones (``params_file``, then ``overrides``), or the recorded snapshots
    ``snaps`` with their changes (replay and resimulation alike)."""
    if params_file is not None or overrides:
        shown: dict = {}
        if params_file is not None:
            from .processes import node_parameters

            if not Path(params_file).is_file():
                raise ReplayError(f'--params-file {params_file}: no such file',
                                  exit_codes.USAGE)
            try:
                shown = node_parameters([Path(params_file)], 'controller')
            except Exception as exc:  # noqa: BLE001 - YAML errors and odd structures alike
                raise ReplayError(f'--params-file {params_file}: not a ROS parameter file '
                                  f'({type(exc).__name__}: {exc})', exit_codes.USAGE) from None
            params_file = str(Path(params_file).resolve())
        given = ', '.join([f'--params-file {params_file}'] * bool(params_file)
                          + [f'-p {k}:={v}' for k, v in (overrides or {}).items()])
        return ParameterPlan(dict(overrides or {}), params_file, [], f'given ({given})',
                             {**shown, **(overrides or {})})
    if not snaps and own_executable:
        return ParameterPlan({}, None, [], f'none: the recording holds no {CONTROLLER_PARAMS} '
                             'and --executable gets no parameters')
    if not snaps:
        raise ReplayError(
            f'{bag}: the recording holds no {CONTROLLER_PARAMS} (recorded before '
            'controllers published parameter snapshots, or by another controller), so the '
            'gains it ran with are unknown: give them with -p NAME:=VALUE or --params-file FILE',
            exit_codes.USAGE)
    initial = dict(snaps[0].values)
    changes: list[tuple[int, dict]] = []
    for s in snaps[1:]:
        if s.last_seq_before < first_seq:
            initial.update(s.values)     # a change before the first state: the start value
        elif s.values != (changes[-1][1] if changes else initial):
            changes.append((s.last_seq_before, s.values))
    first = snaps[0]
    return ParameterPlan(initial, None, changes, shown=dict(initial), source=
                         f'recorded ({CONTROLLER_PARAMS}, node {first.node}'
                         + (f', {len(changes)} change(s) re-applied during the run'
                            if changes else '') + ')')


@dataclass
class ReplayResult:
    bag: str
    replay_bag: str
    mode: str
    tolerance_n: float
    parameters: dict
    parameter_source: str
    controller_command: list[str]
    controller_exit_code: int | None
    controller_died: bool
    n_states: int
    n_actuators: int
    answered: int
    missing: int
    missing_first: list[int]
    late: int
    duplicates: int
    wrong_size: int
    compared: int
    not_in_recording: int
    max_abs_diff_n: list[float]
    rms_diff_n: list[float]
    first_parting: dict | None
    wall_s: float
    states_per_s: float | None
    passed: bool
    exit_code: int
    reasons: list[str]
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def compare(plan: ReplayPlan, replay_bag: Path | str, *, mode: str, tolerance_n: float,
            timeout_s: float, params: ParameterPlan, command: list[str],
            controller_exit_code: int | None, controller_died: bool, wall_s: float
            ) -> ReplayResult:
    """The answers recorded in ``replay_bag`` against the recording's (module docstring)."""
    rb = bagmod.load(replay_bag, ['/vehicle_state', '/actuator_command'])
    pub = rb.vehicle_state
    n = int(plan.seq.size)
    na = plan.n_actuators
    published_seq = pub['seq'] if pub else np.empty(0, np.int64)
    pub_time = dict(zip(published_seq.tolist(), pub['log_time'].tolist(), strict=True)) \
        if pub else {}
    ans = rb.actuator_command
    a_seq = ans['seq'] if ans else np.empty(0, np.int64)
    a_force = ans['force'] if ans else np.empty((0, na))
    a_time = ans['log_time'] if ans else np.empty(0, np.int64)
    uniq, first_idx, counts = np.unique(a_seq, return_index=True, return_counts=True)
    duplicates = int(np.sum(counts - 1))
    first_of = dict(zip(uniq.tolist(), first_idx.tolist(), strict=True))
    pub_list = published_seq.tolist()
    next_pub = dict(zip(pub_list[:-1], pub_list[1:], strict=True))
    missing = [int(s) for s in plan.seq.tolist() if s not in first_of]
    late = 0
    for s, i in first_of.items():
        t_pub = pub_time.get(s)
        if t_pub is None:
            continue
        if mode == 'timed':
            nxt = next_pub.get(s)
            if nxt is not None and a_time[i] > pub_time[nxt]:
                late += 1
        elif (a_time[i] - t_pub) * 1e-9 > timeout_s:
            late += 1
    rec_of = {int(s): k for k, s in enumerate(plan.recorded_seq.tolist())}
    diffs, seqs, wrong, not_rec = [], [], 0, 0
    for s in plan.seq.tolist():
        i = first_of.get(s)
        if i is None:
            continue
        f = a_force[i]
        f = f[~np.isnan(f)] if f.size else f
        if f.size != na:
            wrong += 1
            continue
        k = rec_of.get(s)
        if k is None:
            not_rec += 1
            continue
        diffs.append(f - plan.recorded_force[k][:na])
        seqs.append(s)
    d = np.array(diffs).reshape(len(diffs), na)
    absd = np.abs(d)
    max_abs = [float(np.nanmax(absd[:, j])) if d.shape[0] else 0.0 for j in range(na)]
    rms = [float(np.sqrt(np.nanmean(d[:, j] ** 2))) if d.shape[0] else 0.0 for j in range(na)]
    first = None
    over = np.nonzero(np.any((absd > tolerance_n) | np.isnan(d), axis=1))[0] if d.size else []
    if len(over):
        r = int(over[0])
        s = seqs[r]
        j = int(np.nanargmax(absd[r]))
        i_state = int(np.searchsorted(plan.seq, s))
        k = rec_of[s]
        first = {'seq': s, 't': float(plan.stamps[i_state]),
                 'speed_kmh': float(plan.speed[i_state] * KMH), 'actuator': j,
                 'recorded_n': float(plan.recorded_force[k][j]),
                 'replayed_n': float(plan.recorded_force[k][j] + d[r, j]),
                 'difference_n': float(d[r, j])}
    reasons = []
    if missing:
        reasons.append(f'{len(missing)} state(s) got no answer (first seq {missing[0]})')
    if wrong:
        reasons.append(f'{wrong} answer(s) with a force count other than {na}')
    worst = max(max_abs, default=0.0)
    if worst > tolerance_n or any(math.isnan(x) for x in max_abs):
        reasons.append(f'force difference {worst:.6g} N above the tolerance {tolerance_n:g} N')
    if controller_died:
        reasons.append(f'the controller under test exited (code {controller_exit_code}) '
                       'before the replay ended')
    passed = not reasons
    notes = list(plan.notes) + list(plan.problems)
    if na == 0:
        notes.append('the recorded states have no actuators (passive bogie): the controller '
                     'answers empty commands; only the contract (one answer per state, same '
                     'seq) is checked')
    return ReplayResult(
        plan.bag, str(replay_bag), mode, tolerance_n, {**params.shown}, params.source,
        list(command), controller_exit_code, controller_died, n, na, n - len(missing),
        len(missing), missing[:10], late, duplicates, wrong, len(seqs), not_rec, max_abs, rms,
        first, wall_s, (len(pub_list) / wall_s) if wall_s > 0 else None, passed,
        exit_codes.OK if passed else exit_codes.GATE, reasons, notes)


def summary_text(r: ReplayResult, plan: ReplayPlan) -> str:
    lines = ['replay: OPEN LOOP: the recorded states were played back as they were; the plant '
             'did not react to the new forces (closing the loop again is a new run: make demo, '
             'launch_scripts/deceleration.py)',
             f'recording:   {r.bag} ({r.n_states} states, seq {int(plan.seq[0])}..'
             f'{int(plan.seq[-1])}, {plan.model or "?"}, {plan.n_bogies} bogie(s), '
             f'{r.n_actuators} actuator(s); speed {plan.speed[0] * KMH:.1f} -> '
             f'{plan.speed[-1] * KMH:.1f} km/h)',
             f'controller:  {" ".join(r.controller_command)}',
             f'parameters:  {r.parameter_source}: ' + (', '.join(
                 f'{k} = {v}' for k, v in r.parameters.items()) or 'the controller defaults'),
             f'mode:        {r.mode}, {r.n_states} states in {r.wall_s:.1f} s wall'
             + (f' ({r.states_per_s:.0f} states/s)' if r.states_per_s else ''),
             f'answers:     {r.answered} of {r.n_states} (missing {r.missing}, late {r.late}, '
             f'duplicates {r.duplicates}, wrong size {r.wrong_size}); compared with the '
             f'recording: {r.compared}' + (f', {r.not_in_recording} states had no recorded '
                                           'answer' if r.not_in_recording else '')]
    if r.n_actuators:
        lines.append('force diff:  ' + '; '.join(
            f'actuator {j}: max {m:.6g} N, RMS {s:.6g} N'
            for j, (m, s) in enumerate(zip(r.max_abs_diff_n, r.rms_diff_n, strict=True))))
    fp = r.first_parting
    if not r.n_actuators:
        lines.append('first part:  - (no forces to compare)')
    elif fp is None:
        lines.append('first part:  none' + (' (identical to the bit)' if r.compared and max(
            r.max_abs_diff_n, default=0.0) == 0 else f' above {r.tolerance_n:g} N'))
    else:
        lines.append(f"first part:  seq {fp['seq']} (t = {fp['t']:.3f} s, "
                     f"{fp['speed_kmh']:.1f} km/h): actuator {fp['actuator']} recorded "
                     f"{fp['recorded_n']:.6g} N, replayed {fp['replayed_n']:.6g} N")
    for n in r.notes:
        lines.append(f'note:        {n}')
    lines.append(f'gate:        {"PASS" if r.passed else "FAIL"} (tolerance {r.tolerance_n:g} N)'
                 + ('' if r.passed else ': ' + '; '.join(r.reasons)))
    lines.append(f'new bag:     {r.replay_bag}')
    return '\n'.join(lines)

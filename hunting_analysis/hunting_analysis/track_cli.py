"""``hunting track run``: a deceleration run on irregular track, assessed as a test engineer
would (docs/contact.md section 6, docs/model.md section 1.4).

The offline closed loop (``hunting_sim.closed_loop.simulate_closed_loop``, the same loop the
lockstep graph equals bit for bit) runs the configured vehicle from ``--vmax`` down to
``--vmin`` at ``--rate`` on a track whose lateral alignment comes from the German high-speed
spectrum (seeded) or a measured file; the bogie-frame lateral acceleration at the sensor
against speed is assessed with ``stability_assessment.assess_stability`` (sliding rms in
f0 +- 2 Hz against (12 - m_b/5)/2, six consecutive 0.5-10 Hz peaks of 8 m/s^2) and the
project's 0.8 g alarm (three consecutive 0.5-10 Hz peaks above 0.8 g, as ``hunting bag
analyse``). With an active bogie the passive bogie runs too, on the same track.

**Hunting onset** is the lowest speed whose 10 km/h bin fails a criterion (above it the
vehicle hunts; below it only the track's forced response remains): on a deceleration this is
where the hunting stops, the speed a test engineer reads off the frame-acceleration trace.

    hunting track run                                     # HV3 end-worn, german-low, seed 1
    hunting track run --k1 4e6 --c1 1e5                   # active, and passive beside it
    hunting track run --model full --track german-high --seed 3 --json
    hunting track run --wheel S1002 --rail UIC60 --track my-track.csv --vmax 500
    hunting track run --k1 6e6 --c1 2e5 --k3 1e12 --out out/track   # + track_run.png/.svg
"""

from __future__ import annotations

import sys

import numpy as np

from .cli_args import (
    add_model_arguments,
    describe_model,
    integer,
    model_from_args,
    number,
    output_directory,
)

__all__ = ['register', 'track_deceleration', 'onset_of']

G = 9.80665


def onset_of(assessment) -> float | None:
    """Lowest speed [km/h] (bin's lower edge) of a failing bin, None if every bin passes."""
    bad = [r['speed_lo_kmh'] for r in assessment.per_speed if not r['pass']]
    return min(bad) if bad else None


def track_deceleration(model, track_spec: str = 'german-low', seed: int = 1,
                       v_start_kmh: float = 400.0, v_end_kmh: float = 200.0,
                       rate_kmh_per_s: float = 2.0, y0_mm: float = 0.0,
                       bogie_mass_t: float = 6.2, record_every: int = 2) -> dict:
    """One deceleration on the track: the assessment per speed, the onsets and peaks."""
    from hunting_sim.actuator import ActuatorModel
    from hunting_sim.closed_loop import simulate_closed_loop
    from hunting_sim.signals import bandpass
    from hunting_sim.speed_profile import DecelerationProfile
    from hunting_sim.track_input import TrackInput

    from .bag_assess import mark_alarm
    from .deceleration import _alarm
    from .stability_assessment import assess_stability

    prof = DecelerationProfile(v_start_kmh, rate_kmh_per_s, v_end_kmh)
    t_end = float(prof.knots()[0][-1])
    track = TrackInput.from_spec(track_spec, model, seed=seed,
                                 length_m=TrackInput.run_distance(prof, t_end))
    act = ActuatorModel(F_max=50000.0, n_actuators=model.n_actuators, dt_hint=1e-3) \
        if model.active else None
    res = simulate_closed_loop(model, prof, model.initial_state(y0_mm * 1e-3), t_end,
                               actuator=act, record_every=record_every, track=track)
    acc = res.outputs['frame_acc_sensor']
    a = assess_stability(res.t, res.speed, acc, bogie_mass_t)
    band = bandpass(res.t, acc, 0.5, 10.0)
    settle = res.t > res.t[0] + 2.0  # the zero-phase filter's start transient (1/f_lo)
    assessment = a.as_dict()
    mark_alarm(assessment['per_speed'])
    _, alarm_low = _alarm(res.t[settle], res.speed[settle], band[settle], 0.8 * G, 3)
    series = {'speed_kmh': res.speed[settle] * 3.6, 'acc_band': band[settle]}
    return {'configuration': describe_model(model), 'track': track.describe(),
            '_series': series,
            'onset_kmh': onset_of(a),
            'alarm_0_8g_lowest_kmh': alarm_low,
            'acc_band_peak_g': float(np.max(np.abs(band[settle])) / G),
            'y_lead_max_mm': float(np.max(np.abs(res.outputs['y_lead'])) * 1e3),
            'assessment': assessment, 'profile': repr(prof)}


def _print(run: dict) -> None:
    a = run['assessment']
    o = run['onset_kmh']
    al = run['alarm_0_8g_lowest_kmh']
    print(run['configuration'])
    print(f"  hunting onset: {'none (every speed passes)' if o is None else f'{o:.0f} km/h'}"
          f"; 0.8 g alarm (3 peaks): {'never' if al is None else f'down to {al:.0f} km/h'}; "
          f"band peak {run['acc_band_peak_g']:.2f} g, |y_lead| max {run['y_lead_max_mm']:.1f} mm"
          f"; f0 {a['f0_hz']:.2f} Hz, rms limit {a['rms_limit']:.2f} m/s^2")
    from .bag_assess import speed_table
    for line in speed_table(a['per_speed']):
        print('  ' + line)


def _figure(runs: list, out: str) -> list:
    """Frame acceleration (0.5-10 Hz) and the sliding rms per speed bin against speed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .figures import save

    fig, ax = plt.subplots(len(runs), 1, sharex=True, figsize=(9, 3.2 * len(runs)),
                           squeeze=False)
    for x, r in zip(ax[:, 0], runs, strict=True):
        s = r['_series']
        a = r['assessment']
        x.plot(s['speed_kmh'], s['acc_band'], lw=0.3, color='0.55',
               label='frame acc. at the sensor, 0.5-10 Hz')
        rows = a['per_speed']
        v = [0.5 * (q['speed_lo_kmh'] + q['speed_hi_kmh']) for q in rows]
        x.step(v, [q['rms_max'] for q in rows], where='mid', color='C0', lw=1.5,
               label=f"largest sliding rms, f0 {a['f0_hz']:.1f} +- 2 Hz")
        x.axhline(a['rms_limit'], color='C0', ls='--', lw=0.9,
                  label=f"rms limit {a['rms_limit']:.2f} m/s^2")
        for sgn in (1, -1):
            x.axhline(sgn * 0.8 * G, color='r', ls=':', lw=0.9,
                      label='0.8 g' if sgn > 0 else None)
        if r['onset_kmh'] is not None:
            x.axvline(r['onset_kmh'], color='k', lw=0.9, label=f"onset {r['onset_kmh']:.0f} km/h")
        x.set_ylabel('[m/s^2]')
        x.set_title(r['configuration'], fontsize=8)
        x.legend(loc='upper right', fontsize=7, framealpha=1.0)
    ax[-1, 0].set_xlabel('speed [km/h] (the deceleration runs left to right)')
    ax[-1, 0].invert_xaxis()
    return save(fig, out, 'track_run')


def _cmd_run(a) -> int:
    from hunting_control.control_law import ControlGains
    from hunting_control.exit_codes import OK

    if not a.vmin < a.vmax:
        raise ValueError(f'--vmin {a.vmin:g} km/h must be below --vmax {a.vmax:g} km/h')
    model = model_from_args(a)
    from hunting_sim.track_input import TrackInput
    TrackInput.from_spec(a.track, model, seed=a.seed, length_m=1.0)  # refuse a bad track first
    models = [model]
    if model.active:
        models.insert(0, model.replace(bogie='passive', gains=ControlGains(), actuator_lag=0.0))
    runs = []
    for m in models:
        if not a.json:
            print(f'running {m.bogie} ({(a.vmax - a.vmin) / a.rate:.0f} s of track) ...',
                  file=sys.stderr)
        runs.append(track_deceleration(m, a.track, a.seed, a.vmax, a.vmin, a.rate, a.y0_mm,
                                       a.bogie_mass_t))
    files = _figure(runs, a.out) if a.out else []
    series = [r.pop('_series') for r in runs]
    del series
    if a.json:
        from .analysis_cli import _json  # NaN -> null
        print(_json({'runs': runs, 'files': files}))
        return OK
    t = runs[0]['track']
    print(f"track: {t['source']}, {t['length_m']:.0f} m, alignment {t['rms_mm']:.2f} mm rms; "
          f'deceleration {a.vmax:g} -> {a.vmin:g} km/h at {a.rate:g} km/h/s')
    for r in runs:
        _print(r)
    for f in files:
        print(f'wrote {f}', file=sys.stderr)
    return OK


def register(subparsers) -> None:
    p = subparsers.add_parser('track', help='runs on irregular track: deceleration, stability '
                              'assessment per speed', description=__doc__)
    sub = p.add_subparsers(dest='track_command', metavar='<command>', required=True,
                           parser_class=type(p))
    r = sub.add_parser('run', help='deceleration run on irregular track, frame acceleration '
                       'assessed per speed (passive beside active)', description=__doc__)
    add_model_arguments(r, (200.0, 400.0))
    for act in r._actions:  # the speed range is the deceleration's
        if act.dest == 'vmax':
            act.help = 'start speed of the deceleration [km/h]'
        elif act.dest == 'vmin':
            act.help = 'end speed of the deceleration [km/h]'
    g = r.add_argument_group('track and run')
    g.add_argument('--track', default='german-low', metavar='SPECTRUM|FILE',
                   help='lateral alignment: german-low, german-high (generated, seeded, 1-120 m '
                        'wavelengths) or a CSV distance_m,lateral_mm')
    g.add_argument('--seed', type=integer('--seed', 0, 2 ** 31 - 1), default=1,
                   help='seed of the generated track')
    g.add_argument('--rate', type=number('--rate', 0.1, 50.0, 'km/h/s'), default=2.0,
                   help='deceleration [km/h per s]')
    g.add_argument('--y0-mm', type=number('--y0-mm', 0.0, 8.0, 'mm'), default=0.0,
                   help='initial displacement of the guiding wheelset [mm] (the track '
                        'excites the vehicle anyway)')
    g.add_argument('--out', type=output_directory(), metavar='DIR', default=None,
                   help='write DIR/track_run.png and .svg: frame acceleration and sliding rms '
                        'against speed, limits, onset (default: no figure)')
    g.add_argument('--bogie-mass-t', type=number('--bogie-mass-t', 0.1, 60.0, 't'),
                   default=6.2, help='bogie mass m_b for the rms limit (12 - m_b/5)/2 [t] '
                   '(default: frame 2.4 t + two wheelsets 1.9 t of the packaged parameters)')
    r.set_defaults(func=_cmd_run)

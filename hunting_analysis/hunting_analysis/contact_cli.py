"""``hunting contact``: wheel/rail contact geometry and equivalent conicity from two profiles.

Rigid contact of a wheelset (both wheels, with roll) for every lateral displacement, the rolling
radius difference, EN 15302 equivalent conicity (integration method, Annex B; regression,
Annex C) beside the model's harmonic linearisation, and the model's conicity table
(docs/contact.md). Lengths in mm at this interface; the CSV for the model is in m.

    hunting contact                                   # S1002 on UIC60 1:40, 1435/1360 mm
    hunting contact --wheel worn.csv --rail UIC60 --gauge 1432 --json
    hunting contact --wheel S1002 --rail UIC60 --inclination 1:20 --out out/contact
        # out/contact/conicity.csv is a --conicity table: hunting hopf --conicity ...

Profile files: CSV ``y_mm,z_mm`` or a MiniProf .whl/.ban export, in the conventions of
docs/contact.md section 1 (wheel: y from the tape circle, + field side, z = radius offset;
rail: y from the rail centre line, + field side, z up).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .cli_args import output_directory

_AMPLITUDES_MM = np.arange(1.0, 6.01, 0.5)


def _clean(v):
    return None if v is None or not np.isfinite(v) else float(v)


def _write_tables(out: str, pc, geo, name: str) -> list:
    os.makedirs(out, exist_ok=True)
    files = []
    p = os.path.join(out, 'conicity.csv')
    with open(p, 'w') as fh:
        fh.write(f'# y_m,lambda_e (instantaneous ratio Delta_r/(2y) of {name}; '
                 'hunting ... --conicity this file)\n')
        for u, lam in pc.table:
            fh.write(f'{u:.6g},{lam:.6g}\n')
    files.append(p)
    p = os.path.join(out, 'delta_r.csv')
    with open(p, 'w') as fh:
        fh.write(f'# rigid contact of {name}; y left +, delta_r = r_L - r_R\n')
        fh.write('y_mm,delta_r_mm,roll_rad,gamma_left_rad,gamma_right_rad,'
                 'wheel_y_left_mm,wheel_y_right_mm,rail_y_left_mm,rail_y_right_mm\n')
        cols = (geo.y_mm, geo.delta_r_mm, geo.roll_rad, geo.gamma_left_rad,
                geo.gamma_right_rad, geo.wheel_y_left_mm, geo.wheel_y_right_mm,
                geo.rail_y_left_mm, geo.rail_y_right_mm)
        for row in zip(*cols, strict=True):
            fh.write(','.join(f'{v:.6g}' for v in row) + '\n')
    files.append(p)
    return files


def _cmd(args) -> int:
    from hunting_sim.checks import number_in
    from hunting_sim.contact_geometry import TrackSetup, contact_figure, contact_geometry
    from hunting_sim.en15302 import DeltaR, equivalent_conicity_en15302
    from hunting_sim.equivalent_conicity import equivalent_conicity
    from hunting_sim.params import ParameterError
    from hunting_sim.profile_conicity import profile_conicity
    from hunting_sim.profiles import RAIL, WHEEL, parse_inclination, resolve_profile

    gauge = number_in('--gauge', args.gauge, 900.0, 1700.0, 'mm')
    fb = number_in('--flange-back', args.flange_back, 800.0, 1700.0, 'mm')
    radius = number_in('--wheel-radius', args.wheel_radius, 200.0, 700.0, 'mm')
    max_y = number_in('--max-y', args.max_y, 2.0, 20.0, 'mm')
    try:
        inc = parse_inclination(args.inclination)
    except ParameterError as exc:
        raise ParameterError(f'--{exc}') from None
    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ParameterError(f'--out: {args.out} exists and is not a directory')
    wheel = resolve_profile(args.wheel, WHEEL)
    rail = resolve_profile(args.rail, RAIL)
    setup = TrackSetup(gauge_mm=gauge, inclination=inc, flange_back_mm=fb,
                       wheel_radius_mm=radius)
    geo = contact_geometry(wheel, rail, setup, max_y_mm=max_y)
    pc = profile_conicity(geometry=geo)
    A = _AMPLITUDES_MM[_AMPLITUDES_MM <= max_y - 0.5 + 1e-9]
    en = equivalent_conicity_en15302(DeltaR.from_contact(geo), A * 1e-3, r0_m=radius * 1e-3)
    harm = equivalent_conicity(pc.conicity, A * 1e-3)
    incl = f'1:{1 / inc:.0f}' if inc else 'vertical'
    name = f'{wheel.name} on {rail.name} {incl}, gauge {gauge:g} mm, flange back {fb:g} mm'
    rows = [{'amplitude_mm': float(a), 'en15302': _clean(e), 'en15302_regression': _clean(r),
             'harmonic': _clean(h), 'wavelength_m': _clean(w)}
            for a, e, r, h, w in zip(A, en.tan_gamma_e, en.regression, harm, en.wavelength_m,
                                     strict=True)]
    files = []
    if args.out is not None:
        from .plots import save
        files += _write_tables(args.out, pc, geo, name)
        files += save(contact_figure(geo, wheel, rail), args.out, 'contact')
    if args.json:
        print(json.dumps({
            'name': name, 'wheel': wheel.name, 'rail': rail.name,
            'setup': {'gauge_mm': gauge, 'inclination': inc, 'flange_back_mm': fb,
                      'wheel_radius_mm': radius, 'max_y_mm': max_y},
            'equivalent_conicity': rows,
            'delta_r': geo.as_dict(),
            'model_table': {'u_m': pc.table[:, 0].tolist(), 'lambda_e': pc.table[:, 1].tolist(),
                            'u_max_mm': pc.u_max_mm, 'lambda_0': pc.lambda_0,
                            'even_part_max_mm': pc.even_part_max_mm},
            'flange_contact_mm': geo.flange_contact_mm, 'jumps': geo.jumps, 'files': files}))
        return 0
    print(name)
    print(f'flange contact (contact angle >= {geo.flange_angle_deg:g} deg) at y = '
          + ', '.join(f'{v:+.2f} mm' for v in geo.flange_contact_mm.values() if v is not None)
          if any(v is not None for v in geo.flange_contact_mm.values())
          else f'no flange contact within +-{max_y:g} mm')
    for j in geo.jumps:
        if j['y_from_mm'] >= 0 and j['side'] == 'left':
            print(f"contact jump on the left wheel between y = {j['y_from_mm']:.2f} and "
                  f"{j['y_to_mm']:.2f} mm: wheel y {j['wheel_y_from_mm']:.1f} -> "
                  f"{j['wheel_y_to_mm']:.1f} mm, delta r {j['delta_r_from_mm']:.3f} -> "
                  f"{j['delta_r_to_mm']:.3f} mm")
    print('A [mm]  EN 15302 (B)  regression (C)  harmonic   wavelength [m]')
    for r in rows:
        def f(v):
            return '       -' if v is None else f'{v:8.4f}'
        print(f"{r['amplitude_mm']:5.1f}   {f(r['en15302'])}      {f(r['en15302_regression'])}"
              f"     {f(r['harmonic'])}   {f(r['wavelength_m'])}")
    u = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    u = u[u <= pc.u_max_mm]
    print(f"model table lambda_e(u) (0..{pc.u_max_mm:.2f} mm): "
          + ', '.join(f'{x:g} mm: {v:.4f}' for x, v in zip(u, pc.conicity.lambda_e(u * 1e-3),
                                                          strict=True)))
    for p in files:
        print(f'wrote {p}', file=sys.stderr)
    return 0


# option, default (validated in _cmd, so 'nan' or '1:0' get a one-line message), metavar, help
_OPTIONS = [
    ('--wheel', 'S1002', 'S1002|FILE',
     'wheel profile: packaged S1002 or a CSV/MiniProf file (default S1002)'),
    ('--rail', 'UIC60', 'UIC60|FILE',
     'rail profile: packaged UIC60 (60E1) or a CSV/MiniProf file (default UIC60)'),
    ('--gauge', '1435', 'MM', 'track gauge, 0-14 mm below the running surface [mm] '
     '(default 1435)'),
    ('--inclination', '1:40', '1:N',
     'rail inclination toward the track centre, e.g. 1:40, 1:20 or 0 (default 1:40)'),
    ('--flange-back', '1360', 'MM',
     'wheelset flange back spacing (inner faces) [mm] (default 1360)'),
    ('--wheel-radius', '460', 'MM',
     'rolling radius at the tape circle [mm] (default 460, r0 of params-hv3.yaml)'),
    ('--max-y', '10', 'MM',
     'largest wheelset lateral displacement computed, each side [mm] (default 10)'),
]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        'contact', help='wheel/rail contact geometry and EN 15302 conicity from two profiles',
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for opt, default, metavar, text in _OPTIONS:
        p.add_argument(opt, default=default, metavar=metavar, help=text)
    p.add_argument('--json', action='store_true',
                   help='machine-readable result on stdout (equivalent_conicity, delta_r, '
                        'model_table)')
    p.add_argument('--out', type=output_directory(), metavar='DIR',
                   help='write contact.png/.svg, conicity.csv (y_m, lambda_e for --conicity) and '
                        'delta_r.csv into DIR')
    p.set_defaults(func=_cmd)

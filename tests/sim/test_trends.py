"""Paper trends (model.md section 4) with the default parameter set; each prints its numbers.

Run with ``pytest -s tests/sim/test_trends.py`` to see the tables. V_H: linear critical speed
(model.md section 3) from the eigenvalues of the analytic Jacobian at the centred equilibrium
(tests/sim/_stability.py); f_H = Im(lambda)/(2 pi) there. Gain studies use the active bogie with
the ideal actuator, each term alone, gains from params.study_gains; baseline = the active bogie
with zero gains (one damper per side replaced by an idle actuator).
"""

import numpy as np
import pytest
from _stability import critical_speed

from hunting_control.control_law import ControlGains
from hunting_sim.closed_loop import simulate_closed_loop
from hunting_sim.conicity import Conicity
from hunting_sim.hv3 import HV3Model
from hunting_sim.params import STAGES, load_params
from hunting_sim.signals import dominant_frequency, first_harmonic_amplitude, raw_peak
from hunting_sim.speed_profile import ConstantSpeed
from hunting_sim.units import G

P = load_params()
END = Conicity.from_stage('end-worn', P)


@pytest.fixture(scope='module')
def baseline():
    rows = {}
    for st in STAGES:
        c = Conicity.from_stage(st, P)
        rows[st] = (critical_speed(HV3Model(P, c)), critical_speed(HV3Model(P, c, 'active')))
    print('\nstage      passive V_H [km/h]  f_H [Hz] | active, zero gains V_H [km/h]  f_H [Hz]')
    for st, ((vp, fp), (va, fa)) in rows.items():
        print(f'{st:9s}  {vp:18.1f}  {fp:8.2f} | {va:29.1f}  {fa:8.2f}')
    return rows


@pytest.fixture(scope='module')
def gain_study():
    out = {}
    for term, vals in P.study_gains.items():
        out[term] = [(v, *critical_speed(HV3Model(P, END, 'active', ControlGains(**{term: v}))))
                     for v in vals]
    print('\nend-worn, active bogie, each term alone (ideal actuator)')
    print('term  gain          V_H [km/h]  f_H [Hz]')
    for term, rows in out.items():
        for v, vh, fh in rows:
            print(f'{term:4s}  {v:12.4g}  {vh:10.2f}  {fh:8.3f}')
    return out


@pytest.mark.parametrize('stage', ['new', 'mid-worn'])
def test_passive_new_and_mid_worn_stable_above_400(baseline, stage):
    v_h, _ = baseline[stage][0]
    print(f'\npassive {stage}: V_H = {v_h} km/h (searched up to 1000 km/h)')
    assert v_h > 400.0


def test_passive_end_worn_critical_speed_below_350(baseline):
    v_h, f_h = baseline['end-worn'][0]
    print(f'\npassive end-worn: V_H = {v_h:.1f} km/h, f_H = {f_h:.2f} Hz')
    assert v_h < 350.0


def test_end_worn_limit_cycle_at_350_exceeds_alarm():
    """Simulate 30 s at 350 km/h from y = 3 mm to the steady limit cycle; measure the frame
    lateral acceleration over [25, 29] s (away from the record ends). Asserted: the first-
    harmonic (band-limited) amplitude at the sensor over the leading axle exceeds 0.8 g, and so
    does the raw peak. Steadiness: the first-harmonic amplitude of y_lead changes < 1 % between
    [20, 24] s and [25, 29] s."""
    m = HV3Model(P, END)
    x0 = np.zeros(7)
    x0[0] = 3e-3
    r = simulate_closed_loop(m, ConstantSpeed(350.0), x0, 30.0)
    t, o = r.t, r.outputs
    w1 = (t >= 20.0) & (t < 24.0)
    w2 = (t >= 25.0) & (t < 29.0)
    a1 = first_harmonic_amplitude(t[w1], o['y_lead'][w1])
    a2 = first_harmonic_amplitude(t[w2], o['y_lead'][w2])
    f = dominant_frequency(t[w2], o['y_lead'][w2])
    print(f'\nend-worn passive limit cycle at 350 km/h: f = {f:.2f} Hz, y_lead amplitude '
          f'{a2 * 1e3:.2f} mm (previous window {a1 * 1e3:.2f} mm), y_trail peak '
          f'{raw_peak(t[w2], o["y_trail"][w2]) * 1e3:.2f} mm, peak flange force lead/trail '
          f'{raw_peak(t[w2], o["flange_force_lead"][w2]) / 1e3:.1f} / '
          f'{raw_peak(t[w2], o["flange_force_trail"][w2]) / 1e3:.1f} kN')
    vals = {}
    for key in ('frame_acc_sensor', 'frame_acc_centre'):
        h1 = first_harmonic_amplitude(t[w2], o[key][w2], f) / G
        pk = raw_peak(t[w2], o[key][w2]) / G
        vals[key] = (h1, pk)
        print(f'  {key:17s}: first harmonic {h1:.2f} g, raw peak {pk:.2f} g (alarm 0.8 g)')
    assert abs(a2 / a1 - 1.0) < 0.01
    h1, pk = vals['frame_acc_sensor']
    assert h1 > 0.8 and pk > 0.8


def test_k1_and_c1_raise_critical_speed(gain_study):
    for term in ('k1', 'c1'):
        vh = [row[1] for row in gain_study[term]]
        print(f'\n{term}: V_H = {np.round(vh, 1)} km/h')
        assert np.all(np.diff(vh) > 0.0), term


def test_stiffness_raises_and_damping_lowers_frequency(gain_study):
    fk = [row[2] for row in gain_study['k1']]
    fc = [row[2] for row in gain_study['c1']]
    print(f'\nk1: f_H = {np.round(fk, 3)} Hz\nc1: f_H = {np.round(fc, 3)} Hz')
    assert np.all(np.diff(fk) > 0.0)
    assert np.all(np.diff(fc) < 0.0)


@pytest.mark.parametrize('term', ['k2', 'k3', 'c3'])
def test_nonlinear_terms_leave_vh_and_frequency_unchanged(gain_study, term):
    v0, f0 = gain_study[term][0][1:]
    for v, vh, fh in gain_study[term]:
        assert vh == pytest.approx(v0, abs=1e-6) and fh == pytest.approx(f0, abs=1e-9), v
    print(f'\n{term}: V_H = {v0:.2f} km/h, f_H = {f0:.3f} Hz for every gain')


@pytest.fixture(scope='module')
def cycles_260():
    """Brute-force limit cycles of the active end-worn bogie at 260 km/h (above its zero-gain
    V_H ~ 192 km/h): 30 s from y = 3 mm, measured over [24, 29] s (first harmonic)."""
    x0 = np.zeros(7)
    x0[0] = 3e-3
    cases = {'none': ControlGains()}
    for term in ('k1', 'c1', 'k3', 'c3'):
        for v in P.study_gains[term][1:]:
            cases[f'{term}={v:g}'] = ControlGains(**{term: v})
    out = {}
    for name, g in cases.items():
        r = simulate_closed_loop(HV3Model(P, END, 'active', g), ConstantSpeed(260.0), x0, 30.0,
                                 record_every=2)
        t, o = r.t, r.outputs
        w = (t >= 24.0) & (t < 29.0)
        f = dominant_frequency(t[w], o['y_lead'][w])
        out[name] = {'A': first_harmonic_amplitude(t[w], o['y_lead'][w], f), 'f': f,
                     'acc': first_harmonic_amplitude(t[w], o['frame_acc_sensor'][w], f) / G,
                     'F': raw_peak(t[w], o['control_force'][w])}
    print('\nactive end-worn bogie at 260 km/h, steady cycle (first harmonic)')
    print('gains             y_lead [mm]  f [Hz]  frame acc [g]  peak control force [kN]')
    for name, d in out.items():
        print(f'{name:16s}  {d["A"] * 1e3:11.2f}  {d["f"]:6.2f}  {d["acc"]:13.2f}  '
              f'{d["F"] / 1e3:10.1f}')
    return out


def _series(cyc, term, key):
    return [cyc['none'][key]] + [cyc[f'{term}={v:g}'][key] for v in P.study_gains[term][1:]]


def test_damping_lowers_cycle_amplitude_and_acceleration(cycles_260):
    """model.md 4.4: damping lowers the limit-cycle amplitude and frame acceleration."""
    assert np.all(np.diff(_series(cycles_260, 'c1', 'A')) < 0.0)
    assert np.all(np.diff(_series(cycles_260, 'c1', 'acc')) < 0.0)


def test_cubic_stiffness_strongly_reduces_amplitude(cycles_260):
    """model.md 4.6: cubic stiffness reduces amplitude and frame acceleration strongly."""
    A = _series(cycles_260, 'k3', 'A')
    acc = _series(cycles_260, 'k3', 'acc')
    assert np.all(np.diff(A) < 0.0) and A[-1] < 0.5 * A[0]
    assert np.all(np.diff(acc) < 0.0) and acc[-1] < 0.5 * acc[0]


def test_cubic_damping_lowers_frequency_not_amplitude(cycles_260):
    """model.md 4.7: cubic damping: amplitude nearly unchanged, frequency reduced, control force
    greatly increased, frame acceleration reduced."""
    A = _series(cycles_260, 'c3', 'A')
    assert max(abs(a / A[0] - 1.0) for a in A) < 0.1
    assert np.all(np.diff(_series(cycles_260, 'c3', 'f')) < 0.0)
    assert np.all(np.diff(_series(cycles_260, 'c3', 'F')) > 0.0)
    assert np.all(np.diff(_series(cycles_260, 'c3', 'acc')) < 0.0)


def test_deceleration_method_active_beats_passive():
    """model.md 4.8 direction (HV3, not the full vehicle): deceleration runs from 400 km/h,
    y_lead = 3 mm, 1 km/h/s; the active bogie with k1 + c1 + k3 (the paper's full-vehicle law)
    keeps stable to a higher speed than the passive bogie, at a lower hunting frequency."""
    from hunting_sim.closed_loop import deceleration_run
    dp = deceleration_run(HV3Model(P, END))
    da = deceleration_run(HV3Model(P, END, 'active', ControlGains(k1=6e6, c1=1e5, k3=1e12)))
    print(f'\ndeceleration method, end-worn: passive {dp.critical_speed_kmh:.1f} km/h at '
          f'{dp.frequency_hz:.2f} Hz -> active (k1=6e6, c1=1e5, k3=1e12) '
          f'{da.critical_speed_kmh:.1f} km/h at {da.frequency_hz:.2f} Hz')
    assert dp.found and da.found
    assert da.critical_speed_kmh > dp.critical_speed_kmh
    assert da.frequency_hz < dp.frequency_hz

"""Deceleration method on recorded time histories (model.md section 3): critical speed, hunting
frequency, frame acceleration and the 0.8 g hunting alarm.

The detection criterion is the one of ``hunting_sim.closed_loop.deceleration_run`` (the offline
run), applied here to arrays, so a recorded lockstep run and the offline simulation of the same
configuration are judged identically:

* critical speed: the speed at the last time |y_lead| >= ``threshold`` (default 0.5 mm), provided
  the motion stays below it for the rest of the run and the run lasts at least ``settle_s``
  (1 s) after that time ("decays for good"); otherwise not found (still hunting at the end, or
  never hunting);
* hunting frequency: upward zero crossings of y_lead over the ``window_s`` (3 s) before the
  decay (``hunting_sim.signals.dominant_frequency``), cross-checked by the spectral peak of the
  same window (Hann window, zero-padded FFT);
* frame lateral acceleration at the sensor: raw peak and the 0.5-10 Hz band-limited peak
  (``hunting_sim.signals.bandpass``, zero phase; its first and last 1/f_lo = 2 s, where the
  filter rings, are left out of peak and alarm); the alarm is ``alarm_peaks`` (3) consecutive
  band-limited peaks above 0.8 g; reported with the lowest speed at which it still held;
* decay: the time the y_lead envelope takes from half the hunting amplitude (median envelope of
  the window) down to the threshold (shorter = faster decay), and the decay time constant tau:
  a least-squares fit of log |y_lead| at its peaks against time, from the last peak above half
  the hunting amplitude to ``settle_s`` after the decay (an exponential decay A exp(-t/tau)
  gives tau exactly; tests: within 5 %); neither when half the amplitude is below the
  threshold.

``threshold`` is checked: finite, > 0 and at most ``MAX_THRESHOLD`` (10 mm: the flange clearance
is 8 mm, a wheelset never goes much further, so a larger threshold could never be reached).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks

from hunting_sim.signals import bandpass, dominant_frequency

G = 9.80665
KMH = 3.6

__all__ = ['DecelerationAnalysis', 'MAX_THRESHOLD', 'RUN_DEFAULTS', 'analyse', 'analyse_bag',
           'decay_time_constant', 'envelope', 'validate_threshold']

MAX_THRESHOLD = 10e-3  # m
# The deceleration run of the studies and of a sweep's compute deceleration (docs/model.md
# section 3): from start_kmh down to end_kmh at rate_kmh_per_s, the guiding wheelset y0_mm out.
RUN_DEFAULTS = {'start_kmh': 400.0, 'rate_kmh_per_s': 2.5, 'end_kmh': 240.0, 'y0_mm': 3.0}


@dataclass
class DecelerationAnalysis:
    found: bool
    critical_speed_kmh: float | None
    t_decay_s: float | None
    frequency_hz: float | None            # zero crossings of y_lead before the decay
    frequency_spectral_hz: float | None   # spectral peak, same window
    hunting_amplitude_mm: float | None    # median |y_lead| envelope in the window
    decay_duration_s: float | None        # half amplitude -> threshold
    acc_raw_peak_g: float
    acc_band_peak_g: float
    alarm: bool
    alarm_lowest_speed_kmh: float | None
    speed_start_kmh: float
    speed_end_kmh: float
    duration_s: float
    n_samples: int
    criterion: str
    fallback_share: float = 0.0
    notes: list[str] = field(default_factory=list)
    decay_time_constant_s: float | None = None  # tau of the exponential decay of y_lead
    threshold_mm: float = 0.5

    def as_dict(self) -> dict:
        return asdict(self)


def envelope(t: np.ndarray, x: np.ndarray, window_s: float = 0.25) -> np.ndarray:
    """Running max of |x| over a centred window (robust amplitude envelope of an oscillation)."""
    from scipy.ndimage import maximum_filter1d

    if x.size == 0:
        return x
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    n = max(1, int(round(window_s / dt)))
    return maximum_filter1d(np.abs(x), size=n, mode='nearest')


def _spectral_peak(t: np.ndarray, x: np.ndarray, f_lo: float = 0.5, f_hi: float = 20.0):
    if t.size < 16:
        return None
    dt = float(np.median(np.diff(t)))
    xw = (x - np.mean(x)) * np.hanning(x.size)
    n = 1 << int(math.ceil(math.log2(x.size * 8)))
    spec = np.abs(np.fft.rfft(xw, n))
    f = np.fft.rfftfreq(n, dt)
    sel = (f >= f_lo) & (f <= f_hi)
    if not np.any(sel):
        return None
    return float(f[sel][np.argmax(spec[sel])])


def validate_threshold(threshold: float) -> float:
    """The decay threshold [m] if usable, else ValueError naming the rule."""
    try:
        x = float(threshold)
    except (TypeError, ValueError):
        raise ValueError(f'threshold: must be a number in mm, got {threshold!r}') from None
    if not math.isfinite(x) or x <= 0 or x > MAX_THRESHOLD:
        raise ValueError(f'threshold: must be finite, > 0 and <= {MAX_THRESHOLD * 1e3:g} mm '
                         f'(the flange clearance is 8 mm), got {x * 1e3:g} mm')
    return x


def decay_time_constant(t, y, t_from: float, t_to: float, f_hint: float | None = None):
    """tau [s] of |y| ~ A exp(-t/tau) fitted (least squares on log) to the peaks of |y| in
    [t_from, t_to]; None with fewer than three peaks or no decay."""
    t = np.asarray(t, dtype=float)
    sel = (t >= t_from) & (t <= t_to)
    ts, ys = t[sel], np.abs(np.asarray(y, dtype=float)[sel])
    if ts.size < 8:
        return None
    dt = float(np.median(np.diff(ts)))
    f = f_hint if f_hint and f_hint > 0 else 5.0
    # peaks of |y| come every half period 1 / (2 f): ask for 0.6 of that between peaks
    pk, _ = find_peaks(ys, distance=max(1, int(0.3 / f / dt)))
    pk = pk[ys[pk] > 0]
    if pk.size < 3:
        return None
    slope = float(np.polyfit(ts[pk], np.log(ys[pk]), 1)[0])
    return -1.0 / slope if slope < 0 else None


def _alarm(t, speed, acc_band, limit, n_peaks, f_max=10.0):
    """(alarm?, lowest speed where n consecutive band-limited peaks exceeded the limit)."""
    if acc_band.size < 3:
        return False, None
    dt = float(np.median(np.diff(t)))
    peaks, _ = find_peaks(np.abs(acc_band), distance=max(1, int(0.5 / f_max / dt)))
    if peaks.size < n_peaks:
        return False, None
    over = np.abs(acc_band[peaks]) > limit
    lowest = None
    run = 0
    for j, flag in enumerate(over):
        run = run + 1 if flag else 0
        if run >= n_peaks:
            v = float(speed[peaks[j]] * KMH)
            lowest = v if lowest is None else min(lowest, v)
    return lowest is not None, lowest


def analyse(t, speed, y_lead, acc_sensor=None, *, threshold: float = 0.5e-3,
            window_s: float = 3.0, settle_s: float = 1.0, alarm_g: float = 0.8,
            alarm_peaks: int = 3, band=(0.5, 10.0), fallback=None) -> DecelerationAnalysis:
    """Deceleration-method figures from time histories (SI: s, m/s, m, m/s^2)."""
    threshold = validate_threshold(threshold)
    t = np.asarray(t, dtype=float)
    v = np.asarray(speed, dtype=float)
    y = np.asarray(y_lead, dtype=float)
    if not (t.size == v.size == y.size) or t.size < 2:
        raise ValueError('t, speed and y_lead must have the same length >= 2')
    crit = (f'last time |y_lead| >= {threshold * 1e3:g} mm with the motion below it for the '
            f'rest of the run (>= {settle_s:g} s); frequency from the {window_s:g} s before')
    notes: list[str] = []
    above = np.nonzero(np.abs(y) >= threshold)[0]
    found, v_crit, t_dec, freq, fspec, amp, decay = False, None, None, None, None, None, None
    tau = None
    if above.size == 0:
        notes.append(f'|y_lead| never reached the threshold ({threshold * 1e3:g} mm): no '
                     'hunting by the displacement criterion')
    else:
        i = int(above[-1])
        if t[-1] - t[i] < settle_s:
            notes.append('still hunting at the end of the run: critical speed below its end '
                         'speed')
            sel = t >= t[-1] - window_s
        else:
            found = True
            t_dec = float(t[i])
            v_crit = float(v[i] * KMH)
            sel = (t >= t_dec - window_s) & (t <= t_dec)
        ts, ys = t[sel], y[sel]
        f0 = dominant_frequency(ts, ys)
        freq = None if math.isnan(f0) else float(f0)
        fspec = _spectral_peak(ts, ys)
        env = envelope(t, y)
        amp = float(np.median(env[sel]) * 1e3)
        if found:
            half = 0.5 * amp * 1e-3
            j = np.nonzero((env >= half) & (t <= t_dec))[0]
            if j.size and half > threshold:
                decay = float(t_dec - t[j[-1]])
                # the decay from half the amplitude on: only where that segment exists (a
                # hunting amplitude below twice the threshold has none to fit)
                tau = decay_time_constant(t, y, float(t[j[-1]]), t_dec + settle_s, freq)
    if acc_sensor is not None:
        a = np.asarray(acc_sensor, dtype=float)
        a_band = bandpass(t, a, band[0], band[1]) if a.size > 30 else a
        # the zero-phase filter rings for ~1/f_lo at both ends of the record: leave that out
        edge = 1.0 / band[0]
        inner = (t >= t[0] + edge) & (t <= t[-1] - edge)
        if np.count_nonzero(inner) < 0.5 * t.size:
            inner = np.ones(t.size, dtype=bool)
            notes.append('record too short to leave out the band-pass filter edges')
        raw_peak = float(np.max(np.abs(a)) / G)
        band_peak = float(np.max(np.abs(a_band[inner])) / G)
        alarm, alarm_v = _alarm(t[inner], v[inner], a_band[inner], alarm_g * G, alarm_peaks,
                                band[1])
    else:
        raw_peak = band_peak = float('nan')
        alarm, alarm_v = False, None
    fb = float(np.mean(np.asarray(fallback, dtype=float))) if fallback is not None and \
        len(fallback) else 0.0
    if fb > 0:
        notes.append(f'fail-safe fallback active during {100 * fb:.2f} % of the samples')
    if alarm and above.size == 0:
        notes.append(f'the frame acceleration alarm ({alarm_g:g} g) fired although |y_lead| '
                     'stayed below the threshold: hunting by the acceleration criterion; the '
                     'threshold may be too high for this run')
    return DecelerationAnalysis(found, v_crit, t_dec, freq, fspec, amp, decay, raw_peak,
                                band_peak, alarm, alarm_v, float(v[0] * KMH),
                                float(v[-1] * KMH), float(t[-1] - t[0]), int(t.size), crit,
                                fb, notes, tau, threshold * 1e3)


def analyse_bag(bag: Path | str, **kw) -> tuple[DecelerationAnalysis, dict]:
    """Load a recorded run (``hunting_analysis.bag.load``) and analyse its vehicle_state.

    Time is the header stamp (simulation time), so the result does not depend on how fast the
    lockstep loop ran. Returns the analysis and a small dict about the bag (counts, seq check).
    """
    from . import bag as bagmod

    b = kw.pop('loaded', None) or bagmod.load(bag, ['/vehicle_state', '/actuator_command'])
    vs = bagmod.require_vehicle_state(b)
    seq = vs['seq']
    res = analyse(vs['t'], vs['speed'], vs['y_lead'], vs['acc_sensor'],
                  fallback=vs['fallback'], **kw)
    gaps = int(np.count_nonzero(np.diff(seq) != 1))
    if gaps:
        res.notes.append(f'{gaps} discontinuities in vehicle_state seq')
    for p in b.problems():
        res.notes.append(p)
    meta = {'bag': str(bag), 'counts': b.counts, 'complete': b.complete,
            'problems': b.problems(), 'notes': list(b.notes),
            'seq_first': int(seq[0]), 'seq_last': int(seq[-1]), 'seq_discontinuities': gaps}
    return res, meta

"""Small signal measures for time histories: frequency, amplitudes, band-limited peaks.

model.md section 1/3: report frame acceleration band-limited (first harmonic, or filtered
0.5-10 Hz) beside the raw peak, since raw peaks on a flange-limited cycle are dominated by the
flange impacts.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt, sosfreqz

__all__ = ['dominant_frequency', 'first_harmonic_amplitude', 'bandpass', 'bandpass_gain',
           'band_limited_peak', 'periodic_band_limited_peak', 'raw_peak']


def dominant_frequency(t, x) -> float:
    """Mean frequency [Hz] from the upward zero crossings (linearly interpolated) of x - mean."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float) - np.mean(x)
    i = np.nonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))[0]
    if i.size < 2:
        return float('nan')
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return float((i.size - 1) / (tc[-1] - tc[0]))


def first_harmonic_amplitude(t, x, f: float | None = None) -> float:
    """Amplitude of the least-squares fit a cos(2 pi f t) + b sin(2 pi f t) + c (f default:
    ``dominant_frequency``). Use on a whole number of periods of a steady cycle."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    f = dominant_frequency(t, x) if f is None else f
    w = 2.0 * np.pi * f
    A = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


def _bandpass_sos(fs: float, f_lo: float, f_hi: float, order: int) -> np.ndarray:
    return butter(order, [f_lo, f_hi], btype='bandpass', fs=fs, output='sos')


def bandpass(t, x, f_lo: float = 0.5, f_hi: float = 10.0, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass (railway practice: 0.5-10 Hz for the hunting alarm)."""
    t = np.asarray(t, dtype=float)
    fs = 1.0 / float(np.median(np.diff(t)))
    return sosfiltfilt(_bandpass_sos(fs, f_lo, f_hi, order), np.asarray(x, dtype=float))


def bandpass_gain(freqs, fs: float, f_lo: float = 0.5, f_hi: float = 10.0, order: int = 4
                  ) -> np.ndarray:
    """Steady-state gain of ``bandpass`` at the frequencies ``freqs`` [Hz]: forward-backward
    filtering squares the magnitude and cancels the phase, so the gain is |H(f)|^2."""
    _, h = sosfreqz(_bandpass_sos(fs, f_lo, f_hi, order), worN=np.asarray(freqs, float), fs=fs)
    return np.abs(h) ** 2


def periodic_band_limited_peak(x, period: float, f_lo: float = 0.5, f_hi: float = 10.0,
                               order: int = 4) -> float:
    """Peak of ``bandpass`` applied in steady state to the periodic signal whose one period is
    sampled uniformly in ``x`` (no end point): each Fourier harmonic is scaled by the filter's
    zero-phase gain, so the value equals what the time-domain filter gives on a long record of
    the same cycle. A hunting frequency near or above f_hi is attenuated as the filter does
    (a sharp spectral cut would drop it to zero)."""
    x = np.asarray(x, dtype=float)
    n = x.size
    c = np.fft.rfft(x)
    freqs = np.arange(c.size) / period
    return float(np.max(np.abs(np.fft.irfft(c * bandpass_gain(freqs, n / period, f_lo, f_hi,
                                                              order), n))))


def band_limited_peak(t, x, f_lo: float = 0.5, f_hi: float = 10.0, t_from: float | None = None
                      ) -> float:
    """max |bandpass(x)| over t >= t_from (the filter runs over the whole record first)."""
    y = bandpass(t, x, f_lo, f_hi)
    t = np.asarray(t)
    sel = slice(None) if t_from is None else (t >= t_from)
    return float(np.max(np.abs(y[sel])))


def raw_peak(t, x, t_from: float | None = None) -> float:
    t = np.asarray(t)
    x = np.asarray(x)
    sel = slice(None) if t_from is None else (t >= t_from)
    return float(np.max(np.abs(x[sel])))

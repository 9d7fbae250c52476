"""The steady-state band-limited peak of one period equals the time-domain alarm filter."""

import numpy as np
import pytest

from hunting_sim.signals import bandpass, periodic_band_limited_peak


@pytest.mark.parametrize("f0", [3.0, 8.2, 10.03, 12.0])
def test_periodic_peak_equals_filtering_a_long_record(f0):
    # A flange-like periodic signal: a fundamental with strong odd harmonics.
    fs, T = 2000.0, 1.0 / f0
    # 30 s: the 0.5 Hz edge rings for seconds after the record's ends.
    t = np.arange(0.0, 30.0, 1.0 / fs)
    x = np.sin(2 * np.pi * f0 * t) + 0.3 * np.sin(6 * np.pi * f0 * t + 0.4)
    y = bandpass(t, x)
    mid = (t > 10.0) & (t < 20.0)  # far from both ends of the forward-backward pass
    n = 400
    tp = np.arange(n) * T / n
    xp = np.sin(2 * np.pi * f0 * tp) + 0.3 * np.sin(6 * np.pi * f0 * tp + 0.4)
    assert periodic_band_limited_peak(xp, T) == pytest.approx(np.max(np.abs(y[mid])), rel=5e-3)


def test_cutoff_attenuates_instead_of_dropping():
    T = 1.0 / 10.03
    xp = np.sin(2 * np.pi * np.arange(400) / 400)
    peak = periodic_band_limited_peak(xp, T)
    assert 0.3 < peak < 0.7  # |H|^2 ~ 0.5 at the cut-off, not the 0 of a spectral cut

"""Unit conversions used at the user interface (model.md: SI inside, km/h only at interfaces)."""

from __future__ import annotations

KMH_PER_MS = 3.6
G = 9.80665  # m/s^2, standard gravity (the 0.8 g hunting alarm of model.md section 3)


def kmh_to_ms(v_kmh):
    """Speed in km/h -> m/s (works on floats and numpy arrays)."""
    return v_kmh / KMH_PER_MS


def ms_to_kmh(v_ms):
    """Speed in m/s -> km/h (works on floats and numpy arrays)."""
    return v_ms * KMH_PER_MS

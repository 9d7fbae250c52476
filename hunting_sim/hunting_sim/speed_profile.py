"""Speed profiles V(t) for closed-loop runs (architecture.md 'Speed profiles'; model.md s. 3).

Every profile is piecewise linear in time and held constant outside its knots, so the numba
integrators can evaluate V at the RK4 stage times with ``np.interp`` on ``knots()`` (t [s],
V [m/s]). Constructors take km/h (interface unit); ``speed(t)`` returns m/s.
"""

from __future__ import annotations

import math

import numpy as np

from .units import kmh_to_ms

__all__ = ['SpeedProfile', 'ConstantSpeed', 'RampSpeed', 'DecelerationProfile', 'TabulatedSpeed']


def _pos_kmh(name, v):
    v = float(v)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f'{name}: speed must be finite and > 0 km/h, got {v!r}')
    return v


class SpeedProfile:
    """Base: piecewise-linear V(t) through ``knots()``, constant before the first and after the
    last knot."""

    _t: np.ndarray
    _v: np.ndarray

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """(t [s], V [m/s]) knots, t strictly increasing."""
        return self._t, self._v

    def speed(self, t):
        """V(t) in m/s (vectorised)."""
        out = np.interp(np.asarray(t, dtype=float), self._t, self._v)
        return float(out) if np.ndim(out) == 0 else out

    def time_at_speed(self, v_ms: float) -> float | None:
        """First time the profile passes v_ms (None if never)."""
        for i in range(len(self._t) - 1):
            v0, v1 = self._v[i], self._v[i + 1]
            if (v0 - v_ms) * (v1 - v_ms) <= 0.0 and v0 != v1:
                return float(self._t[i] + (v_ms - v0) / (v1 - v0) * (self._t[i + 1] - self._t[i]))
            if v0 == v_ms:
                return float(self._t[i])
        return None


class ConstantSpeed(SpeedProfile):
    """V(t) = v_kmh / 3.6."""

    def __init__(self, v_kmh: float):
        self.v_kmh = _pos_kmh('v_kmh', v_kmh)
        v = kmh_to_ms(self.v_kmh)
        self._t = np.array([0.0, 1.0])
        self._v = np.array([v, v])

    def __repr__(self):
        return f'ConstantSpeed({self.v_kmh:g} km/h)'


class RampSpeed(SpeedProfile):
    """v0 until t_start, linear to v1 over ``duration`` seconds, then v1."""

    def __init__(self, v0_kmh: float, v1_kmh: float, duration: float, t_start: float = 0.0):
        self.v0_kmh = _pos_kmh('v0_kmh', v0_kmh)
        self.v1_kmh = _pos_kmh('v1_kmh', v1_kmh)
        duration = float(duration)
        if not math.isfinite(duration) or duration <= 0.0:
            raise ValueError(f'duration: must be finite and > 0 s, got {duration!r}')
        t_start = float(t_start)
        if not math.isfinite(t_start) or t_start < 0.0:
            raise ValueError(f't_start: must be finite and >= 0 s, got {t_start!r}')
        self.duration, self.t_start = duration, t_start
        self._t = np.array([t_start, t_start + duration])
        self._v = np.array([kmh_to_ms(self.v0_kmh), kmh_to_ms(self.v1_kmh)])

    def __repr__(self):
        return f'RampSpeed({self.v0_kmh:g} -> {self.v1_kmh:g} km/h over {self.duration:g} s)'


class DecelerationProfile(SpeedProfile):
    """Deceleration method (model.md section 3): hold v0 for ``hold`` s, then decelerate at
    ``rate_kmh_per_s`` down to v_end, then hold v_end. Defaults: 400 km/h, 1 km/h per s (slow
    compared with the growth/decay time of the hunting motion, ~1 s), down to 200 km/h."""

    def __init__(self, v0_kmh: float = 400.0, rate_kmh_per_s: float = 1.0,
                 v_end_kmh: float = 200.0, hold: float = 0.0):
        self.v0_kmh = _pos_kmh('v0_kmh', v0_kmh)
        self.v_end_kmh = _pos_kmh('v_end_kmh', v_end_kmh)
        r = float(rate_kmh_per_s)
        if not math.isfinite(r) or r <= 0.0:
            raise ValueError(f'rate_kmh_per_s: must be finite and > 0, got {rate_kmh_per_s!r}')
        if self.v_end_kmh >= self.v0_kmh:
            raise ValueError('v_end_kmh: must be below v0_kmh for a deceleration')
        hold = float(hold)
        if not math.isfinite(hold) or hold < 0.0:
            raise ValueError(f'hold: must be finite and >= 0 s, got {hold!r}')
        self.rate_kmh_per_s, self.hold = r, hold
        self.duration = hold + (self.v0_kmh - self.v_end_kmh) / r
        t = [hold, self.duration]
        v = [kmh_to_ms(self.v0_kmh), kmh_to_ms(self.v_end_kmh)]
        if hold > 0.0:
            t.insert(0, 0.0)
            v.insert(0, v[0])
        self._t, self._v = np.array(t), np.array(v)

    def __repr__(self):
        return (f'DecelerationProfile({self.v0_kmh:g} -> {self.v_end_kmh:g} km/h at '
                f'{self.rate_kmh_per_s:g} km/h/s)')


class TabulatedSpeed(SpeedProfile):
    """Any piecewise-linear profile through (t [s], v [km/h]) points."""

    def __init__(self, t, v_kmh):
        t = np.asarray(t, dtype=float)
        v = np.asarray(v_kmh, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or t.size < 2:
            raise ValueError('t, v_kmh: need two 1-D arrays of equal length >= 2')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError('t, v_kmh: must be finite')
        if np.any(np.diff(t) <= 0.0):
            raise ValueError('t: must be strictly increasing')
        if np.any(v <= 0.0):
            raise ValueError('v_kmh: must be > 0')
        self._t, self._v = t, kmh_to_ms(v)

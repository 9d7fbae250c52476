"""Minimal linear-critical-speed finder for the trend tests (private to tests/sim).

The full linear-stability module belongs to hunting_analysis; this helper only does what the
tests need (model.md section 3): the largest real part of the Jacobian's eigenvalues at the
centred equilibrium against speed, the first sign change bracketed on a grid and refined with
brentq; the hunting frequency is Im(lambda)/(2 pi) of that eigenvalue at V_H.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from hunting_sim.units import kmh_to_ms, ms_to_kmh


def leading_eigenvalue(model, v_kmh: float) -> complex:
    J = model.jacobian(model.equilibrium(), kmh_to_ms(v_kmh))
    ev = np.linalg.eigvals(J)
    return complex(ev[np.argmax(ev.real)])


def max_real_part(model, v_kmh: float) -> float:
    return leading_eigenvalue(model, v_kmh).real


def critical_speed(model, v_lo_kmh: float = 30.0, v_hi_kmh: float = 1000.0,
                   n: int = 195) -> tuple[float, float]:
    """(V_H [km/h], f_H [Hz]); (inf, nan) if stable over the whole range."""
    grid = np.linspace(v_lo_kmh, v_hi_kmh, n)
    re = np.array([max_real_part(model, v) for v in grid])
    if re[0] > 0.0:
        raise ValueError(f'unstable already at {v_lo_kmh} km/h')
    idx = np.nonzero(re > 0.0)[0]
    if idx.size == 0:
        return float('inf'), float('nan')
    i = idx[0]
    v_h = brentq(lambda v: max_real_part(model, v), grid[i - 1], grid[i], xtol=1e-6)
    lam = leading_eigenvalue(model, v_h)
    return float(v_h), abs(lam.imag) / (2.0 * np.pi)


__all__ = ['critical_speed', 'leading_eigenvalue', 'max_real_part', 'kmh_to_ms', 'ms_to_kmh']

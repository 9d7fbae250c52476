"""Floquet multipliers by integrating the variational equation (the second method).

The continuation gets its multipliers from the condensed collocation Jacobian
(``Collocation.monodromy``). This module integrates ``x' = f(x, V)``,
``Phi' = J(x, V) Phi``, ``Phi(0) = I`` over one period with ``solve_ivp``
(Radau, tight tolerances) as an independent check, and classifies a set of
multipliers.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def monodromy_by_integration(system, x0: np.ndarray, T: float, V: float, *,
                             rtol: float = 1e-10, atol: float = 1e-12,
                             scale: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Monodromy matrix (physical states) and the end state x(T) from x(0) = x0."""
    n = int(system.n_states)
    S = np.ones(n) if scale is None else np.asarray(scale, float)

    def rhs(t, z):
        xs = z[:n] * S
        Ph = z[n:].reshape(n, n)
        J = np.asarray(system.jacobian(xs, V)) * S[None, :] / S[:, None]
        return np.concatenate([np.asarray(system.rhs(xs, V)) / S, (J @ Ph).ravel()])

    z0 = np.concatenate([np.asarray(x0, float) / S, np.eye(n).ravel()])
    sol = solve_ivp(rhs, (0.0, T), z0, method='Radau', rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f'variational integration failed: {sol.message}')
    z = sol.y[:, -1]
    M = z[n:].reshape(n, n) * S[:, None] / S[None, :]
    return M, z[:n] * S


def nontrivial_multipliers(M: np.ndarray) -> tuple[np.ndarray, float]:
    """Multipliers without the trivial one (closest to 1) and its distance to 1."""
    mu = np.linalg.eigvals(M)
    k = int(np.argmin(np.abs(mu - 1.0)))
    return np.delete(mu, k), float(abs(mu[k] - 1.0))


def classify(mu: np.ndarray) -> dict:
    """Counts of multipliers outside the unit circle, by kind (real +, real -, complex)."""
    out = np.abs(mu) > 1.0
    real = np.abs(mu.imag) <= 1e-9 * np.maximum(1.0, np.abs(mu))
    return {
        'unstable': int(np.sum(out)),
        'real_pos': int(np.sum(out & real & (mu.real > 0))),
        'pd': int(np.sum(out & real & (mu.real < 0))),
        'ns': int(np.sum(out & ~real)),
    }

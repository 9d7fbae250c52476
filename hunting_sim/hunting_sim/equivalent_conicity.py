"""Amplitude-based equivalent conicity from the instantaneous ratio, and back (model.md s. 1).

model.md's ``lambda_e(u) = Delta_r(u) / (2 u)`` is the *instantaneous* ratio. Railway practice
quotes the *equivalent* conicity as a function of the wheelset's lateral amplitude A (UIC 519,
EN 15302). The converter here uses harmonic linearisation (the describing function of
Delta_r / 2, the method UIC 519 calls harmonic linearisation): the wheelset moves as
y = A sin(phi), and the equivalent conicity is the first-harmonic gain of Delta_r / 2,

    lambda_eq(A) = 1/(pi A) * int_0^{2 pi} Delta_r(A sin phi)/2 * sin phi d phi
                 = 4/pi * int_0^{pi/2} lambda_e(A sin phi) sin^2 phi d phi        (Delta_r odd).

Properties (tested): a constant lambda_e gives lambda_eq = lambda_e; lambda_eq(0) = lambda_e(0);
where lambda_e rises with amplitude, lambda_eq(A) < lambda_e(A) (the ratio near the peak of the
motion is weighted less than 1, the rest of the cycle sits at smaller u). EN 15302's reference
procedure (a kinematic simulation of the wheelset over a measured Delta_r function, or a
regression of Delta_r) can differ from harmonic linearisation by a few per cent on strongly
nonlinear profiles; this module is the harmonic-linearisation method, named as such.

The inverse (an Abel-type integral equation) is solved exactly for a lambda_e that is piecewise
linear between the given amplitudes: lambda_eq(A_i) depends on lambda_e on [0, A_i] only, so the
discrete system is lower triangular and is solved by forward substitution. It needs lambda_eq at
A = 0 (equal to lambda_e(0)) as its first sample.
"""

from __future__ import annotations

import numpy as np

from .conicity import Conicity

__all__ = ['equivalent_conicity', 'instantaneous_from_equivalent']

# Gauss-Legendre on [0, pi/2]. lambda_e is only C1 (PCHIP knots), so convergence is algebraic:
# against 4000 nodes the error is 3e-9 at 96 nodes, 3e-11 at 400; 512 costs nothing here.
_GL_N = 512
_x, _w = np.polynomial.legendre.leggauss(_GL_N)
_PHI = 0.25 * np.pi * (_x + 1.0)
_W = 0.25 * np.pi * _w * np.sin(_PHI) ** 2 * (4.0 / np.pi)


def equivalent_conicity(conicity: Conicity, amplitudes) -> np.ndarray:
    """lambda_eq(A) [-] by harmonic linearisation for amplitudes A [m] (>= 0, any shape)."""
    A = np.asarray(amplitudes, dtype=float)
    if not np.all(np.isfinite(A)) or np.any(A < 0.0):
        raise ValueError('amplitudes: must be finite and >= 0 m')
    u = A[..., None] * np.sin(_PHI)
    return np.asarray(conicity.lambda_e(u.reshape(-1)), float).reshape(u.shape) @ _W


def _segment_weights(A: float, nodes: np.ndarray) -> np.ndarray:
    """Weights w_j with lambda_eq(A) = sum_j w_j lambda_j for lambda_e piecewise linear on
    ``nodes`` (nodes[-1] == A), each segment integrated exactly in phi (closed form)."""
    w = np.zeros(nodes.size)
    # phi_j where A sin(phi) crosses node j
    ph = np.arcsin(np.clip(nodes / A, 0.0, 1.0))
    # int sin^2 = (phi - sin phi cos phi)/2 ; int sin^3 = -cos phi + cos^3 phi / 3
    def i2(p):
        return 0.5 * (p - np.sin(p) * np.cos(p))

    def i3(p):
        return -np.cos(p) + np.cos(p) ** 3 / 3.0

    for j in range(nodes.size - 1):
        a, b = ph[j], ph[j + 1]
        du = nodes[j + 1] - nodes[j]
        s2 = i2(b) - i2(a)
        s3 = A * (i3(b) - i3(a))  # int A sin phi * sin^2 phi
        # lambda = lam_j (u_{j+1} - u)/du + lam_{j+1} (u - u_j)/du, u = A sin phi
        w[j] += (nodes[j + 1] * s2 - s3) / du
        w[j + 1] += (s3 - nodes[j] * s2) / du
    return w * (4.0 / np.pi)


def instantaneous_from_equivalent(amplitudes, lambda_eq, name: str = 'from-equivalent'
                                  ) -> Conicity:
    """The instantaneous-ratio Conicity whose harmonic linearisation reproduces ``lambda_eq`` at
    ``amplitudes`` [m] (strictly increasing, starting at 0): piecewise linear between them,
    exact at the samples; returned as a table Conicity (PCHIP through the nodal values)."""
    A = np.asarray(amplitudes, dtype=float)
    leq = np.asarray(lambda_eq, dtype=float)
    if A.ndim != 1 or A.shape != leq.shape or A.size < 2:
        raise ValueError('amplitudes and lambda_eq: two 1-D arrays of the same length >= 2')
    if A[0] != 0.0 or np.any(np.diff(A) <= 0.0):
        raise ValueError('amplitudes: must start at 0 and increase strictly')
    if not (np.all(np.isfinite(leq)) and np.all(leq >= 0.0)):
        raise ValueError('lambda_eq: must be finite and >= 0')
    lam = np.empty(A.size)
    lam[0] = leq[0]
    for i in range(1, A.size):
        w = _segment_weights(A[i], A[:i + 1])
        lam[i] = (leq[i] - w[:i] @ lam[:i]) / w[i]
    if np.any(lam < 0.0):
        raise ValueError('lambda_eq: no non-negative instantaneous conicity reproduces it '
                         '(the data fall faster with amplitude than any profile allows)')
    return Conicity(np.column_stack([A, lam]), name=name)

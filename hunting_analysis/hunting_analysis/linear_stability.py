"""Linear stability of the centred equilibrium: eigenvalues, V_H, f_H, mode shape, root loci.

``V_H`` (model.md section 3) is the lowest speed in the studied range where the
largest real part of the eigenvalues of the exact Jacobian at the equilibrium
crosses zero. It is found by *bracketing and root finding*: the spectral
abscissa is evaluated at a few bracketing speeds (16 by default, enough to see
the first sign change), then ``scipy.optimize.brentq`` closes the bracket to
``xtol`` (1e-9 m/s by default). The result carries the hunting frequency
``f_H = Im(lambda)/2 pi``, the right and left eigenvectors (mode shape) and the
transversality ``d Re(lambda)/dV`` (from the speed derivative of the Jacobian,
by central differences, projected on the critical eigenvectors).

Actuator dynamics (extension): with a transport delay ``tau`` and a first-order
lag ``T_a`` the linearised actuator force is ``F_a = h(s) F_a*`` with
``h(s) = exp(-s tau) / (1 + s T_a)``. The gains enter the equilibrium Jacobian as
a rank-one term ``A_g = A_0 + u v^T`` (``u``: the actuator force direction,
``v``: the linear gains on stroke and stroke rate; obtained by an SVD of
``A_g - A_0``), so the *exact* characteristic equation is

    g(s) = 1 - h(s) v^T (s I - A_0)^{-1} u = 0.

Its rightmost root is found by Newton's method on ``g`` (complex, analytic
derivative) started from the rightmost eigenvalue of a Pade(p, p)
state-space realisation of ``h`` (p = 6 by default). The difference between the
Pade eigenvalue and the exact root is reported as the Pade error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq
from scipy.signal import tf2ss


def equilibrium(model) -> np.ndarray:
    return np.zeros(int(model.n_states))


def equilibrium_jacobian(model, V: float, x_eq: np.ndarray | None = None) -> np.ndarray:
    x = equilibrium(model) if x_eq is None else x_eq
    return np.asarray(model.jacobian(x, V), float)


def eigenvalues(model, V: float, x_eq=None) -> np.ndarray:
    """Eigenvalues at the equilibrium, sorted by decreasing real part."""
    lam = np.linalg.eigvals(equilibrium_jacobian(model, V, x_eq))
    return lam[np.argsort(-lam.real)]


def spectral_abscissa(model, V: float, x_eq=None, min_imag: float = 0.0) -> float:
    """Largest real part among eigenvalues with |Im| >= min_imag (rad/s)."""
    lam = np.linalg.eigvals(equilibrium_jacobian(model, V, x_eq))
    sel = lam[np.abs(lam.imag) >= min_imag] if min_imag > 0 else lam
    return float(np.max(sel.real)) if len(sel) else -np.inf


def root_locus(model, speeds: np.ndarray, x_eq=None) -> np.ndarray:
    """Eigenvalues (len(speeds), n) against speed, each row sorted by decreasing real part."""
    return np.array([eigenvalues(model, float(V), x_eq) for V in speeds])


@dataclass
class HopfPoint:
    """The linear critical speed and the critical mode."""

    found: bool
    V: float | None = None  # m/s
    omega: float | None = None  # rad/s
    eigenvalue: complex | None = None
    q: np.ndarray | None = None  # right eigenvector (mode shape), q[ref] = 1
    p: np.ndarray | None = None  # left eigenvector, p^H q = 1
    dre_dV: float | None = None  # transversality d Re(lambda)/dV (1/s per m/s)
    note: str = ''
    evaluations: int = 0
    bracket: tuple = field(default_factory=tuple)

    @property
    def f(self) -> float | None:
        return None if self.omega is None else self.omega / (2 * math.pi)


def critical_mode(A: np.ndarray, ref: int = 0):
    """Rightmost eigenvalue with Im > 0, right eigenvector (q[ref] = 1), left (p^H q = 1)."""
    lam, vr = np.linalg.eig(A)
    osc = np.where(lam.imag > 1e-9)[0]
    k = osc[np.argmax(lam[osc].real)] if len(osc) else int(np.argmax(lam.real))
    q = vr[:, k]
    q = q / q[ref] if abs(q[ref]) > 1e-12 * np.max(np.abs(q)) else q / np.linalg.norm(q)
    lamL, vl = np.linalg.eig(A.conj().T)
    kk = int(np.argmin(np.abs(lamL - np.conj(lam[k]))))
    p = vl[:, kk]
    p = p / np.conj(np.vdot(p, q))  # now vdot(p, q) = p^H q = 1
    return lam[k], q, p


def find_hopf(model, v_min: float, v_max: float, *, n_bracket: int = 16, xtol: float = 1e-9,
              x_eq=None, min_imag: float = 0.0, ref: int = 0) -> HopfPoint:
    """The lowest speed in [v_min, v_max] (m/s) where the spectral abscissa crosses zero."""
    count = [0]

    def g(V):
        count[0] += 1
        return spectral_abscissa(model, V, x_eq, min_imag)

    vs = np.linspace(v_min, v_max, n_bracket)
    g_prev = g(vs[0])
    if g_prev >= 0:
        return HopfPoint(False, note=f'unstable already at the lowest speed {v_min:.4g} m/s',
                         evaluations=count[0])
    for a, b in zip(vs[:-1], vs[1:], strict=False):
        gb = g(b)
        if gb >= 0:
            V = brentq(g, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps)
            A = equilibrium_jacobian(model, V, x_eq)
            lam, q, p = critical_mode(A, ref)
            h = 1e-4 * max(abs(V), 1.0)
            dA = (equilibrium_jacobian(model, V + h, x_eq)
                  - equilibrium_jacobian(model, V - h, x_eq)) / (2 * h)
            dre = float(np.real(np.vdot(p, dA @ q)))
            return HopfPoint(True, V=float(V), omega=float(abs(lam.imag)), eigenvalue=lam,
                             q=q, p=p, dre_dV=dre, evaluations=count[0] + 3,
                             bracket=(float(a), float(b)))
        g_prev = gb
    return HopfPoint(False, note=f'stable up to {v_max:.4g} m/s', evaluations=count[0])


def mode_shape(hp: HopfPoint, names=None) -> list:
    """Magnitude and phase (deg) of each state in the critical mode, reference state = 1."""
    names = names or [f'x{i}' for i in range(len(hp.q))]
    return [{'state': nm, 'magnitude': float(abs(c)), 'phase_deg': float(np.degrees(np.angle(c)))}
            for nm, c in zip(names, hp.q, strict=False)]


# ------------------------------------------------------------------ actuator delay / lag
def rank_one_gain_split(A_gain: np.ndarray, A_zero: np.ndarray, rtol: float = 1e-9):
    """A_gain - A_zero = u v^T (the linearised control loop), by SVD."""
    M = A_gain - A_zero
    U, S, Vt = np.linalg.svd(M)
    if S[0] == 0.0:
        return np.zeros(len(M)), np.zeros(len(M))
    if len(S) > 1 and S[1] > rtol * S[0]:
        raise ValueError('the gain term of the Jacobian is not rank one')
    return U[:, 0] * S[0], Vt[0]


def pade_coefficients(p: int):
    """Numerator and denominator (highest power first) of the (p, p) Pade of exp(-x)."""
    c = [math.factorial(2 * p - k) * math.factorial(p)
         / (math.factorial(2 * p) * math.factorial(k) * math.factorial(p - k))
         for k in range(p + 1)]
    num = np.array([c[k] * (-1) ** k for k in range(p + 1)])[::-1]
    den = np.array(c)[::-1]
    return num, den


def actuator_transfer_ss(tau: float, T_a: float, order: int = 6):
    """State-space (A, B, C, D) of exp(-s tau)/(1 + s T_a), the delay by Pade(order)."""
    num = np.array([1.0])
    den = np.array([1.0])
    if tau > 0:
        n, d = pade_coefficients(order)
        num = n * tau ** np.arange(order, -1, -1)
        den = d * tau ** np.arange(order, -1, -1)
    if T_a > 0:
        den = np.polymul(den, [T_a, 1.0])
    if len(den) == 1:
        return (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                np.array([[num[0] / den[0]]]))
    return tf2ss(num, den)


@dataclass
class DelayedRoot:
    eigenvalue: complex
    pade_eigenvalue: complex
    pade_error: float
    newton_iters: int
    residual: float


def delayed_rightmost_root(A0: np.ndarray, u: np.ndarray, v: np.ndarray, tau: float,
                           T_a: float, order: int = 6, guess: complex | None = None,
                           tol: float = 1e-12) -> DelayedRoot:
    """Rightmost root of det(sI - A0 - h(s) u v^T) = 0, h = exp(-s tau)/(1 + s T_a)."""
    n = len(A0)
    Aa, Ba, Ca, Da = actuator_transfer_ss(tau, T_a, order)
    k = Aa.shape[0]
    big = np.zeros((n + k, n + k))
    big[:n, :n] = A0 + Da[0, 0] * np.outer(u, v)
    if k:
        big[:n, n:] = np.outer(u, Ca[0])
        big[n:, :n] = np.outer(Ba[:, 0], v)
        big[n:, n:] = Aa
    lam = np.linalg.eigvals(big)
    osc = lam[lam.imag > 1e-9]
    lp = osc[np.argmax(osc.real)] if len(osc) else lam[np.argmax(lam.real)]
    s = lp if guess is None else guess
    eye = np.eye(n)
    it = 0
    res = np.inf
    for it in range(1, 60):  # noqa: B007 (the count is reported)
        h = np.exp(-s * tau) / (1 + s * T_a)
        dh = h * (-tau - T_a / (1 + s * T_a))
        R = np.linalg.solve(s * eye - A0, np.column_stack([u, np.zeros(n)]))[:, 0]
        R2 = np.linalg.solve(s * eye - A0, R)
        gval = 1 - h * (v @ R)
        dg = -dh * (v @ R) + h * (v @ R2)
        step = gval / dg
        s = s - step
        res = abs(gval)
        if abs(step) < tol * max(1.0, abs(s)):
            break
    return DelayedRoot(eigenvalue=complex(s), pade_eigenvalue=complex(lp),
                       pade_error=float(abs(lp - s)), newton_iters=it, residual=float(res))


def find_hopf_delayed(model_gain, model_zero, tau: float, T_a: float, v_min: float,
                      v_max: float, *, order: int = 6, n_bracket: int = 16,
                      xtol: float = 1e-9) -> dict:
    """V_H and f_H of the loop with actuator delay and lag (exact characteristic equation).

    ``model_gain``: the active bogie with the gains (ideal actuator); ``model_zero``: the
    same bogie with zero gains. The actuator acts through the rank-one term of their
    Jacobian difference.
    """
    def root(V):
        A0 = equilibrium_jacobian(model_zero, V)
        u, v = rank_one_gain_split(equilibrium_jacobian(model_gain, V), A0)
        return delayed_rightmost_root(A0, u, v, tau, T_a, order)

    def g(V):
        return root(V).eigenvalue.real

    vs = np.linspace(v_min, v_max, n_bracket)
    if g(vs[0]) >= 0:
        return {'found': False, 'note': 'unstable at the lowest speed'}
    for a, b in zip(vs[:-1], vs[1:], strict=False):
        if g(b) >= 0:
            V = brentq(g, a, b, xtol=xtol)
            r = root(V)
            return {'found': True, 'V': float(V), 'omega': abs(r.eigenvalue.imag),
                    'f': abs(r.eigenvalue.imag) / (2 * math.pi), 'pade_order': order,
                    'pade_error': r.pade_error, 'residual': r.residual}
    return {'found': False, 'note': 'stable over the range'}

"""Hopf classification: first Lyapunov coefficient and the branch's initial direction.

Two independent answers:

1. ``first_lyapunov`` - Kuznetsov's projection formula (Elements of Applied
   Bifurcation Theory, 3rd ed., eq. 3.20 / 5.?):

       l1 = 1/(2 omega) Re[ <p, C(q,q,qb)> - 2 <p, B(q, A^{-1} B(q,qb))>
                            + <p, B(qb, (2 i omega - A)^{-1} B(q,q))> ]

   with A q = i omega q, A^H p = -i omega p, <q, q> = 1, <p, q> = 1. The
   multilinear forms B and C are directional derivatives of the rhs by central
   differences (in scaled states). This needs a C^3 right-hand side near the
   equilibrium. l1 < 0: supercritical, l1 > 0: subcritical. The result is
   computed with two difference steps; their relative disagreement is returned
   as ``consistency`` (a large value flags a non-smooth rhs, e.g. PCHIP
   conicity tables or s|s| terms whose y|y| nonlinearity has no Taylor
   expansion at the equilibrium - there the amplitude equation has an r^2
   term and l1 is not the right object).

2. ``classify_branch`` - the sign of the initial direction of the computed
   periodic-orbit branch (speed decreasing from V_H: subcritical), and its
   curvature ``kappa = (V - V_H) / r^2`` against the normal-form amplitude
   ``r = |<p, x>|``. The normal form predicts ``kappa = -omega l1 / Re(lambda'(V_H))``.
   This is the answer for non-smooth systems and the cross-check for smooth ones.
"""

from __future__ import annotations

import numpy as np


def _d2(f, x0, w, h):
    return (f(x0 + h * w) + f(x0 - h * w) - 2 * f(x0)) / (h * h)


def _d3(f, x0, w, h):
    return (f(x0 + 2 * h * w) - 2 * f(x0 + h * w) + 2 * f(x0 - h * w) - f(x0 - 2 * h * w)) \
        / (2 * h ** 3)


def _B(f, x0, a, b, h):
    """Real symmetric bilinear form (second derivative) by polarisation."""
    return 0.25 * (_d2(f, x0, a + b, h) - _d2(f, x0, a - b, h))


def _Bc(f, x0, u, v, h):
    ur, ui, vr, vi = u.real, u.imag, v.real, v.imag
    return (_B(f, x0, ur, vr, h) - _B(f, x0, ui, vi, h)
            + 1j * (_B(f, x0, ur, vi, h) + _B(f, x0, ui, vr, h)))


def _C_qqqb(f, x0, q, h):
    """C(q, q, conj q) from directional third derivatives (q = a + i b)."""
    a, b = q.real, q.imag
    Daaa = _d3(f, x0, a, h)
    Dbbb = _d3(f, x0, b, h)
    Dp = _d3(f, x0, a + b, h)
    Dm = _d3(f, x0, a - b, h)
    Caab = (Dp - Dm - 2 * Dbbb) / 6.0
    Cabb = (Dp + Dm - 2 * Daaa) / 6.0
    return Daaa + Cabb + 1j * (Caab + Dbbb)


def first_lyapunov(system, V: float, x_eq: np.ndarray | None = None,
                   scale: np.ndarray | None = None, h: float = 1e-3) -> dict:
    """First Lyapunov coefficient at the Hopf point V (in the scaled states x = S x~)."""
    n = int(system.n_states)
    S = np.ones(n) if scale is None else np.asarray(scale, float)
    x0 = np.zeros(n) if x_eq is None else np.asarray(x_eq, float) / S

    def f(xs):
        return np.asarray(system.rhs(xs * S, V), float) / S

    A = np.asarray(system.jacobian(x0 * S, V), float) * S[None, :] / S[:, None]
    lam, vr = np.linalg.eig(A)
    k = int(np.argmax(np.where(lam.imag > 1e-12, -np.abs(lam.real), -np.inf)))
    omega = float(lam[k].imag)
    q = vr[:, k] / np.linalg.norm(vr[:, k])
    lamL, vl = np.linalg.eig(A.T)
    kk = int(np.argmin(np.abs(lamL - lam[k])))
    p = vl[:, kk].conj()  # A^T w = lam w  ->  p = conj(w) satisfies A^H p = conj(lam) p
    p = p / np.conj(np.vdot(p, q))

    def l1_at(hh):
        Bqqb = _Bc(f, x0, q, q.conj(), hh)
        Bqq = _Bc(f, x0, q, q, hh)
        Cq = _C_qqqb(f, x0, q, hh)
        t1 = np.vdot(p, Cq)
        t2 = np.vdot(p, _Bc(f, x0, q, np.linalg.solve(A, Bqqb), hh))
        t3 = np.vdot(p, _Bc(f, x0, q.conj(), np.linalg.solve(2j * omega * np.eye(n) - A, Bqq),
                             hh))
        return float(np.real(t1 - 2 * t2 + t3) / (2 * omega))

    l1 = l1_at(h)
    l1b = l1_at(0.5 * h)
    cons = abs(l1 - l1b) / max(abs(l1), abs(l1b), 1e-300)
    return {'l1': l1, 'l1_half_step': l1b, 'consistency': cons, 'omega': omega,
            'type': 'subcritical' if l1 > 0 else 'supercritical',
            'q_scaled': q, 'p_scaled': p}


def classify_branch(branch, hopf, scale: np.ndarray | None = None, n_first: int = 3) -> dict:
    """Initial direction and curvature of a branch started at the Hopf point ``hopf``."""
    pts = branch.points[:n_first]
    n = len(hopf.q)
    S = np.ones(n) if scale is None else np.asarray(scale, float)
    # normal-form amplitude in the scaled coordinates with <q, q> = 1
    qs = hopf.q / S
    nq = np.linalg.norm(qs)
    ps = hopf.p * S * nq  # so that <ps, qs/nq> = 1
    ks = []
    rs = []
    for pt in pts:
        z = ps.conj() @ (pt.samples / S[:, None])
        r = float(np.mean(np.abs(z)))
        rs.append(r)
        ks.append((pt.V - hopf.V) / r ** 2)
    direction = 'subcritical' if pts and pts[0].V < hopf.V else 'supercritical'
    kappa = ks[0] if ks else float('nan')
    out = {'type': direction, 'kappa': kappa, 'r': rs, 'kappa_all': ks}
    if hopf.dre_dV:
        out['l1_from_branch'] = -kappa * hopf.dre_dV / hopf.omega
    return out

"""Orthogonal collocation of periodic orbits (the AUTO / MatCont discretisation).

A periodic orbit of ``x' = f(x, V)`` with period ``T`` is written on the unit
interval, ``u'(tau) = T f(u(tau), V)``, ``u(0) = u(1)``. The interval is cut
into ``N`` mesh intervals; on each one ``u`` is the Lagrange polynomial of
degree ``m`` through ``m + 1`` equally spaced nodes, and the ODE is imposed at
the ``m`` Gauss-Legendre points of the interval (superconvergent at the mesh
points, order ``2m``). Periodicity is built in by identifying the last node
with the first, so the unknowns are the ``N m`` distinct nodes (``N m n``
numbers), the period ``T`` and the speed ``V``.

Everything here works in *scaled* states ``x = S x~`` (``S`` a diagonal
scale, e.g. metres for displacements and newtons for damper forces would
otherwise differ by 1e7); the caller passes physical states in and gets
physical states out.

The system is any object with ``n_states``, ``rhs(x, V)`` and
``jacobian(x, V)`` vectorised over columns (``x`` of shape ``(n, M)`` gives
``(n, M)`` and ``(M, n, n)``) and ``dfdV(x, V)`` (``(n, M)``).

Floquet multipliers come from condensation of the collocation Jacobian of the
variational equation: each interval gives the transfer matrix from its first
to its last node, and the monodromy is their product.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.special import roots_legendre


def _lagrange_matrices(m: int):
    """Basis values / derivatives at the Gauss points, on nodes k/m (k = 0..m) of [0, 1]."""
    nodes = np.arange(m + 1) / m
    g, w = roots_legendre(m)
    c = 0.5 * (g + 1.0)
    w = 0.5 * w
    vander = np.vander(nodes, m + 1, increasing=True)  # [k, p] = s_k^p
    coef = np.linalg.inv(vander)  # [p, k]: l_k(s) = sum_p coef[p, k] s^p
    powers = np.arange(m + 1)
    cv = c[:, None] ** powers[None, :]  # [i, p]
    dcv = np.zeros_like(cv)
    dcv[:, 1:] = powers[1:][None, :] * c[:, None] ** (powers[1:] - 1)[None, :]
    L = cv @ coef
    D = dcv @ coef
    # m-th derivative of each basis polynomial (a constant): m! * leading coefficient
    dm = math.factorial(m) * coef[m, :]
    return nodes, c, w, L, D, coef, dm


def lagrange_eval(coef: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Values of the m+1 basis polynomials at local coordinates s (shape (len(s), m+1))."""
    powers = np.arange(coef.shape[0])
    return (s[:, None] ** powers[None, :]) @ coef


@dataclass
class Mesh:
    """Mesh points ``t`` (N+1, from 0 to 1) and collocation degree ``m``."""

    t: np.ndarray
    m: int

    @property
    def n_int(self) -> int:
        return len(self.t) - 1

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.t)

    def node_times(self) -> np.ndarray:
        """The N m distinct node times (the last node, tau = 1, is the first one)."""
        s = np.arange(self.m) / self.m
        return (self.t[:-1, None] + self.h[:, None] * s[None, :]).ravel()

    @staticmethod
    def uniform(n_int: int, m: int) -> Mesh:
        return Mesh(np.linspace(0.0, 1.0, n_int + 1), m)


class Collocation:
    """Collocation equations, their sparse Jacobian and the condensed monodromy."""

    def __init__(self, system, mesh: Mesh, scale: np.ndarray | None = None):
        self.system = system
        self.n = int(system.n_states)
        self.scale = np.ones(self.n) if scale is None else np.asarray(scale, float)
        self.set_mesh(mesh)

    # ------------------------------------------------------------------ mesh
    def set_mesh(self, mesh: Mesh) -> None:
        self.mesh = mesh
        m, n, N = mesh.m, self.n, mesh.n_int
        (self.snodes, self.c, self.w, self.L, self.D, self.coef,
         self.dm) = _lagrange_matrices(m)
        self.h = mesh.h
        self.n_nodes = N * m
        self.idx = (np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]) % self.n_nodes
        # sparse pattern of d(residual)/d(nodes): blocks (j, i, k, a, b)
        j, i, k, a, b = np.meshgrid(np.arange(N), np.arange(m), np.arange(m + 1),
                                    np.arange(n), np.arange(n), indexing='ij')
        self._rows = (((j * m + i) * n) + a).ravel()
        self._cols = (self.idx[j, k] * n + b).ravel()
        self.n_eq = N * m * n
        # quadrature weights of the node values (for L2 inner products of node vectors)
        qw = np.zeros(self.n_nodes)
        np.add.at(qw, self.idx.ravel(),
                  (self.h[:, None] * (self.w @ self.L)[None, :]).ravel())
        self.node_weights = qw

    # -------------------------------------------------------- scaled system
    def f(self, xs: np.ndarray, V: float) -> np.ndarray:
        """Scaled rhs at scaled states xs (M, n) -> (M, n)."""
        return (self.system.rhs((xs * self.scale).T, V).T) / self.scale

    def jac(self, xs: np.ndarray, V: float) -> np.ndarray:
        J = np.asarray(self.system.jacobian((xs * self.scale).T, V))
        if J.ndim == 2:
            J = J[None]
        return J * self.scale[None, None, :] / self.scale[None, :, None]

    def dfdV(self, xs: np.ndarray, V: float) -> np.ndarray:
        return (self.system.dfdV((xs * self.scale).T, V).T) / self.scale

    # ---------------------------------------------------------- discretisation
    def colloc_states(self, U: np.ndarray) -> np.ndarray:
        """States at the collocation points, (N, m, n), from the nodes U (N m, n)."""
        return np.einsum('ik,jkn->jin', self.L, U[self.idx])

    def colloc_derivs(self, U: np.ndarray) -> np.ndarray:
        """du/dtau at the collocation points (N, m, n)."""
        return np.einsum('ik,jkn->jin', self.D, U[self.idx]) / self.h[:, None, None]

    def residual(self, U: np.ndarray, T: float, V: float) -> np.ndarray:
        N, m, n = self.mesh.n_int, self.mesh.m, self.n
        xc = self.colloc_states(U).reshape(N * m, n)
        r = self.colloc_derivs(U).reshape(N * m, n) - T * self.f(xc, V)
        return r.ravel()

    def residual_and_blocks(self, U: np.ndarray, T: float, V: float):
        """Residual (N m n,), Jacobian blocks (N, m, m+1, n, n) and the T and V columns."""
        N, m, n = self.mesh.n_int, self.mesh.m, self.n
        xc = self.colloc_states(U).reshape(N * m, n)
        fx = self.f(xc, V)
        r = (self.colloc_derivs(U).reshape(N * m, n) - T * fx).ravel()
        J = self.jac(xc, V).reshape(N, m, n, n)
        blocks = self._blocks(J, T)
        dT = -fx.ravel()
        dV = -T * self.dfdV(xc, V).ravel()
        return r, blocks, dT, dV

    def residual_and_jacobian(self, U: np.ndarray, T: float, V: float):
        """Residual and Jacobian (sparse CSR, N m n x (N m n + 2): nodes, T, V)."""
        r, blocks, dT, dV = self.residual_and_blocks(U, T, V)
        A = sp.csr_matrix((blocks.ravel(), (self._rows, self._cols)),
                          shape=(self.n_eq, self.n_eq))
        return r, sp.hstack([A, dT[:, None], dV[:, None]]).tocsr(), blocks

    def _blocks(self, J: np.ndarray, T: float) -> np.ndarray:
        n = self.n
        eye = np.eye(n)
        return (self.D[None, :, :, None, None] / self.h[:, None, None, None, None]
                * eye[None, None, None] - T * self.L[None, :, :, None, None]
                * J[:, :, None, :, :])

    def phase_row(self, Uref: np.ndarray) -> np.ndarray:
        """Row of the integral phase condition  int <u, u_ref'> dtau = 0  (N m n,)."""
        dref = self.colloc_derivs(Uref)  # (N, m, n)
        # coefficient of node idx[j, k]: sum_i h_j w_i L[i, k] dref[j, i]
        contrib = np.einsum('j,i,ik,jin->jkn', self.h, self.w, self.L, dref)
        row = np.zeros((self.n_nodes, self.n))
        np.add.at(row, self.idx, contrib)
        return row.ravel()

    # ---------------------------------------------------------------- Floquet
    def monodromy(self, blocks: np.ndarray) -> np.ndarray:
        """Monodromy matrix (scaled states) by condensation of the collocation blocks."""
        N, m, _, n, _ = blocks.shape
        # rows (i, a), columns (k, b)
        B = blocks.transpose(0, 1, 3, 2, 4).reshape(N, m * n, (m + 1) * n)
        A0 = B[:, :, :n]
        A1 = B[:, :, n:]
        X = np.linalg.solve(A1, -A0)  # (N, m n, n): nodes 1..m from node 0
        phi = X[:, (m - 1) * n:, :]
        M = np.eye(n)
        for jj in range(N):
            M = phi[jj] @ M
        return M

    # ---------------------------------------------------------- evaluation
    def evaluate(self, U: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Interpolated states at times tau in [0, 1], (len(tau), n)."""
        tau = np.mod(np.asarray(tau, float), 1.0)
        j = np.clip(np.searchsorted(self.mesh.t, tau, side='right') - 1, 0, self.mesh.n_int - 1)
        s = (tau - self.mesh.t[j]) / self.h[j]
        Lv = lagrange_eval(self.coef, s)  # (M, m+1)
        return np.einsum('pk,pkn->pn', Lv, U[self.idx[j]])

    def error_density(self, U: np.ndarray) -> np.ndarray:
        """Per-interval density for mesh equidistribution (AUTO-like, from u^(m) jumps)."""
        dmu = np.einsum('k,jkn->jn', self.dm, U[self.idx]) / self.h[:, None] ** self.mesh.m
        # (m+1)-th derivative ~ divided difference of the piecewise constant u^(m)
        tm = 0.5 * (self.mesh.t[:-1] + self.mesh.t[1:])
        dnext = np.roll(dmu, -1, axis=0) - dmu
        dtn = np.roll(tm, -1) - tm
        dtn[-1] += 1.0
        slope = np.abs(dnext) / dtn[:, None]
        slope = 0.5 * (slope + np.roll(slope, 1, axis=0))
        return np.max(slope, axis=1) ** (1.0 / (self.mesh.m + 1))

    def adapted_mesh(self, U: np.ndarray, floor: float = 0.15) -> Mesh:
        """Equidistribute the error density (with a floor, fraction of its mean)."""
        rho = self.error_density(U)
        rho = rho + floor * max(np.mean(rho), 1e-300)
        cum = np.concatenate([[0.0], np.cumsum(rho * self.h)])
        cum /= cum[-1]
        targets = np.linspace(0.0, 1.0, self.mesh.n_int + 1)
        t = np.interp(targets, cum, self.mesh.t)
        t[0], t[-1] = 0.0, 1.0
        return Mesh(t, self.mesh.m)

    def mesh_error_ratio(self, U: np.ndarray) -> float:
        """max/mean of h * density: 1 for a perfectly equidistributed mesh."""
        e = self.error_density(U) * self.h
        return float(np.max(e) / max(np.mean(e), 1e-300))

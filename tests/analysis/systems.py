"""Textbook systems with known periodic orbits, for the generic machinery tests."""

import numpy as np


class NormalFormHopf:
    """Hopf normal form to fifth order plus a forced, damped third state.

    z' = (mu + i omega) z + c1 |z|^2 z + c2 |z|^4 z,   mu = V - v0,   z = x + i y
    w' = -k w + x^2 y                                  (slaved, does not act back)

    Periodic orbits: mu + a1 r^2 + a2 r^4 = 0 (a = Re c), angular frequency
    omega + b1 r^2 + b2 r^4 (b = Im c); radial Floquet exponent 2 a1 r^2 + 4 a2 r^4;
    w multiplier exp(-k T). With a1 > 0 > a2 the Hopf point is subcritical and the
    branch folds at r^2 = -a1 / (2 a2), mu = a1^2 / (4 a2).
    First Lyapunov coefficient in Kuznetsov's normalisation (x = z q + conj(z q), <q, q> = 1,
    so z = (X + iY)/sqrt(2) and the z-equation has cubic coefficient 2 c1): l1 = 2 a1 / omega.
    """

    n_states = 3

    def __init__(self, omega=2.0, c1=1.0 + 0.5j, c2=-1.0 + 0.0j, v0=2.0, k=1.5):
        self.omega = omega
        self.a1, self.b1 = c1.real, c1.imag
        self.a2, self.b2 = c2.real, c2.imag
        self.v0 = v0
        self.k = k

    def rhs(self, x, V):
        x = np.asarray(x, float)
        X, Y, W = x[0], x[1], x[2]
        mu = V - self.v0
        r2 = X * X + Y * Y
        A = mu + self.a1 * r2 + self.a2 * r2 * r2
        B = self.omega + self.b1 * r2 + self.b2 * r2 * r2
        return np.array([A * X - B * Y, B * X + A * Y, -self.k * W + X * X * Y])

    def jacobian(self, x, V):
        x = np.asarray(x, float)
        single = x.ndim == 1
        if single:
            x = x[:, None]
        X, Y = x[0], x[1]
        mu = V - self.v0
        r2 = X * X + Y * Y
        A = mu + self.a1 * r2 + self.a2 * r2 * r2
        B = self.omega + self.b1 * r2 + self.b2 * r2 * r2
        dA = self.a1 + 2 * self.a2 * r2  # dA/d(r2)
        dB = self.b1 + 2 * self.b2 * r2
        J = np.zeros((x.shape[1], 3, 3))
        J[:, 0, 0] = A + X * dA * 2 * X - Y * dB * 2 * X
        J[:, 0, 1] = -B + X * dA * 2 * Y - Y * dB * 2 * Y
        J[:, 1, 0] = B + X * dB * 2 * X + Y * dA * 2 * X
        J[:, 1, 1] = A + X * dB * 2 * Y + Y * dA * 2 * Y
        J[:, 2, 0] = 2 * X * Y
        J[:, 2, 1] = X * X
        J[:, 2, 2] = -self.k
        return J[0] if single else J

    def dfdV(self, x, V):
        x = np.asarray(x, float)
        return np.array([x[0], x[1], np.zeros_like(x[2])])

    # analytic branch
    def mu_of_r(self, r):
        r2 = r * r
        return -(self.a1 * r2 + self.a2 * r2 * r2)

    def omega_of_r(self, r):
        r2 = r * r
        return self.omega + self.b1 * r2 + self.b2 * r2 * r2

    def radial_exponent(self, r):
        r2 = r * r
        return 2 * self.a1 * r2 + 4 * self.a2 * r2 * r2

    def fold(self):
        r2 = -self.a1 / (2 * self.a2)
        return self.v0 + self.a1 ** 2 / (4 * self.a2), np.sqrt(r2)

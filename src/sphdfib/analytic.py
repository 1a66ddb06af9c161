"""Analytic solutions used by the tests and the validation scripts."""

from __future__ import annotations

import numpy as np


def taylor_green(x, y, t, length, amplitude, nu):
    """Taylor-Green vortex on the periodic square of side ``length``:

        u = -U e^{bt} cos(kx) sin(ky),  v = U e^{bt} sin(kx) cos(ky),
        p = -U^2 e^{2bt} (cos(2kx) + cos(2ky))/4,  k = 2 pi/L, b = -2 nu k^2

    (b = -8 pi^2/Re for L = U = 1). Returns (u, v, p).
    """
    k = 2.0 * np.pi / length
    decay = np.exp(-2.0 * nu * k * k * t)
    u = -amplitude * decay * np.cos(k * x) * np.sin(k * y)
    v = amplitude * decay * np.sin(k * x) * np.cos(k * y)
    p = -0.25 * amplitude**2 * decay**2 * (np.cos(2 * k * x) + np.cos(2 * k * y))
    return u, v, p


def taylor_green_decay_rate(length, nu):
    """Exponential decay rate of |u|max: 2 nu k^2 = 8 pi^2 nu / L^2."""
    return 2.0 * nu * (2.0 * np.pi / length) ** 2


def poiseuille_startup(y, t, width, body_force, nu, n_terms=200):
    """Body-force-driven flow between plates at y = 0 and y = width, started from rest.

        u = F y (L - y)/(2 nu) - sum_{n odd} 4 F L^2/(nu pi^3 n^3) sin(n pi y/L) exp(-n^2 pi^2 nu t/L^2)

    Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214, eq. (21) (written for y in [0, L]).
    """
    y = np.asarray(y, dtype=float)
    L, F = width, body_force
    u = F * y * (L - y) / (2.0 * nu)
    n = 2 * np.arange(n_terms) + 1
    coef = 4.0 * F * L**2 / (nu * np.pi**3 * n**3) * np.exp(-(n**2) * np.pi**2 * nu * t / L**2)
    return u - np.sin(np.outer(y, n) * np.pi / L) @ coef


def couette_startup(y, t, width, wall_speed, nu, n_terms=400):
    """Flow between a fixed plate at y = 0 and one moving at U at y = width, started from rest.

        u = U y/L + sum_n 2U(-1)^n/(n pi) sin(n pi y/L) exp(-n^2 pi^2 nu t/L^2)

    Morris, Fox & Zhu (1997), eq. (22).
    """
    y = np.asarray(y, dtype=float)
    L, U = width, wall_speed
    n = np.arange(1, n_terms + 1)
    coef = 2.0 * U * (-1.0) ** n / (n * np.pi) * np.exp(-(n**2) * np.pi**2 * nu * t / L**2)
    return U * y / L + np.sin(np.outer(y, n) * np.pi / L) @ coef


def hydrostatic_pressure(y, depth, g):
    """p = rho0 g (H - y) below the free surface (rho0 = 1)."""
    return g * (depth - np.asarray(y, dtype=float))

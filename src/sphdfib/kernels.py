"""Smoothing kernels.

The Wendland C2 kernel (Wendland 1995; called "quintic Wendland" in SPH codes) with support
radius 2h:

    W(q) = alpha_d (1 - q/2)^4 (2q + 1),   0 <= q <= 2,  q = r/h
    alpha_2 = 7 / (4 pi h^2),  alpha_3 = 21 / (16 pi h^3)
    dW/dr = (alpha_d / h) (-5 q) (1 - q/2)^3

The pair loops never need dW/dr itself but F(r) = (1/r) dW/dr, because
grad_i W_ij = F(r_ij) (x_i - x_j). For Wendland C2, F = -5 alpha_d / h^2 (1 - q/2)^3, which is
finite at r = 0 and needs no division by r: the self pair contributes exactly zero to every
gradient sum.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SUPPORT_RADIUS = 2.0  # in units of h


@njit(cache=True, inline="always")
def kernel_alpha(h: float, dim: int) -> float:
    """Normalisation alpha_d of Wendland C2 in ``dim`` = 2 or 3 dimensions."""
    if dim == 3:
        return 21.0 / (16.0 * math.pi * h * h * h)
    return 7.0 / (4.0 * math.pi * h * h)


@njit(cache=True, inline="always")
def wendland_c2(r: float, inv_h: float, alpha: float) -> float:
    """W(r) of Wendland C2; zero beyond r = 2h, branch-free."""
    q = r * inv_h
    t = max(0.0, 1.0 - 0.5 * q)
    t2 = t * t
    return alpha * t2 * t2 * (2.0 * q + 1.0)


@njit(cache=True, inline="always")
def wendland_c2_f(r: float, inv_h: float, alpha: float) -> float:
    """F(r) = (1/r) dW/dr of Wendland C2 (negative inside the support, zero beyond)."""
    t = max(0.0, 1.0 - 0.5 * r * inv_h)
    return -5.0 * alpha * inv_h * inv_h * t * t * t


def wendland_c2_np(r: np.ndarray, h: float, dim: int = 2) -> np.ndarray:
    """Vectorised W(r) for post-processing and tests."""
    q = np.asarray(r, dtype=float) / h
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return kernel_alpha(h, dim) * t**4 * (2.0 * q + 1.0)


def wendland_c2_f_np(r: np.ndarray, h: float, dim: int = 2) -> np.ndarray:
    """Vectorised F(r) = (1/r) dW/dr."""
    t = np.clip(1.0 - 0.5 * np.asarray(r, dtype=float) / h, 0.0, None)
    return -5.0 * kernel_alpha(h, dim) / h**2 * t**3

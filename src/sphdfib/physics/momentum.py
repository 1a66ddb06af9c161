"""Momentum equation: pressure gradient and laminar viscosity."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def pressure_pair(m_j, pterm_i, pterm_j, f, dx, dy):
    """-m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij, the symmetric pressure gradient.

    Monaghan (1992), eq. (3.3); momentum-conserving pairwise. ``pterm = p/rho^2``.
    Returns the (x, y) acceleration contribution.
    """
    s = -m_j * (pterm_i + pterm_j) * f
    return s * dx, s * dy


@njit(cache=True, inline="always")
def morris_laplacian_pair(m_j, rho_i, rho_j, du_ji, dv_ji, f):
    """Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214, eq. (10): the Laplacian of velocity

        <lap u>_i = sum_j 4 m_j/(rho_i + rho_j) (u_j - u_i) (x_ji . grad_i W_ij)/|x_ij|^2

    With grad_i W_ij = F r_ij the fraction is exactly -F, finite at r = 0, so Morris' 0.01 h^2
    guard in the denominator is not needed; dropping it removes a 1.5 % low bias of the
    Laplacian at h/dx = 2 (measured on a lattice: 1.970 with the guard, 1.998 without, for
    lap(y^2) = 2). ``du_ji = u_j - u_i``. Returns the (x, y) contribution to <lap u>_i (multiply by
    nu for the acceleration). Read literally, the slides' scalar form has a constant 4x too small
    in 2D (method.md section 4); this is the intended Morris form.
    """
    s = -4.0 * m_j / (rho_i + rho_j) * f
    return s * du_ji, s * dv_ji

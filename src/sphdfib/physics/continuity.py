"""Continuity equation with delta-SPH density diffusion.

All pair terms take F = (1/r) dW/dr and the separation r_ij = x_i - x_j, so that
grad_i W_ij = F r_ij and (x_j - x_i) . grad_i W_ij / |x_ij|^2 = -F exactly (no division by r).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def continuity_pair(m_j, du, dv, f, dx, dy):
    """m_j (u_i - u_j) . grad_i W_ij, the SPH divergence form of Drho/Dt = -rho div u.

    Monaghan (1992), Ann. Rev. Astron. Astrophys. 30, eq. (2.11). ``du = u_i - u_j``.
    """
    return m_j * f * (du * dx + dv * dy)


@njit(cache=True, inline="always")
def density_diffusion_pair(drho_ji, hydro_ji, gsx, gsy, vol_j, f, dx, dy):
    """psi_ij . grad_i W_ij V_j of the renormalised delta-SPH diffusion (without delta h c0).

        psi_ij = 2 (rho_j - rho_i - rho^H_ji) (x_j - x_i)/|x_ij|^2 - (<grad rho>_i^L + <grad rho>_j^L)

    Antuono, Colagrossi, Marrone & Molteni (2010), CPC 181, 532, eq. (9) with the renormalised
    gradient of Randles & Libersky. ``gs = <grad rho>_i^L + <grad rho>_j^L``; zero gradients give
    Molteni & Colagrossi (2009). ``hydro_ji`` = rho^H_j - rho^H_i is the hydrostatic density
    difference subtracted by Fourtakas et al. (2019), Comput. Fluids 190, 346 (zero otherwise).
    """
    return vol_j * (-2.0 * f * (drho_ji - hydro_ji) - f * (gsx * dx + gsy * dy))

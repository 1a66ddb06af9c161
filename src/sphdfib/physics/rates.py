"""Pass 2: acceleration and density diffusion; pass 3: the continuity term.

    pass 2   Du_i/Dt = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij
                       + nu ( <lap u>_i^Morris + c_corr term from pass 1 ) + g + f_body
             D_i     = delta h c0 sum_j psi_ij . grad_i W_ij V_j          (density diffusion)
    pass 3   Drho_i/Dt = sum_j m_j (u_i - u_j) . grad_i W_ij + D_i, with the velocity u^{n+1}

method.md sections 3 and 4. Why the continuity term has a pass of its own: evaluating
div u with the same velocity u^n as the pressure gradient makes the acoustic part of the scheme
a forward-Euler oscillator, which grows as 1 + (c0 k dt)^2 per step; the renormalised
diffusion is fourth order for smooth fields and does not damp the long waves, so the lid-driven
cavity at Re = 100 blew up within 1500 steps. Taking div u from the corrected velocity u^{n+1}
makes the acoustic update symplectic Euler (stable for c0 k dt < 2) at the cost of one light
pass. The forcing of walls and bodies is applied in between (the corrector).
"""

from __future__ import annotations

import numpy as np

from ..kernels import wendland_c2_f
from ..neighbours import (N_RANGES, candidate_bounds, periodic_factors, range_image_shift, stencil_image_shifts,
                          stencil_ranges)
from ..particles import WALL
from ..shares import on_shares, share_kernel
from .continuity import continuity_pair, density_diffusion_pair
from .momentum import morris_laplacian_pair, pressure_pair


@share_kernel(fastmath=True)
def momentum_cells(
    k0, k1, share,
    x, y, u_visc, v_visc, rho, mass, vol, pterm, grad_rho_x, grad_rho_y, visc_corr_x, visc_corr_y,
    cell_start, occupied, n_occupied, trims, candidates, ncx, ncy, period_x, period_y, inv_h, alpha,
    delta_h_c0, hydro_coef_x, hydro_coef_y, nu, accel_x, accel_y, kind, diffuse_with_walls,
    diffusion_rate, ax, ay,
):
    """Pass 2 (gather form). The viscous term uses (u_visc, v_visc): the velocity, except on
    Adami walls where it is the extrapolated no-slip velocity (physics/walls.py).
    ``hydro_coef`` = rho0 g / c0^2 for the Fourtakas variant, else 0.

    ``accel_x, accel_y`` is the uniform acceleration (gravity plus body force).
    With ``diffuse_with_walls`` False the density diffusion skips wall partners: Adami walls take
    their density from the fluid, so diffusing into them is meaningless, and doing so let the
    hydrostatic tank drift (interior pressure error 1.8 % of rho0 g H at t = 10 with wall pairs,
    0.5 % without). A skipped partner enters the diffusion with zero volume. Runs over the
    occupied cells k0..k1-1 (one share, shares.over_shares) with row ``share`` of the
    ``candidates`` buffer (neighbours.py), skipping the
    candidates that pass 1 cut from the ends of each stencil range (``trims``; zero cuts nothing).
    """
    px_on, py_on, _, _ = periodic_factors(period_x, period_y)
    for k in range(k0, k1):
        c = occupied[k]
        bx = candidates[share, 0]
        by = candidates[share, 1]
        bu = candidates[share, 2]
        bv = candidates[share, 3]
        brho = candidates[share, 4]
        bmass = candidates[share, 5]
        bvol = candidates[share, 6]  # the diffusion's V_j: zero for a skipped wall partner
        bpt = candidates[share, 7]
        bgx = candidates[share, 8]
        bgy = candidates[share, 9]
        ranges = stencil_ranges(cell_start, c, ncx, ncy, px_on, py_on)
        shifts = stencil_image_shifts(c, ncx, ncy, period_x, period_y)
        m = 0
        for s in range(N_RANGES):
            shx, shy = range_image_shift(shifts, s)
            lo, hi, off = candidate_bounds(ranges, trims[k], s, m)
            # two loops of five fields: with all ten in one, LLVM kept the copy scalar
            for j in range(lo, hi):
                slot = off + j
                bx[slot] = x[j] + shx
                by[slot] = y[j] + shy
                bu[slot] = u_visc[j]
                bv[slot] = v_visc[j]
                brho[slot] = rho[j]
            for j in range(lo, hi):
                slot = off + j
                bmass[slot] = mass[j]
                bvol[slot] = vol[j] if (kind[j] != WALL or diffuse_with_walls) else 0.0
                bpt[slot] = pterm[j]
                bgx[slot] = grad_rho_x[j]
                bgy[slot] = grad_rho_y[j]
            m += np.int64(hi - lo)
        for i in range(cell_start[c], cell_start[c + 1]):
            xi = x[i]
            yi = y[i]
            uvi = u_visc[i]
            vvi = v_visc[i]
            rhoi = rho[i]
            pti = pterm[i]
            gix = grad_rho_x[i]
            giy = grad_rho_y[i]
            ddiff = 0.0
            apx = 0.0
            apy = 0.0
            lx = 0.0
            ly = 0.0
            for q in range(m):
                dx = xi - bx[q]  # the minimum image: the buffer holds the nearest images
                dy = yi - by[q]
                f = wendland_c2_f(np.sqrt(dx * dx + dy * dy), inv_h, alpha)
                mj = bmass[q]
                # rho^H_j - rho^H_i = rho0 g . (x_j - x_i) / c0^2, x_j - x_i = -(dx, dy)
                hydro = -(hydro_coef_x * dx + hydro_coef_y * dy)
                ddiff += density_diffusion_pair(brho[q] - rhoi, hydro, gix + bgx[q], giy + bgy[q], bvol[q], f, dx, dy)
                px_, py_ = pressure_pair(mj, pti, bpt[q], f, dx, dy)
                apx += px_
                apy += py_
                lxp, lyp = morris_laplacian_pair(mj, rhoi, brho[q], bu[q] - uvi, bv[q] - vvi, f)
                lx += lxp
                ly += lyp
            diffusion_rate[i] = delta_h_c0 * ddiff
            ax[i] = apx + nu * (lx + visc_corr_x[i]) + accel_x
            ay[i] = apy + nu * (ly + visc_corr_y[i]) + accel_y


momentum_pass = on_shares(momentum_cells, "momentum_pass", "n_occupied")


@share_kernel(fastmath=True)
def continuity_cells(k0, k1, share, x, y, u, v, mass, cell_start, occupied, n_occupied, trims, candidates, ncx,
                     ncy, period_x, period_y, inv_h, alpha, diffusion_rate, density_rate):
    """Pass 3: Drho_i/Dt = sum_j m_j (u_i - u_j) . grad_i W_ij + D_i (gather form).

    ``diffusion_rate`` (D_i from pass 2) may be the same array as ``density_rate``: each i reads
    and writes only its own entry. Runs over the occupied cells k0..k1-1 (one share,
    shares.over_shares) with row ``share`` of the ``candidates`` buffer (neighbours.py), skipping
    the candidates that pass 1 cut from the ends of each stencil range (``trims``; zero cuts
    nothing).
    """
    px_on, py_on, _, _ = periodic_factors(period_x, period_y)
    for k in range(k0, k1):
        c = occupied[k]
        bx = candidates[share, 0]
        by = candidates[share, 1]
        bu = candidates[share, 2]
        bv = candidates[share, 3]
        bmass = candidates[share, 4]
        ranges = stencil_ranges(cell_start, c, ncx, ncy, px_on, py_on)
        shifts = stencil_image_shifts(c, ncx, ncy, period_x, period_y)
        m = 0
        for s in range(N_RANGES):
            shx, shy = range_image_shift(shifts, s)
            lo, hi, off = candidate_bounds(ranges, trims[k], s, m)
            for j in range(lo, hi):
                slot = off + j
                bx[slot] = x[j] + shx
                by[slot] = y[j] + shy
                bu[slot] = u[j]
                bv[slot] = v[j]
                bmass[slot] = mass[j]
            m += np.int64(hi - lo)
        for i in range(cell_start[c], cell_start[c + 1]):
            xi = x[i]
            yi = y[i]
            ui = u[i]
            vi = v[i]
            dcont = 0.0
            for q in range(m):
                dx = xi - bx[q]  # the minimum image: the buffer holds the nearest images
                dy = yi - by[q]
                f = wendland_c2_f(np.sqrt(dx * dx + dy * dy), inv_h, alpha)
                dcont += continuity_pair(bmass[q], ui - bu[q], vi - bv[q], f, dx, dy)
            density_rate[i] = dcont + diffusion_rate[i]


continuity_pass = on_shares(continuity_cells, "continuity_pass", "n_occupied")

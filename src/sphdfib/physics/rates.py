"""Pass 2: density rate and acceleration of every particle, fused over one neighbour walk.

    Drho_i/Dt = sum_j m_j (u_i - u_j) . grad_i W_ij + delta h c0 sum_j psi_ij . grad_i W_ij V_j
    Du_i/Dt   = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij
                + nu ( <lap u>_i^Morris + c_corr term from pass 1 ) + g + f_body

method.md sections 3 and 4. The forcing of immersed bodies and walls is applied afterwards by
the scheme (corrector), so these are the rates without forcing for every particle.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..kernels import wendland_c2_f
from ..neighbours import minimum_image, stencil_row, stencil_rows
from .continuity import continuity_pair, density_diffusion_pair
from .momentum import morris_laplacian_pair, pressure_pair


@njit(cache=True, parallel=True, fastmath=True)
def rates_pass(
    x, y, u, v, u_visc, v_visc, rho, mass, vol, pterm, grad_rho_x, grad_rho_y, visc_corr_x, visc_corr_y,
    cell, cell_start, ncx, ncy, period_x, period_y, inv_h, alpha,
    delta_h_c0, hydro_coef_x, hydro_coef_y, nu, accel_x, accel_y,
    density_rate, ax, ay,
):
    """Pass 2 (gather form). The viscous term uses (u_visc, v_visc): the velocity, except on
    Adami walls where it is the extrapolated no-slip velocity (physics/walls.py). ``hydro_coef`` = rho0 g / c0^2 for the Fourtakas variant, else 0.

    ``accel_x, accel_y`` is the uniform acceleration (gravity plus body force).
    """
    n = x.shape[0]
    px_on = period_x > 0.0
    py_on = period_y > 0.0
    inv_px = 1.0 / period_x if px_on else 0.0
    inv_py = 1.0 / period_y if py_on else 0.0
    for i in prange(n):
        xi = x[i]
        yi = y[i]
        ui = u[i]
        vi = v[i]
        uvi = u_visc[i]
        vvi = v_visc[i]
        rhoi = rho[i]
        pti = pterm[i]
        gix = grad_rho_x[i]
        giy = grad_rho_y[i]
        c = cell[i]
        iy = c // ncx
        ix = c - iy * ncx
        dcont = 0.0
        ddiff = 0.0
        apx = 0.0
        apy = 0.0
        lx = 0.0
        ly = 0.0
        rows = stencil_rows(iy, ncy, py_on)
        for r in range(3):
            row = rows[r]
            if row < 0:
                continue
            seg = stencil_row(cell_start, row, ix, ncx, px_on)
            for s in range(3):
                a = np.uint64(seg[2 * s])
                b = np.uint64(seg[2 * s + 1])
                for j in range(a, b):
                    dx = minimum_image(xi - x[j], period_x, inv_px)
                    dy = minimum_image(yi - y[j], period_y, inv_py)
                    r2 = dx * dx + dy * dy
                    f = wendland_c2_f(np.sqrt(r2), inv_h, alpha)
                    mj = mass[j]
                    du = ui - u[j]
                    dv = vi - v[j]
                    dcont += continuity_pair(mj, du, dv, f, dx, dy)
                    # rho^H_j - rho^H_i = rho0 g . (x_j - x_i) / c0^2, x_j - x_i = -(dx, dy)
                    hydro = -(hydro_coef_x * dx + hydro_coef_y * dy)
                    ddiff += density_diffusion_pair(
                        rho[j] - rhoi, hydro, gix + grad_rho_x[j], giy + grad_rho_y[j],
                        vol[j], f, dx, dy,
                    )
                    px_, py_ = pressure_pair(mj, pti, pterm[j], f, dx, dy)
                    apx += px_
                    apy += py_
                    lxp, lyp = morris_laplacian_pair(mj, rhoi, rho[j], u_visc[j] - uvi, v_visc[j] - vvi, f)
                    lx += lxp
                    ly += lyp
        density_rate[i] = dcont + delta_h_c0 * ddiff
        ax[i] = apx + nu * (lx + visc_corr_x[i]) + accel_x
        ay[i] = apy + nu * (ly + visc_corr_y[i]) + accel_y

"""Pass 1: the renormalisation matrix L_i and the renormalised gradients it gives.

    L_i = [ sum_j V_j grad_i W_ij (x) (x_j - x_i) ]^-1                    (Randles & Libersky 1996)
    <grad rho>_i^L = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j              (Antuono et al. 2010)
    G_i^L = sum_j V_j (u_j - u_i) (x) L_i grad_i W_ij                       velocity gradient
    S_i  = sum_j V_j grad_i W_ij                                           kernel-gradient sum

With grad_i W_ij = F(r) (x_i - x_j) the matrix sum is -F V_j r_ij (x) r_ij: symmetric, and equal to
+I on a full lattice (so the plain gradient is the L = I limit). Where the support is badly
truncated (det M below ``DET_MIN``: isolated or splashing particles) L falls back to I, the plain
gradient, as PySPH does (pysph/sph/wc/kernel_correction.py).

The viscous truncation correction of method.md section 4, -C_corr 2 G^L . S, is finished here
because it needs only pass-1 sums: on a free surface it cancels the first-order error of the
Morris Laplacian exactly when G is renormalised.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..kernels import wendland_c2_f
from ..neighbours import minimum_image, stencil_row, stencil_rows

DET_MIN = 1.0e-2  # full support gives det M = 1; a particle with a quarter of its support ~ 0.06


@njit(cache=True, inline="always")
def invert_renormalisation(mxx, mxy, myy):
    """Inverse of the symmetric 2x2 matrix M, or I where M is ill-conditioned."""
    det = mxx * myy - mxy * mxy
    if det < DET_MIN:
        return 1.0, 0.0, 1.0
    inv = 1.0 / det
    return myy * inv, -mxy * inv, mxx * inv


@njit(cache=True, parallel=True, fastmath=True)
def renormalisation_pass(
    x, y, u_visc, v_visc, rho, vol, cell, cell_start, ncx, ncy, period_x, period_y,
    inv_h, alpha, c_corr, renormalise_density, grad_rho_x, grad_rho_y, visc_corr_x, visc_corr_y,
):
    """Pass 1 over all particles (gather form: each i writes only its own outputs).

    Writes <grad rho>^L (zero when ``renormalise_density`` is False, which turns the Antuono
    diffusion into the Molteni-Colagrossi one) and the viscous correction -c_corr 2 G^L . S.
    """
    n = x.shape[0]
    px_on = period_x > 0.0
    py_on = period_y > 0.0
    inv_px = 1.0 / period_x if px_on else 0.0
    inv_py = 1.0 / period_y if py_on else 0.0
    for i in prange(n):
        xi = x[i]
        yi = y[i]
        ui = u_visc[i]
        vi = v_visc[i]
        rhoi = rho[i]
        c = cell[i]
        iy = c // ncx
        ix = c - iy * ncx
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        drx = 0.0
        dry = 0.0
        gxx = 0.0
        gxy = 0.0
        gyx = 0.0
        gyy = 0.0
        sx = 0.0
        sy = 0.0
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
                    rr = np.sqrt(dx * dx + dy * dy)
                    fv = wendland_c2_f(rr, inv_h, alpha) * vol[j]
                    gwx = fv * dx  # V_j grad_i W_ij
                    gwy = fv * dy
                    mxx -= gwx * dx
                    mxy -= gwx * dy
                    myy -= gwy * dy
                    drho = rho[j] - rhoi
                    drx += drho * gwx
                    dry += drho * gwy
                    du = u_visc[j] - ui
                    dv = v_visc[j] - vi
                    gxx += du * gwx
                    gxy += du * gwy
                    gyx += dv * gwx
                    gyy += dv * gwy
                    sx += gwx
                    sy += gwy
        lxx, lxy, lyy = invert_renormalisation(mxx, mxy, myy)
        if renormalise_density:
            grad_rho_x[i] = lxx * drx + lxy * dry
            grad_rho_y[i] = lxy * drx + lyy * dry
        else:
            grad_rho_x[i] = 0.0
            grad_rho_y[i] = 0.0
        # G^L = G_raw L^T (L symmetric), then the correction -c 2 G^L . S
        glxx = gxx * lxx + gxy * lxy
        glxy = gxx * lxy + gxy * lyy
        glyx = gyx * lxx + gyy * lxy
        glyy = gyx * lxy + gyy * lyy
        visc_corr_x[i] = -2.0 * c_corr * (glxx * sx + glxy * sy)
        visc_corr_y[i] = -2.0 * c_corr * (glyx * sx + glyy * sy)

"""Pass 1: the renormalisation matrix L_i and the renormalised gradients it gives.

    L_i = [ sum_j V_j grad_i W_ij (x) (x_j - x_i) ]^-1                    (Randles & Libersky 1996)
    <grad rho>_i^L = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j              (Antuono et al. 2010)
    G_i^L = sum_j V_j (u_j - u_i) (x) L_i grad_i W_ij                       velocity gradient
    S_i  = sum_j V_j grad_i W_ij                                           kernel-gradient sum

With grad_i W_ij = F(r) (x_i - x_j) the matrix sum is -F V_j r_ij (x) r_ij: symmetric, and equal to
+I on a full lattice (so the plain gradient is the L = I limit). Where the support is badly
truncated (det M below ``DET_MIN``: isolated or splashing particles) L falls back to I, the plain
gradient, as PySPH does (pysph/sph/wc/kernel_correction.py).

With shifting on (numerics.shifting > 0), pass 1 also gathers the particle-shifting displacement
of the delta+-SPH model (Sun, Colagrossi, Marrone, Antuono & Zhang 2017, CMAME 315, 25, eq. 11):

    dr_i = -C_shift Ma (2h)^2 sum_j [1 + R (W_ij/W(dx))^n] grad_i W_ij V_j,   R = 0.2, n = 4

Free surface (Marrone et al. 2010, JSC 2010; Sun et al. 2017, section 2.3): a fluid particle whose
smallest eigenvalue of M is below ``LAMBDA_SURFACE`` is a surface particle; a particle with a
surface particle (of the previous step) within 2h is near the surface and is shifted only along
the surface, dr <- (I - n n) dr with n = -S/|S|, so that shifting cannot push particles out of
the free surface. Walls fill the support of their neighbours and keep them off the wall. Why:
a shift with a normal component lifted the free surface of the hydrostatic tank by 3 % and raised
its interior pressure by 7 % of rho0 g H in 10 time units.

The viscous truncation correction of method.md section 4, -C_corr 2 G^L . S, is finished here
because it needs only pass-1 sums: on a free surface it cancels the first-order error of the
Morris Laplacian exactly when G is renormalised.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels import wendland_c2, wendland_c2_f
from ..neighbours import (N_RANGES, REACH_MARGIN, candidate_bounds, cell_trims, periodic_factors,
                          range_image_shift, stencil_image_shifts, stencil_ranges)
from ..shares import on_shares, share_kernel

DET_MIN = 1.0e-2  # full support gives det M = 1; a particle with a quarter of its support ~ 0.06
LAMBDA_SURFACE = 0.75  # smallest eigenvalue of M below which a fluid particle is on the free surface
SHIFT_R = 0.2


@njit(cache=True, inline="always")
def invert_renormalisation(mxx, mxy, myy):
    """Inverse of the symmetric 2x2 matrix M, or I where M is ill-conditioned."""
    det = mxx * myy - mxy * mxy
    if det < DET_MIN:
        return 1.0, 0.0, 1.0
    inv = 1.0 / det
    return myy * inv, -mxy * inv, mxx * inv


@njit(cache=True, inline="always")
def shifting_tensile_pair(rr, gwx, gwy, inv_h, alpha, inv_w_dx):
    """The anti-clustering part of a pair's shifting term, R (W_ij/W(dx))^4 V_j grad_i W_ij
    (Sun et al. 2017, eq. 11), from V_j grad_i W_ij = (gwx, gwy)."""
    wr = wendland_c2(rr, inv_h, alpha) * inv_w_dx
    wr2 = wr * wr
    tensile = SHIFT_R * wr2 * wr2
    return tensile * gwx, tensile * gwy


@njit(cache=True, inline="always")
def renormalisation_pair_sums(xi, yi, ui, vi, rhoi, m, bx, by, bu, bv, brho, bvol, bsurf,
                              inv_h, alpha, inv_w_dx, support, shifting):
    """The pair sums of pass 1 for particle i over the m candidates in the buffer rows:
    M (mxx, mxy, myy), the density-difference sum, the raw velocity gradient and S, and with
    ``shifting`` the shifting's tensile sum (cx, cy) and the count of surface particles of the
    previous step within the support (returned as zero without). Called with a literal flag, so
    that each call site is a loop of its own: without the shifting, W_ij and three of the
    fourteen sums (which do not fit the 16 vector registers) drop out of the loop."""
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
    cx = 0.0
    cy = 0.0
    near = 0.0  # > 0: a surface particle within the support
    for q in range(m):
        dx = xi - bx[q]  # the minimum image: the buffer holds the nearest images
        dy = yi - by[q]
        rr = np.sqrt(dx * dx + dy * dy)
        fv = wendland_c2_f(rr, inv_h, alpha) * bvol[q]
        gwx = fv * dx  # V_j grad_i W_ij
        gwy = fv * dy
        mxx -= gwx * dx
        mxy -= gwx * dy
        myy -= gwy * dy
        drho = brho[q] - rhoi
        drx += drho * gwx
        dry += drho * gwy
        du = bu[q] - ui
        dv = bv[q] - vi
        gxx += du * gwx
        gxy += du * gwy
        gyx += dv * gwx
        gyy += dv * gwy
        sx += gwx
        sy += gwy
        if shifting:
            tx, ty = shifting_tensile_pair(rr, gwx, gwy, inv_h, alpha, inv_w_dx)
            cx += tx
            cy += ty
            near += bsurf[q] * (rr < support)
    return mxx, mxy, myy, drx, dry, gxx, gxy, gyx, gyy, sx, sy, cx, cy, near


@share_kernel(fastmath=True)
def renormalisation_cells(
    k0, k1, share,
    x, y, u_visc, v_visc, rho, vol, cell_start, occupied, n_occupied, trims, candidates,
    ncx, ncy, period_x, period_y,
    inv_h, alpha, c_corr, renormalise_density, shift_coef, inv_w_dx, kind, surface, surface_next,
    grad_rho_x, grad_rho_y, visc_corr_x, visc_corr_y, shift_x, shift_y,
):
    """Pass 1 over all particles (gather form: each i writes only its own outputs).

    Writes <grad rho>^L (zero when ``renormalise_density`` is False, which turns the Antuono
    diffusion into the Molteni-Colagrossi one), the viscous correction -c_corr 2 G^L . S, and the
    shifting displacement of fluid particles (``shift_coef`` = C_shift Ma (2h)^2; 0 disables it;
    ``inv_w_dx`` = 1/W(dx)). ``surface`` holds the free-surface flags of the previous step (read),
    ``surface_next`` receives this step's (written): two buffers, so no thread reads what another
    writes. Without shifting the flags are not needed (they only steer the shift): they are
    neither read nor found, and are written as zero. Runs over the
    ``n_occupied`` cells in ``occupied``, the share k0..k1-1 of them
    (shares.over_shares), with row ``share`` of the candidate buffer ``candidates``
    (neighbours.py). Writes ``trims[k]``, the candidates out of reach at the ends of cell k's
    stencil ranges (neighbours.cell_trims), before copying the rest: passes 2
    and 3 of the same step skip them too.
    """
    px_on, py_on, _, _ = periodic_factors(period_x, period_y)
    support = 2.0 / inv_h
    reach2 = REACH_MARGIN * support * support
    shifting = shift_coef != 0.0
    for k in range(k0, k1):
        c = occupied[k]
        bx = candidates[share, 0]
        by = candidates[share, 1]
        bu = candidates[share, 2]
        bv = candidates[share, 3]
        brho = candidates[share, 4]
        bvol = candidates[share, 5]
        bsurf = candidates[share, 6]  # the surface flags of the previous step, as 0.0 / 1.0
        ranges = stencil_ranges(cell_start, c, ncx, ncy, px_on, py_on)
        shifts = stencil_image_shifts(c, ncx, ncy, period_x, period_y)
        cell_trims(x, y, cell_start, c, ranges, shifts, reach2, trims[k])
        m = 0
        for s in range(N_RANGES):
            shx, shy = range_image_shift(shifts, s)
            lo, hi, off = candidate_bounds(ranges, trims[k], s, m)
            for j in range(lo, hi):
                slot = off + j
                bx[slot] = x[j] + shx
                by[slot] = y[j] + shy
                bu[slot] = u_visc[j]
                bv[slot] = v_visc[j]
                brho[slot] = rho[j]
                bvol[slot] = vol[j]
            if shifting:
                for j in range(lo, hi):
                    bsurf[off + j] = surface[j]
            m += np.int64(hi - lo)
        for i in range(cell_start[c], cell_start[c + 1]):
            xi = x[i]
            yi = y[i]
            rhoi = rho[i]
            # two calls with a literal flag, not one with ``shifting``: each is its own loop
            if shifting:
                sums = renormalisation_pair_sums(xi, yi, u_visc[i], v_visc[i], rhoi, m, bx, by, bu, bv, brho, bvol,
                                                 bsurf, inv_h, alpha, inv_w_dx, support, True)
            else:
                sums = renormalisation_pair_sums(xi, yi, u_visc[i], v_visc[i], rhoi, m, bx, by, bu, bv, brho, bvol,
                                                 bsurf, inv_h, alpha, inv_w_dx, support, False)
            mxx, mxy, myy, drx, dry, gxx, gxy, gyx, gyy, sx, sy, cx, cy, near = sums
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
            if not shifting:
                surface_next[i] = 0
                shift_x[i] = 0.0
                shift_y[i] = 0.0
                continue
            # smallest eigenvalue of the symmetric M: full support when >= LAMBDA_FULL_SUPPORT
            half_tr = 0.5 * (mxx + myy)
            lam = half_tr - np.sqrt(max(0.0, 0.25 * (mxx - myy) ** 2 + mxy * mxy))
            is_surface = kind[i] == 0 and lam < LAMBDA_SURFACE
            surface_next[i] = 1 if is_surface else 0
            dsx = -shift_coef * (sx + cx)
            dsy = -shift_coef * (sy + cy)
            if is_surface or near > 0.0:
                s2 = sx * sx + sy * sy
                if s2 > 0.0:
                    proj = (dsx * sx + dsy * sy) / s2
                    dsx -= proj * sx
                    dsy -= proj * sy
            if kind[i] != 0:
                dsx = 0.0
                dsy = 0.0
            shift_x[i] = dsx
            shift_y[i] = dsy


renormalisation_pass = on_shares(renormalisation_cells, "renormalisation_pass", "n_occupied")

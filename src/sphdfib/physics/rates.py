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

Both passes make each pair once and add its share to both particles (Newton's third law): every
term here is, seen from j, the term seen from i with the partner's mass or volume and the opposite
sign (the continuity term with the same sign). So a cell visits only its half stencil
(neighbours.half_stencil: 13 of the 25 cells), and the pair arithmetic is done half as often as
in the gather form, where each particle sums over all its neighbours and every pair is made
twice. The j's shares go to per-thread accumulators beside the candidate buffer and are added
to the particle arrays once per cell. Two threads must not add to the same particle at once, so
the cells run in bands of cell rows, in phases whose bands write to disjoint particles
(neighbours.band_phases); each particle receives its shares in an order fixed by the grid, so the
results do not depend on the number of threads. Measured against the gather form on the
Taylor-Green vortex (1e5 particles, 2 threads, the two alternating in one process): pass 2 took
0.80-0.85 and pass 3 0.67-0.73 of the time (benchmarks/README.md, 2026-12-23). Pass 1 stays a
gather: its fourteen sums would need fourteen accumulators per particle for the whole pass.
"""

from __future__ import annotations

import numpy as np

from ..kernels import wendland_c2_f
from ..neighbours import HALF_PIECES, band_phases, half_stencil
from ..particles import WALL
from ..shares import LIGHT_SHARE, over_shares, share_kernel
from .continuity import continuity_pair, density_diffusion_pair
from .momentum import morris_laplacian_pair, pressure_pair


@share_kernel(fastmath=True)
def momentum_start(lo, hi, share, visc_corr_x, visc_corr_y, nu, accel_x, accel_y, diffusion_rate, ax, ay):
    """The parts of pass 2's outputs that are no pair sums, before the half-pair phases add theirs:
    a_i = nu c_corr term (pass 1) + the uniform acceleration, and no diffusion yet."""
    for i in range(lo, hi):
        ax[i] = nu * visc_corr_x[i] + accel_x
        ay[i] = nu * visc_corr_y[i] + accel_y
        diffusion_rate[i] = 0.0


@share_kernel(fastmath=True)
def momentum_half_cells(
    k0, k1, share, bands, bounds,
    x, y, u_visc, v_visc, rho, mass, vol, pterm, grad_rho_x, grad_rho_y,
    cell_start, occupied, trims, candidates, pair_sums, ncx, ncy, period_x, period_y, inv_h, alpha,
    delta_h_c0, hydro_coef_x, hydro_coef_y, nu, kind, diffuse_with_walls,
    diffusion_rate, ax, ay,
):
    """Pass 2 over half the pairs (as continuity_half_cells, whose docstring says how): adds to
    (ax, ay) the pressure gradient and nu times the Morris Laplacian, and to diffusion_rate the
    density diffusion, each pair made once. Seen from j, the pressure and viscous terms of a pair
    are those of i with m_i for m_j and the opposite sign, and the diffusion's psi_ij . grad W
    changes sign, with V_i for V_j. The viscous term uses (u_visc, v_visc): the velocity, except on
    Adami walls where it is the extrapolated no-slip velocity (physics/walls.py).
    ``hydro_coef`` = rho0 g / c0^2 for the Fourtakas variant, else 0.

    With ``diffuse_with_walls`` False the density diffusion skips wall partners: Adami walls take
    their density from the fluid, so diffusing into them is meaningless, and doing so let the
    hydrostatic tank drift (interior pressure error 1.8 % of rho0 g H at t = 10 with wall pairs,
    0.5 % without). A skipped partner enters the diffusion with zero volume, from either side.
    momentum_start must have set (ax, ay) and diffusion_rate first.
    """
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
    acc_x = pair_sums[share, 0]
    acc_y = pair_sums[share, 1]
    acc_d = pair_sums[share, 2]
    for band in range(k0, k1):
        b = bands[band]
        for k in range(bounds[b], bounds[b + 1]):
            c = occupied[k]
            n_own = cell_start[c + 1] - cell_start[c]
            los, his, sxs, sys_ = half_stencil(cell_start, c, ncx, ncy, period_x, period_y, trims[k])
            m = np.uint64(0)
            for p in range(HALF_PIECES):
                shx = sxs[p]
                shy = sys_[p]
                lo = np.uint64(los[p])
                hi = np.uint64(his[p])
                off = m - lo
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
                m += hi - lo
            for q in range(m):
                acc_x[q] = 0.0
                acc_y[q] = 0.0
                acc_d[q] = 0.0
            for q in range(n_own):
                xi = bx[q]
                yi = by[q]
                uvi = bu[q]
                vvi = bv[q]
                rhoi = brho[q]
                mi = bmass[q]
                dvi = delta_h_c0 * bvol[q]
                pti = bpt[q]
                gix = bgx[q]
                giy = bgy[q]
                ddiff = 0.0
                sx = 0.0
                sy = 0.0
                for r in range(np.uint64(q + 1), m):  # unsigned: a signed index's wrap test kept it scalar
                    dx = xi - bx[r]  # the minimum image: the buffer holds the nearest images
                    dy = yi - by[r]
                    f = wendland_c2_f(np.sqrt(dx * dx + dy * dy), inv_h, alpha)
                    # rho^H_j - rho^H_i = rho0 g . (x_j - x_i) / c0^2, x_j - x_i = -(dx, dy)
                    hydro = -(hydro_coef_x * dx + hydro_coef_y * dy)
                    psi = density_diffusion_pair(brho[r] - rhoi, hydro, gix + bgx[r], giy + bgy[r], 1.0, f, dx, dy)
                    ddiff += bvol[r] * psi
                    acc_d[r] -= dvi * psi
                    px_, py_ = pressure_pair(1.0, pti, bpt[r], f, dx, dy)
                    lxp, lyp = morris_laplacian_pair(1.0, rhoi, brho[r], bu[r] - uvi, bv[r] - vvi, f)
                    ex = px_ + nu * lxp
                    ey = py_ + nu * lyp
                    sx += bmass[r] * ex
                    sy += bmass[r] * ey
                    acc_x[r] -= mi * ex
                    acc_y[r] -= mi * ey
                acc_x[q] += sx
                acc_y[q] += sy
                acc_d[q] += delta_h_c0 * ddiff
            m = np.uint64(0)
            for p in range(HALF_PIECES):
                lo = np.uint64(los[p])
                hi = np.uint64(his[p])
                off = m - lo
                for j in range(lo, hi):
                    ax[j] += acc_x[off + j]
                    ay[j] += acc_y[off + j]
                    diffusion_rate[j] += acc_d[off + j]
                m += hi - lo


def momentum_pass(x, y, u_visc, v_visc, rho, mass, vol, pterm, grad_rho_x, grad_rho_y, visc_corr_x, visc_corr_y,
                  cell_start, occupied, band_bounds, trims, candidates, pair_sums, ncx, ncy, period_x, period_y,
                  inv_h, alpha, delta_h_c0, hydro_coef_x, hydro_coef_y, nu, accel_x, accel_y, kind,
                  diffuse_with_walls, diffusion_rate, ax, ay):
    """Pass 2: the acceleration without forcing into (ax, ay) and the density diffusion
    delta h c0 sum_j psi_ij . grad_i W_ij V_j into ``diffusion_rate``: momentum_start, then the
    phases of momentum_half_cells, each on the run's threads (shares.py)."""
    over_shares(momentum_start, x.shape[0], visc_corr_x, visc_corr_y, nu, accel_x, accel_y, diffusion_rate, ax, ay,
                min_share=LIGHT_SHARE)
    for bands in band_phases(ncy, period_y > 0.0):
        over_shares(momentum_half_cells, bands.shape[0], bands, band_bounds, x, y, u_visc, v_visc, rho, mass, vol, pterm,
                    grad_rho_x, grad_rho_y, cell_start, occupied, trims, candidates, pair_sums, ncx, ncy, period_x,
                    period_y, inv_h, alpha, delta_h_c0, hydro_coef_x, hydro_coef_y, nu, kind, diffuse_with_walls,
                    diffusion_rate, ax, ay)


@share_kernel(fastmath=True)
def continuity_half_cells(k0, k1, share, bands, bounds, x, y, u, v, mass, cell_start, occupied, trims,
                          candidates, pair_sums, ncx, ncy, period_x, period_y, inv_h, alpha, density_rate):
    """Pass 3 over half the pairs: density_rate += sum_j m_j (u_i - u_j) . grad_i W_ij.

    The pair term t_ij = F(r) (u_i - u_j) . (x_i - x_j) is the same seen from j, so each pair is
    made once (Newton's third law): i gains m_j t_ij and j gains m_i t_ij. A cell visits its half
    stencil (neighbours.half_stencil, with pass 1's cuts): within the cell, the later
    particles; then the cells after it in its row and the two rows above. The j's gains go to an
    accumulator beside the candidate buffer (row 0 of ``pair_sums``, its own array so that its
    read-add-write does not alias the loads) and are added to density_rate once per cell.

    Runs the bands ``bands[k0:k1]`` of one phase (neighbours.band_phases), band b being the
    occupied cells ``bounds[b]..bounds[b+1]`` in order: the bands of a phase write to disjoint
    particles, and every particle receives its sums in an order fixed by the grid, whatever the
    number of threads."""
    bx = candidates[share, 0]
    by = candidates[share, 1]
    bu = candidates[share, 2]
    bv = candidates[share, 3]
    bmass = candidates[share, 4]
    acc = pair_sums[share, 0]
    for band in range(k0, k1):
        b = bands[band]
        for k in range(bounds[b], bounds[b + 1]):
            c = occupied[k]
            n_own = cell_start[c + 1] - cell_start[c]
            los, his, sxs, sys_ = half_stencil(cell_start, c, ncx, ncy, period_x, period_y, trims[k])
            m = np.uint64(0)
            for p in range(HALF_PIECES):
                shx = sxs[p]
                shy = sys_[p]
                lo = np.uint64(los[p])
                hi = np.uint64(his[p])
                off = m - lo
                for j in range(lo, hi):
                    slot = off + j
                    bx[slot] = x[j] + shx
                    by[slot] = y[j] + shy
                    bu[slot] = u[j]
                    bv[slot] = v[j]
                    bmass[slot] = mass[j]
                m += hi - lo
            # one zeroing per cell: inside the copy loops LLVM made it a memset call per range
            for q in range(m):
                acc[q] = 0.0
            # the cell's own particles are the first n_own slots, unshifted
            for q in range(n_own):
                xi = bx[q]
                yi = by[q]
                ui = bu[q]
                vi = bv[q]
                mi = bmass[q]
                dcont = 0.0
                for r in range(np.uint64(q + 1), m):  # unsigned: a signed index's wrap test kept it scalar
                    dx = xi - bx[r]
                    dy = yi - by[r]
                    f = wendland_c2_f(np.sqrt(dx * dx + dy * dy), inv_h, alpha)
                    t = continuity_pair(1.0, ui - bu[r], vi - bv[r], f, dx, dy)
                    dcont += bmass[r] * t
                    acc[r] += mi * t
                acc[q] += dcont
            m = np.uint64(0)
            for p in range(HALF_PIECES):
                lo = np.uint64(los[p])
                hi = np.uint64(his[p])
                off = m - lo
                for j in range(lo, hi):
                    density_rate[j] += acc[off + j]
                m += hi - lo


def continuity_pass(x, y, u, v, mass, cell_start, occupied, band_bounds, trims, candidates, pair_sums, ncx, ncy,
                    period_x, period_y, inv_h, alpha, density_rate):
    """Pass 3: adds the continuity term of the velocity (u, v) to ``density_rate`` (which holds
    pass 2's density diffusion in the step), over the phases of continuity_half_cells, each on
    the run's threads (shares.py)."""
    for bands in band_phases(ncy, period_y > 0.0):
        over_shares(continuity_half_cells, bands.shape[0], bands, band_bounds, x, y, u, v, mass, cell_start, occupied,
                    trims, candidates, pair_sums, ncx, ncy, period_x, period_y, inv_h, alpha, density_rate)

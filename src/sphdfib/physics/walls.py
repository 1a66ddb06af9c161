"""Wall boundary condition of Adami, Hu & Adams (2012), J. Comput. Phys. 231, 7057.

Wall particles are kept at their prescribed velocity u_wall in the continuity equation, but the
viscous term sees the extrapolated velocity

    u_visc_w = 2 u_wall - u~_w,   u~_w = sum_f u_f W_wf / sum_f W_wf           (eq. 22-23)

so that the no-slip condition holds on the wall surface (half a spacing outside the last fluid
row) rather than half a spacing inside the wall. The wall pressure is the Shepard extrapolation
of the fluid pressure with the hydrostatic (and wall-acceleration) correction

    p_w = ( sum_f p_f W_wf + (g - a_w) . sum_f rho_f (x_w - x_f) W_wf ) / sum_f W_wf   (eq. 27)

and the wall density follows from the EOS. Why: with plain forced wall particles at u_wall
(DualSPHysics' dynamic boundaries) the Poiseuille start-up is off by 6.5 % of u_max at
dx = 1/40 (a slip of about half a spacing); with this condition it is within 0.5 %
(validation numbers in tests/test_physics.py and README).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels import wendland_c2
from ..neighbours import N_RANGES, minimum_image, periodic_factors, stencil_ranges
from ..particles import BODY, FLUID, WALL
from ..shares import on_shares, share_kernel


@njit(cache=True, inline="always")
def wall_gradient_extension(us, vs, zeta, s2, s3, s4, au1, au2, av1, av2, du_mean, dv_mean, eta_mean):
    """Viscous velocity of a wall particle at depth zeta: the fluid's velocity extended linearly
    through the wall surface with its wall-normal gradient a,

        u_visc = u_wall - a zeta,   u_f - u_wall = a eta + b eta^2   (weighted least squares)

    over the fluid neighbours f at distance eta from the surface (weights W_wf; the sums
    s_k = sum W eta^k, au_k = sum W (u_f - u_wall) eta^k; the Shepard means u~ - u_wall and
    eta~ for the fallback). Adami's mirror 2 u_wall - u~ is the
    same extension with the gradient (u~ - u_wall)/zeta: it assumes the mean fluid neighbour lies
    as far from the surface as the wall particle does, which holds only for the first layer, so
    deeper layers get too small a velocity and the wall stress of a layer a few spacings thick
    comes out low (lattice, h/dx = 2, tanh layer of thickness 3 dx: -6.4 % with the mirror,
    -0.9 % with this; tests/test_walls.py). Where the neighbours span too few distances for the
    quadratic (one row), the gradient is the secant (u~ - u_wall)/eta~ instead; exact for a
    linear profile either way.
    """
    det = s2 * s4 - s3 * s3
    if det > 1e-6 * s2 * s4:
        a_u = (au1 * s4 - au2 * s3) / det
        a_v = (av1 * s4 - av2 * s3) / det
    else:
        a_u = du_mean / eta_mean
        a_v = dv_mean / eta_mean
    return us - a_u * zeta, vs - a_v * zeta


@share_kernel(fastmath=True)
def wall_boundary_particles(
    lo, hi, share,
    x, y, u, v, rho, kind, us, vs, cell, cell_start, ncx, ncy, period_x, period_y,
    inv_h, alpha, c0, p_background, gx, gy, adami_walls, extrapolate_bodies, body_surface_velocity,
    wall_gradient, normal_ghost, xlo, xhi, ylo, yhi, u_visc, v_visc, u_mirror, v_mirror,
    body_gradient, body_nx, body_ny, body_depth,
):
    """Extrapolated viscous velocity and density of wall particles (fluid: u_visc = u).

    Fluid pressures are computed here from the EOS on the fly, p_f = c0^2 (rho_f - 1) + p_b, so the
    pass needs no pressure array; the wall density is set so that the EOS returns p_w.
    Walls move at constant velocity here (a_w = 0). With ``extrapolate_bodies`` the forced
    particles of immersed bodies get the same extrapolated viscous velocity (their density still
    follows the continuity equation, as DFIB particles).

    The mirror u_visc = 2 u_surface - u~ must use the solid velocity at the surface point between
    the particle and its fluid neighbours. For walls and translating bodies that is the particle's
    own u_s. A rotating body's particle at depth d moves slower than its surface by omega d, which
    puts the no-slip surface about a quarter spacing inside the body (circular Couette: the torque
    3 % low at D/dx = 40, tests/test_bodies.py). With ``body_surface_velocity`` the caller has put
    the rigid velocity at each body particle's nearest surface point in (u_visc, v_visc) on entry
    (scheme.DeltaSPHScheme.set_body_surface_velocity), and body particles mirror that instead.

    With ``wall_gradient`` a wall particle extends the fluid's velocity linearly instead,
    u_visc = u_wall - a zeta (:func:`wall_gradient_extension`), where zeta is its distance from
    the fluid box [xlo, xhi] x [ylo, yhi] and a the wall-normal gradient fitted to its fluid
    neighbours. With ``body_gradient`` body particles do the same about their nearest surface
    point, at depth ``body_depth`` along the unit normal (``body_nx``, ``body_ny``) into the body
    (scheme.DeltaSPHScheme.set_body_normals). The mirror of every wall particle then goes to
    (u_mirror, v_mirror) for the continuity term (integrate.continuity_velocity), which keeps it:
    the mirror doubles the normal approach velocity, the guard against penetration, where the
    extension of a normal component that vanishes at the wall with its gradient would not. With
    ``normal_ghost`` what goes there is the fluid's u~ with only its normal component (relative
    to the wall's) mirrored, u~ - 2 ((u~ - u_w).n) n, n the normal of the fluid box at the
    particle (integrate.continuity_velocity says why).
    """
    px_on, py_on, inv_px, inv_py = periodic_factors(period_x, period_y)
    c2 = c0 * c0
    for i in range(lo, hi):
        is_body = kind[i] == BODY
        if not ((kind[i] == WALL and adami_walls) or (is_body and extrapolate_bodies)):
            u_visc[i] = u[i]
            v_visc[i] = v[i]
            continue
        xi = x[i]
        yi = y[i]
        # the particle's depth below the solid's surface and the unit normal into the solid:
        # for walls from the fluid box, for bodies from set_body_normals
        nxw = 0.0
        nyw = 0.0
        zeta = 0.0
        if is_body:
            if body_gradient:
                nxw = body_nx[i]
                nyw = body_ny[i]
                zeta = body_depth[i]
            fit = body_gradient and zeta > 0.0
        else:
            if wall_gradient or normal_ghost:
                nxw = xi - min(max(xi, xlo), xhi)
                nyw = yi - min(max(yi, ylo), yhi)
                zeta = np.sqrt(nxw * nxw + nyw * nyw)
                if zeta > 0.0:
                    nxw /= zeta
                    nyw /= zeta
            fit = wall_gradient and zeta > 0.0
        # the solid's velocity at the surface point between the particle and its fluid neighbours
        surface_u = us[i]
        surface_v = vs[i]
        if is_body and body_surface_velocity:
            surface_u = u_visc[i]
            surface_v = v_visc[i]
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        s4 = 0.0
        au1 = 0.0
        au2 = 0.0
        av1 = 0.0
        av2 = 0.0
        sw = 0.0
        su = 0.0
        sv = 0.0
        sp = 0.0
        srx = 0.0
        sry = 0.0
        ranges = stencil_ranges(cell_start, cell[i], ncx, ncy, px_on, py_on)
        for s in range(N_RANGES):
            for j in range(np.uint64(ranges[2 * s]), np.uint64(ranges[2 * s + 1])):
                dx = minimum_image(xi - x[j], period_x, inv_px)
                dy = minimum_image(yi - y[j], period_y, inv_py)
                w = wendland_c2(np.sqrt(dx * dx + dy * dy), inv_h, alpha)
                w = w if kind[j] == FLUID else 0.0
                sw += w
                su += u[j] * w
                sv += v[j] * w
                sp += (c2 * (rho[j] - 1.0) + p_background) * w
                srx += rho[j] * dx * w
                sry += rho[j] * dy * w
                if fit and w > 0.0:
                    # the fluid particle's distance from the wall surface, along the normal
                    eta = dx * nxw + dy * nyw - zeta
                    e2 = eta * eta
                    s1 += w * eta
                    s2 += w * e2
                    s3 += w * e2 * eta
                    s4 += w * e2 * e2
                    au1 += w * (u[j] - surface_u) * eta
                    au2 += w * (u[j] - surface_u) * e2
                    av1 += w * (v[j] - surface_v) * eta
                    av2 += w * (v[j] - surface_v) * e2
        if sw > 0.0:
            inv = 1.0 / sw
            u_visc[i] = 2.0 * surface_u - su * inv
            v_visc[i] = 2.0 * surface_v - sv * inv
            if normal_ghost and not is_body and zeta > 0.0:
                # reflect only the normal component (relative to the wall's): the ghost field
                # is then divergence-free with the fluid's, where the full mirror adds
                # -2 du_t/dt along a wall on which the tangential flow varies (corners)
                dun = (su * inv - surface_u) * nxw + (sv * inv - surface_v) * nyw
                u_mirror[i] = su * inv - 2.0 * dun * nxw
                v_mirror[i] = sv * inv - 2.0 * dun * nyw
            elif (wall_gradient or normal_ghost) and not is_body:
                u_mirror[i] = u_visc[i]
                v_mirror[i] = v_visc[i]
            if fit and s1 > 0.0:
                u_visc[i], v_visc[i] = wall_gradient_extension(surface_u, surface_v, zeta, s2, s3, s4,
                                                               au1, au2, av1, av2, su * inv - surface_u,
                                                               sv * inv - surface_v, s1 * inv)
            if not is_body:
                p_w = (sp + gx * srx + gy * sry) * inv
                rho[i] = 1.0 + (p_w - p_background) / c2
        else:
            u_visc[i] = surface_u
            v_visc[i] = surface_v
            if (wall_gradient or normal_ghost) and not is_body:
                u_mirror[i] = surface_u
                v_mirror[i] = surface_v
            if not is_body:
                rho[i] = 1.0


wall_boundary_pass = on_shares(wall_boundary_particles, "wall_boundary_pass", "x")

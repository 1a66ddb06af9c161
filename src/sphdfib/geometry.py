"""Particle generation: fluid lattices and wall layers, from a case.

Fluid fills the box [0, L] x [0, H] (or up to the fill height) on a square lattice at cell
centres, (i + 1/2) dx, so the box faces lie half a spacing from the outermost particles. Walls
are ``Case.wall_layers`` layers of forced particles on the same lattice outside the box; the
no-slip surface then sits on the box face. Side walls own the corner blocks, so a moving lid
spans exactly 0 <= x <= L (the Ghia et al. geometry).
"""

from __future__ import annotations

import math

import numpy as np

from .case import Case, CaseError
from .neighbours import CellGrid
from .particles import FLUID, WALL, ParticleSet

#: index of each wall side, stored in ParticleSet.body for wall particles
WALL_SIDES = ("bottom", "top", "left", "right")


def lattice(x0: float, x1: float, y0: float, y1: float, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centred square lattice covering [x0, x1] x [y0, y1]."""
    nx = int(round((x1 - x0) / dx))
    ny = int(round((y1 - y0) / dx))
    xs = x0 + (np.arange(nx) + 0.5) * dx
    ys = y0 + (np.arange(ny) + 0.5) * dx
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    return gx.ravel(), gy.ravel()


def _fill_height_lattice(case: Case) -> tuple[np.ndarray, np.ndarray]:
    d, dx = case.domain, case.dx
    depth = case.water_depth
    ny = int(math.floor(depth / dx + 1e-9))
    if ny < 1:
        raise CaseError("domain.fill_height is less than one particle spacing")
    return lattice(0.0, d.length, 0.0, ny * dx, dx)


def wall_blocks(case: Case) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(side, x, y) of every wall block, side walls including the corners."""
    d, dx, t = case.domain, case.dx, case.wall_layers * case.dx
    walls = case.walls.present()
    y_lo = -t if "bottom" in walls else 0.0
    y_hi = d.height + t if "top" in walls else d.height
    blocks = []
    if "bottom" in walls:
        blocks.append(("bottom", *lattice(0.0, d.length, -t, 0.0, dx)))
    if "top" in walls:
        blocks.append(("top", *lattice(0.0, d.length, d.height, d.height + t, dx)))
    if "left" in walls:
        blocks.append(("left", *lattice(-t, 0.0, y_lo, y_hi, dx)))
    if "right" in walls:
        blocks.append(("right", *lattice(d.length, d.length + t, y_lo, y_hi, dx)))
    return blocks


def initial_velocity(case: Case, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial (u, v, p) of the fluid from the named initial condition."""
    f = case.fluid
    zeros = np.zeros_like(x)
    if f.initial_condition == "uniform":
        return zeros + f.initial_velocity[0], zeros + f.initial_velocity[1], zeros
    if f.initial_condition == "taylor_green":
        from .analytic import taylor_green

        return taylor_green(x, y, 0.0, case.domain.length, f.taylor_green_amplitude, case.nu)
    return zeros, zeros.copy(), zeros.copy()


def hydrostatic_density(case: Case, y: np.ndarray) -> np.ndarray:
    """rho = 1 + |g| (H_w - y)/c0^2 below the free surface (method.md section 7), 1 above."""
    g = case.g_magnitude
    if g == 0.0:
        return np.ones_like(y)
    if case.fluid.gravity[0] != 0.0:
        raise CaseError("fluid.gravity must point in -y (x component 0) for the hydrostatic start")
    depth = case.water_depth if case.domain.fill_height is not None else case.domain.height
    return 1.0 + g * np.clip(depth - y, 0.0, None) / case.c0**2


def build_particles(case: Case) -> ParticleSet:
    """All particles of a case: fluid first, then the wall blocks."""
    dx = case.dx
    xf, yf = _fill_height_lattice(case) if case.domain.fill_height is not None else lattice(
        0.0, case.domain.length, 0.0, case.domain.height, dx)
    uf, vf, pf = initial_velocity(case, xf, yf)
    xs, ys, us_, vs_, kinds = [xf], [yf], [np.zeros_like(xf)], [np.zeros_like(xf)], [np.full(xf.size, FLUID)]
    groups = [np.full(xf.size, -1)]
    for side, xw, yw in wall_blocks(case):
        wall = getattr(case.walls, side)
        vel = np.array(wall.velocity) * wall.speed_factor(0.0)
        groups.append(np.full(xw.size, WALL_SIDES.index(side)))
        xs.append(xw)
        ys.append(yw)
        us_.append(np.full(xw.size, vel[0]))
        vs_.append(np.full(xw.size, vel[1]))
        kinds.append(np.full(xw.size, WALL))
    x, y = np.concatenate(xs), np.concatenate(ys)
    us, vs, kind = np.concatenate(us_), np.concatenate(vs_), np.concatenate(kinds)
    is_fluid = kind == FLUID
    u = np.where(is_fluid, np.concatenate([uf] + [np.zeros(a.size) for a in xs[1:]]), us)
    v = np.where(is_fluid, np.concatenate([vf] + [np.zeros(a.size) for a in xs[1:]]), vs)
    rho = hydrostatic_density(case, y)
    if case.fluid.initial_condition == "taylor_green":
        rho[: xf.size] = 1.0 + pf / case.c0**2
    mass = np.full(x.size, dx * dx) * rho  # uniform volume dx^2 at the initial density
    eta = (kind != FLUID).astype(float)
    return ParticleSet(x=x, y=y, u=u, v=v, rho=rho, mass=mass, eta=eta, us=us, vs=vs,
                       x_ref=x.copy(), y_ref=y.copy(), kind=kind, body=np.concatenate(groups))


def cell_grid(case: Case) -> CellGrid:
    """Cell grid covering the fluid box and its walls (cells of side >= 2h)."""
    d, t = case.domain, case.wall_layers * case.dx
    walls = case.walls.present()
    xmin = -t if "left" in walls else 0.0
    xmax = d.length + t if "right" in walls else d.length
    ymin = -t if "bottom" in walls else 0.0
    ymax = d.height + t if "top" in walls else d.height
    return CellGrid.covering(xmin, xmax, ymin, ymax, 2.0 * case.h,
                             period_x=d.length if d.periodic_x else 0.0,
                             period_y=d.height if d.periodic_y else 0.0)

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

from .bodies import Body, Circle, Fixed, Harmonic, Polygon, Rectangle, Rotation, Tabulated, Towing
from .case import BodySpec, Case, CaseError
from .neighbours import CellGrid
from .particles import BODY, FLUID, WALL, ParticleSet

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
    """The water: the lattice up to fill_height (a whole number of spacings), over fill_length.

    A standing wave stretches each lattice column to its initial surface, y -> y (H + eta(x))/H
    with eta = a cos(k x), so the surface is smooth at any spacing (cutting the lattice at the
    surface would move it in steps of dx); the particle volumes are scaled by the same factor
    (``fill_volume_scale``)."""
    d, dx, f = case.domain, case.dx, case.fluid
    depth = case.water_depth
    ny = int(math.floor(depth / dx + 1e-9))
    if ny < 1:
        raise CaseError("domain.fill_height is less than one particle spacing")
    length = d.fill_length if d.fill_length is not None else d.length
    if int(round(length / dx)) < 1:
        raise CaseError("domain.fill_length is less than one particle spacing")
    x, y = lattice(0.0, length, 0.0, ny * dx, dx)
    if f.initial_condition != "standing_wave":
        return x, y
    return x, y * fill_volume_scale(case, x)


def fill_volume_scale(case: Case, x: np.ndarray) -> np.ndarray | float:
    """Volume factor (H + eta(x))/H of the stretched standing-wave columns, 1 otherwise."""
    if case.fluid.initial_condition != "standing_wave":
        return 1.0
    depth = int(math.floor(case.water_depth / case.dx + 1e-9)) * case.dx
    return (depth + standing_wave_surface(case, x)) / depth


def standing_wave_surface(case: Case, x: np.ndarray) -> np.ndarray:
    """Initial elevation a cos(k x), k = mode pi / L, of the standing-wave initial condition."""
    f = case.fluid
    return f.wave_amplitude * np.cos(f.wave_mode * math.pi / case.domain.length * x)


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


def wall_profile(case: Case, side: str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The share of ``walls.<side>.velocity`` that the wall particles at (x, y) carry: its
    ``profile`` at their fraction of the wall's length (along x for bottom and top, along y for
    left and right)."""
    d = case.domain
    s = x / d.length if side in ("bottom", "top") else y / d.height
    return getattr(case.walls, side).profile_factor(s)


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


def standing_wave_density(case: Case, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """rho = 1 + p/c0^2 of a linear standing wave at rest (its extreme of elevation):

        p = g (H - y) + g a cos(k x) cosh(k y) / cosh(k H)        (y from the bottom)

    the hydrostatic pressure plus the dynamic pressure of the mode, which makes p = g eta at the
    mean level y = H: the linear free-surface condition (p = 0 on the displaced surface to O(ka))."""
    f, g = case.fluid, case.g_magnitude
    depth = case.water_depth
    k = f.wave_mode * math.pi / case.domain.length
    p = g * (depth - y) + g * f.wave_amplitude * np.cos(k * x) * np.cosh(k * y) / np.cosh(k * depth)
    return 1.0 + np.clip(p, 0.0, None) / case.c0**2


def build_particles(case: Case, bodies: list[Body] | None = None) -> ParticleSet:
    """All particles of a case: fluid first, then the wall blocks, then the bodies.

    Fluid lattice points inside a body (signed distance < 0) are removed; the body is filled
    with its own body-conforming particles (rings for a circle) of exact total volume.
    """
    dx = case.dx
    xf, yf = _fill_height_lattice(case) if case.domain.fill_height is not None else lattice(
        0.0, case.domain.length, 0.0, case.domain.height, dx)
    bodies = build_bodies(case) if bodies is None else bodies
    if bodies:
        check_body_placement(case, bodies)
    body_blocks = []
    for index, b in enumerate(bodies):
        st = b.motion.state(0.0)
        c, sn = math.cos(st.theta + b.initial_angle), math.sin(st.theta + b.initial_angle)
        # signed distance in body coordinates of each fluid point
        rx, ry = xf - st.x, yf - st.y
        inside = b.shape.signed_distance(c * rx + sn * ry, -sn * rx + c * ry) < 0.0
        xf, yf = xf[~inside], yf[~inside]
        bx, by, bvol = b.shape.fill(dx)
        px, py, pu, pv = b.particles_at(bx, by, 0.0)
        body_blocks.append((index, bx, by, bvol, px, py, pu, pv))
    uf, vf, pf = initial_velocity(case, xf, yf)
    xs, ys, us_, vs_, kinds = [xf], [yf], [np.zeros_like(xf)], [np.zeros_like(xf)], [np.full(xf.size, FLUID)]
    groups = [np.full(xf.size, -1)]
    for side, xw, yw in wall_blocks(case):
        wall = getattr(case.walls, side)
        share = wall.speed_factor(0.0) * wall_profile(case, side, xw, yw)
        groups.append(np.full(xw.size, WALL_SIDES.index(side)))
        xs.append(xw)
        ys.append(yw)
        us_.append(share * wall.velocity[0])
        vs_.append(share * wall.velocity[1])
        kinds.append(np.full(xw.size, WALL))
    n_no_body = sum(a.size for a in xs)
    vols = [np.full(n_no_body, dx * dx)]
    if case.domain.fill_height is not None:
        vols[0][: xf.size] *= fill_volume_scale(case, xf)
    xr, yr = [np.concatenate(xs)], [np.concatenate(ys)]
    for index, bx, by, bvol, px, py, pu, pv in body_blocks:
        xs.append(px)
        ys.append(py)
        us_.append(pu)
        vs_.append(pv)
        kinds.append(np.full(px.size, BODY))
        groups.append(np.full(px.size, index))
        vols.append(bvol)
        xr.append(bx)
        yr.append(by)
    x, y = np.concatenate(xs), np.concatenate(ys)
    us, vs, kind = np.concatenate(us_), np.concatenate(vs_), np.concatenate(kinds)
    is_fluid = kind == FLUID
    u = np.where(is_fluid, np.concatenate([uf] + [np.zeros(a.size) for a in xs[1:]]), us)
    v = np.where(is_fluid, np.concatenate([vf] + [np.zeros(a.size) for a in xs[1:]]), vs)
    rho = hydrostatic_density(case, y)
    if case.fluid.initial_condition == "standing_wave":
        rho[: xf.size] = standing_wave_density(case, xf, yf)
    if case.fluid.initial_condition == "taylor_green":
        rho[: xf.size] = 1.0 + pf / case.c0**2
    mass = np.concatenate(vols) * rho  # lattice volume dx^2, body-conforming volumes in bodies
    eta = (kind != FLUID).astype(float)
    # reference positions: lattice positions for fluid and walls, body coordinates for bodies
    return ParticleSet(x=x, y=y, u=u, v=v, rho=rho, mass=mass, eta=eta, us=us, vs=vs,
                       x_ref=np.concatenate(xr), y_ref=np.concatenate(yr), kind=kind, body=np.concatenate(groups))


def make_body(case: Case, name: str, spec: BodySpec, case_dir: str | None = None) -> Body:
    """The Body (shape + motion) of one case entry."""
    if spec.shape == "circle":
        shape = Circle(0.5 * spec.diameter)
    elif spec.shape == "rectangle":
        shape = Rectangle(spec.width, spec.height)
    else:
        shape = Polygon(tuple(tuple(v) for v in spec.vertices))
    m, c = spec.motion, tuple(spec.centre)
    if m.type == "fixed":
        motion = Fixed(c)
    elif m.type == "harmonic":
        norm = math.hypot(*m.direction)
        motion = Harmonic.from_kc(c, m.kc, shape.size, m.max_velocity or case.fluid.reference_velocity,
                                  (m.direction[0] / norm, m.direction[1] / norm))
    elif m.type == "towing":
        motion = Towing(c, tuple(m.velocity), m.ramp_time)
    elif m.type == "rotation":
        motion = Rotation(c, m.omega, m.ramp_time)
    else:
        from pathlib import Path

        path = Path(m.file)
        if not path.is_absolute() and case_dir is not None:
            path = Path(case_dir) / path
        try:
            motion = Tabulated(path, offset=c)
        except ValueError as exc:
            raise CaseError(f"bodies.{name}.motion.file: {exc}") from None
    ref = spec.reference_length or shape.size
    return Body(name, shape, motion, initial_angle=spec.angle, reference_length=ref, reference_velocity=(
        m.max_velocity or case.fluid.reference_velocity) if m.type == "harmonic" else case.fluid.reference_velocity)


def build_bodies(case: Case, case_dir: str | None = None, motions: dict | None = None) -> list[Body]:
    """Bodies of a case, in the order of the case file (the index stored in ParticleSet.body).

    ``motions`` (Python API only) maps a body name to any motion object with ``state(t)`` (for
    example ``bodies.UserMotion``); it replaces the motion of that case entry, whose shape,
    centre and angle stay those of the case."""
    motions = dict(motions or {})
    unknown = sorted(set(motions) - set(case.bodies))
    if unknown:
        raise CaseError(f"motions: no body named {', '.join(map(repr, unknown))} in the case "
                        f"(bodies: {sorted(case.bodies)})")
    for name, motion in motions.items():
        if not callable(getattr(motion, "state", None)):
            raise CaseError(f"motions[{name!r}]: {type(motion).__name__} has no state(t) method "
                            "(use sphdfib.bodies.UserMotion(position, velocity, acceleration))")
    out = []
    for name, spec in case.bodies.items():
        if name in motions:  # the case's own motion is not built (a motion file need not exist)
            spec = spec.model_copy(update={"motion": spec.motion.model_copy(update={"type": "fixed", "file": None})})
        body = make_body(case, name, spec, case_dir)
        if name in motions:
            body.motion = motions[name]
        out.append(body)
    return out


def check_body_placement(case: Case, bodies: list[Body]) -> None:
    """A body must stay inside the fluid box, off the walls and off other bodies for its motion.

    Checked on the body's bounding circle, with a clearance of one kernel support to walls and
    between bodies, at instants close enough that no body moves more than dx/2 between two of
    them (`placement_times`).
    """
    d, support = case.domain, 2.0 * case.h
    times = placement_times(case, bodies)
    walls = case.walls.present()
    track = {}
    for b in bodies:
        states = [b.motion.state(float(t)) for t in times]
        cx = np.array([s.x for s in states])
        cy = np.array([s.y for s in states])
        speed = max(float(np.hypot(s.u, s.v)) for s in states)
        if case.numerics.sound_speed is None and 2.0 * speed > case.expected_speed * (1.0 + 1e-9):
            # the flow round a moving body reaches about twice its speed (method.md section 5)
            raise CaseError(f"bodies.{b.name}: the body moves at up to {speed:.4g}, but the sound speed is set "
                            f"for flow speeds up to {case.expected_speed:.4g}; set numerics.max_expected_speed "
                            f">= {2.0 * speed:.4g} (twice the body speed) to keep the Mach number below 0.1")
        r = b.shape.bounding_radius
        track[b.name] = (cx, cy, r)
        for axis, lo, hi, periodic, lo_wall, hi_wall in (
                ("x", cx - r, cx + r, d.periodic_x, "left", "right"),
                ("y", cy - r, cy + r, d.periodic_y, "bottom", "top")):
            if periodic:
                continue
            length = d.length if axis == "x" else d.height
            lo_clear = support if lo_wall in walls else 0.0
            hi_clear = support if hi_wall in walls else 0.0
            if lo.min() < lo_clear or hi.max() > length - hi_clear:
                when = float(times[np.argmax((lo < lo_clear) | (hi > length - hi_clear))])
                what = "overlaps a wall" if (lo_wall in walls or hi_wall in walls) else "leaves the domain"
                raise CaseError(f"bodies.{b.name}: the body {what} in {axis} at t = {when:.4g} "
                                f"(it must stay {support:g} = 2h clear of walls and inside 0..{length:g})")
        if case.domain.fill_height is not None and (cy + r).max() > case.domain.fill_height:
            raise CaseError(f"bodies.{b.name}: the body rises above the free surface "
                            f"(domain.fill_height = {case.domain.fill_height:g})")
        zone = case.damping
        if zone is not None and (zone.left > 0 or zone.right > 0):
            lo, hi = cx - r, cx + r
            if (zone.left > 0 and lo.min() < zone.left) or (zone.right > 0 and hi.max() > d.length - zone.right):
                raise CaseError(f"bodies.{b.name}: the body's path ({lo.min():.4g} <= x <= {hi.max():.4g}) enters a "
                                f"damping zone (damping.left = {zone.left:g}, damping.right = {zone.right:g} from "
                                f"the ends of a tank {d.length:g} long)")
    names = list(track)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ax_, ay_, ra = track[a]
            bx_, by_, rb = track[b]
            gap = np.hypot(ax_ - bx_, ay_ - by_) - ra - rb
            if gap.min() < support:
                raise CaseError(f"bodies.{a} and bodies.{b} overlap or come closer than 2h = {support:g} "
                                f"at t = {float(times[np.argmin(gap)]):.4g}")


#: the most instants the placement check samples (a body faster than dx/2 per sample beyond this
#: is checked at this many)
MAX_PLACEMENT_SAMPLES = 200_001


def placement_times(case: Case, bodies: list[Body]) -> np.ndarray:
    """Instants at which body placement is checked: over the run, or over one period when every
    moving body oscillates harmonically (the path then repeats exactly), spaced so that no body
    moves more than dx/2 between two of them (at least 401)."""
    t_end = case.time.end
    moving = [b for b in bodies if not isinstance(b.motion, (Fixed, Rotation))]  # rotation: same bounding circle
    if not moving:
        return np.array([0.0])
    window = t_end
    if all(isinstance(b.motion, Harmonic) for b in moving):
        periods = [b.motion.period for b in moving]
        if max(periods) / min(periods) - 1.0 < 1e-12:  # one common period
            window = min(t_end, periods[0])
    coarse = np.linspace(0.0, window, 401)
    speed = max(float(np.hypot(s.u, s.v)) for b in moving for s in (b.motion.state(float(t)) for t in coarse))
    n = int(math.ceil(window * speed / (0.5 * case.dx))) + 1
    return np.linspace(0.0, window, min(max(n, 401), MAX_PLACEMENT_SAMPLES))


def cell_grid(case: Case) -> CellGrid:
    """Cell grid covering the fluid box and its walls (cells of side >= h, neighbours.py)."""
    d, t = case.domain, case.wall_layers * case.dx
    walls = case.walls.present()
    xmin = -t if "left" in walls else 0.0
    xmax = d.length + t if "right" in walls else d.length
    ymin = -t if "bottom" in walls else 0.0
    ymax = d.height + t if "top" in walls else d.height
    return CellGrid.covering(xmin, xmax, ymin, ymax, 2.0 * case.h,
                             period_x=d.length if d.periodic_x else 0.0,
                             period_y=d.height if d.periodic_y else 0.0)

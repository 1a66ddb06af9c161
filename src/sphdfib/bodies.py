"""Immersed bodies: a shape given by its signed distance, filled with forced particles, and a
prescribed rigid motion (WaterLily's "a body is a signed distance plus a motion").

Shapes are described in body coordinates (centre at the origin, angle 0). ``fill(dx)`` returns
the reference particle positions and volumes; their volumes add up to the body area, so the
mass of the fictitious fluid inside the body is M_int = rho0 * area exactly (method.md section 6).

Motions return the rigid-body state at time t: centre position, angle, velocity, angular
velocity and accelerations. Everything a case file can name is data (numbers, a table file);
arbitrary laws are available only through the Python API (:class:`UserMotion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol

import numpy as np


# --------------------------------------------------------------------------- shapes
class Shape(Protocol):
    area: float

    def signed_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray: ...

    def fill(self, dx: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    # A shape may also define surface_offset(x, y), the vector to the nearest boundary point;
    # bodies.surface_offset falls back to the signed distance's gradient without it.

    @property
    def size(self) -> float: ...

    @property
    def radius_of_gyration_sq(self) -> float: ...


@dataclass(frozen=True)
class Circle:
    """Disk of the given radius."""

    radius: float

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    @property
    def size(self) -> float:
        """Smallest extent across the body (the diameter)."""
        return 2.0 * self.radius

    @property
    def bounding_radius(self) -> float:
        return self.radius

    @property
    def radius_of_gyration_sq(self) -> float:
        """(1/A) int r^2 dA = R^2/2."""
        return 0.5 * self.radius**2

    def signed_distance(self, x, y):
        return np.hypot(x, y) - self.radius

    def surface_offset(self, x, y):
        """Vector from each point to the nearest point of the circle, (R/r - 1)(x, y); zero at
        the centre, where every surface point is nearest."""
        r = np.hypot(x, y)
        k = np.where(r > 0.0, self.radius / np.where(r > 0.0, r, 1.0) - 1.0, 0.0)
        return k * x, k * y

    def fill(self, dx: float):
        """Concentric rings r_k = R - (k + 1/2) dx with N_k = round(2 pi r_k/dx) particles of volume
        2 pi r_k dx/N_k each (method.md section 6); a centre particle takes the area left inside
        the last ring. The volumes sum to pi R^2 exactly."""
        xs, ys, vs = [], [], []
        k = 0
        while True:
            r = self.radius - (k + 0.5) * dx
            if r < 0.5 * dx - 1e-12:
                break
            n = max(1, int(round(2.0 * math.pi * r / dx)))
            theta = (np.arange(n) + 0.5 * (k % 2)) * 2.0 * math.pi / n
            xs.append(r * np.cos(theta))
            ys.append(r * np.sin(theta))
            vs.append(np.full(n, 2.0 * math.pi * r * dx / n))
            k += 1
        inner = self.radius - k * dx  # radius of the disk left inside the last ring
        if inner > 1e-12 * self.radius:
            xs.append(np.zeros(1))
            ys.append(np.zeros(1))
            vs.append(np.array([math.pi * inner**2]))
        return np.concatenate(xs), np.concatenate(ys), np.concatenate(vs)


@dataclass(frozen=True)
class Rectangle:
    """Axis-aligned rectangle (in body coordinates) of the given width and height."""

    width: float
    height: float

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def size(self) -> float:
        return min(self.width, self.height)

    @property
    def bounding_radius(self) -> float:
        return 0.5 * math.hypot(self.width, self.height)

    @property
    def radius_of_gyration_sq(self) -> float:
        return (self.width**2 + self.height**2) / 12.0

    def signed_distance(self, x, y):
        qx = np.abs(x) - 0.5 * self.width
        qy = np.abs(y) - 0.5 * self.height
        outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
        return outside + np.minimum(np.maximum(qx, qy), 0.0)

    def surface_offset(self, x, y):
        """Vector from each point inside to the nearest point of the boundary (the nearer side)."""
        gap_x = 0.5 * self.width - np.abs(x)
        gap_y = 0.5 * self.height - np.abs(y)
        to_side = gap_x <= gap_y
        sx = np.where(x < 0.0, -1.0, 1.0)
        sy = np.where(y < 0.0, -1.0, 1.0)
        return np.where(to_side, sx * gap_x, 0.0), np.where(to_side, 0.0, sy * gap_y)

    def fill(self, dx: float):
        """Cell-centred lattice with the spacing stretched per axis to fit the sides exactly."""
        nx = max(1, int(round(self.width / dx)))
        ny = max(1, int(round(self.height / dx)))
        sx, sy = self.width / nx, self.height / ny
        gx, gy = np.meshgrid((np.arange(nx) + 0.5) * sx - 0.5 * self.width,
                             (np.arange(ny) + 0.5) * sy - 0.5 * self.height)
        return gx.ravel(), gy.ravel(), np.full(nx * ny, sx * sy)


@dataclass(frozen=True)
class Polygon:
    """Simple polygon, vertices counter-clockwise or clockwise, in body coordinates."""

    vertices: tuple[tuple[float, float], ...]

    @property
    def _v(self) -> np.ndarray:
        return np.asarray(self.vertices, dtype=float)

    @property
    def area(self) -> float:
        v = self._v
        return 0.5 * abs(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))

    @property
    def bounding_radius(self) -> float:
        return float(np.hypot(self._v[:, 0], self._v[:, 1]).max())

    @property
    def size(self) -> float:
        """Twice the largest inscribed distance found on a fine lattice (a lower bound)."""
        v = self._v
        lo, hi = v.min(0), v.max(0)
        g = np.meshgrid(np.linspace(lo[0], hi[0], 101), np.linspace(lo[1], hi[1], 101))
        return float(2.0 * max(0.0, -self.signed_distance(g[0].ravel(), g[1].ravel()).min()))

    @property
    def radius_of_gyration_sq(self) -> float:
        x, y, vol = self.fill(min(self.size, 1.0) / 50.0)
        return float(np.sum(vol * (x**2 + y**2)) / np.sum(vol))

    def _nearest_edge_point(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance from each row of p to the polygon's edges, and the vector to that point."""
        v = self._v
        best = np.full(p.shape[0], np.inf)
        off = np.zeros_like(p)
        for a, b in zip(v, np.roll(v, -1, axis=0)):
            ab = b - a
            t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
            q = a + t[:, None] * ab - p
            d = np.hypot(q[:, 0], q[:, 1])
            nearer = d < best
            best = np.where(nearer, d, best)
            off[nearer] = q[nearer]
        return best, off

    def signed_distance(self, x, y):
        from matplotlib.path import Path as MplPath

        p = np.column_stack([np.ravel(x), np.ravel(y)])
        d, _ = self._nearest_edge_point(p)
        inside = MplPath(self._v).contains_points(p)
        return np.where(inside, -d, d).reshape(np.shape(x))

    def surface_offset(self, x, y):
        """Vector from each point to the nearest point of the polygon's edges."""
        _, off = self._nearest_edge_point(np.column_stack([np.ravel(x), np.ravel(y)]))
        return off[:, 0].reshape(np.shape(x)), off[:, 1].reshape(np.shape(x))

    def fill(self, dx: float):
        """Body-conforming layers, as the rings of a circle (method.md section 6): layer k is the
        band between the inward offsets of the boundary by k dx and (k + 1) dx (shapely's buffer:
        the level sets of the signed distance), its particles are spaced about dx along the mid
        offset (k + 1/2) dx,
        and they share the band's area. The outermost particles therefore sit dx/2 inside every
        edge, slanted ones included, and the volumes sum to the polygon's area exactly (the bands
        telescope). Where the mid offset vanishes, the rest of the area goes to one particle at its
        representative point."""
        import shapely

        poly = shapely.Polygon(self._v)
        if not poly.is_valid:
            raise ValueError("the polygon's edges cross each other")

        def inward(d: float):
            # the level set {signed distance = -d}: sharp at convex corners, arcs round re-entrant ones
            return poly if d == 0.0 else poly.buffer(-d, quad_segs=32)

        xs, ys, vols = [], [], []
        k, outer = 0, poly
        while not outer.is_empty and outer.area > 0.0:
            inner = inward((k + 1) * dx)
            band = outer.area - (0.0 if inner.is_empty else inner.area)
            mid = inward((k + 0.5) * dx)
            rings = [] if mid.is_empty else [r for g in getattr(mid, "geoms", [mid])
                                             for r in (g.exterior, *g.interiors)]
            length = sum(r.length for r in rings)
            if length <= 0.0:  # the band has no mid line: its area at one point inside it
                c = outer.representative_point()
                xs.append([c.x]), ys.append([c.y]), vols.append([band])
            else:
                for r in rings:
                    n = max(1, int(round(r.length / dx)))
                    pts = [r.interpolate((j + 0.5) * r.length / n) for j in range(n)]
                    xs.append([q.x for q in pts]), ys.append([q.y for q in pts])
                    vols.append(np.full(n, band * r.length / length / n))
            k, outer = k + 1, inner
        return (np.concatenate(xs).astype(float), np.concatenate(ys).astype(float),
                np.concatenate(vols).astype(float))


def surface_offset(shape: Shape, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vector from each point (body coordinates) to the nearest point of the shape's boundary.

    The shape's own ``surface_offset`` where it has one (every shape here does); for a shape given
    only by its signed distance phi, -phi grad(phi), with the gradient by central differences
    (zero where the gradient vanishes, as at the centre of a disk)."""
    own = getattr(shape, "surface_offset", None)
    if own is not None:
        return own(x, y)
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    eps = 1e-6 * max(float(getattr(shape, "size", 1.0)), 1e-12)
    phi = shape.signed_distance(x, y)
    gx = (shape.signed_distance(x + eps, y) - shape.signed_distance(x - eps, y)) / (2.0 * eps)
    gy = (shape.signed_distance(x, y + eps) - shape.signed_distance(x, y - eps)) / (2.0 * eps)
    norm = np.hypot(gx, gy)
    k = np.where(norm > 0.5, -phi / np.where(norm > 0.5, norm, 1.0) ** 2, 0.0)
    return k * gx, k * gy


# --------------------------------------------------------------------------- motions
@dataclass(frozen=True)
class MotionState:
    """Rigid-body state at one time: centre (x, y), angle theta and their derivatives."""

    x: float
    y: float
    theta: float
    u: float
    v: float
    omega: float
    ax: float
    ay: float
    alpha: float


class Motion(Protocol):
    def state(self, t: float) -> MotionState: ...


@dataclass(frozen=True)
class Fixed:
    """A body at rest (its initial angle is Body.initial_angle)."""

    centre: tuple[float, float]

    def state(self, t: float) -> MotionState:
        return MotionState(self.centre[0], self.centre[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Harmonic:
    """x_b(t) = x_0 - A e sin(2 pi f t): the Dütsch et al. (1998) convention (method.md section 1).

    u_b = -U_m e cos(2 pi f t) with U_m = 2 pi f A, a_b = A w^2 e sin(2 pi f t); e the unit
    direction. With D = 1 and U_m = 1: KC = U_m T/D = 2 pi A/D, so T = KC and A = KC/(2 pi).
    """

    centre: tuple[float, float]
    amplitude: float
    frequency: float
    direction: tuple[float, float] = (1.0, 0.0)

    @classmethod
    def from_kc(cls, centre, kc: float, diameter: float, max_velocity: float, direction=(1.0, 0.0)):
        amplitude = kc * diameter / (2.0 * math.pi)
        return cls(centre, amplitude, max_velocity / (2.0 * math.pi * amplitude), direction)

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    @property
    def max_velocity(self) -> float:
        return 2.0 * math.pi * self.frequency * self.amplitude

    def phase(self, t: float) -> float:
        """Phase angle 2 pi f t in radians (180 degrees: at x_0 moving in +e at U_m)."""
        return 2.0 * math.pi * self.frequency * t

    def state(self, t: float) -> MotionState:
        w = 2.0 * math.pi * self.frequency
        s, c = math.sin(w * t), math.cos(w * t)
        ex, ey = self.direction
        d, vel, acc = -self.amplitude * s, -self.amplitude * w * c, self.amplitude * w * w * s
        return MotionState(self.centre[0] + d * ex, self.centre[1] + d * ey, 0.0, vel * ex, vel * ey, 0.0,
                           acc * ex, acc * ey, 0.0)


def _smooth_ramp(t: float, t_ramp: float) -> tuple[float, float, float]:
    """s(t) = (1 - cos(pi t/T))/2 for t < T, 1 after; returns (integral of s, s, ds/dt)."""
    if t_ramp <= 0.0 or t >= t_ramp:
        return (t - 0.5 * t_ramp if t_ramp > 0.0 else t), 1.0, 0.0
    a = math.pi / t_ramp
    return 0.5 * (t - math.sin(a * t) / a), 0.5 * (1.0 - math.cos(a * t)), 0.5 * a * math.sin(a * t)


@dataclass(frozen=True)
class Towing:
    """Constant velocity U reached smoothly over ``ramp_time`` (no acceleration jump)."""

    centre: tuple[float, float]
    velocity: tuple[float, float]
    ramp_time: float = 1.0

    def state(self, t: float) -> MotionState:
        integral, s, ds = _smooth_ramp(t, self.ramp_time)
        ux, uy = self.velocity
        return MotionState(self.centre[0] + ux * integral, self.centre[1] + uy * integral, 0.0,
                           ux * s, uy * s, 0.0, ux * ds, uy * ds, 0.0)


@dataclass(frozen=True)
class Rotation:
    """Steady rotation about the centre at angular velocity omega, reached over ``ramp_time``."""

    centre: tuple[float, float]
    omega: float
    ramp_time: float = 1.0

    def state(self, t: float) -> MotionState:
        integral, s, ds = _smooth_ramp(t, self.ramp_time)
        return MotionState(self.centre[0], self.centre[1], self.omega * integral, 0.0, 0.0,
                           self.omega * s, 0.0, 0.0, self.omega * ds)


class Tabulated:
    """Motion from a table of t, x, y[, theta] (CSV with a header), interpolated by cubic splines.

    Velocities and accelerations are the spline derivatives. Outside the table the body stays at
    the last (or first) state with zero velocity.
    """

    def __init__(self, path: str | Path, offset: tuple[float, float] = (0.0, 0.0)):
        from scipy.interpolate import CubicSpline

        self.path = Path(path)
        table = read_motion_table(self.path)
        self.t = table["t"]
        self.offset = offset
        self.splines = {k: CubicSpline(self.t, table[k]) for k in ("x", "y", "theta")}

    def state(self, t: float) -> MotionState:
        tc = min(max(t, self.t[0]), self.t[-1])
        inside = self.t[0] <= t <= self.t[-1]
        val = {k: float(s(tc)) for k, s in self.splines.items()}
        d1 = {k: float(s(tc, 1)) if inside else 0.0 for k, s in self.splines.items()}
        d2 = {k: float(s(tc, 2)) if inside else 0.0 for k, s in self.splines.items()}
        return MotionState(val["x"] + self.offset[0], val["y"] + self.offset[1], val["theta"], d1["x"], d1["y"],
                           d1["theta"], d2["x"], d2["y"], d2["theta"])


def read_motion_table(path: Path) -> dict[str, np.ndarray]:
    """Read and check a motion table; raise ValueError naming the problem."""
    if not path.is_file():
        raise ValueError(f"motion file {path} does not exist")
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float, comments="#")
    except ValueError as exc:
        raise ValueError(f"motion file {path} is malformed: {exc}") from None
    names = data.dtype.names or ()
    if not {"t", "x", "y"} <= set(names):
        raise ValueError(f"motion file {path} needs the columns t, x, y (and optionally theta); found {names}")
    data = np.atleast_1d(data)
    if data.size < 4:
        raise ValueError(f"motion file {path} needs at least 4 rows")
    cols = {k: np.asarray(data[k], dtype=float) for k in names if k in ("t", "x", "y", "theta")}
    cols.setdefault("theta", np.zeros_like(cols["t"]))
    if not all(np.all(np.isfinite(v)) for v in cols.values()):
        raise ValueError(f"motion file {path} contains missing or non-numeric values")
    if np.any(np.diff(cols["t"]) <= 0):
        raise ValueError(f"motion file {path}: the time column is not strictly increasing")
    return cols


class UserMotion:
    """Any rigid motion through the Python API: position(t) -> (x, y, theta) and optional
    velocity(t), acceleration(t) (central differences of position otherwise)."""

    def __init__(self, position: Callable[[float], tuple[float, float, float]],
                 velocity: Callable[[float], tuple[float, float, float]] | None = None,
                 acceleration: Callable[[float], tuple[float, float, float]] | None = None, h: float = 1e-5):
        self.position, self.velocity, self.acceleration, self.h = position, velocity, acceleration, h

    def __repr__(self) -> str:
        def name(f):
            return None if f is None else f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', repr(f))}"
        return (f"UserMotion(position={name(self.position)}, velocity={name(self.velocity)}, "
                f"acceleration={name(self.acceleration)})")

    def state(self, t: float) -> MotionState:
        p = np.asarray(self.position(t), dtype=float)
        h = self.h
        v = np.asarray(self.velocity(t), dtype=float) if self.velocity else \
            (np.asarray(self.position(t + h)) - np.asarray(self.position(t - h))) / (2 * h)
        a = np.asarray(self.acceleration(t), dtype=float) if self.acceleration else \
            (np.asarray(self.position(t + h)) - 2 * p + np.asarray(self.position(t - h))) / h**2
        return MotionState(*p, *v, *a)


# --------------------------------------------------------------------------- a body
@dataclass
class Body:
    """A named rigid body: shape, motion, and the reference fill of its forced particles."""

    name: str
    shape: Shape
    motion: Motion
    initial_angle: float = 0.0
    reference_length: float = 1.0
    reference_velocity: float = 1.0

    def particles_at(self, x_ref: np.ndarray, y_ref: np.ndarray, t: float):
        """Positions and rigid velocities u_s = U_b + omega x r of the forced particles at t.

        ``x_ref, y_ref`` are body coordinates (centre at the origin, angle 0): particles are placed
        rigidly from them at every step, never integrated (method.md section 6).
        """
        s = self.motion.state(t)
        c, sn = math.cos(s.theta + self.initial_angle), math.sin(s.theta + self.initial_angle)
        rx = c * x_ref - sn * y_ref
        ry = sn * x_ref + c * y_ref
        return s.x + rx, s.y + ry, s.u - s.omega * ry, s.v + s.omega * rx

    @property
    def enclosed_mass(self) -> float:
        """M_int = rho0 A of the fictitious fluid inside the body (rho0 = 1)."""
        return self.shape.area

    @property
    def enclosed_inertia(self) -> float:
        """I_int = rho0 int r^2 dA about the centre, for the moment of a rotating body."""
        return self.shape.area * self.shape.radius_of_gyration_sq

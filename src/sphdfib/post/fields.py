"""Particle fields on arbitrary points and on uniform grids; vorticity of gridded velocity.

Shepard-normalised kernel interpolation (zeroth-order consistent SPH interpolation):

    A(x) = sum_j V_j A_j W(|x - x_j|, h) / sum_j V_j W(|x - x_j|, h),   V_j = m_j / rho_j

with the Wendland C2 kernel of :mod:`sphdfib.kernels` (support 2h). The denominator, the
kernel sum S(x) = sum_j V_j W, is about 1 inside the fluid, about 1/2 on a wall face and 0 far
outside; where S(x) < ``min_weight`` the value is NaN (the point is outside the particles that
contribute). Constants are reproduced exactly; linear fields exactly wherever the particle
distribution is symmetric about x (the interior of a lattice, up to the lattice's own
quadrature error), with a first-order error O(h dA/dn) where the support is truncated.

The neighbour search uses :class:`scipy.spatial.cKDTree` (``sparse_distance_matrix``) and
the sums ``numpy.bincount``: no Python loop over particles or points. Periodic directions
are handled with image particles; the periodic box starts at the origin (the geometry
convention of sphdfib: fluid box [0, L] x [0, H]).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from ..kernels import SUPPORT_RADIUS, wendland_c2_np

__all__ = [
    "DEFAULT_MIN_WEIGHT",
    "grid_axes",
    "interpolate",
    "interpolate_to_grid",
    "kernel_sum",
    "shepard_interpolate",
    "speed",
    "vorticity",
]

#: Kernel sum below which an interpolated value is NaN. A point on a flat face of the fluid
#: has S ~ 0.5 and in a convex corner S ~ 0.25 (fluid-only sums), so 0.2 keeps the whole
#: fluid box and drops points more than about one spacing outside it.
DEFAULT_MIN_WEIGHT = 0.2

_CHUNK_TARGETS = 20000  # target points per neighbour query (bounds the pair-list memory)


def _as_xy(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2:
        raise ValueError(f"points must have shape (N, 2) or (N, 3), got {pts.shape}")
    return np.ascontiguousarray(pts[:, :2])


def _periodic_images(pos: np.ndarray, vals: np.ndarray, vol: np.ndarray, period, reach: float):
    """Add image particles within ``reach`` of the periodic faces (box from the origin)."""
    if period is None:
        return pos, vals, vol
    for axis, length in enumerate(period):
        if not length:
            continue
        length = float(length)
        pos = pos.copy()
        pos[:, axis] = np.mod(pos[:, axis], length)
        lo = pos[:, axis] < reach
        hi = pos[:, axis] > length - reach
        shifted_lo, shifted_hi = pos[lo].copy(), pos[hi].copy()
        shifted_lo[:, axis] += length
        shifted_hi[:, axis] -= length
        pos = np.concatenate([pos, shifted_lo, shifted_hi])
        vals = np.concatenate([vals, vals[lo], vals[hi]])
        vol = np.concatenate([vol, vol[lo], vol[hi]])
    return pos, vals, vol


def _wrap_targets(targets: np.ndarray, period) -> np.ndarray:
    if period is None:
        return targets
    targets = targets.copy()
    for axis, length in enumerate(period):
        if length:
            targets[:, axis] = np.mod(targets[:, axis], float(length))
    return targets


def shepard_interpolate(targets, positions, values, volume, h: float, *,
                        min_weight: float = DEFAULT_MIN_WEIGHT,
                        period: Sequence[float] | None = None,
                        return_weight: bool = False):
    """Shepard interpolation of particle values onto target points.

        A(x) = sum_j V_j A_j W(x - x_j) / sum_j V_j W(x - x_j)

    Parameters
    ----------
    targets : array (M, 2) or (M, 3)
        Points to interpolate to (z ignored).
    positions : array (N, 2) or (N, 3)
        Positions of the contributing particles.
    values : array (N,) or (N, k)
        Particle values A_j (scalars or k-component vectors).
    volume : array (N,)
        Particle volumes V_j = m_j / rho_j.
    h : float
        Smoothing length (Wendland C2, support 2h).
    min_weight : float
        Points whose kernel sum S(x) = sum_j V_j W is below this get NaN.
    period : (Px, Py), optional
        Periodic lengths (0 for a non-periodic direction); the periodic box starts at 0.
    return_weight : bool
        Also return S(x).

    Returns
    -------
    array (M,) or (M, k) [, array (M,)]
    """
    tgt = _as_xy(targets)
    pos = _as_xy(positions)
    vals = np.asarray(values, dtype=float)
    vol = np.asarray(volume, dtype=float).ravel()
    if vals.shape[0] != pos.shape[0] or vol.shape[0] != pos.shape[0]:
        raise ValueError("positions, values and volume must have the same number of particles")
    scalar = vals.ndim == 1
    vals2 = vals.reshape(pos.shape[0], -1)
    ncomp = vals2.shape[1]
    m = tgt.shape[0]
    out = np.full((m, ncomp), np.nan)
    weight = np.zeros(m)
    radius = SUPPORT_RADIUS * h
    pos, vals2, vol = _periodic_images(pos, vals2, vol, period, radius)
    tgt = _wrap_targets(tgt, period)
    if pos.shape[0] and m:
        tree = cKDTree(pos)
        for start in range(0, m, _CHUNK_TARGETS):
            stop = min(start + _CHUNK_TARGETS, m)
            pairs = cKDTree(tgt[start:stop]).sparse_distance_matrix(tree, radius, output_type="ndarray")
            i, j, r = pairs["i"], pairs["j"], pairs["v"]
            w = vol[j] * wendland_c2_np(r, h, 2)
            n = stop - start
            s = np.bincount(i, weights=w, minlength=n)
            num = np.stack([np.bincount(i, weights=w * vals2[j, c], minlength=n) for c in range(ncomp)],
                           axis=1)
            ok = s >= min_weight
            with np.errstate(invalid="ignore", divide="ignore"):
                block = num / s[:, None]
            block[~ok] = np.nan
            out[start:stop] = block
            weight[start:stop] = s
    result = out[:, 0] if scalar else out
    return (result, weight) if return_weight else result


def _select(kind, kinds, n: int) -> np.ndarray:
    if kind is None or kinds is None:
        return np.ones(n, dtype=bool)
    return np.isin(np.asarray(kind).ravel(), np.atleast_1d(kinds))


def interpolate(targets, positions, values, mass, density, h: float, *, kind=None,
                kinds: Sequence[int] | int | None = (0,), min_weight: float = DEFAULT_MIN_WEIGHT,
                period: Sequence[float] | None = None, return_weight: bool = False):
    """Shepard interpolation of a particle field, A(x) = sum_j V_j A_j W / sum_j V_j W.

    Like :func:`shepard_interpolate`, with V_j = m_j / rho_j computed from ``mass`` and
    ``density`` and only the particles whose ``kind`` is in ``kinds`` contributing
    (default: fluid only, kind 0; ``kinds=None`` or ``kind=None``: all particles; e.g.
    ``kinds=(0, 1)`` for fluid and walls).
    """
    pos = _as_xy(positions)
    sel = _select(kind, kinds, pos.shape[0])
    vol = np.asarray(mass, dtype=float).ravel() / np.asarray(density, dtype=float).ravel()
    vals = np.asarray(values, dtype=float)
    return shepard_interpolate(targets, pos[sel], vals[sel], vol[sel], h, min_weight=min_weight,
                               period=period, return_weight=return_weight)


def kernel_sum(targets, positions, mass, density, h: float, *, kind=None,
               kinds: Sequence[int] | int | None = (0,), period: Sequence[float] | None = None):
    """S(x) = sum_j V_j W(x - x_j) over the selected particles (about 1 inside the fluid)."""
    pos = _as_xy(positions)
    _, s = interpolate(targets, pos, np.zeros(pos.shape[0]), mass, density, h, kind=kind, kinds=kinds,
                       min_weight=0.0, period=period, return_weight=True)
    return s


def grid_axes(bounds: Sequence[float], spacing: float | None = None,
              shape: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centred axes (x, y) covering ``bounds`` = (xmin, xmax, ymin, ymax).

    Give either ``spacing`` or ``shape`` = (nx, ny).
    """
    x0, x1, y0, y1 = map(float, bounds)
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"empty grid bounds {bounds}")
    if shape is None:
        if spacing is None or spacing <= 0:
            raise ValueError("give a positive spacing or a shape")
        shape = (max(2, int(round((x1 - x0) / spacing))), max(2, int(round((y1 - y0) / spacing))))
    nx, ny = int(shape[0]), int(shape[1])
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    return xs, ys


def interpolate_to_grid(positions, values, mass, density, h: float, bounds: Sequence[float], *,
                        spacing: float | None = None, shape: tuple[int, int] | None = None, kind=None,
                        kinds: Sequence[int] | int | None = (0,), min_weight: float = DEFAULT_MIN_WEIGHT,
                        period: Sequence[float] | None = None):
    """Shepard interpolation onto a uniform cell-centred grid.

    Returns ``(x, y, field)`` with 1-D axes x (nx,), y (ny,) and ``field`` of shape
    (ny, nx) or (ny, nx, k) (row index = y, the layout of matplotlib and ``numpy.gradient``);
    NaN outside the contributing particles (kernel sum < ``min_weight``).
    """
    xs, ys = grid_axes(bounds, spacing, shape)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    targets = np.column_stack([gx.ravel(), gy.ravel()])
    vals = np.asarray(values, dtype=float)
    out = interpolate(targets, positions, vals, mass, density, h, kind=kind, kinds=kinds,
                      min_weight=min_weight, period=period)
    shape_out = (ys.size, xs.size) + vals.shape[1:]
    return xs, ys, out.reshape(shape_out)


def vorticity(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """omega_z = dv/dx - du/dy of gridded velocity (u, v of shape (ny, nx)).

    Second-order central differences (one-sided at the edges) by ``numpy.gradient`` on the
    axes x (nx,), y (ny,); NaN propagates to the neighbours of NaN cells.
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    dv_dx = np.gradient(v, np.asarray(x, dtype=float), axis=1)
    du_dy = np.gradient(u, np.asarray(y, dtype=float), axis=0)
    return dv_dx - du_dy


def speed(velocity: np.ndarray) -> np.ndarray:
    """|u| of an (N, 2) or (N, 3) velocity array, from its in-plane components."""
    vel = np.asarray(velocity, dtype=float)
    return np.hypot(vel[..., 0], vel[..., 1])

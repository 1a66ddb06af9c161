"""Wave gauges: the free-surface elevation above the still water at fixed x positions.

A gauge walks up the vertical line x = x_g from the bottom and finds where the Shepard kernel
sum of all particles (fluid, walls and bodies: the walls and a submerged body fill the support
like water, so the sum is about 1 below the surface)

    S(y) = sum_j V_j W(|(x_g, y) - x_j|, h)

first falls below 1/2; the surface lies between that point and the one below it, linearly
interpolated. This is the DualSPHysics criterion (JGaugeItem.cpp: the kernel-interpolated mass
drops below 0.4-0.5 m) in its Shepard form (method.md section 7). On a flat lattice surface S
crosses 1/2 half a spacing above the top row, which is the face of the fluid: the still level.

The points along the line are dx/4 apart; only the particles of the strip |x - x_g| < 2h take
part (by minimum image in a periodic direction), sorted in y, so a gauge costs O(strip) rather
than O(N). A gauge within 2h of a side wall is refused by the case (the wall particles above the
water would count as water). Rows go to ``gauges.csv``: t and
one column per gauge (elevation eta = y_s - H_w).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from .case import Case
from .io import CSVSeriesWriter
from .kernels import kernel_alpha, wendland_c2

THRESHOLD = 0.5
POINTS_PER_SPACING = 4


@njit(cache=True)
def _surface_from_strip(xg, xs, ys, vs, inv_h, alpha, y0, dy, n_points, threshold):
    """y where the kernel sum along x = xg first falls below ``threshold`` (strip sorted by y).

    NaN when the sum is already below the threshold at y0 (no water under the gauge); the top of
    the line when it never falls below it."""
    support = 2.0 / inv_h
    lo = 0
    n = xs.shape[0]
    prev = 0.0
    for k in range(n_points):
        yq = y0 + k * dy
        while lo < n and ys[lo] < yq - support:
            lo += 1
        s = 0.0
        j = lo
        while j < n and ys[j] <= yq + support:
            ddx = xg - xs[j]
            ddy = yq - ys[j]
            s += vs[j] * wendland_c2(np.sqrt(ddx * ddx + ddy * ddy), inv_h, alpha)
            j += 1
        if s < threshold:
            if k == 0:
                return np.nan
            return yq - dy + dy * (prev - threshold) / (prev - s)
        prev = s
    return y0 + (n_points - 1) * dy


def surface_height(xg: float, x: np.ndarray, y: np.ndarray, vol: np.ndarray, h: float, dx: float,
                   y_bottom: float, y_top: float, dim: int = 2, period_x: float = 0.0) -> float:
    """Height of the free surface above y = 0 on the line x = xg (NaN where it is dry).

    With ``period_x`` > 0 the strip takes the particles by their minimum-image distance, so a
    gauge at a periodic end sees the particles across it."""
    sep = x - xg
    if period_x > 0.0:
        sep = sep - period_x * np.round(sep / period_x)
    strip = np.abs(sep) < 2.0 * h
    order = np.argsort(y[strip], kind="stable")
    xs = np.ascontiguousarray(xg + sep[strip][order])
    ys, vs = (np.ascontiguousarray(a[strip][order]) for a in (y, vol))
    dy = dx / POINTS_PER_SPACING
    n_points = int(np.ceil((y_top - y_bottom) / dy)) + 1
    return float(_surface_from_strip(float(xg), xs, ys, vs, 1.0 / h, kernel_alpha(h, dim), float(y_bottom), dy,
                                     n_points, THRESHOLD))


def gauge_elevations(case: Case, ps, names=None) -> list[float]:
    """Elevation eta = y_s - H_w at the case's gauges (all, or ``names``), from the volumes in ``ps``."""
    # from half a spacing above the bottom wall's face to the top of the box
    y0, y1 = 0.5 * case.dx, case.domain.height
    period = case.domain.length if case.domain.periodic_x else 0.0
    return [surface_height(case.gauge_x(n), ps.x, ps.y, ps.vol, case.h, case.dx, y0, y1, period_x=period)
            - case.water_depth for n in (case.gauges if names is None else names)]


class WaveGauges:
    """Writer of gauges.csv: t and the elevation eta = y_s - H_w of every gauge of the case."""

    def __init__(self, directory: Path, case: Case, resume_time=None):
        self.case = case
        self.names = list(case.gauges)
        path = Path(directory) / "gauges.csv"
        self.writer = CSVSeriesWriter(path, ["t", *self.names], resume_time=resume_time if path.exists() else None)

    def __call__(self, sim) -> None:
        sim.scheme.update_pressure(sim.ps)  # V = m / rho of the current density
        self.writer.append([sim.t, *gauge_elevations(self.case, sim.ps, self.names)])

    def close(self) -> None:
        self.writer.close()

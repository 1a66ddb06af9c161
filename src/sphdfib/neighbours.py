"""Cell-linked lists by counting sort, with particles reordered by cell.

The grid covers a bounding box with square-ish cells of side >= 2h (the kernel support), so the
neighbours of a particle lie in the 3 x 3 block of cells around its own. Cells are numbered
row-major, x fastest (c = iy * ncx + ix). Because particles are stored sorted by cell, the three
cells of one stencil row are one contiguous index range: the pair loops walk three merged ranges
instead of nine cells, which keeps the inner loop long and branch-free (design.md, Conventions).

Periodic directions use the minimum-image convention inside the pair loop; where a stencil row
wraps round a periodic edge it is split into its separate cells. A periodic direction needs at
least three cells, so no cell is visited twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange


@dataclass(frozen=True)
class CellGrid:
    """Geometry of the cell grid.

    ``period_x``/``period_y`` are the periodic lengths, 0 for a non-periodic direction.
    """

    x0: float
    y0: float
    cell_x: float
    cell_y: float
    ncx: int
    ncy: int
    period_x: float = 0.0
    period_y: float = 0.0

    @classmethod
    def covering(cls, xmin, xmax, ymin, ymax, support, period_x=0.0, period_y=0.0) -> "CellGrid":
        """Grid over [xmin, xmax] x [ymin, ymax] with cells no smaller than ``support``.

        A periodic direction spans exactly its period; its cell count must be >= 3.
        """
        lx, ly = xmax - xmin, ymax - ymin
        ncx = max(1, int(math.floor(lx / support)))
        ncy = max(1, int(math.floor(ly / support)))
        for name, period, n in (("x", period_x, ncx), ("y", period_y, ncy)):
            if period > 0 and n < 3:
                raise ValueError(
                    f"periodic length in {name} ({period:g}) must be at least 3 kernel supports "
                    f"(3 x {support:g}) for the cell search"
                )
        return cls(xmin, ymin, lx / ncx, ly / ncy, ncx, ncy, float(period_x), float(period_y))

    @property
    def n_cells(self) -> int:
        return self.ncx * self.ncy


@njit(cache=True, parallel=True)
def cell_of(x, y, x0, y0, inv_cx, inv_cy, ncx, ncy, cell):
    """Cell index of every particle; particles outside the box are clamped to its edge cells.

    Clamping is a contraction, so two particles closer than one cell still land in adjacent
    cells and no pair is lost.
    """
    for i in prange(x.shape[0]):
        ix = int(math.floor((x[i] - x0) * inv_cx))
        iy = int(math.floor((y[i] - y0) * inv_cy))
        ix = min(max(ix, 0), ncx - 1)
        iy = min(max(iy, 0), ncy - 1)
        cell[i] = iy * ncx + ix


@njit(cache=True)
def counting_sort(cell, n_cells, order, cell_start):
    """Stable counting sort of particles by cell.

    Writes ``order`` (new position -> old index) and ``cell_start`` (n_cells + 1 offsets, so the
    particles of cell c are order[cell_start[c]:cell_start[c + 1]]).
    """
    cell_start[:] = 0
    for i in range(cell.shape[0]):
        cell_start[cell[i] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    cursor = cell_start[:-1].copy()
    for i in range(cell.shape[0]):
        c = cell[i]
        order[cursor[c]] = i
        cursor[c] += 1


@njit(cache=True, parallel=True)
def gather_f8(src, order, dst):
    """dst[k] = src[order[k]] for float arrays."""
    for k in prange(order.shape[0]):
        dst[k] = src[order[k]]


@njit(cache=True, parallel=True)
def gather_i8(src, order, dst):
    """dst[k] = src[order[k]] for integer arrays."""
    for k in prange(order.shape[0]):
        dst[k] = src[order[k]]


@njit(cache=True, inline="always")
def stencil_row(cell_start, row, ix, ncx, periodic_x):
    """Index ranges of the stencil cells ix-1..ix+1 in cell row ``row``.

    Returns (a0, b0, a1, b1, a2, b2): one merged range (a0, b0) with empty others, or three
    separate ranges where the row wraps round a periodic x edge.
    """
    base = row * ncx
    if periodic_x and (ix == 0 or ix == ncx - 1):
        cl = base + (ix - 1 + ncx) % ncx
        cc = base + ix
        cr = base + (ix + 1) % ncx
        return (cell_start[cl], cell_start[cl + 1], cell_start[cc], cell_start[cc + 1],
                cell_start[cr], cell_start[cr + 1])
    lo = base + max(ix - 1, 0)
    hi = base + min(ix + 1, ncx - 1)
    return cell_start[lo], cell_start[hi + 1], 0, 0, 0, 0


@njit(cache=True, inline="always")
def stencil_rows(iy, ncy, periodic_y):
    """The (up to three) cell rows iy-1..iy+1 of a stencil, -1 where a row does not exist."""
    if periodic_y:
        return (iy - 1 + ncy) % ncy, iy, (iy + 1) % ncy
    r0 = iy - 1 if iy > 0 else -1
    r2 = iy + 1 if iy < ncy - 1 else -1
    return r0, iy, r2


@njit(cache=True, inline="always")
def stencil_ranges(cell_start, c, ncx, ncy, periodic_x, periodic_y):
    """The nine (start, end) index ranges holding the neighbours of a particle in cell ``c``.

    Returned flat as 18 values (a0, b0, ..., a8, b8): three merged rows of three cells each, or
    the single cells of a row that wraps round a periodic x edge; absent rows are empty ranges.
    Every pair pass walks ``for s in range(9): for j in range(r[2s], r[2s+1])``.
    """
    iy = c // ncx
    ix = c - iy * ncx
    rows = stencil_rows(iy, ncy, periodic_y)
    r0 = stencil_row(cell_start, rows[0], ix, ncx, periodic_x) if rows[0] >= 0 else (0, 0, 0, 0, 0, 0)
    r1 = stencil_row(cell_start, rows[1], ix, ncx, periodic_x)
    r2 = stencil_row(cell_start, rows[2], ix, ncx, periodic_x) if rows[2] >= 0 else (0, 0, 0, 0, 0, 0)
    return r0 + r1 + r2


@njit(cache=True, inline="always")
def periodic_factors(period_x, period_y):
    """(periodic in x, periodic in y, 1/period_x or 0, 1/period_y or 0) for the pair loops."""
    px_on = period_x > 0.0
    py_on = period_y > 0.0
    return px_on, py_on, 1.0 / period_x if px_on else 0.0, 1.0 / period_y if py_on else 0.0


@njit(cache=True, inline="always")
def wrap_periodic(x, period):
    """x wrapped into [0, period); unchanged where the direction is not periodic (period 0)."""
    return x - period * math.floor(x / period) if period > 0.0 else x


@njit(cache=True, inline="always")
def minimum_image(d, period, inv_period):
    """Minimum-image separation; identity where the direction is not periodic (inv_period 0)."""
    return d - period * math.floor(d * inv_period + 0.5)


def build_neighbour_order(grid: CellGrid, x, y, cell, order, cell_start):
    """Cell of each particle, then the counting-sort order and cell offsets (in place)."""
    cell_of(x, y, grid.x0, grid.y0, 1.0 / grid.cell_x, 1.0 / grid.cell_y, grid.ncx, grid.ncy, cell)
    counting_sort(cell, grid.n_cells, order, cell_start)

"""Cell-linked lists by counting sort, with particles reordered by cell.

The grid covers a bounding box with square-ish cells of side >= h (half the kernel support 2h),
so the neighbours of a particle lie in the 5 x 5 block of cells around its own (STENCIL_REACH = 2
cells each way). Cells are numbered row-major, x fastest (c = iy * ncx + ix). Because particles
are stored sorted by cell, the five cells of one stencil row are one contiguous index range: the
pair loops walk five merged ranges instead of 25 cells, which keeps the inner loop long and
branch-free (design.md, Conventions).

Why cells of side h and not 2h: the candidates a pair loop visits cover the stencil's area, 36 h^2
for a 3 x 3 block of 2h cells but 25 h^2 for a 5 x 5 block of h cells, against the 4 pi h^2 =
12.6 h^2 of the support. Visiting 30 % fewer candidates made the full step 1.3x faster (measured
in benchmarks/README.md); smaller cells would add ranges faster than they remove candidates.

The pair passes run over the occupied cells, one share of them per thread (shares.py): the
candidates of the cell's stencil (its five ranges) are first copied into the share's buffer, one
contiguous array per field, and every particle of the cell then runs one long loop over that
buffer. A stencil row holds about 11 candidates, so a loop per row ran 2 vector iterations and a
scalar remainder; one loop of about 57 candidates per particle made the step 1.3x (h/dx = 1.5) to
1.6x (h/dx = 2) faster (benchmarks/README.md). The candidates are shifted to their periodic images as they are
copied (stencil_image_shifts), because a minimum-image floor per pair kept the long loop from
vectorising. Each particle still sums its candidates in the same order, whatever the thread
count.

Pass 1 cuts from the ends of every cell's stencil ranges the candidates farther than 2h from the
cell's particle box (they give exactly zero; cell_trims) and keeps the cuts for passes 2 and 3:
the pair loops then visit about a quarter fewer candidates, and the copy stays one loop per range.

The copy, not the pair arithmetic, is most of a light pass. In pass 3 (Taylor-Green, 1e5
particles, h/dx = 1.5, ns per particle) the pass took 59-64, the copy and the stencil ranges
alone 43-57, and a second run of the pair loop added 15. So the copy loops index with unsigned
integers (numba wraps negative indices, and the sign test on every load and store kept the loop
scalar), the periodic shifts are computed once per cell, and pass 2 copies its ten fields in two
loops (in one, LLVM kept the copy scalar): pass 3 49-50 (from 59-61), pass 2 106-108 (from
130-139), pass 1 135-140 (from 149-167), with bit-identical results; the 1e5 step gained 12-18 %
in five of seven runs (benchmarks/README.md, 2026-12-18).

Passes 2 and 3 make each pair once (physics/rates.py): a cell visits its half stencil
(half_stencil), the cell itself, the STENCIL_REACH cells after it in its row and the full rows
above it, and the cells run in bands of BAND_ROWS rows whose phases (band_phases) never have two
threads write to the same particle.

Where a stencil row wraps round a periodic x edge it is split into its two contiguous pieces;
the buffered passes shift each piece by its period as they copy it, and the wall pass, which
loops over the ranges directly, uses the minimum-image convention per pair. A periodic direction
needs at least 2 STENCIL_REACH + 1 cells, so no cell is visited twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np
from numba import njit

from .shares import LIGHT_SHARE, on_shares, over_shares, share_kernel

#: cells per kernel support: the stencil is (2 STENCIL_REACH + 1)^2 cells of side >= 2h/STENCIL_REACH
STENCIL_REACH = 2
#: index ranges per stencil: two per stencil row (the second is used where a row wraps)
N_RANGES = 2 * (2 * STENCIL_REACH + 1)
#: float rows of the per-thread candidate buffer (the most any pair pass copies: pass 2's ten)
CANDIDATE_FIELDS = 10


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
        """Grid over [xmin, xmax] x [ymin, ymax] with cells no smaller than support/STENCIL_REACH.

        A periodic direction spans exactly its period; its cell count must be >= 2 R + 1.
        """
        lx, ly = xmax - xmin, ymax - ymin
        side = support / STENCIL_REACH
        ncx = max(1, int(math.floor(lx / side)))
        ncy = max(1, int(math.floor(ly / side)))
        need = 2 * STENCIL_REACH + 1
        for name, period, n in (("x", period_x, ncx), ("y", period_y, ncy)):
            if period > 0 and n < need:
                raise ValueError(
                    f"periodic length in {name} ({period:g}) must be at least {need / STENCIL_REACH:g} kernel "
                    f"supports ({need / STENCIL_REACH:g} x {support:g}) for the cell search"
                )
        return cls(xmin, ymin, lx / ncx, ly / ncy, ncx, ncy, float(period_x), float(period_y))

    @property
    def n_cells(self) -> int:
        return self.ncx * self.ncy


@share_kernel(fastmath=False)
def cell_of_particles(lo, hi, share, x, y, x0, y0, inv_cx, inv_cy, ncx, ncy, cell):
    """Cell index of every particle; particles outside the box are clamped to its edge cells.

    Clamping is a contraction, so two particles closer than one cell still land in adjacent
    cells and no pair is lost.
    """
    for i in range(lo, hi):
        ix = int(math.floor((x[i] - x0) * inv_cx))
        iy = int(math.floor((y[i] - y0) * inv_cy))
        ix = min(max(ix, 0), ncx - 1)
        iy = min(max(iy, 0), ncy - 1)
        cell[i] = iy * ncx + ix


cell_of = on_shares(cell_of_particles, "cell_of", "x", min_share=LIGHT_SHARE)


@njit(cache=True)
def counting_sort(cell, n_cells, order, cell_start, cursor):
    """Stable counting sort of particles by cell.

    Writes ``order`` (new position -> old index) and ``cell_start`` (n_cells + 1 offsets, so the
    particles of cell c are order[cell_start[c]:cell_start[c + 1]]); ``cursor`` (n_cells) is
    scratch, passed in so that the step allocates nothing.
    """
    cell_start[:] = 0
    for i in range(cell.shape[0]):
        cell_start[cell[i] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
        cursor[c] = cell_start[c]
    for i in range(cell.shape[0]):
        c = cell[i]
        order[cursor[c]] = i
        cursor[c] += 1


@share_kernel()
def gather_fields_shares(lo, hi, share, fields, scratch, order, n_shares):
    """Shares lo..hi-1 of the reorder of ``fields`` (a tuple of arrays of one type) into cell
    order, dst[k] = src[order[k]]: share s reorders the fields s, s + n_shares, ... one after
    the other, the first into ``scratch[s]`` and each next one into the array the one before it
    was read from (gather_fields says what holds what afterwards). Shares split the fields, not
    the particles, so that the whole reorder is one hand-off: split by particle, each field
    would be one, since no share may write an array another is still reading."""
    n = order.shape[0]
    for s in range(lo, hi):
        dst = scratch[s]
        for f in range(s, len(fields), n_shares):
            src = fields[f]
            for k in range(n):
                dst[k] = src[order[k]]
            dst = src


#: spare arrays handed to the reorder kernel: always this many, so that its argument types (and
#: its compiled signature) do not depend on the thread count; the unused ones are empty
MAX_REORDER_SHARES = 8


def gather_fields(fields: tuple, scratch: tuple, order) -> tuple[list, list]:
    """Reorder every array of ``fields`` (one dtype) by ``order``, on the run's threads, one
    share of the fields each. ``scratch`` holds MAX_REORDER_SHARES spare arrays, of which the
    leading ones with as many entries as ``order`` are used, one per share (the rest may be
    empty); no more shares than those run. Nothing is copied back: returns (the reordered fields,
    in the order given, and the spare arrays left over), the same arrays as before, reassigned."""
    n = order.shape[0]
    usable = 0
    while usable < len(scratch) and scratch[usable].shape[0] == n:
        usable += 1
    shares = max(1, min(int(numba.get_num_threads()), len(fields), usable, n // LIGHT_SHARE))
    over_shares(gather_fields_shares, shares, fields, scratch, order, shares)
    out = list(fields)
    spare = list(scratch)
    for s in range(shares):
        dst = scratch[s]
        for f in range(s, len(fields), shares):
            out[f], dst = dst, fields[f]
        spare[s] = dst
    return out, spare


@njit(cache=True, inline="always")  # inlined into stencil_ranges only: one compilation instead of three
def stencil_row(cell_start, row, ix, ncx, periodic_x):
    """Index ranges of the stencil cells ix-R..ix+R of cell row ``row`` (R = STENCIL_REACH).

    Returns (a0, b0, a1, b1): one merged range (a0, b0) and an empty one, or, where the row wraps
    round a periodic x edge, its two contiguous pieces. ``row`` = -1 (a row beyond a
    non-periodic edge) gives two empty ranges.
    """
    if row < 0:
        return 0, 0, 0, 0
    base = row * ncx
    lo = ix - STENCIL_REACH
    hi = ix + STENCIL_REACH
    if periodic_x:
        if lo < 0:
            return (cell_start[base], cell_start[base + hi + 1],
                    cell_start[base + ncx + lo], cell_start[base + ncx])
        if hi > ncx - 1:
            return (cell_start[base + lo], cell_start[base + ncx],
                    cell_start[base], cell_start[base + hi - ncx + 1])
    lo = max(lo, 0)
    hi = min(hi, ncx - 1)
    return cell_start[base + lo], cell_start[base + hi + 1], 0, 0


@njit(cache=True, inline="always")
def stencil_row_index(iy, k, ncy, periodic_y):
    """Cell row iy + k of a stencil (|k| <= STENCIL_REACH < ncy), wrapped where y is periodic, -1
    where it does not exist. (Wrapped by adding or subtracting ncy: a modulo is an integer
    division, four per cell and pass.)"""
    r = iy + k
    if periodic_y:
        if r < 0:
            return r + ncy
        return r - ncy if r >= ncy else r
    return r if 0 <= r < ncy else -1


@njit(cache=True)  # not inline="always": numba-IR inlining into every parfor doubled the compile time
def stencil_ranges(cell_start, c, ncx, ncy, periodic_x, periodic_y):
    """The N_RANGES (start, end) index ranges holding the neighbours of a particle in cell ``c``.

    Returned flat as 2 N_RANGES values (a0, b0, a1, b1, ...): for each of the 2R + 1 stencil rows,
    the merged range of its 2R + 1 cells and a second range that is empty unless the row wraps
    round a periodic x edge. Every pair pass walks
    ``for s in range(N_RANGES): for j in range(r[2s], r[2s+1])``.
    """
    iy = c // ncx
    ix = c - iy * ncx
    r0 = stencil_row(cell_start, stencil_row_index(iy, -2, ncy, periodic_y), ix, ncx, periodic_x)
    r1 = stencil_row(cell_start, stencil_row_index(iy, -1, ncy, periodic_y), ix, ncx, periodic_x)
    r2 = stencil_row(cell_start, iy, ix, ncx, periodic_x)
    r3 = stencil_row(cell_start, stencil_row_index(iy, 1, ncy, periodic_y), ix, ncx, periodic_x)
    r4 = stencil_row(cell_start, stencil_row_index(iy, 2, ncy, periodic_y), ix, ncx, periodic_x)
    return r0 + r1 + r2 + r3 + r4


@njit(cache=True)
def stencil_image_shifts(c, ncx, ncy, period_x, period_y):
    """The shifts that put the ranges of cell ``c``'s stencil (as stencil_ranges numbers them) at
    the images nearest the cell: (sx, sy_0, ..., sy_4), where range s takes sx if it is the
    second piece of a row that wraps round a periodic x edge (s odd) and sy_{s // 2} of its row,
    -period_y or +period_y for a row across a periodic y edge, else 0. Every pair within the
    support then has x_i - (x_j + sx) equal to its minimum-image separation, so the pair loops
    over the candidate buffer need no per-pair wrapping (a floor per candidate stopped the long
    loop vectorising: pass 3 ran at 0.80x instead of 1.23x). Computed once per cell: with one
    call per range (its own division c // ncx each time) the shifts took 8 ns per particle of
    each pass at 1e5 particles."""
    iy = c // ncx
    ix = c - iy * ncx
    sx = 0.0
    if period_x > 0.0:
        sx = -period_x if ix - STENCIL_REACH < 0 else period_x
    r = iy - STENCIL_REACH
    # branch-free: a row below the grid (r < 0) is shifted down, one above it (r >= ncy) up
    return (sx, period_y * ((r >= ncy) - (r < 0)), period_y * ((r + 1 >= ncy) - (r + 1 < 0)),
            period_y * ((r + 2 >= ncy) - (r + 2 < 0)), period_y * ((r + 3 >= ncy) - (r + 3 < 0)),
            period_y * ((r + 4 >= ncy) - (r + 4 < 0)))


@njit(cache=True, inline="always")
def range_image_shift(shifts, s):
    """(sx, sy) to add to the positions of range ``s``, from its cell's ``stencil_image_shifts``."""
    return (shifts[0] if s & 1 else 0.0), shifts[1 + (s >> 1)]


@njit(cache=True, inline="always")
def candidate_bounds(ranges, cuts, s, m):
    """(lo, hi, off) for copying range ``s`` without its cut ends (``cuts`` = the cell's trims)
    into the candidate buffer after its first ``m`` slots: candidate j goes to slot off + j.
    Unsigned (modulo 2^64): numba wraps negative indices, and the sign test on every load and
    store kept the copy loops scalar and made them the slowest part of a pass."""
    lo = np.uint64(ranges[2 * s] + cuts[2 * s])
    hi = np.uint64(ranges[2 * s + 1] - cuts[2 * s + 1])
    return lo, hi, np.uint64(m) - lo


#: pieces of a half stencil (half_stencil): two for the cell's own row and for each row above it
HALF_PIECES = 2 * (STENCIL_REACH + 1)
#: cell rows per band of the half-pair passes: a cell's half stencil reaches STENCIL_REACH rows up
BAND_ROWS = STENCIL_REACH
#: accumulator rows of the per-thread pair-sum buffer (the most any half-pair pass keeps: pass 2's
#: two acceleration components and its density diffusion)
PAIR_SUM_FIELDS = 3


@njit(cache=True)  # not inline="always": inlined into both half-pair passes it doubled their compile time
def half_stencil(cell_start, c, ncx, ncy, period_x, period_y, cuts):
    """The half stencil of cell ``c`` for the half-pair passes, each pair of a particle with a
    later candidate visited once (Newton's third law): the cell itself and the STENCIL_REACH
    cells after it in its row, then the full rows of the stencil above it, as
    (lo, hi, shift x, shift y), four 6-tuples (two pieces per row, as stencil_ranges gives
    them; the second is empty unless the row wraps round a periodic x edge). ``cuts`` are pass
    1's trims of the cell's full stencil: the rows above keep them (a cut candidate is out of
    reach of the whole cell), and so does the end of its own row, which starts at the cell
    itself. Of its own row only a piece that wraps to the right is kept."""
    iy = c // ncx
    ix = c - iy * ncx
    px_on = period_x > 0.0
    py_on = period_y > 0.0
    sx = 0.0
    if px_on:
        sx = -period_x if ix - STENCIL_REACH < 0 else period_x
    # cuts[2 s], cuts[2 s + 1]: the start and end cuts of stencil range s; the own row is range 2 R
    o = 4 * STENCIL_REACH
    a0, b0, a1, b1 = stencil_row(cell_start, iy, ix, ncx, px_on)
    own_lo = cell_start[c]
    own_hi = b0 - cuts[o + 1]
    if px_on and ix + STENCIL_REACH >= ncx:  # the row wraps to the right: its second piece follows
        w_lo = a1 + cuts[o + 2]
        w_hi = b1 - cuts[o + 3]
    else:
        w_lo = 0
        w_hi = 0
    r1 = stencil_row_index(iy, 1, ncy, py_on)
    a2, b2, a3, b3 = stencil_row(cell_start, r1, ix, ncx, px_on)
    r2 = stencil_row_index(iy, 2, ncy, py_on)
    a4, b4, a5, b5 = stencil_row(cell_start, r2, ix, ncx, px_on)
    sy1 = period_y if py_on and iy + 1 >= ncy else 0.0
    sy2 = period_y if py_on and iy + 2 >= ncy else 0.0
    return ((own_lo, w_lo, a2 + cuts[o + 4], a3 + cuts[o + 6], a4 + cuts[o + 8], a5 + cuts[o + 10]),
            (own_hi, w_hi, b2 - cuts[o + 5], b3 - cuts[o + 7], b4 - cuts[o + 9], b5 - cuts[o + 11]),
            (0.0, sx, 0.0, sx, 0.0, sx), (0.0, 0.0, sy1, sy1, sy2, sy2))


def band_count(ncy: int) -> int:
    """Bands of a half-pair pass: BAND_ROWS cell rows each, the last taking the rows left over (so
    that no band is thinner than the reach of the one below it)."""
    return max(1, ncy // BAND_ROWS)


@lru_cache(maxsize=64)
def band_phases(ncy: int, periodic_y: bool) -> tuple[np.ndarray, ...]:
    """The bands, as their numbers, grouped into the phases of a half-pair pass. A cell writes to
    its own band and to the BAND_ROWS rows above it, which lie in the next band, so two bands of
    the same parity never write to the same particle: the even bands run on the threads at once,
    then the odd ones. Where y is periodic with an odd number of bands, the last band (even)
    writes into band 0 across the edge and runs in a third phase of its own. The phases depend on
    the grid only, not on the number of threads, and neither do the sums."""
    n_bands = band_count(ncy)
    bands = np.arange(n_bands, dtype=np.int64)
    even, odd = bands[0::2], bands[1::2]
    phases = [even, odd]
    if periodic_y and n_bands % 2 == 1 and n_bands > 1:
        phases = [even[:-1], odd, even[-1:]]
    # contiguous copies: numba types a strided view as 'A' but a one-band view as 'C' (a recompile)
    return tuple(np.ascontiguousarray(p) for p in phases if p.size)


@njit(cache=True)
def band_bounds(occupied, n_occupied, ncx, out):
    """out[b]..out[b + 1]: the occupied cells (their positions in ``occupied``, which lists them
    in order) of band b of the half-pair passes, for the out.size - 1 bands of band_count. Made
    once per sort, beside the occupied cells (ParticleSet.sort_by_cell)."""
    n_bands = out.shape[0] - 1
    k = 0
    for b in range(n_bands):
        first = b * BAND_ROWS * ncx
        while k < n_occupied and occupied[k] < first:
            k += 1
        out[b] = k
    out[n_bands] = n_occupied


#: the longest stencil range whose cut fits the uint16 trims (a longer one is not cut)
TRIM_MAX = 65535
#: the kept candidates' reach, as a multiple of the squared support (2h)^2: a hair over 1, so that no
#: candidate whose kernel rounds to a non-zero value at r = 2h is cut
REACH_MARGIN = 1.0 + 1.0e-9


@njit(cache=True, inline="always", fastmath=True)
def out_of_reach(xj, yj, xlo, xhi, ylo, yhi, reach2):
    """Whether (xj, yj) lies at least sqrt(reach2) from the box [xlo, xhi] x [ylo, yhi]."""
    ex = max(max(xlo - xj, xj - xhi), 0.0)
    ey = max(max(ylo - yj, yj - yhi), 0.0)
    return ex * ex + ey * ey >= reach2


@njit(cache=True, fastmath=True)
def cell_trims(x, y, cell_start, c, ranges, shifts, reach2, out):
    """How many candidates to cut from the ends of the stencil ranges of cell ``c`` (``ranges``,
    from stencil_ranges; ``shifts``, from stencil_image_shifts): out[2 s] from the front and
    out[2 s + 1] from the back of range s.
    ``reach2`` is the squared support (2h)^2 times REACH_MARGIN.

    A candidate farther than the support 2h from the bounding box of a cell's particles is
    farther than 2h from each of them, so every pair term it gives is exactly zero. Such
    candidates gather at the ends of a stencil row: in its outer cells, and in the outer rows in
    most of it. Cutting them from the ends keeps each range contiguous, so the pair passes still
    copy it into their candidate buffer as a vector copy, and their long loops run over a
    quarter fewer candidates (59 -> 43 per particle at h/dx = 1.5, 100 -> 75 at h/dx = 2, on a
    lattice). Each end is scanned inwards to its first candidate in reach (a branch-free scan of
    the whole range took 1.5x as long).

    Pass 1 calls it for each cell before its copy and keeps the result in ParticleSet.trims for
    passes 2 and 3, which read the same positions. What did not pay (benchmarks/README.md):
    cutting in each pass; a parallel loop of its own after the sort (every new parallel loop
    cost about 1 s of a cold start while the loops were prange); scanning inside pass 1's copy
    loop (the copy stopped vectorising); and removing every out-of-reach candidate with a
    compacting copy (39 % fewer candidates, but a scalar copy: the step was 12 % slower). A range
    longer than TRIM_MAX is left whole.
    """
    # the cell's particle box (written out here: a function of its own added 0.5 s to a cold start)
    start = cell_start[c]
    xlo = x[start]
    xhi = xlo
    ylo = y[start]
    yhi = ylo
    for i in range(start + 1, cell_start[c + 1]):
        xlo = min(xlo, x[i])
        xhi = max(xhi, x[i])
        ylo = min(ylo, y[i])
        yhi = max(yhi, y[i])
    for s in range(N_RANGES):
        a0 = ranges[2 * s]
        b0 = ranges[2 * s + 1]
        a = a0
        b = b0
        if b0 - a0 <= TRIM_MAX:
            shx, shy = range_image_shift(shifts, s)
            while a < b and out_of_reach(x[a] + shx, y[a] + shy, xlo, xhi, ylo, yhi, reach2):
                a += 1
            while b > a and out_of_reach(x[b - 1] + shx, y[b - 1] + shy, xlo, xhi, ylo, yhi, reach2):
                b -= 1
        out[2 * s] = a - a0
        out[2 * s + 1] = b0 - b


@njit(cache=True)
def occupied_cells(cell_start, out):
    """Writes the indices of the non-empty cells, in order, to ``out``; returns their count and
    the most particles any cell holds.

    The pair passes share these cells out between the threads: a free-surface tank leaves the
    cells above the water empty, and shares of all cells would give one thread mostly empty ones.
    A stencil holds at most (2 STENCIL_REACH + 1)^2 times the largest occupancy candidates: the
    length the candidate buffers need (only the filled part of a buffer is ever touched, so the
    bound may be loose).
    """
    k = 0
    most = 0
    for c in range(cell_start.shape[0] - 1):
        count = cell_start[c + 1] - cell_start[c]
        if count > 0:
            out[k] = c
            k += 1
            most = max(most, count)
    return k, most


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


def build_neighbour_order(grid: CellGrid, x, y, cell, order, cell_start, cursor=None):
    """Cell of each particle, then the counting-sort order and cell offsets (in place)."""
    cell_of(x, y, grid.x0, grid.y0, 1.0 / grid.cell_x, 1.0 / grid.cell_y, grid.ncx, grid.ncy, cell)
    if cursor is None:
        cursor = np.zeros(grid.n_cells, dtype=np.int64)
    counting_sort(cell, grid.n_cells, order, cell_start, cursor)

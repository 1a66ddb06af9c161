"""The particle set: one struct of arrays for fluid, walls and forced bodies.

Every particle belongs to the SPH continuum (it carries mass, density and pressure and enters
every sum). ``kind`` says how it moves: fluid particles are advected; forced particles (walls,
lids and, later, immersed bodies) have volume-of-solid eta = 1 and take the solid velocity
(us, vs) in the corrector while their positions are prescribed.
"""

from __future__ import annotations

import numba
import numpy as np

from .neighbours import (CANDIDATE_FIELDS, MAX_REORDER_SHARES, N_RANGES, PAIR_SUM_FIELDS, STENCIL_REACH, CellGrid,
                         band_bounds, band_count, build_neighbour_order, gather_fields, occupied_cells)

FLUID = 0
WALL = 1
BODY = 2

#: arrays that define the state and travel with the particles when they are reordered
STATE_FLOAT = ("x", "y", "u", "v", "rho", "mass", "eta", "us", "vs", "x_ref", "y_ref")
STATE_INT = ("id", "kind", "body", "surface")
#: per-step work arrays, recomputed every step
#: (the pressure is not stored: p = pterm rho^2; the density diffusion is accumulated in
#: density_rate, and the continuity velocity overwrites u_visc, which the step no longer needs)
WORK_FLOAT = (
    "pterm", "vol", "grad_rho_x", "grad_rho_y", "visc_corr_x", "visc_corr_y",
    "density_rate", "ax", "ay", "fvx", "fvy", "u_visc", "v_visc", "shift_x", "shift_y",
)
#: integer arrays are int32: the particle count is capped at 2e8 (case.py), so every index fits
INT = np.int32


class ParticleSet:
    """Struct-of-arrays particle storage, kept in cell order for the pair passes."""

    def __init__(self, **arrays: np.ndarray):
        n = len(arrays["x"])
        for name in STATE_FLOAT:
            a = arrays.get(name)
            setattr(self, name, np.zeros(n) if a is None else np.ascontiguousarray(a, dtype=np.float64))
        for name in STATE_INT:
            a = arrays.get(name)
            default = np.arange(n) if name == "id" else (np.full(n, -1) if name == "body" else np.zeros(n))
            # "surface": free-surface flag of the last step (delta+-SPH shifting)
            setattr(self, name, np.ascontiguousarray(default if a is None else a, dtype=INT))
        for name in WORK_FLOAT:
            setattr(self, name, np.zeros(n))
        self.surface_next = np.zeros(n, dtype=INT)
        self.cell = np.zeros(n, dtype=INT)
        self.order = np.zeros(n, dtype=INT)
        # spare arrays for the reorder (neighbours.gather_fields): one per share of it, the rest empty
        self._scratch_f = [np.empty(0) for _ in range(MAX_REORDER_SHARES)]
        self._scratch_i = [np.empty(0, dtype=INT) for _ in range(MAX_REORDER_SHARES)]
        self._make_spares()
        self.cell_start = np.zeros(1, dtype=np.int64)
        self._cursor = np.zeros(0, dtype=np.int64)
        self.occupied = np.zeros(0, dtype=INT)
        self.n_occupied = 0
        # the occupied cells of each band of the half-pair passes (neighbours.band_bounds)
        self.band_bounds = np.zeros(2, dtype=np.int64)
        # per occupied cell, the candidates cut from the ends of its stencil ranges
        # (neighbours.cell_trims): made by pass 1, read by passes 2 and 3 of the same step
        self.trims = np.zeros((0, 2 * N_RANGES), dtype=np.uint16)
        # per-thread candidate buffers of the pair passes (CANDIDATE_FIELDS rows per thread),
        # sized in sort_by_cell
        self.candidates = np.zeros((1, CANDIDATE_FIELDS, 0))
        # per-thread accumulators of the half-pair passes, one row per sum, beside the candidates
        self.pair_sums = np.zeros((1, PAIR_SUM_FIELDS, 0))
        for name in STATE_FLOAT + STATE_INT:
            if getattr(self, name).shape != (n,):
                raise ValueError(f"particle array {name!r} must have shape ({n},)")

    @property
    def p(self) -> np.ndarray:
        """Pressure p = (p/rho^2) rho^2 from the last equation-of-state evaluation (a new array)."""
        return self.pterm * self.rho**2

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind == kind))

    def sort_by_cell(self, grid: CellGrid) -> None:
        """Rebuild the cell lists and reorder every state array into cell order.

        The counting sort is stable, so the order (and hence every result) is a deterministic
        function of the positions, independent of the thread count.
        """
        if self.cell_start.shape[0] != grid.n_cells + 1:
            self.cell_start = np.zeros(grid.n_cells + 1, dtype=np.int64)
            self._cursor = np.zeros(grid.n_cells, dtype=np.int64)
        build_neighbour_order(grid, self.x, self.y, self.cell, self.order, self.cell_start, self._cursor)
        if self.occupied.shape[0] != grid.n_cells:
            self.occupied = np.zeros(grid.n_cells, dtype=INT)
        self.n_occupied, most = occupied_cells(self.cell_start, self.occupied)
        n_bands = band_count(grid.ncy)
        if self.band_bounds.shape[0] != n_bands + 1:
            self.band_bounds = np.zeros(n_bands + 1, dtype=np.int64)
        band_bounds(self.occupied, self.n_occupied, grid.ncx, self.band_bounds)
        need = (2 * STENCIL_REACH + 1) ** 2 * most
        threads = numba.config.NUMBA_NUM_THREADS  # the most threads a run may use: shares stay below it
        if self.candidates.shape[2] < need or self.candidates.shape[0] != threads:
            # with room to spare, so that a denser step does not reallocate every time
            size = int(need * 1.25) + 16
            self.candidates = np.zeros((threads, CANDIDATE_FIELDS, size))
            self.pair_sums = np.zeros((threads, PAIR_SUM_FIELDS, size))
        self._make_spares()
        for names, spare in ((STATE_FLOAT, "_scratch_f"), (STATE_INT + ("cell",), "_scratch_i")):
            arrays, left = gather_fields(tuple(getattr(self, name) for name in names), tuple(getattr(self, spare)),
                                         self.order)
            for name, a in zip(names, arrays):
                setattr(self, name, a)
            setattr(self, spare, left)
        # no cuts until pass 1 makes them for the new order (an uncut range is always right)
        if self.trims.shape[0] != grid.n_cells:
            self.trims = np.zeros((grid.n_cells, 2 * N_RANGES), dtype=np.uint16)
        else:
            self.trims[:] = 0

    def _make_spares(self) -> None:
        """Spare arrays for as many shares of the reorder as it can use now: one per thread, at
        most one per integer field (the fewer kind) and MAX_REORDER_SHARES. The threads are
        numba's for the calling thread, which may change between steps."""
        n = self.n
        want = min(int(numba.get_num_threads()), len(STATE_INT) + 1, MAX_REORDER_SHARES)
        for spares, dtype in ((self._scratch_f, np.float64), (self._scratch_i, INT)):
            for k in range(want):
                if spares[k].shape[0] != n:
                    spares[k] = np.empty(n, dtype=dtype)

    def state(self) -> dict[str, np.ndarray]:
        """Copies of the state arrays (for checkpoints)."""
        return {name: getattr(self, name).copy() for name in STATE_FLOAT + STATE_INT}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray]) -> "ParticleSet":
        return cls(**{k: arrays[k] for k in STATE_FLOAT + STATE_INT if k in arrays})

    def in_id_order(self) -> np.ndarray:
        """Permutation that lists particles by their id (stable output order)."""
        return np.argsort(self.id, kind="stable")

    def nbytes(self) -> int:
        return sum(getattr(self, k).nbytes for k in STATE_FLOAT + STATE_INT + WORK_FLOAT) + \
            self.cell.nbytes + self.order.nbytes + sum(a.nbytes for a in self._scratch_f + self._scratch_i) + \
            self.cell_start.nbytes + self._cursor.nbytes + self.surface_next.nbytes + self.occupied.nbytes + self.band_bounds.nbytes + \
            self.trims.nbytes + \
            self.candidates.nbytes + self.pair_sums.nbytes

"""Shared fixtures: particle lattices on which operators are compared with exact values."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from sphdfib.kernels import kernel_alpha, wendland_c2
from sphdfib.neighbours import CellGrid
from sphdfib.particles import ParticleSet
from sphdfib.physics.eos import equation_of_state
from sphdfib.physics.rates import continuity_pass, momentum_pass
from sphdfib.physics.renormalise import renormalisation_pass

ROOT = Path(__file__).resolve().parents[1]

# CI explores the same examples on every run (a failure there is reproducible); locally hypothesis
# keeps exploring new ones and remembers failures in .hypothesis/
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(autouse=True)
def _private_throughput_cache(tmp_path_factory, monkeypatch):
    """Runs in tests record their throughput (calibration.py) in a throw-away cache, never the user's,
    and every test's estimates start from the reference figures."""
    monkeypatch.setenv("SPHDFIB_CACHE_DIR", str(tmp_path_factory.mktemp("sphdfib-cache")))


def pytest_addoption(parser):
    parser.addoption("--data-dir", default=str(ROOT.parent / "shared" / "data"),
                     help="folder with the reference data (ghia_1982/, dutsch_1998/)")


@pytest.fixture
def data_dir(request) -> Path:
    path = Path(request.config.getoption("--data-dir"))
    if not path.is_dir():
        pytest.skip(f"reference data not found at {path} (pass --data-dir)")
    return path


@pytest.fixture
def lbm_in_child():
    """``run(code, cwd)``: run ``code``, which prints one JSON object last, in a fresh interpreter
    in ``cwd`` and return that object. For the lattice-Boltzmann references: building an lbmpy
    step loads kernels compiled with -Ofast, which set flush-to-zero for the whole process, and
    the tests after it in this one must not inherit that."""

    def run(code: str, cwd: Path) -> dict:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=cwd)
        return json.loads(out.stdout.strip().splitlines()[-1])

    return run


class Lattice:
    """A square block of n x n particles (spacing dx), periodic or not, with the two passes."""

    def __init__(self, n=24, dx=0.1, h_over_dx=2.0, periodic=False):
        self.dx, self.h = dx, h_over_dx * dx
        xs = (np.arange(n) + 0.5) * dx
        gx, gy = np.meshgrid(xs, xs)
        L = n * dx
        self.grid = CellGrid.covering(0.0, L, 0.0, L, 2 * self.h,
                                      period_x=L if periodic else 0.0, period_y=L if periodic else 0.0)
        self.ps = ParticleSet(x=gx.ravel(), y=gy.ravel(), rho=np.ones(n * n), mass=np.full(n * n, dx * dx))
        self.ps.sort_by_cell(self.grid)
        self.diffusion_rate = np.zeros(n * n)  # pass 2's density diffusion, kept apart for the tests
        self.L = L

    def passes(self, c0=10.0, delta=0.1, nu=1.0, c_corr=1.0, renormalise=True, accel=(0.0, 0.0),
               hydro_coef=(0.0, 0.0), shift_coef=0.0, uncut=False):
        """Pass 1, 2 and 3. ``uncut``: passes 2 and 3 visit every stencil candidate, not only those
        left after pass 1's cuts (neighbours.cell_trims)."""
        ps, g = self.ps, self.grid
        alpha = kernel_alpha(self.h, 2)
        equation_of_state(ps.rho, ps.mass, c0, 0.0, ps.pterm, ps.vol)
        renormalisation_pass(ps.x, ps.y, ps.u, ps.v, ps.rho, ps.vol, ps.cell_start, ps.occupied, ps.n_occupied,
                             ps.trims, ps.candidates, g.ncx, g.ncy, g.period_x, g.period_y, 1 / self.h, alpha, c_corr, renormalise,
                             shift_coef, 1.0 / wendland_c2(self.dx, 1 / self.h, alpha), ps.kind, ps.surface, ps.surface_next,
                             ps.grad_rho_x, ps.grad_rho_y, ps.visc_corr_x, ps.visc_corr_y,
                             ps.shift_x, ps.shift_y)
        if uncut:
            ps.trims[:] = 0
        momentum_pass(ps.x, ps.y, ps.u, ps.v, ps.rho, ps.mass, ps.vol, ps.pterm, ps.grad_rho_x,
                   ps.grad_rho_y, ps.visc_corr_x, ps.visc_corr_y, ps.cell_start, ps.occupied, ps.band_bounds,
                   ps.trims, ps.candidates, ps.pair_sums, g.ncx, g.ncy,
                   g.period_x, g.period_y, 1 / self.h, alpha, delta * self.h * c0,
                   hydro_coef[0], hydro_coef[1], nu, accel[0], accel[1], ps.kind, True,
                      self.diffusion_rate, ps.ax, ps.ay)
        ps.density_rate[:] = self.diffusion_rate
        continuity_pass(ps.x, ps.y, ps.u, ps.v, ps.mass, ps.cell_start, ps.occupied, ps.band_bounds, ps.trims, ps.candidates,
                        ps.pair_sums, g.ncx, g.ncy, g.period_x, g.period_y, 1 / self.h, alpha, ps.density_rate)
        return ps

    def interior(self, margin_h=2.0):
        ps, m = self.ps, margin_h * self.h
        return (ps.x > m) & (ps.x < self.L - m) & (ps.y > m) & (ps.y < self.L - m)


@pytest.fixture
def lattice():
    return Lattice

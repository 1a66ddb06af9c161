"""Passes 2 and 3 visit each pair once (Newton's third law) and add its share to both particles.

They are checked here against the gather form written out over all pairs in numpy, on a
disordered block of particles with a periodic x edge (the rows that wrap), walls on one side
(the density diffusion skips wall partners) and unequal masses, densities and pressures, so that
no term is symmetric by accident. And the bands that the threads share never write to the same
particle at once.
"""

from __future__ import annotations

import numpy as np
import pytest

from sphdfib.kernels import kernel_alpha, wendland_c2, wendland_c2_f_np
from sphdfib.neighbours import BAND_ROWS, STENCIL_REACH, CellGrid, band_count, band_phases
from sphdfib.particles import WALL, ParticleSet
from sphdfib.physics.eos import equation_of_state
from sphdfib.physics.rates import continuity_pass, momentum_pass
from sphdfib.physics.renormalise import renormalisation_pass


def disordered_block(n, dx, h_over_dx, seed, periodic_y=False):
    rng = np.random.default_rng(seed)
    xs = (np.arange(n) + 0.5) * dx
    gx, gy = np.meshgrid(xs, xs)
    x = (gx + rng.uniform(-0.25, 0.25, gx.shape) * dx).ravel()
    y = (gy + rng.uniform(-0.25, 0.25, gy.shape) * dx).ravel()
    length = n * dx
    x %= length  # periodic in x
    y = y % length if periodic_y else np.clip(y, 1e-9, length - 1e-9)
    h = h_over_dx * dx
    grid = CellGrid.covering(0.0, length, 0.0, length, 2 * h, period_x=length, period_y=length if periodic_y else 0.0)
    kind = np.where(y < 2 * dx, WALL, 0)
    ps = ParticleSet(x=x, y=y, u=rng.normal(size=x.size), v=rng.normal(size=x.size),
                     rho=1.0 + 0.02 * rng.uniform(-1, 1, x.size), mass=dx * dx * (1.0 + 0.1 * rng.uniform(-1, 1, x.size)),
                     kind=kind)
    ps.sort_by_cell(grid)
    return ps, grid, h, length


def gather_reference(ps, h, length, c0, delta, nu, accel, hydro, periodic_y):
    """ax, ay, the diffusion and the continuity term over all pairs within 2h (minimum image in x)."""
    dx = ps.x[:, None] - ps.x[None, :]
    dx -= length * np.round(dx / length)
    dy = ps.y[:, None] - ps.y[None, :]
    if periodic_y:
        dy -= length * np.round(dy / length)
    r = np.hypot(dx, dy)
    f = wendland_c2_f_np(r, h)
    np.fill_diagonal(f, 0.0)
    mj = ps.mass[None, :]
    pt = ps.pterm
    press = -mj * (pt[:, None] + pt[None, :]) * f
    visc = -4.0 * mj / (ps.rho[:, None] + ps.rho[None, :]) * f
    ax = (press * dx).sum(1) + nu * ((visc * (ps.u[None, :] - ps.u[:, None])).sum(1) + ps.visc_corr_x) + accel[0]
    ay = (press * dy).sum(1) + nu * ((visc * (ps.v[None, :] - ps.v[:, None])).sum(1) + ps.visc_corr_y) + accel[1]
    vol = np.where(ps.kind == WALL, 0.0, ps.vol)[None, :]  # wall partners skipped
    hyd = -(hydro[0] * dx + hydro[1] * dy)
    gsx = ps.grad_rho_x[:, None] + ps.grad_rho_x[None, :]
    gsy = ps.grad_rho_y[:, None] + ps.grad_rho_y[None, :]
    psi = vol * (-2.0 * f * (ps.rho[None, :] - ps.rho[:, None] - hyd) - f * (gsx * dx + gsy * dy))
    diffusion = delta * h * c0 * psi.sum(1)
    cont = (mj * f * ((ps.u[:, None] - ps.u[None, :]) * dx + (ps.v[:, None] - ps.v[None, :]) * dy)).sum(1)
    return ax, ay, diffusion, cont


@pytest.mark.parametrize("periodic_y", [False, True])
@pytest.mark.parametrize("h_over_dx", [1.5, 2.0])
def test_half_pair_passes_equal_the_sum_over_all_pairs(h_over_dx, periodic_y):
    """Periodic in x, and in y too (an odd number of bands at both h/dx: the third phase)."""
    ps, g, h, length = disordered_block(28, 0.1, h_over_dx, seed=int(10 * h_over_dx), periodic_y=periodic_y)
    if periodic_y:
        assert len(band_phases(g.ncy, True)) == 3
    c0, delta, nu, accel, hydro = 10.0, 0.1, 0.3, (0.5, -1.0), (0.02, -0.03)
    alpha = kernel_alpha(h, 2)
    equation_of_state(ps.rho, ps.mass, c0, 0.0, ps.pterm, ps.vol)
    renormalisation_pass(ps.x, ps.y, ps.u, ps.v, ps.rho, ps.vol, ps.cell_start, ps.occupied, ps.n_occupied,
                         ps.trims, ps.candidates, g.ncx, g.ncy, g.period_x, g.period_y, 1 / h, alpha, 1.0, True,
                         0.0, 1.0 / wendland_c2(0.1, 1 / h, alpha), ps.kind, ps.surface, ps.surface_next,
                         ps.grad_rho_x, ps.grad_rho_y, ps.visc_corr_x, ps.visc_corr_y, ps.shift_x, ps.shift_y)
    assert ps.trims.sum() > 0  # the half stencils keep pass 1's cuts: they are exercised
    diffusion = np.zeros(ps.n)
    momentum_pass(ps.x, ps.y, ps.u, ps.v, ps.rho, ps.mass, ps.vol, ps.pterm, ps.grad_rho_x, ps.grad_rho_y,
                  ps.visc_corr_x, ps.visc_corr_y, ps.cell_start, ps.occupied, ps.band_bounds, ps.trims, ps.candidates,
                  ps.pair_sums, g.ncx, g.ncy, g.period_x, g.period_y, 1 / h, alpha, delta * h * c0, hydro[0],
                  hydro[1], nu, accel[0], accel[1], ps.kind, False, diffusion, ps.ax, ps.ay)
    ps.density_rate[:] = 0.0
    continuity_pass(ps.x, ps.y, ps.u, ps.v, ps.mass, ps.cell_start, ps.occupied, ps.band_bounds, ps.trims,
                    ps.candidates, ps.pair_sums, g.ncx, g.ncy, g.period_x, g.period_y, 1 / h, alpha, ps.density_rate)
    ref_ax, ref_ay, ref_diff, ref_cont = gather_reference(ps, h, length, c0, delta, nu, accel, hydro, periodic_y)
    for got, want in ((ps.ax, ref_ax), (ps.ay, ref_ay), (diffusion, ref_diff), (ps.density_rate, ref_cont)):
        scale = np.abs(want).max()
        assert scale > 0.0
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-11 * scale)


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("ncy", list(range(5, 16)))
def test_bands_of_one_phase_never_write_to_the_same_row(ncy, periodic):
    """A band writes to its own rows and the STENCIL_REACH rows above (wrapped where y is
    periodic); within a phase these row sets are disjoint, and every band is in one phase."""
    n_bands = band_count(ncy)
    first = [b * BAND_ROWS for b in range(n_bands)]
    last = [min((b + 1) * BAND_ROWS, ncy) - 1 for b in range(n_bands)]
    last[-1] = ncy - 1
    seen = []
    for phase in band_phases(ncy, periodic):
        written = set()
        for b in phase:
            rows = set()
            for r in range(first[b], last[b] + 1 + STENCIL_REACH):
                if r < ncy or periodic:
                    rows.add(r % ncy)
            assert not rows & written, (ncy, periodic, list(phase))
            written |= rows
        seen += list(phase)
    assert sorted(seen) == list(range(n_bands))

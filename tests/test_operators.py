"""Every SPH term against its exact value on a particle lattice (method.md sections 2-4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from sphdfib.kernels import kernel_alpha, wendland_c2_f_np, wendland_c2_np
from sphdfib.neighbours import N_RANGES, CellGrid, build_neighbour_order, range_image_shift, stencil_image_shifts, stencil_ranges


# ------------------------------------------------------------------ kernel
@pytest.mark.parametrize("dim", [2, 3])
def test_kernel_integrates_to_one(dim):
    h = 0.37
    area = 2 * math.pi if dim == 2 else 4 * math.pi
    total, _ = integrate.quad(lambda r: wendland_c2_np(r, h, dim) * area * r ** (dim - 1), 0, 2 * h)
    assert total == pytest.approx(1.0, abs=1e-12)


def test_kernel_derivative_matches_finite_difference_and_support():
    h, r = 0.5, np.linspace(1e-3, 1.2, 200)
    fd = (wendland_c2_np(r + 1e-7, h) - wendland_c2_np(r - 1e-7, h)) / 2e-7
    np.testing.assert_allclose(wendland_c2_f_np(r, h) * r, fd, rtol=1e-6, atol=1e-9)
    assert wendland_c2_np(np.array([2 * h, 2.5 * h]), h).tolist() == [0.0, 0.0]
    # the (1/r) dW/dr form is finite at r = 0: the self pair needs no special case
    assert wendland_c2_f_np(np.array([0.0]), h)[0] == pytest.approx(-5 * kernel_alpha(h, 2) / h**2)


@pytest.mark.parametrize("h_over_dx, tol", [(1.5, 6e-3), (2.0, 2e-3)])
def test_kernel_moments_on_full_lattice(lattice, h_over_dx, tol):
    """Lattice quadrature of the kernel moments (measured: sum V W = 1.0051 and 1.0012)."""
    lat = lattice(n=30, dx=0.1, h_over_dx=h_over_dx, periodic=True)
    ps, L = lat.ps, lat.L
    dx = ps.x[0] - ps.x
    dy = ps.y[0] - ps.y
    dx -= L * np.round(dx / L)
    dy -= L * np.round(dy / L)
    r = np.hypot(dx, dy)
    vol = lat.dx**2
    assert np.sum(vol * wendland_c2_np(r, lat.h)) == pytest.approx(1.0, abs=tol)
    f = wendland_c2_f_np(r, lat.h)
    # sum_j V_j (x_j - x_i) (x) grad_i W_ij = +I with grad_i W_ij = F (x_i - x_j)
    m = np.array([[np.sum(vol * f * (-a) * b) for b in (dx, dy)] for a in (dx, dy)])
    np.testing.assert_allclose(m, np.eye(2), atol=tol)


# ------------------------------------------------------------------ neighbours
@pytest.mark.parametrize("n, h_over_dx", [(20, 1.7), (10, 1.9)])  # 11 cells a side; the minimum 5
def test_cell_search_matches_brute_force_on_disordered_periodic_set(lattice, n, h_over_dx):
    """The merged-row stencil (with periodic wrap) finds exactly the brute-force neighbours."""
    rng = np.random.default_rng(3)
    lat = lattice(n=n, dx=0.1, h_over_dx=h_over_dx, periodic=True)
    assert lat.grid.ncx == (11 if n == 20 else 5)
    ps = lat.ps
    ps.x[:] = (ps.x + rng.uniform(-0.04, 0.04, ps.n)) % lat.L
    ps.y[:] = (ps.y + rng.uniform(-0.04, 0.04, ps.n)) % lat.L
    ps.rho[:] = 1.0 + 0.1 * rng.standard_normal(ps.n)
    ps.sort_by_cell(lat.grid)
    lat.passes(renormalise=False)  # plain gradient: grad_rho = 0 here, use the S-sum instead
    # brute force of the raw density gradient (L = I): sum_j (rho_j - rho_i) F r_ij V_j
    vol = ps.mass / ps.rho
    dx = ps.x[:, None] - ps.x[None, :]
    dy = ps.y[:, None] - ps.y[None, :]
    dx -= lat.L * np.round(dx / lat.L)
    dy -= lat.L * np.round(dy / lat.L)
    f = wendland_c2_f_np(np.hypot(dx, dy), lat.h) * vol[None, :]
    drho = ps.rho[None, :] - ps.rho[:, None]
    mxx, mxy, myy = (-(f * dx * dx).sum(1), -(f * dx * dy).sum(1), -(f * dy * dy).sum(1))
    gx, gy = (drho * f * dx).sum(1), (drho * f * dy).sum(1)
    det = mxx * myy - mxy**2
    lat.passes(renormalise=True)
    np.testing.assert_allclose(ps.grad_rho_x, (myy * gx - mxy * gy) / det, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ps.grad_rho_y, (-mxy * gx + mxx * gy) / det, rtol=1e-9, atol=1e-9)


def test_counting_sort_orders_by_cell_and_is_stable():
    rng = np.random.default_rng(0)
    n = 500
    x, y = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    grid = CellGrid.covering(0, 1, 0, 1, 0.1)
    cell = np.zeros(n, dtype=np.int64)
    order = np.zeros(n, dtype=np.int64)
    start = np.zeros(grid.n_cells + 1, dtype=np.int64)
    build_neighbour_order(grid, x, y, cell, order, start)
    np.testing.assert_array_equal(order, np.argsort(cell, kind="stable"))
    assert start[-1] == n and np.all(np.diff(start) == np.bincount(cell, minlength=grid.n_cells))


def test_periodic_length_too_short_is_rejected():
    CellGrid.covering(0, 0.5, 0, 1, 0.2, period_x=0.5)  # five cells of 0.1: enough
    with pytest.raises(ValueError, match="at least 2.5 kernel supports"):
        CellGrid.covering(0, 0.45, 0, 1, 0.2, period_x=0.45)


@pytest.mark.parametrize("h_over_dx, periodic", [(1.5, True), (2.0, False)])
def test_stencil_cuts_drop_only_candidates_out_of_reach_and_change_no_rate(lattice, h_over_dx, periodic):
    """Pass 1 cuts from the ends of each cell's stencil ranges the candidates farther than 2h from
    the cell's particles (neighbours.cell_trims). Every cut candidate is out of reach of every
    particle of its cell, the cuts remove a real share of the candidates, and passes 2 and 3 give
    the same rates with the cuts as over the whole stencil (to round-off: only the order of the
    vector sums changes)."""
    lat = lattice(n=24, h_over_dx=h_over_dx, periodic=periodic)
    ps, g, rng = lat.ps, lat.grid, np.random.default_rng(7)
    ps.x += rng.uniform(-0.3, 0.3, ps.n) * lat.dx
    ps.y += rng.uniform(-0.3, 0.3, ps.n) * lat.dx
    if periodic:
        ps.x %= lat.L
        ps.y %= lat.L
    ps.u[:] = rng.normal(size=ps.n)
    ps.v[:] = rng.normal(size=ps.n)
    ps.rho[:] = 1.0 + 0.01 * rng.normal(size=ps.n)
    ps.sort_by_cell(g)
    lat.passes()
    cut = {name: getattr(ps, name).copy() for name in ("ax", "ay", "density_rate")}
    support, total, removed = 2.0 * lat.h, 0, 0
    for k in range(ps.n_occupied):
        c = ps.occupied[k]
        own = slice(ps.cell_start[c], ps.cell_start[c + 1])
        ranges = stencil_ranges(ps.cell_start, c, g.ncx, g.ncy, g.period_x > 0, g.period_y > 0)
        for s in range(N_RANGES):
            a, b = ranges[2 * s], ranges[2 * s + 1]
            front, back = ps.trims[k, 2 * s], ps.trims[k, 2 * s + 1]
            assert front + back <= b - a
            shx, shy = range_image_shift(stencil_image_shifts(c, g.ncx, g.ncy, g.period_x, g.period_y), s)
            dropped = np.r_[a:a + front, b - back:b]
            r = np.hypot(ps.x[own, None] - ps.x[dropped] - shx, ps.y[own, None] - ps.y[dropped] - shy)
            assert r.size == 0 or r.min() >= support
            total += (b - a) * (own.stop - own.start)
            removed += dropped.size * (own.stop - own.start)
    assert removed > 0.15 * total
    lat.passes(uncut=True)
    for name, value in cut.items():
        whole = getattr(ps, name)
        np.testing.assert_allclose(value, whole, rtol=0, atol=1e-12 * np.abs(whole).max())


# ------------------------------------------------------------------ renormalisation
def test_renormalised_gradient_exact_for_linear_density_everywhere(lattice):
    """Exact (< 1e-10) even at the edges and corners of a block, where the support is truncated."""
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    ps.rho[:] = 1.0 + 0.01 * ps.x - 0.03 * ps.y
    ps.mass[:] = lat.dx**2 * ps.rho
    lat.passes()
    assert np.abs(ps.grad_rho_x - 0.01).max() < 1e-10
    assert np.abs(ps.grad_rho_y + 0.03).max() < 1e-10


# ------------------------------------------------------------------ density diffusion
def test_delta_term_zero_for_linear_density_even_at_surface(lattice):
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    ps.rho[:] = 1.0 + 0.01 * ps.x + 0.02 * ps.y
    ps.mass[:] = lat.dx**2 * ps.rho
    lat.passes(c0=10.0, delta=1.0)
    assert np.abs(lat.diffusion_rate).max() < 1e-10
    # without the renormalised gradient (Molteni-Colagrossi) the surface sees a spurious rate
    lat.passes(c0=10.0, delta=1.0, renormalise=False)
    assert np.abs(lat.diffusion_rate).max() > 0.1
    assert np.abs(lat.diffusion_rate[lat.interior()]).max() < 1e-2 * np.abs(lat.diffusion_rate).max()


def test_delta_term_conserves_volume_weighted_density(lattice):
    rng = np.random.default_rng(1)
    lat = lattice(n=20, dx=0.1, h_over_dx=2.0, periodic=True)
    ps = lat.ps
    ps.rho[:] = 1.0 + 0.01 * rng.standard_normal(ps.n)
    lat.passes(c0=10.0, delta=0.1)
    vol = ps.mass / ps.rho
    assert abs(np.sum(vol * lat.diffusion_rate)) < 1e-12 * np.sum(np.abs(vol * lat.diffusion_rate))
    # and it is diffusive: the density variance decreases
    assert np.sum((ps.rho - ps.rho.mean()) * lat.diffusion_rate * vol) < 0


# ------------------------------------------------------------------ continuity and pressure
def test_continuity_gives_minus_rho_div_u(lattice):
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    ps.u[:] = 0.3 * ps.x
    ps.v[:] = -0.1 * ps.y + 0.2 * ps.x
    lat.passes(delta=0.0)
    np.testing.assert_allclose(ps.density_rate[lat.interior()], -0.2, rtol=2e-3)


def test_pressure_gradient_of_linear_pressure_and_momentum_conservation(lattice):
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    c0 = 10.0
    ps.rho[:] = 1.0 + (0.5 * ps.x + 0.2 * ps.y) / c0**2  # p = 0.5 x + 0.2 y
    ps.mass[:] = lat.dx**2 * ps.rho  # consistent with the lattice: V = dx^2
    lat.passes(c0=c0, nu=0.0, delta=0.0)
    inn = lat.interior()
    np.testing.assert_allclose(ps.ax[inn] * ps.rho[inn], -0.5, rtol=5e-3)
    np.testing.assert_allclose(ps.ay[inn] * ps.rho[inn], -0.2, rtol=5e-3)
    # pairwise antisymmetric: the total pressure force vanishes for any pressure field
    rng = np.random.default_rng(2)
    ps.rho[:] = 1.0 + 0.01 * rng.standard_normal(ps.n)
    lat.passes(c0=c0, nu=0.0, delta=0.0)
    assert abs(np.sum(ps.mass * ps.ax)) < 1e-12 and abs(np.sum(ps.mass * ps.ay)) < 1e-12


# ------------------------------------------------------------------ viscosity (method.md section 4 table)
def test_morris_laplacian_full_support(lattice):
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    ps.u[:] = ps.y**2
    lat.passes(nu=1.0, c0=0.0, delta=0.0)
    inn = lat.interior()
    # method.md table: 1.998 against the exact 2 (within 1 %)
    np.testing.assert_allclose(ps.ax[inn], 2.0, rtol=1e-2)
    assert ps.ax[inn].mean() == pytest.approx(1.998, abs=1e-3)


def test_viscous_correction_removes_surface_error_only_with_renormalised_gradient(lattice):
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    ps.u[:] = ps.y  # lap u = 0 everywhere, also at the truncated edges
    lat.passes(nu=1.0, c0=0.0, delta=0.0, c_corr=0.0)
    plain = np.abs(ps.ax).max()
    lat.passes(nu=1.0, c0=0.0, delta=0.0, c_corr=1.0)
    assert plain > 5.0  # method.md: about -68 for h = 2 dx in its units; large in any case
    assert np.abs(ps.ax).max() < 1e-10


def test_slide_literal_viscous_constant_is_four_times_too_small(lattice):
    """The slides' scalar form, (1/Re) sum 4 m/(rho_i + rho_j) pi_ij grad W, read literally, gives a
    Laplacian 4x too small (0.48 instead of 2): why sphdfib uses Morris' vector form instead."""
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    i = int(np.argmin((ps.x - lat.L / 2) ** 2 + (ps.y - lat.L / 2) ** 2))
    dx, dy = ps.x[i] - ps.x, ps.y[i] - ps.y
    r2 = dx * dx + dy * dy
    u = ps.y**2
    f = wendland_c2_f_np(np.sqrt(r2), lat.h)
    with np.errstate(invalid="ignore", divide="ignore"):
        pi_ij = np.where(r2 > 0, (u - u[i]) * (-dx) / r2, 0.0)  # (u_j - u_i) . x_ji / r^2
    literal = np.sum(4 * lat.dx**2 / 2.0 * pi_ij * f * dx)  # x component of pi_ij grad_i W_ij
    assert literal == pytest.approx(0.48, abs=0.02)


def test_fourtakas_variant_is_zero_for_hydrostatic_density_without_renormalisation(lattice):
    """Fourtakas et al. (2019) subtract rho0 g (z_j - z_i)/c0^2 instead of renormalising."""
    lat = lattice(n=24, dx=0.1, h_over_dx=2.0)
    ps, c0, g = lat.ps, 10.0, 1.0
    ps.rho[:] = 1.0 + g * (lat.L - ps.y) / c0**2
    ps.mass[:] = lat.dx**2 * ps.rho
    lat.passes(c0=c0, delta=1.0, renormalise=False, hydro_coef=(0.0, -g / c0**2))
    assert np.abs(lat.diffusion_rate).max() < 1e-12
    lat.passes(c0=c0, delta=1.0, renormalise=False)  # plain Molteni-Colagrossi: not zero at the edges
    assert np.abs(lat.diffusion_rate).max() > 1e-3


def test_ill_conditioned_renormalisation_falls_back_to_plain_gradient(lattice):
    """An isolated pair has a singular M: L falls back to I and the gradient stays finite."""
    lat = lattice(n=2, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    keep = np.array([0, 1])  # two particles side by side in x
    ps.x[:], ps.y[:] = ps.x[keep[[0, 1, 0, 1]]], ps.y[0]
    ps.x[2:] += 10.0  # far away: isolated
    ps.rho[:] = [1.0, 1.01, 1.0, 1.0]
    ps.sort_by_cell(lat.grid)
    lat.passes()
    assert np.all(np.isfinite(ps.grad_rho_x)) and np.all(np.isfinite(ps.grad_rho_y))
    assert np.all(np.isfinite(ps.ax)) and np.all(np.isfinite(ps.density_rate))


def test_pass1_without_shifting_gives_the_same_gradients(lattice):
    """Pass 1 runs one of two pair loops, with or without the shifting's terms. The renormalised
    gradients must not depend on which loop made them, the loop without must write no shift and
    no flag, and with shifting the flags of the previous step must steer the shift near them only
    (the flags are found at the block's edges and fed back as the previous step's)."""
    lat = lattice(n=20, dx=0.1, h_over_dx=2.0)
    ps = lat.ps
    rng = np.random.default_rng(7)
    ps.x += rng.uniform(-0.2, 0.2, ps.n) * lat.dx
    ps.y += rng.uniform(-0.2, 0.2, ps.n) * lat.dx
    ps.sort_by_cell(lat.grid)
    ps.rho[:] = 1.0 + 0.01 * np.sin(3.0 * ps.x) * np.cos(2.0 * ps.y)
    ps.mass[:] = lat.dx**2 * ps.rho
    ps.u[:] = np.sin(2.0 * ps.y)
    ps.v[:] = np.cos(3.0 * ps.x)
    fields = ("grad_rho_x", "grad_rho_y", "visc_corr_x", "visc_corr_y")

    lat.passes(shift_coef=0.01)  # no flag set yet: shifts everywhere, flags found at the edges
    with_shift = {f: getattr(ps, f).copy() for f in fields}
    free = (ps.shift_x.copy(), ps.shift_y.copy())
    flags = ps.surface_next.copy()
    assert np.abs(free[0]).max() > 0.0 and np.abs(free[1]).max() > 0.0
    edge = np.minimum.reduce([ps.x, ps.y, lat.L - ps.x, lat.L - ps.y])
    assert flags[edge < lat.dx].all() and not flags[edge > 3.0 * lat.h].any()

    lat.passes(shift_coef=0.0)  # over the shifts and flags just written: they must be cleared
    plain = {f: getattr(ps, f).copy() for f in fields}
    assert not ps.shift_x.any() and not ps.shift_y.any() and not ps.surface_next.any()
    assert np.abs(plain["visc_corr_x"]).max() > 1e-3  # the comparison below is not of zeros
    for f in fields:
        np.testing.assert_allclose(with_shift[f], plain[f], rtol=1e-12, atol=1e-14)

    ps.surface[:] = flags
    lat.passes(shift_coef=0.01)  # flags set: near them the shift is projected on the surface
    for f in fields:
        np.testing.assert_allclose(getattr(ps, f), plain[f], rtol=1e-12, atol=1e-14)
    flagged = flags.astype(bool)
    d_to_flag = np.array([np.min(np.hypot(ps.x[flagged] - xi, ps.y[flagged] - yi)) for xi, yi in zip(ps.x, ps.y)])
    far = d_to_flag > 2.0 * lat.h
    near = (d_to_flag < 2.0 * lat.h) & ~flagged
    moved = np.hypot(ps.shift_x - free[0], ps.shift_y - free[1])
    assert far.any() and near.any()
    np.testing.assert_allclose(ps.shift_x[far], free[0][far], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(ps.shift_y[far], free[1][far], rtol=1e-12, atol=1e-18)
    assert (moved[near] > 1e-6 * np.abs(free[0]).max()).mean() > 0.5

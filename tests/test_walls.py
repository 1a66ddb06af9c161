"""Adami walls: the viscous velocity of the wall particles, on a lattice and in channel start-ups.

Two ways to give the wall particles a velocity for the viscous term (numerics.wall_viscous_velocity):
Adami et al.'s mirror 2 u_w - u~, and the fluid's velocity extended linearly through the wall with
its fitted wall-normal gradient (physics.walls.wall_gradient_extension).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sphdfib import analytic
from sphdfib.case import load_case
from sphdfib.particles import FLUID, WALL
from sphdfib.simulation import Simulation

CASES = Path(__file__).resolve().parents[1] / "cases"


def _couette_rates(mode: str):
    """The Couette channel (dx = 1/40, h/dx = 2) holding its exact steady profile u = U y/H; the
    rates of one evaluation. Returns (case, particles)."""
    case = load_case(CASES / "couette.toml", [f"numerics.wall_viscous_velocity={mode}"])
    sim = Simulation(case)
    ps = sim.ps
    fluid = ps.kind == FLUID
    ps.u[fluid] = ps.y[fluid] / case.domain.height
    ps.v[fluid] = 0.0
    sim.scheme.compute_rates(ps)  # sorts the particles: masks are taken after it
    return case, ps


def test_gradient_extension_is_the_linear_profile_continued_into_the_wall():
    """Every layer of both walls gets u = U y/H, the steady profile continued (the mirror gives the
    lid's four layers 1.0186, 1.0141, 1.0125, 1.0125 against 1.0125, 1.0375, 1.0625, 1.0875)."""
    case, ps = _couette_rates("gradient")
    depth = np.maximum(ps.y - case.domain.height, -ps.y)
    # the fourth layer, 3.5 dx deep, lies at 2h or more from every fluid particle: it enters no sum
    wall = (ps.kind == WALL) & (depth < 3.0 * case.dx)
    assert wall.sum() == 3 * 2 * round(case.domain.length / case.dx)
    np.testing.assert_allclose(ps.u_visc[wall], ps.y[wall] / case.domain.height, atol=1e-12)
    assert np.abs(ps.v_visc[wall]).max() < 1e-12


def test_steady_couette_profile_feels_no_viscous_force_with_the_extension():
    """The exact steady profile has zero Laplacian: with the extension the fluid's acceleration
    is zero to round-off."""
    _, ps = _couette_rates("gradient")
    fluid = ps.kind == FLUID
    assert np.abs(ps.ax[fluid]).max() < 1e-10
    assert np.abs(ps.ay[fluid]).max() < 1e-10


def test_steady_couette_profile_is_decelerated_under_the_lid_with_the_mirror():
    """What the extension removes: with the mirror the first row under the lid is decelerated
    (measured a = -0.162, where nu U/H^2 = 0.1) and the next two rows pushed (+0.072, +0.012), so
    the wall stress of a linear layer comes out 1.9 % low."""
    case, ps = _couette_rates("mirror")
    fluid = ps.kind == FLUID
    first_row = fluid & (np.abs(ps.y - (case.domain.height - 0.5 * case.dx)) < 0.25 * case.dx)
    assert ps.ax[first_row].mean() == pytest.approx(-0.1615, abs=2e-3)


def _startup_error(name: str, mode: str, times, spacing: float) -> list[float]:
    solution = {"couette": lambda c, y, t: analytic.couette_startup(y, t, 1.0, 1.0, c.nu),
                "poiseuille": lambda c, y, t: analytic.poiseuille_startup(y, t, 1.0, c.fluid.body_force[0], c.nu)}
    case = load_case(CASES / f"{name}.toml", [f"numerics.wall_viscous_velocity={mode}",
                                              f"numerics.spacing={spacing!r}", "domain.length=1.0"])
    sim = Simulation(case)
    errors = []
    for t in times:
        while sim.t < t - 1e-9:
            sim.advance()
        fluid = sim.ps.kind == FLUID
        errors.append(float(np.abs(sim.ps.u[fluid] - solution[name](case, sim.ps.y[fluid], sim.t)).max()))
    return errors


@pytest.mark.parametrize("name, times, limits", [
    # measured at dx = 1/20 (L-inf, fraction of u_max), mirror -> extension:
    # Couette 15.5 -> 5.1 % (t = 0.02), 4.7 -> 1.5 % (0.05), 0.81 -> 0.34 % (0.2);
    # Poiseuille 0.79 -> 0.28 % (0.2), 0.91 -> 0.29 % (0.5)
    ("couette", (0.02, 0.05, 0.2), (0.06, 0.02, 0.005)),
    ("poiseuille", (0.2, 0.5), (0.004, 0.004)),
])
def test_channel_startup_is_more_accurate_with_the_gradient_extension(name, times, limits):
    """The start-ups at dx = 1/20, where the Stokes layer is a few spacings thick: the extension
    meets the limits, the mirror misses them by at least 2x at every time."""
    gradient = _startup_error(name, "gradient", times, 0.05)
    mirror = _startup_error(name, "mirror", times, 0.05)
    for t, g, m, limit in zip(times, gradient, mirror, limits):
        assert g < limit, f"{name} t = {t}: {g:.4f} with the extension"
        assert m > 2.0 * g, f"{name} t = {t}: mirror {m:.4f} against extension {g:.4f}"


@pytest.mark.parametrize("mode", ["normal_mirror", "mirror"])
def test_continuity_next_to_a_wall_along_which_the_flow_stretches(mode):
    """u = (x - 1/2, 0) slides along the lid and stretches: Drho/Dt = -rho du/dx = -1 everywhere.
    With only its normal component mirrored, the wall's continuity velocity continues the
    fluid's tangential velocity, and the rows under the lid get the interior's rate (measured
    -0.9992 in every row). The full mirror 2 u_w - u~ reverses it, so the wall stretches the other
    way: -0.370 in the first row, -0.854 in the second (the case that shows the test can fail)."""
    from sphdfib.integrate import continuity_velocity
    from sphdfib.physics.rates import continuity_pass

    case = load_case(CASES / "cavity_re100.toml", ["numerics.spacing=0.025",
                                                   f"numerics.wall_continuity_velocity={mode}"])
    sim = Simulation(case)
    ps, sc, g = sim.ps, sim.scheme, sim.scheme.grid
    fluid = ps.kind == FLUID
    ps.u[fluid] = ps.x[fluid] - 0.5
    ps.v[fluid] = 0.0
    ps.us[:] = 0.0  # the lid at rest: only the continuity's wall velocity is under test
    sc.compute_rates(ps)
    continuity_velocity(ps.kind, ps.u, ps.v, ps.u_visc, ps.v_visc, *sc.wall_mirror, sc.keep_mirror)
    ps.density_rate[:] = 0.0
    continuity_pass(ps.x, ps.y, ps.u_visc, ps.v_visc, ps.mass, ps.cell_start, ps.occupied, ps.band_bounds,
                    ps.trims, ps.candidates, ps.pair_sums, g.ncx, g.ncy, g.period_x, g.period_y, sc.inv_h, sc.alpha,
                    ps.density_rate)
    fluid = ps.kind == FLUID
    top = fluid & (ps.y > 1.0 - case.dx) & (np.abs(ps.x - 0.5) < 0.25)
    rate = ps.density_rate[top] / ps.rho[top]
    if mode == "normal_mirror":
        np.testing.assert_allclose(rate, -1.0, atol=2e-3)
    else:
        assert np.abs(rate + 1.0).max() > 0.5


@pytest.mark.parametrize("profile", ["uniform", "regularised"])
def test_the_lid_carries_its_profile_through_the_ramp_and_after(profile):
    """walls.top.profile: the lid particles move at velocity x ramp(t) x 16 s^2 (1 - s)^2, s = x/L,
    for the regularised lid (at velocity x ramp(t) for the uniform one); the corner blocks, owned by
    the side walls, and the other walls stay at rest. The corrector uses u_s at t^{n+1}, so after a
    step to t the lid holds its velocity at t."""
    case = load_case(CASES / "cavity_re100.toml", ["numerics.spacing=0.05", "walls.top.ramp_time=0.05",
                                                   f"walls.top.profile='{profile}'"])
    sim = Simulation(case)
    ps = sim.ps
    top = case.walls.top

    def expected(x):
        share = np.ones_like(x) if profile == "uniform" else 16.0 * x**2 * (1.0 - x) ** 2
        return top.velocity[0] * top.speed_factor(sim.t) * share

    lid = (ps.kind == WALL) & (ps.body == 1)
    assert np.all(ps.us[lid] == 0.0)  # the ramp starts from rest
    seen = []
    while sim.t < 2.0 * top.ramp_time:
        sim.advance()
        lid = (ps.kind == WALL) & (ps.body == 1)  # the step reorders the particles
        assert ps.us[lid] == pytest.approx(expected(ps.x[lid]), rel=1e-13, abs=1e-15)
        assert np.all(ps.vs[lid] == 0.0)
        assert np.all(ps.us[(ps.kind == WALL) & (ps.body != 1)] == 0.0)
        seen.append(ps.us[lid].max())
    assert 0.0 < seen[0] < seen[-1]
    if profile == "regularised":
        # the lid spans 0 < x < 1 at the particles' half-spacing offsets: its fastest particles sit
        # dx/2 from the middle, and its slowest one dx/2 from each corner
        order = np.argsort(ps.x[lid])
        assert seen[-1] == pytest.approx(16.0 * 0.475**2 * 0.525**2, rel=1e-12)
        assert ps.x[lid][order[0]] == pytest.approx(0.025)
        assert ps.us[lid][order[0]] == pytest.approx(16 * 0.025**2 * 0.975**2, rel=1e-12)
    else:
        assert seen[-1] == pytest.approx(1.0, rel=1e-12)

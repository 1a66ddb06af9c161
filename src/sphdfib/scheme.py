"""The scheme: the one place that orders the terms of a time step (method.md section 8).

    1. cell lists (radius 2h), particles reordered into cell order
    2. walls: Adami extrapolation of the no-slip velocity and the wall pressure
    3. EOS: p, p/rho^2 and V = m/rho from the current density
    4. pass 1: renormalisation L_i, <grad rho>^L, viscous truncation correction
    5. pass 2: Drho/Dt and the acceleration without forcing, for every particle
    6. predictor, virtual force on forced particles (eta > 0), corrector, drift
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .case import Case
from .geometry import cell_grid
from .integrate import predict_force_drift
from .kernels import kernel_alpha
from .neighbours import CellGrid
from .particles import ParticleSet
from .physics.eos import equation_of_state
from .physics.renormalise import renormalisation_pass
from .physics.rates import rates_pass
from .physics.walls import wall_boundary_pass

PHASES = ("neighbours", "walls", "eos", "pass1", "pass2", "integrate")


@dataclass
class PhaseTimer:
    """Accumulated wall time per phase of the step (for benchmarks; off by default)."""

    enabled: bool = False
    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PHASES, 0.0))

    def mark(self, phase: str, t0: float) -> float:
        t1 = time.perf_counter()
        self.seconds[phase] += t1 - t0
        return t1


class DeltaSPHScheme:
    """Weakly compressible delta-SPH with forced particles for walls (and, later, bodies)."""

    def __init__(self, case: Case, grid: CellGrid | None = None, dim: int = 2):
        n = case.numerics
        self.case = case
        self.grid = grid or cell_grid(case)
        self.h = case.h
        self.inv_h = 1.0 / case.h
        self.alpha = kernel_alpha(case.h, dim)
        self.c0 = case.c0
        self.nu = case.nu
        self.c_corr = n.viscous_correction
        self.p_background = n.background_pressure
        diffusion = n.density_diffusion
        self.delta_h_c0 = 0.0 if diffusion == "none" else n.delta * case.h * case.c0
        self.renormalise_density = diffusion == "antuono"
        g = case.fluid.gravity
        k = 1.0 / case.c0**2 if diffusion == "fourtakas" else 0.0
        self.hydro_coef = (k * g[0], k * g[1])
        self.accel = case.uniform_acceleration
        self.adami_walls = n.wall_model == "adami"
        self.gravity = g
        self.timer = PhaseTimer()

    def update_pressure(self, ps: ParticleSet) -> None:
        equation_of_state(ps.rho, ps.mass, self.c0, self.p_background, ps.p, ps.pterm, ps.vol)

    def compute_rates(self, ps: ParticleSet) -> None:
        """Steps 1-4: neighbours, EOS and both pair passes; fills density_rate, ax, ay."""
        g, timer = self.grid, self.timer
        t0 = time.perf_counter() if timer.enabled else 0.0
        ps.sort_by_cell(g)
        if timer.enabled:
            t0 = timer.mark("neighbours", t0)
        if self.adami_walls:
            wall_boundary_pass(
                ps.x, ps.y, ps.u, ps.v, ps.rho, ps.kind, ps.us, ps.vs, ps.cell, ps.cell_start,
                g.ncx, g.ncy, g.period_x, g.period_y, self.inv_h, self.alpha, self.c0,
                self.p_background, self.gravity[0], self.gravity[1], ps.u_visc, ps.v_visc,
            )
        else:
            ps.u_visc[:] = ps.u
            ps.v_visc[:] = ps.v
        if timer.enabled:
            t0 = timer.mark("walls", t0)
        self.update_pressure(ps)
        if timer.enabled:
            t0 = timer.mark("eos", t0)
        renormalisation_pass(
            ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.vol, ps.cell, ps.cell_start, g.ncx, g.ncy,
            g.period_x, g.period_y, self.inv_h, self.alpha, self.c_corr, self.renormalise_density,
            ps.grad_rho_x, ps.grad_rho_y, ps.visc_corr_x, ps.visc_corr_y,
        )
        if timer.enabled:
            t0 = timer.mark("pass1", t0)
        rates_pass(
            ps.x, ps.y, ps.u, ps.v, ps.u_visc, ps.v_visc, ps.rho, ps.mass, ps.vol, ps.pterm, ps.grad_rho_x, ps.grad_rho_y,
            ps.visc_corr_x, ps.visc_corr_y, ps.cell, ps.cell_start, g.ncx, g.ncy, g.period_x,
            g.period_y, self.inv_h, self.alpha, self.delta_h_c0, self.hydro_coef[0],
            self.hydro_coef[1], self.nu, self.accel[0], self.accel[1], ps.density_rate, ps.ax, ps.ay,
        )
        if timer.enabled:
            timer.mark("pass2", t0)

    def step(self, ps: ParticleSet, t: float, dt: float) -> None:
        """Advance the particle set from t to t + dt."""
        self.compute_rates(ps)
        t0 = time.perf_counter() if self.timer.enabled else 0.0
        g = self.grid
        predict_force_drift(
            ps.x, ps.y, ps.u, ps.v, ps.rho, ps.density_rate, ps.ax, ps.ay, ps.eta, ps.us, ps.vs,
            ps.kind, ps.fvx, ps.fvy, dt, g.period_x, g.period_y,
        )
        if self.timer.enabled:
            self.timer.mark("integrate", t0)

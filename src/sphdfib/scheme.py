"""The scheme: the one place that orders the terms of a time step (method.md section 8).

    1. cell lists (radius 2h), particles reordered into cell order
    2. walls: Adami extrapolation of the no-slip velocity and the wall pressure
    3. EOS: p, p/rho^2 and V = m/rho from the current density
    4. pass 1: renormalisation L_i, <grad rho>^L, viscous truncation correction
    5. pass 2: acceleration without forcing and the delta-SPH density diffusion
    6. solid velocity of walls and bodies at t^{n+1}; predictor u*, virtual force on forced
       particles (eta > 0), corrector u^{n+1}
    7. pass 3: continuity with u^{n+1}, at x^n or (numerics.continuity_positions = "midpoint")
       at x^n + dt/2 u^{n+1}; density update; drift of the fluid particles; bodies placed
       rigidly at t^{n+1}; body loads from the virtual force
    8. damping zones at the tank ends (physics/damping.py) on the fluid velocity u^{n+1}
"""

from __future__ import annotations

import math
import time

import numpy as np
from dataclasses import dataclass, field

from .bodies import surface_offset
from .case import Case
from .dfib import BodyLoad, body_load, rigid_body_kinematics, smoothed_fluid_eta, state_array, virtual_force_sums
from .geometry import WALL_SIDES, build_bodies, cell_grid, wall_profile
from .integrate import continuity_velocity, predict_and_force, update_density_and_drift
from .kernels import kernel_alpha, wendland_c2
from .neighbours import CellGrid
from .particles import BODY, WALL, ParticleSet
from .physics.damping import damp_velocity
from .physics.eos import equation_of_state
from .physics.renormalise import renormalisation_pass
from .physics.rates import continuity_pass, momentum_pass
from .physics.walls import wall_boundary_pass

PHASES = ("neighbours", "walls", "eos", "pass1", "pass2", "forcing", "pass3", "integrate")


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

    def __init__(self, case: Case, grid: CellGrid | None = None, dim: int = 2, bodies: list | None = None):
        n = case.numerics
        self.bodies = build_bodies(case) if bodies is None else bodies
        self.loads = [BodyLoad() for _ in self.bodies]
        self._virtual = np.zeros((len(self.bodies), 3))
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
        # without walls the wall pass would only copy u into u_visc: skipping it also spares its
        # compilation (2 s of a cold start) in doubly periodic cases
        self.adami_walls = n.wall_model == "adami" and bool(case.walls.present())
        self.forced_walls = n.wall_model == "forced" and bool(case.walls.present())
        self.extrapolate_bodies = n.body_viscous_velocity in ("extrapolated", "gradient") and bool(self.bodies)
        self.body_gradient = n.body_viscous_velocity == "gradient" and bool(self.bodies)
        self.body_normals = (np.zeros(0), np.zeros(0), np.zeros(0))
        self.wall_gradient = self.adami_walls and n.wall_viscous_velocity == "gradient"
        self.normal_ghost = self.adami_walls and n.wall_continuity_velocity == "normal_mirror"
        self.keep_mirror = self.wall_gradient or self.normal_ghost
        # the fluid's box, whose sides are the wall surfaces (wall particles lie outside it)
        self.fluid_box = (0.0, float(case.domain.length), 0.0, float(case.domain.height))
        # the walls' mirror velocity for the continuity term, beside the extension in u_visc;
        # filled and read within one step (after the step's sort), so it needs no reordering
        # (sized on the first step; empty without the extension)
        self.wall_mirror = (np.zeros(0), np.zeros(0))
        self.smoothed_eta = n.body_eta == "smoothed" and bool(self.bodies)
        # (t, body states at t): the states at t^{n+1} of one step are those at t^n of the next
        self._states_at: tuple[float, np.ndarray] | None = None
        # delta+-SPH shifting: C_shift Ma (2h)^2 with Ma = U/c0 of the case (fixed, so the
        # result does not depend on the measured state), capped at 0.1 dx per step
        self.shift_coef = n.shifting * case.expected_speed / case.c0 * (2.0 * case.h) ** 2
        self.inv_w_dx = 1.0 / wendland_c2(case.dx, self.inv_h, self.alpha)
        self.max_shift = 0.1 * case.dx
        # fraction of the step's drift made before the continuity pass: 1/2 evaluates div u^{n+1/2}
        # at x^{n+1/2} (midpoint rule); 0 at x^n, first order in dt (integrate.predict_and_force)
        self.continuity_drift = 0.5 if n.continuity_positions == "midpoint" else 0.0
        self.gravity = g
        zone = case.damping
        self.damping = None
        if zone is not None and (zone.left > 0 or zone.right > 0):
            self.damping = (zone.left, case.domain.length - zone.right, zone.right, zone.strength)
        self.timer = PhaseTimer()

    def update_pressure(self, ps: ParticleSet) -> None:
        equation_of_state(ps.rho, ps.mass, self.c0, self.p_background, ps.pterm, ps.vol)

    def compute_rates(self, ps: ParticleSet) -> None:
        """Steps 1-5: neighbours, walls, EOS, pass 1 and pass 2; fills ax, ay, diffusion rate."""
        g, timer = self.grid, self.timer
        t0 = time.perf_counter() if timer.enabled else 0.0
        ps.sort_by_cell(g)
        if timer.enabled:
            t0 = timer.mark("neighbours", t0)
        surface_velocity = self.extrapolate_bodies and self.set_body_surface_velocity(ps)
        if self.keep_mirror and self.wall_mirror[0].size != ps.n:
            self.wall_mirror = (np.zeros(ps.n), np.zeros(ps.n))
        if self.body_gradient:
            self.set_body_normals(ps)
        if self.adami_walls or self.extrapolate_bodies:
            wall_boundary_pass(
                ps.x, ps.y, ps.u, ps.v, ps.rho, ps.kind, ps.us, ps.vs, ps.cell, ps.cell_start,
                g.ncx, g.ncy, g.period_x, g.period_y, self.inv_h, self.alpha, self.c0,
                self.p_background, self.gravity[0], self.gravity[1], self.adami_walls, self.extrapolate_bodies,
                surface_velocity, self.wall_gradient, self.normal_ghost, *self.fluid_box, ps.u_visc, ps.v_visc, *self.wall_mirror,
                self.body_gradient, *self.body_normals,
            )
        else:
            ps.u_visc[:] = ps.u
            ps.v_visc[:] = ps.v
        if timer.enabled:
            t0 = timer.mark("walls", t0)
        self.update_pressure(ps)
        if timer.enabled:
            t0 = timer.mark("eos", t0)
        self.renormalise(ps)
        if timer.enabled:
            t0 = timer.mark("pass1", t0)
        self.momentum(ps)
        if timer.enabled:
            timer.mark("pass2", t0)

    def renormalise(self, ps: ParticleSet) -> None:
        """Pass 1 (physics/renormalise.py): <grad rho>^L, the viscous correction and the shift,
        from the walls' u_visc; this step's free-surface flags become the previous step's."""
        g = self.grid
        renormalisation_pass(
            ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.vol, ps.cell_start, ps.occupied, ps.n_occupied,
            ps.trims, ps.candidates, g.ncx, g.ncy, g.period_x, g.period_y, self.inv_h, self.alpha, self.c_corr, self.renormalise_density,
            self.shift_coef, self.inv_w_dx, ps.kind, ps.surface, ps.surface_next,
            ps.grad_rho_x, ps.grad_rho_y, ps.visc_corr_x, ps.visc_corr_y, ps.shift_x, ps.shift_y,
        )
        ps.surface, ps.surface_next = ps.surface_next, ps.surface

    def momentum(self, ps: ParticleSet) -> None:
        """Pass 2 (physics/rates.py): the acceleration without forcing into (ax, ay) and the density
        diffusion into density_rate."""
        g = self.grid
        momentum_pass(
            ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.mass, ps.vol, ps.pterm, ps.grad_rho_x, ps.grad_rho_y,
            ps.visc_corr_x, ps.visc_corr_y, ps.cell_start, ps.occupied, ps.band_bounds, ps.trims, ps.candidates,
            ps.pair_sums, g.ncx, g.ncy, g.period_x,
            g.period_y, self.inv_h, self.alpha, self.delta_h_c0, self.hydro_coef[0],
            self.hydro_coef[1], self.nu, self.accel[0], self.accel[1], ps.kind, not self.adami_walls,
            ps.density_rate, ps.ax, ps.ay,
        )

    def continuity(self, ps: ParticleSet, uc: np.ndarray, vc: np.ndarray) -> None:
        """Pass 3 (physics/rates.py): adds the continuity term of the velocity (uc, vc) to pass 2's
        diffusion in density_rate."""
        g = self.grid
        continuity_pass(ps.x, ps.y, uc, vc, ps.mass, ps.cell_start, ps.occupied, ps.band_bounds, ps.trims, ps.candidates,
                        ps.pair_sums, g.ncx, g.ncy, g.period_x, g.period_y, self.inv_h, self.alpha, ps.density_rate)

    def _surface_offsets(self, ps: ParticleSet, wanted):
        """(k, particle indices, offset x, offset y) for each body k where ``wanted(k)``: the vector
        from each of its particles to the nearest surface point, in the world frame (the offset in
        body coordinates turned by the body's angle). Bodies with no particles are skipped."""
        states = self._states_at[1] if self._states_at is not None else None
        index = np.flatnonzero(ps.kind == BODY)
        owner = ps.body[index]
        for k, b in enumerate(self.bodies):
            sel = index[owner == k]
            if sel.size == 0 or not wanted(k):
                continue
            ox, oy = surface_offset(b.shape, ps.x_ref[sel], ps.y_ref[sel])
            theta = states[k, 2] if states is not None else 0.0
            c, s = math.cos(theta), math.sin(theta)
            yield k, sel, c * ox - s * oy, s * ox + c * oy

    def set_body_surface_velocity(self, ps: ParticleSet) -> bool:
        """Put in (u_visc, v_visc) of each body particle the rigid velocity at its nearest surface
        point, u_s + omega x (x_surface - x), for the no-slip mirror of the wall pass; return
        whether any body turns. For bodies that only translate that velocity is u_s itself and
        nothing is written (physics/walls.py says why a turning body needs it)."""
        states = self._states_at[1] if self._states_at is not None else None
        if states is None or not np.any(states[:, 5]):
            return False
        body = ps.kind == BODY
        ps.u_visc[body] = ps.us[body]
        ps.v_visc[body] = ps.vs[body]
        for k, sel, wx, wy in self._surface_offsets(ps, lambda k: states[k, 5] != 0.0):
            ps.u_visc[sel] -= states[k, 5] * wy
            ps.v_visc[sel] += states[k, 5] * wx
        return True

    def set_body_normals(self, ps: ParticleSet) -> None:
        """Depth below the surface and unit normal into the body of every body particle, from its
        offset to the nearest surface point, for the gradient extension of the wall pass. Zero
        depth elsewhere."""
        if self.body_normals[0].size != ps.n:
            self.body_normals = (np.zeros(ps.n), np.zeros(ps.n), np.zeros(ps.n))
        nx, ny, depth = self.body_normals
        depth[:] = 0.0
        for _, sel, wx, wy in self._surface_offsets(ps, lambda k: True):
            d = np.hypot(wx, wy)
            inv = np.where(d > 0.0, 1.0 / np.where(d > 0.0, d, 1.0), 0.0)
            nx[sel], ny[sel], depth[sel] = -wx * inv, -wy * inv, d

    def set_wall_velocity(self, ps: ParticleSet, t: float) -> None:
        """Solid velocity u_s of wall particles at time t (only walls that ramp up change)."""
        for index, side in enumerate(WALL_SIDES):
            wall = getattr(self.case.walls, side)
            if wall is None or wall.ramp_time <= 0.0 or t > wall.ramp_time + 1e-12 * wall.ramp_time:
                continue
            mask = (ps.kind == WALL) & (ps.body == index)
            share = wall.speed_factor(t) * wall_profile(self.case, side, ps.x[mask], ps.y[mask])
            ps.us[mask] = share * wall.velocity[0]
            ps.vs[mask] = share * wall.velocity[1]

    def step(self, ps: ParticleSet, t: float, dt: float) -> None:
        """Advance the particle set from t to t + dt."""
        timer, g = self.timer, self.grid
        if self.extrapolate_bodies and (self._states_at is None or self._states_at[0] != t):
            self._states_at = (t, state_array(self.bodies, t)[0])
        self.compute_rates(ps)
        t0 = time.perf_counter() if timer.enabled else 0.0
        # forced particles take the solid velocity at t^{n+1} in the corrector (method.md 8.5)
        self.set_wall_velocity(ps, t + dt)
        if self.bodies:
            states, after = state_array(self.bodies, t + dt)
            self._states_at = (t + dt, states)
            rigid_body_kinematics(ps.kind, ps.body, ps.x_ref, ps.y_ref, states, ps.x, ps.y, ps.us, ps.vs, False,
                                  g.period_x, g.period_y)
            if self.smoothed_eta:
                # the body geometry at t^{n+1}: it differs from that at t^n by U dt << dx
                smoothed_fluid_eta(ps.kind, ps.x, ps.y, ps.eta, ps.body, ps.us, ps.vs, self.bodies, states,
                                   self.case.dx, g.period_x, g.period_y)
        predict_and_force(ps.u, ps.v, ps.ax, ps.ay, ps.eta, ps.us, ps.vs, ps.fvx, ps.fvy, dt,
                          ps.x, ps.y, ps.kind, self.continuity_drift * dt)
        if timer.enabled:
            t0 = timer.mark("forcing", t0)
        # At the midpoint the particles stand up to dt/2 |u| <= 0.012 h (CFL 0.25, c0 >= 10 U) from
        # the positions the cells and the cuts of pass 1 were made for; a pair that comes within 2h
        # only by that has a kernel gradient about 1e-5 of a typical pair's, so it is left out.
        if self.adami_walls:
            continuity_velocity(ps.kind, ps.u, ps.v, ps.u_visc, ps.v_visc, *self.wall_mirror, self.keep_mirror)
            uc, vc = ps.u_visc, ps.v_visc
        else:
            uc, vc = ps.u, ps.v
        self.continuity(ps, uc, vc)
        if timer.enabled:
            t0 = timer.mark("pass3", t0)
        update_density_and_drift(ps.x, ps.y, ps.u, ps.v, ps.rho, ps.density_rate, ps.kind,
                                 ps.shift_x, ps.shift_y, ps.grad_rho_x, ps.grad_rho_y, self.max_shift,
                                 dt, dt - self.continuity_drift * dt, g.period_x, g.period_y, self.forced_walls)
        if self.bodies:
            rigid_body_kinematics(ps.kind, ps.body, ps.x_ref, ps.y_ref, states, ps.x, ps.y, ps.us, ps.vs, True,
                                  g.period_x, g.period_y)
            virtual_force_sums(ps.kind, ps.body, ps.mass, ps.fvx, ps.fvy, ps.x, ps.y, states,
                               g.period_x, g.period_y, self._virtual)
            before = [b.motion.state(t) for b in self.bodies]
            self.loads = [body_load(b, self._virtual[k], before[k], after[k], dt)
                          for k, b in enumerate(self.bodies)]
        if self.damping is not None:
            damp_velocity(ps.x, ps.u, ps.v, ps.kind, *self.damping, dt)
        if timer.enabled:
            timer.mark("integrate", t0)

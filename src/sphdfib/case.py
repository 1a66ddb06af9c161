"""Case files: TOML loaded into frozen pydantic models with typed, bounded, documented fields.

Everything in a case is data; nothing is ever evaluated. Quantities are non-dimensional
(rho0 = 1); lengths in units of the reference length, velocities of the reference velocity.
Derived quantities (nu, h, c0, dt, step count) are properties computed once here, so that the
solver, ``sphdfib check`` and the resolved ``case.toml`` of a run all agree.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

Vector = tuple[float, float]
#: the largest particle count a case may ask for (about 60 GiB of particle arrays)
MAX_PARTICLES = 2e8
Positive = Annotated[float, Field(gt=0)]


class CaseError(ValueError):
    """A case file that cannot be loaded or built; the message names the field."""


def _contains_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, (list, tuple)) and any(_contains_bool(v) for v in value)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_numbers(cls, value: Any, info):
        """pydantic reads true/false as 1/0 for numbers; in a case file that is always a mistake."""
        if _contains_bool(value) and cls.model_fields[info.field_name].annotation is not bool:
            raise ValueError("expected a number, got a boolean")
        return value


class CaseInfo(_Model):
    name: str = Field("case", min_length=1, max_length=80, pattern=r"^[A-Za-z0-9_.\-]+$",
                      description="short name of the case, used in file names and plot titles")
    description: str = Field("", max_length=2000, description="free text")
    reference: Literal["none", "poiseuille", "couette", "taylor_green", "hydrostatic", "ghia1982", "dutsch1998",
                       "towed_cylinder_re40", "standing_wave", "dam_break"] = Field(
        "none", description="analytic solution or data set that `sphdfib post` compares against")


class Wall(_Model):
    velocity: Vector = Field((0.0, 0.0), description="wall (or lid) velocity; must be tangential")
    ramp_time: Annotated[float, Field(ge=0.0)] = Field(
        0.0, description="the wall speed rises smoothly from 0 over this time (0: impulsive start)")
    profile: Literal["uniform", "regularised"] = Field(
        "uniform", description="the wall velocity along the wall: uniform, or regularised, velocity times "
        "16 s^2 (1 - s)^2 with s the fraction of the wall's length from its first corner (the regularised "
        "lid of Shen 1991, J. Comput. Phys. 95, 228: no velocity jump at the corners)")

    def profile_factor(self, s: np.ndarray) -> np.ndarray:
        """The profile's share of the wall velocity at the fractions ``s`` of the wall's length (0 and
        1 at its corners; the corner blocks, beyond them, take 0 in the regularised profile)."""
        s = np.asarray(s, dtype=float)
        if self.profile == "uniform":
            return np.ones_like(s)
        inside = (s > 0.0) & (s < 1.0)
        return np.where(inside, 16.0 * s**2 * (1.0 - s) ** 2, 0.0)

    def speed_factor(self, t: float) -> float:
        """Smooth start (1 - cos(pi t/T))/2 for t < T, then 1: avoids the acoustic shock of an
        impulsive start (Delta p ~ rho0 c0 U, 10 % of the density at c0 = 10 U)."""
        if self.ramp_time <= 0.0 or t >= self.ramp_time:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / self.ramp_time))


class Walls(_Model):
    bottom: Wall | None = None
    top: Wall | None = None
    left: Wall | None = None
    right: Wall | None = None

    def present(self) -> dict[str, Wall]:
        return {k: w for k in ("bottom", "top", "left", "right") if (w := getattr(self, k)) is not None}


class Domain(_Model):
    length: Positive = Field(1.0, description="fluid box length in x (the periodic length if periodic_x)")
    height: Positive = Field(1.0, description="fluid box height in y")
    periodic_x: bool = False
    periodic_y: bool = False
    fill_height: Positive | None = Field(
        None, description="water depth for a free-surface case; the box is filled completely if absent")
    fill_length: Positive | None = Field(
        None, description="length of the water column from the left end (a dam break); the whole length if absent")


class Fluid(_Model):
    reynolds: Positive | None = Field(None, description="Re = U_ref L_ref / nu")
    viscosity: Positive | None = Field(None, description="kinematic viscosity nu, instead of reynolds")
    reference_velocity: Positive = Field(1.0, description="U_ref for Re and coefficients")
    reference_length: Positive = Field(1.0, description="L_ref for Re and coefficients")
    gravity: Vector = Field((0.0, 0.0), description="gravitational acceleration (g*, non-dimensional)")
    froude: Positive | None = Field(
        None, description="Fr = U_ref / sqrt(g L_ref): gravity (0, -U_ref^2/(Fr^2 L_ref)) instead of fluid.gravity "
        "(method.md section 1)")
    body_force: Vector = Field((0.0, 0.0), description="uniform body force per unit mass")
    initial_condition: Literal["rest", "uniform", "taylor_green", "standing_wave"] = "rest"
    initial_velocity: Vector = Field((0.0, 0.0), description="velocity of the 'uniform' initial condition")
    taylor_green_amplitude: Positive = Field(1.0, description="U of the Taylor-Green vortex")
    wave_amplitude: Positive = Field(
        0.01, description="standing_wave: amplitude a of the initial surface y = H + a cos(k x)")
    wave_mode: Annotated[int, Field(ge=1, le=100)] = Field(
        1, description="standing_wave: number of half wavelengths across the tank, k = mode pi / L")

    @model_validator(mode="before")
    @classmethod
    def _gravity_from_froude(cls, data: Any):
        """Fr = U/sqrt(g L) sets the gravity; a resolved case holds both, and they must agree."""
        if not isinstance(data, dict) or data.get("froude") is None:
            return data
        fr, u, length = data["froude"], data.get("reference_velocity", 1.0), data.get("reference_length", 1.0)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in (fr, u, length)):
            return data  # the field validators name the bad value
        g = (0.0, -u * u / (fr * fr * length))
        given = data.get("gravity")
        if given is None:
            return {**data, "gravity": g}
        try:
            gx, gy = float(given[0]), float(given[1])
        except (TypeError, ValueError, IndexError, KeyError):
            return data  # the gravity field's own validation names it
        if (gx, gy) == (0.0, 0.0):
            return {**data, "gravity": g}
        same = math.isclose(gx, 0.0, abs_tol=1e-12) and math.isclose(gy, g[1], rel_tol=1e-12)
        if not same:
            raise ValueError(f"fluid.froude = {fr:g} gives gravity (0, {g[1]:.6g}); fluid.gravity = {list(given)} "
                             "disagrees: give one of them")
        return data

    @model_validator(mode="after")
    def _one_viscosity(self):
        if (self.reynolds is None) == (self.viscosity is None):
            raise ValueError("give exactly one of fluid.reynolds or fluid.viscosity")
        return self

    @property
    def nu(self) -> float:
        if self.viscosity is not None:
            return self.viscosity
        return self.reference_velocity * self.reference_length / self.reynolds


class Numerics(_Model):
    spacing: Positive = Field(..., description="initial particle spacing dx")
    h_over_dx: Annotated[float, Field(ge=1.0, le=4.0)] = Field(2.0, description="smoothing length ratio h/dx")
    sound_speed: Positive | None = Field(None, description="c0; derived from the case when absent")
    sound_speed_factor: Annotated[float, Field(ge=1.0, le=100.0)] = Field(
        10.0, description="c0 = factor x max expected speed (method.md section 5)")
    max_expected_speed: Positive | None = Field(
        None, description="largest expected flow speed; default: max of U_ref, wall speeds, sqrt(|g| depth)")
    wall_model: Literal["adami", "forced"] = Field(
        "adami", description="walls: Adami et al. (2012) extrapolated no-slip, or plain forced particles (dynamic "
        "boundaries, density kept at rho0 or above)")
    wall_viscous_velocity: Literal["mirror", "gradient"] = Field(
        "mirror", description="velocity of Adami wall particles in the viscous term: the mirror 2 u_w - u~ of "
        "Adami et al. (2012), or the fluid's velocity extended linearly through the wall with its fitted "
        "wall-normal gradient (physics.walls.wall_gradient_extension; the wall stress of thin layers)")
    wall_continuity_velocity: Literal["mirror", "normal_mirror"] = Field(
        "mirror", description="velocity of Adami wall particles in the continuity term: the full mirror "
        "2 u_w - u~ (integrate.continuity_velocity), or the fluid's u~ with only its normal component mirrored")
    body_viscous_velocity: Literal["forced", "extrapolated", "gradient"] = Field(
        "extrapolated", description="velocity of body particles in the viscous term: Adami's extrapolated "
        "2 u_s - u~ (no slip on the body surface; every validation uses it), the forced u_s (DFIB as in the "
        "source's slides: the Dütsch drag 40 % low at D/dx = 10, the Couette torque 17 % low at D/dx = 20), "
        "or the fluid's velocity extended through the surface with its fitted normal gradient (as "
        "numerics.wall_viscous_velocity = gradient)")
    body_eta: Literal["sharp", "smoothed"] = Field(
        "sharp", description="volume of solid of the forcing: sharp (eta = 1 on body particles, 0 on fluid) or "
        "smoothed, eta = clip(0.5 - phi/dx, 0, 1) from the signed distance phi, which also forces the fluid "
        "particles within dx/2 of the surface (method.md section 6; for sensitivity studies)")
    density_diffusion: Literal["antuono", "molteni", "fourtakas", "none"] = "antuono"
    delta: Annotated[float, Field(ge=0.0, le=1.0)] = 0.1
    viscous_correction: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        1.0, description="C_corr of the renormalised truncation correction (0 = plain Morris)")
    shifting: Annotated[float, Field(ge=0.0, le=5.0)] = Field(
        1.0, description="particle shifting coefficient C_shift of delta+-SPH (Sun et al. 2017); 0 = off")
    continuity_positions: Literal["start", "midpoint"] = Field(
        "start", description="positions at which the continuity pass takes div u^{n+1}: those at the start of "
        "the step, x^n (first order in dt; every recorded validation ran with it), or the midpoint "
        "x^n + dt/2 u^{n+1} (the midpoint rule of the drift: the Taylor-Green excess dissipation at Re = 1000, dx = 1/70, "
        "falls from 9.7 % to 3.9 %; integrate.predict_and_force)")
    background_pressure: Annotated[float, Field(ge=0.0)] = 0.0
    time_step: Positive | None = Field(None, description="fixed dt; derived from the criteria when absent")
    adaptive_time_step: bool = Field(False, description="recompute dt every step from the measured state")
    max_density_error: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.2, description="runtime guard: stop when max |rho - 1| over the fluid exceeds this")
    cfl: Annotated[float, Field(gt=0.0, le=0.5)] = 0.25
    viscous_cfl: Annotated[float, Field(gt=0.0, le=0.25)] = 0.125
    force_cfl: Annotated[float, Field(gt=0.0, le=0.5)] = 0.25


class Tank(_Model):
    """Tank builder for a body beneath a free surface (method.md sections 1 and 7).

    It sets the domain (length, depth + headroom, fill_height = depth), the bottom and side walls,
    the centre of the body from the gap H/D, and the damping zones. Unless given, the zones are
    one radiated wavelength long and the body keeps ``clearance`` wavelengths from them; the
    wavelength solves the finite-depth dispersion relation w^2 = g k tanh(k H_w) at the harmonic
    ``wave_harmonic`` of the body's oscillation. A resolved case.toml keeps [tank] and the values
    it derived; they must agree when it is read again.
    """

    depth: Positive = Field(..., description="still-water depth H_w")
    gap_over_diameter: Positive = Field(..., description="gap H/D between the free surface and the body")
    gap_to: Literal["top", "centre"] = Field(
        "top", description="H measured from the still surface to the top of the body or to its centre")
    body: str | None = Field(None, description="the body placed from the gap (default: the only body)")
    body_x: Positive | None = Field(None, description="mean x of the body centre (default: the middle of the tank)")
    length: Positive | None = Field(None, description="tank length (default: zones and clearances, see above)")
    headroom: Positive | None = Field(None, description="height of the box above the still water (default depth/2)")
    damping_length: Annotated[float, Field(ge=0.0)] | None = Field(
        None, description="length of each damping zone (default: one radiated wavelength; 0: no damping)")
    damping_strength: Annotated[float, Field(gt=0.0, le=1000.0)] = Field(
        10.0, description="R_max of the damping zones (method.md section 7)")
    wave_harmonic: Annotated[int, Field(ge=1, le=4)] | None = Field(
        None, description="harmonic of the oscillation frequency whose wavelength sizes the zones (default: 1 "
        "for KC < 5, 2 otherwise: the radiated waves of the source work)")
    clearance: Annotated[float, Field(ge=0.0, le=10.0)] = Field(
        2.0, description="distance from the body's path to each zone, in radiated wavelengths")


class Damping(_Model):
    """Damping zones at the tank ends (DualSPHysics JDsDamping): in a zone of length L_d the velocity
    is multiplied by max(0, 1 - dt R_max (d/L_d)^2) every step, d the depth into the zone."""

    left: Annotated[float, Field(ge=0.0)] = Field(0.0, description="zone length from the left end (0: none)")
    right: Annotated[float, Field(ge=0.0)] = Field(0.0, description="zone length from the right end (0: none)")
    strength: Annotated[float, Field(gt=0.0, le=1000.0)] = Field(10.0, description="R_max")


class GaugeSpec(_Model):
    """A wave gauge: free-surface elevation above the still water at x, written to gauges.csv."""

    x: float = Field(..., description="position (relative to the body's mean centre if body is set)")
    body: str | None = Field(None, description="body whose mean centre x is relative to")


class Time(_Model):
    end: Positive = Field(..., description="end time (derived from periods when that is given)")
    periods: Positive | None = Field(
        None, description="end time in periods of the harmonic body (output.phases_body or the only one): "
        "end = periods x T, T = KC D / U_m; a sweep over KC keeps the same number of periods")
    max_steps: Annotated[int, Field(gt=0)] | None = Field(None, description="stop after this many steps")


class Output(_Model):
    particles_every: Annotated[float, Field(ge=0.0)] = Field(
        0.0, description="time between particle snapshots (0: initial and final only)")
    timeseries_every: Annotated[int, Field(ge=1)] = Field(10, description="steps between time-series rows")
    checkpoint_every: Annotated[float, Field(ge=0.0)] = Field(0.0, description="time between checkpoints (0: final only)")
    particles_at_phases: list[Annotated[float, Field(ge=0.0, lt=360.0)]] = Field(
        default_factory=list, description="extra particle snapshots at these phase angles (degrees) of a "
        "harmonic body, in every period after phases_after (for vorticity and streamlines at phases)")
    phases_body: str | None = Field(None, description="the harmonic body of particles_at_phases (default: the only one)")
    phases_after: Annotated[float, Field(ge=0.0)] = Field(0.0, description="particles_at_phases only after this time")
    gauges_every: Annotated[int, Field(ge=1)] | None = Field(
        None, description="steps between gauges.csv rows (default: timeseries_every)")
    particle_format: Literal["vtkhdf", "vtu"] = "vtkhdf"
    log_every: Annotated[float, Field(gt=0.0)] = Field(10.0, description="wall seconds between log lines")


class BodyMotion(_Model):
    """Prescribed rigid motion of a body (method.md sections 1 and 6); no code is ever evaluated."""

    type: Literal["fixed", "harmonic", "towing", "rotation", "tabulated"] = "fixed"
    kc: Positive | None = Field(None, description="harmonic: Keulegan-Carpenter number U_m T / D")
    direction: Vector = Field((1.0, 0.0), description="harmonic: direction of oscillation (in-line = [1, 0])")
    max_velocity: Positive | None = Field(None, description="harmonic: U_m (default fluid.reference_velocity)")
    velocity: Vector = Field((0.0, 0.0), description="towing: constant velocity")
    omega: float = Field(0.0, description="rotation: angular velocity (counter-clockwise positive)")
    ramp_time: Annotated[float, Field(ge=0.0)] = Field(1.0, description="towing/rotation: smooth start time")
    file: str | None = Field(None, description="tabulated: CSV with columns t, x, y[, theta] (relative to centre)")

    @model_validator(mode="after")
    def _complete(self):
        if self.type == "harmonic":
            if self.kc is None:
                raise ValueError("motion.kc is required for a harmonic motion")
            if math.hypot(*self.direction) == 0.0:
                raise ValueError("motion.direction must be non-zero")
        if self.type == "tabulated" and not self.file:
            raise ValueError("motion.file is required for a tabulated motion")
        if self.type == "towing" and math.hypot(*self.velocity) == 0.0:
            raise ValueError("motion.velocity must be non-zero for towing")
        return self


class BodySpec(_Model):
    """An immersed body: a shape at a centre, filled with forced particles, and a motion."""

    shape: Literal["circle", "rectangle", "polygon"] = "circle"
    centre: Vector = Field(..., description="centre (reference point) of the body at t = 0")
    diameter: Positive | None = Field(None, description="circle: diameter")
    width: Positive | None = Field(None, description="rectangle: width")
    height: Positive | None = Field(None, description="rectangle: height")
    vertices: list[Vector] | None = Field(None, description="polygon: vertices relative to the centre")
    angle: float = Field(0.0, description="initial angle in radians")
    reference_length: Positive | None = Field(None, description="length of the coefficients (default: the size)")
    motion: BodyMotion = BodyMotion()

    @model_validator(mode="after")
    def _shape_fields(self):
        need = {"circle": ("diameter",), "rectangle": ("width", "height"), "polygon": ("vertices",)}[self.shape]
        for name in need:
            if getattr(self, name) is None:
                raise ValueError(f"{name} is required for a {self.shape}")
        if self.shape == "polygon" and len(self.vertices) < 3:
            raise ValueError("vertices: a polygon needs at least 3 vertices")
        return self


class ProbeSpec(_Model):
    """A line probe: velocity and pressure sampled at ``points`` points from ``start`` to ``end``."""

    start: Vector = Field(..., description="first point (relative to the body's mean centre if body is set)")
    end: Vector = Field(..., description="last point")
    points: Annotated[int, Field(ge=2, le=100000)] = 51
    body: str | None = Field(None, description="harmonic body whose mean centre and phase the probe follows")
    phases: list[Annotated[float, Field(ge=0.0, lt=360.0)]] = Field(
        default_factory=list, description="phase angles in degrees (2 pi f t) at which to sample, every period")
    times: list[Annotated[float, Field(ge=0.0)]] = Field(default_factory=list, description="absolute sample times")
    after: Annotated[float, Field(ge=0.0)] = Field(0.0, description="sample phases only after this time")

    @model_validator(mode="after")
    def _when(self):
        if not self.phases and not self.times:
            raise ValueError("give probe phases (with body) or times")
        if self.phases and self.body is None:
            raise ValueError("probe phases need the harmonic body they refer to (body = ...)")
        return self


#: numerics fields that a case without bodies does not use
BODY_ONLY_NUMERICS = ("body_viscous_velocity", "body_eta")


class Case(_Model):
    case: CaseInfo = CaseInfo()
    domain: Domain = Domain()
    walls: Walls = Walls()
    bodies: dict[Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", max_length=40)], BodySpec] = Field(
        default_factory=dict, description="immersed bodies by name")
    probes: dict[Annotated[str, Field(pattern=r"^[A-Za-z0-9_.\-]+$", max_length=40)], ProbeSpec] = Field(
        default_factory=dict, description="line probes by name, written to probes/<name>.csv")
    gauges: dict[Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", max_length=40)], GaugeSpec] = Field(
        default_factory=dict, description="wave gauges by name, columns of gauges.csv")
    tank: Tank | None = None
    damping: Damping | None = None
    fluid: Fluid
    numerics: Numerics
    time: Time
    output: Output = Output()

    @model_validator(mode="before")
    @classmethod
    def _build_tank(cls, data: Any):
        """Expand [tank] into the domain, walls, body centre and damping zones (tank.py)."""
        from .tank import expand_periods, expand_tank

        if isinstance(data, dict) and isinstance(data.get("tank"), dict):
            data = expand_tank(data)
        if isinstance(data, dict) and isinstance(data.get("time"), dict) and data["time"].get("periods") is not None:
            data = expand_periods(data)
        return data

    @model_validator(mode="after")
    def _consistent(self):
        d, w, dx = self.domain, self.walls, self.numerics.spacing
        if dx > min(d.length, d.height) / 4:
            raise ValueError(
                f"numerics.spacing = {dx:g} is too large for the domain: it must be at most a quarter "
                f"of the smaller side ({min(d.length, d.height):g})")
        if d.periodic_x and (w.left or w.right):
            raise ValueError("walls.left/right cannot be combined with domain.periodic_x = true")
        if d.periodic_y and (w.bottom or w.top):
            raise ValueError("walls.bottom/top cannot be combined with domain.periodic_y = true")
        for side, wall in w.present().items():
            normal = wall.velocity[1] if side in ("bottom", "top") else wall.velocity[0]
            if normal != 0.0:
                raise ValueError(f"walls.{side}.velocity must be tangential to the wall (normal component 0)")
            if wall.profile != "uniform" and (d.periodic_x if side in ("bottom", "top") else d.periodic_y):
                raise ValueError(f"walls.{side}.profile = '{wall.profile}' needs the wall to end at two corners; "
                                 f"the domain is periodic along it (use 'uniform')")
        if d.fill_height is not None:
            if d.fill_height > d.height:
                raise ValueError(f"domain.fill_height = {d.fill_height:g} exceeds domain.height = {d.height:g}")
            if d.periodic_y:
                raise ValueError("domain.fill_height (a free surface) needs domain.periodic_y = false")
            if w.bottom is None:
                raise ValueError("domain.fill_height (a free surface) needs walls.bottom")
        if d.fill_length is not None and d.fill_length > d.length:
            raise ValueError(f"domain.fill_length = {d.fill_length:g} exceeds domain.length = {d.length:g}")
        if d.fill_length is not None and d.fill_height is None:
            raise ValueError("domain.fill_length (a water column) needs domain.fill_height")
        if d.fill_length is not None and d.periodic_x:
            raise ValueError("domain.fill_length (a water column) needs domain.periodic_x = false")
        f = self.fluid
        if f.initial_condition == "standing_wave":
            if d.fill_height is None or self.g_magnitude == 0.0:
                raise ValueError("fluid.initial_condition = 'standing_wave' needs domain.fill_height and gravity")
            if d.periodic_x and f.wave_mode % 2:
                raise ValueError(f"fluid.wave_mode = {f.wave_mode}: a standing wave in a periodic channel needs an "
                                 "even mode (whole wavelengths across the period)")
            if f.wave_amplitude >= 0.5 * d.fill_height or d.fill_height + f.wave_amplitude > d.height:
                raise ValueError(f"fluid.wave_amplitude = {f.wave_amplitude:g} must be below half the depth "
                                 f"({0.5 * d.fill_height:g}) and keep the crest inside domain.height = {d.height:g}")
        if self.damping is not None:
            zone = self.damping
            if d.periodic_x and (zone.left > 0 or zone.right > 0):
                raise ValueError("damping: zones at the tank ends need domain.periodic_x = false")
            if zone.left + zone.right >= d.length:
                raise ValueError(f"damping: the zones ({zone.left:g} + {zone.right:g}) are as long as the tank "
                                 f"(domain.length = {d.length:g}): the tank is shorter than its damping zones")
        for name, gauge in self.gauges.items():
            if d.fill_height is None:
                raise ValueError(f"gauges.{name}: a wave gauge needs a free surface (domain.fill_height)")
            if gauge.body is not None and gauge.body not in self.bodies:
                raise ValueError(f"gauges.{name}.body: no body named {gauge.body!r} (bodies: {sorted(self.bodies)})")
            x = gauge.x + (self.bodies[gauge.body].centre[0] if gauge.body is not None else 0.0)
            if not 0.0 <= x <= d.length:
                raise ValueError(f"gauges.{name}.x: the gauge is at x = {x:g}, outside the tank 0..{d.length:g}")
            support = 2.0 * self.numerics.h_over_dx * dx
            near = [side for side, face in (("left", 0.0), ("right", d.length))
                    if getattr(w, side) is not None and abs(x - face) < support]
            if near:
                raise ValueError(f"gauges.{name}.x: the gauge at x = {x:g} is within one kernel support "
                                 f"(2h = {support:g}) of the {near[0]} wall, whose particles above the water would "
                                 "count as water; move it at least 2h inside")
        n_estimate = (d.length / dx + 8) * (d.height / dx + 8)
        if n_estimate > MAX_PARTICLES:
            raise ValueError(f"numerics.spacing = {dx:g} gives about {n_estimate:.3g} particles for a "
                             f"{d.length:g} x {d.height:g} domain; at most {MAX_PARTICLES:.0e} are allowed")
        support = 2.0 * self.numerics.h_over_dx * dx
        for name, on, length in (("x", d.periodic_x, d.length), ("y", d.periodic_y, d.height)):
            if on and length < 3 * support:
                raise ValueError(f"domain.periodic_{name}: the periodic length {length:g} must be at least "
                                 f"3 kernel supports ({3 * support:g}); refine numerics.spacing")
            if on and abs(length / dx - round(length / dx)) > 1e-6:
                raise ValueError(f"domain.periodic_{name}: the periodic length must be a whole number of "
                                 f"numerics.spacing ({length:g} / {dx:g} = {length / dx:g})")
        # fluid that fills the box between two walls: the lattice has round(L/dx) columns of dx, so
        # any other L leaves a gap (or an overlap) of up to dx/2 at the far wall, where the corner
        # particle then drifts into the wall (cavity at dx = 1/141.4: a fluid particle crossed the
        # bottom wall at step 65)
        for field, side_a, side_b, length, filled in (
                ("domain.length", "left", "right", d.length, not d.periodic_x and d.fill_length is None),
                ("domain.height", "bottom", "top", d.height, not d.periodic_y and d.fill_height is None)):
            n_cells = length / dx
            if filled and getattr(w, side_a) is not None and getattr(w, side_b) is not None \
                    and abs(n_cells - round(n_cells)) > 1e-6:
                lo, hi = math.floor(n_cells), math.ceil(n_cells)
                raise ValueError(
                    f"numerics.spacing = {dx:g}: the fluid fills {field} = {length:g} between the {side_a} and "
                    f"{side_b} walls, which must be a whole number of spacings ({length:g} / {dx:g} = "
                    f"{n_cells:.4g}); use {length:g}/{hi} = {length / hi:.6g} or {length:g}/{lo} = {length / lo:.6g}")
        for name, b in self.bodies.items():
            if b.shape == "polygon":
                from .bodies import Polygon

                size = Polygon(tuple(tuple(v) for v in b.vertices)).size  # twice the inscribed radius
            else:
                size = b.diameter if b.shape == "circle" else min(b.width, b.height)
            if size < 8 * dx:
                raise ValueError(f"bodies.{name}: the body is {size / dx:.3g} particle spacings across; at least 8 "
                                 f"are needed (refine numerics.spacing to <= {size / 8:g})")
        for name, pr in self.probes.items():
            if pr.body is not None:
                if pr.body not in self.bodies:
                    raise ValueError(f"probes.{name}.body: no body named {pr.body!r} (bodies: {sorted(self.bodies)})")
                if pr.phases and self.bodies[pr.body].motion.type != "harmonic":
                    raise ValueError(f"probes.{name}.phases: body {pr.body!r} has no harmonic motion")
        if self.output.particles_at_phases:
            self.phase_body  # raises with the field named when there is no harmonic body to follow
        if f.initial_condition == "taylor_green" and not (d.periodic_x and d.periodic_y):
            raise ValueError("fluid.initial_condition = 'taylor_green' needs a doubly periodic domain")
        if self.numerics.time_step is not None and self.numerics.time_step > self.stable_dt() * (1 + 1e-12):
            raise ValueError(f"numerics.time_step = {self.numerics.time_step:g} exceeds the stability limit "
                             f"{self.stable_dt():.4g} (method.md section 5); leave it out to use the limit")
        if self.time.end / self.dt > 5e7:
            raise ValueError(f"time.end = {self.time.end:g} needs {self.time.end / self.dt:.3g} steps (> 5e7) with "
                             f"dt = {self.dt:.3g} from the numerics section: coarsen numerics.spacing, lower "
                             f"numerics.sound_speed or shorten time.end")
        return self

    # ---------------------------------------------------------------- derived quantities
    @property
    def phase_body(self) -> str:
        """The harmonic body whose phase output.particles_at_phases refers to."""
        harmonic = [n for n, b in self.bodies.items() if b.motion.type == "harmonic"]
        name = self.output.phases_body
        if name is None:
            if not harmonic:
                raise ValueError("output.particles_at_phases: needs a body with a harmonic motion (there is none)")
            if len(harmonic) > 1:
                raise ValueError(f"output.particles_at_phases: {len(harmonic)} bodies have a harmonic motion; "
                                 "name the one to follow in output.phases_body")
            return harmonic[0]
        if name not in harmonic:
            raise ValueError(f"output.phases_body: {name!r} is not a body with a harmonic motion "
                             f"(harmonic bodies: {harmonic})")
        return name

    def gauge_x(self, name: str) -> float:
        """Absolute x of a wave gauge."""
        gauge = self.gauges[name]
        return gauge.x + (self.bodies[gauge.body].centre[0] if gauge.body is not None else 0.0)

    @property
    def dx(self) -> float:
        return self.numerics.spacing

    @property
    def h(self) -> float:
        return self.numerics.h_over_dx * self.numerics.spacing

    @property
    def nu(self) -> float:
        return self.fluid.nu

    @property
    def water_depth(self) -> float:
        """Still-water depth: the top of the fluid lattice, floor(fill_height/dx) dx (the lattice is
        filled in whole rows), or the box height without a free surface."""
        if self.domain.fill_height is None:
            return self.domain.height
        return math.floor(self.domain.fill_height / self.numerics.spacing + 1e-9) * self.numerics.spacing

    @property
    def g_magnitude(self) -> float:
        return math.hypot(*self.fluid.gravity)

    @property
    def expected_speed(self) -> float:
        if self.numerics.max_expected_speed is not None:
            return self.numerics.max_expected_speed
        speeds = [self.fluid.reference_velocity, math.hypot(*self.fluid.initial_velocity)]
        speeds += [math.hypot(*w.velocity) for w in self.walls.present().values()]
        if self.fluid.initial_condition == "taylor_green":
            speeds.append(self.fluid.taylor_green_amplitude)
        for b in self.bodies.values():
            m = b.motion
            if m.type == "harmonic":
                # the flow round an oscillating cylinder reaches about 2 U_m (method.md section 5)
                speeds.append(2.0 * (m.max_velocity or self.fluid.reference_velocity))
            elif m.type == "towing":
                speeds.append(2.0 * math.hypot(*m.velocity))
            elif m.type == "rotation":
                r = 0.5 * (b.diameter or math.hypot(b.width or 0.0, b.height or 0.0) or 1.0)
                speeds.append(abs(m.omega) * r)
        if self.g_magnitude > 0:
            speeds.append(math.sqrt(self.g_magnitude * self.water_depth))
        return max(speeds)

    @property
    def c0(self) -> float:
        if self.numerics.sound_speed is not None:
            return self.numerics.sound_speed
        return self.numerics.sound_speed_factor * self.expected_speed

    @property
    def uniform_acceleration(self) -> Vector:
        g, f = self.fluid.gravity, self.fluid.body_force
        return (g[0] + f[0], g[1] + f[1])

    def stable_dt(self, max_speed: float | None = None, max_accel: float | None = None) -> float:
        """dt = min(cfl h/(c0 + U), viscous_cfl h^2/nu, force_cfl sqrt(h/|a|)), method.md section 5."""
        n = self.numerics
        u = self.expected_speed if max_speed is None else max_speed
        a = math.hypot(*self.uniform_acceleration) if max_accel is None else max_accel
        dt = min(n.cfl * self.h / (self.c0 + u), n.viscous_cfl * self.h**2 / self.nu)
        if a > 0:
            dt = min(dt, n.force_cfl * math.sqrt(self.h / a))
        return dt

    @property
    def dt(self) -> float:
        return self.numerics.time_step if self.numerics.time_step is not None else self.stable_dt()

    @property
    def n_steps(self) -> int:
        n = int(math.ceil(self.time.end / self.dt - 1e-9))
        return min(n, self.time.max_steps) if self.time.max_steps else n

    @property
    def wall_layers(self) -> int:
        """Layers of forced wall particles: enough to fill the kernel support 2h."""
        return int(math.ceil(2.0 * self.numerics.h_over_dx - 1e-9))

    # ---------------------------------------------------------------- I/O
    def comparable(self) -> dict:
        """The case as JSON data for comparing two cases (resume, sweep reuse): without the
        numerics fields that only apply to bodies when it has none, so that a change of their
        default does not make a run without bodies look different."""
        data = self.model_dump(mode="json")
        if not self.bodies:
            for key in BODY_ONLY_NUMERICS:
                data["numerics"].pop(key, None)
        return data

    def to_toml(self) -> str:
        return dict_to_toml(self.model_dump(mode="json", exclude_none=True))


# -------------------------------------------------------------------- loading
def _format_error(err: dict[str, Any]) -> str:
    loc = ".".join(str(p) for p in err["loc"] if p != "__root__")
    msg = err["msg"].removeprefix("Value error, ")
    if not loc:  # a cross-field check: its message names the fields itself
        return msg
    if err["type"] == "extra_forbidden":
        return f"{loc}: unknown key (check the spelling; allowed keys are documented in the case reference)"
    if err["type"] == "missing":
        return f"{loc}: required field is missing"
    inp = err.get("input")
    shown = "" if isinstance(inp, dict) or err["type"] == "value_error" else f" (got {inp!r})"
    return f"{loc}: {msg}{shown}"


def parse_case(data: dict[str, Any], source: str = "case") -> Case:
    """Validate a dict into a Case; raise CaseError with one line per problem."""
    try:
        return Case.model_validate(data)
    except ValidationError as exc:
        lines = [f"{source}: {_format_error(e)}" for e in exc.errors()]
        raise CaseError("\n".join(lines)) from None
    except (ArithmeticError, OverflowError) as exc:  # a derived quantity out of range (e.g. dt of 0)
        raise CaseError(f"{source}: the case gives no usable derived quantities ({type(exc).__name__}: {exc}); "
                        "check that every number is finite and within range") from None


def read_toml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise CaseError(f"{path}: no such case file")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CaseError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: malformed TOML: {exc}") from None
    if not data:
        raise CaseError(f"{path}: the case file is empty")
    return data


def parse_override(item: str) -> tuple[list[str], Any]:
    """``section.key=value`` with value in TOML syntax (bare words are taken as strings)."""
    if "=" not in item:
        raise CaseError(f"--set {item!r}: expected section.key=value")
    key, value = item.split("=", 1)
    parts = [p.strip() for p in key.strip().split(".")]
    if len(parts) < 2 or not all(parts):
        raise CaseError(f"--set {item!r}: the key must name a section and a field, e.g. numerics.spacing")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return parts, parsed


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    import copy

    data = copy.deepcopy(data)
    for item in overrides:
        parts, value = parse_override(item)
        node = data
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise CaseError(f"--set {item!r}: {p} is not a section")
            node = nxt
        node[parts[-1]] = value
    return data


def load_case(path: str | Path, overrides: list[str] | None = None) -> Case:
    """Read, override and validate a case file.

    A relative motion file is taken relative to the case file and stored as an absolute path, so
    that the run directory's case.toml names it wherever a resume or a post-processing runs."""
    data = apply_overrides(read_toml(path), overrides or [])
    for body in (data.get("bodies") or {}).values():
        motion = body.get("motion") if isinstance(body, dict) else None
        if isinstance(motion, dict) and isinstance(motion.get("file"), str) and not Path(motion["file"]).is_absolute():
            motion["file"] = str((Path(path).resolve().parent / motion["file"]).resolve())
    return parse_case(data, str(path))


# -------------------------------------------------------------------- TOML writing
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(key: str) -> str:
    """A bare key when allowed, else a quoted one (probe names such as "x-0.6" contain dots)."""
    import re

    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_value(key)


def dict_to_toml(data: dict[str, Any], prefix: str = "") -> str:
    """Minimal TOML writer for nested dicts of scalars and lists (round-trips with tomllib)."""
    lines: list[str] = []
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    if prefix and (scalars or not tables):
        lines.append(f"[{prefix}]")
    for k, v in scalars.items():
        lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    if scalars or (prefix and not tables):
        lines.append("")
    for k, v in tables.items():
        key = _toml_key(k)
        lines.append(dict_to_toml(v, f"{prefix}.{key}" if prefix else key).rstrip("\n"))
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"

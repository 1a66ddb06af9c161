"""``post_process``: figures and ``summary.json`` of a run directory, with the validation
metrics of the case's reference solution.

summary.json (schema_version 1)::

    {
      "schema_version": 1,
      "sphdfib_version": "0.1.0",
      "generated": "2025-01-01T00:00:00+00:00",
      "case": "poiseuille",                 # case.name
      "description": "...",
      "reference": "poiseuille",            # case.reference
      "final_time": 2.0,                    # last time-series row (or snapshot) time, null if none
      "steps": 1234,                        # last time-series step, null if none
      "snapshots": 5,                       # number of particle snapshots
      "validation": {                       # empty when nothing was validated
        "<metric>": {"value": float, "tolerance": float, "pass": bool, "description": str}
      },
      "passed": true | false | null,        # all metrics pass (and none was uncomputable);
                                            # null when nothing was validated
      "details": {...},                     # per-reference extras (per-snapshot errors, samples)
      "figures": ["figures/timeseries.png", ...],   # relative to the run directory
      "notes": ["..."]                      # why something was skipped, caveats
    }

Metrics by reference (tolerances in :data:`TOLERANCES`):

- ``ghia1982``: ``u_rms``, ``v_rms``: RMS errors of u on x = 0.5 and v on y = 0.5 against
  Ghia et al. (1982) at the interior table points (fluid-only Shepard interpolation, lid-speed
  units); tolerance 0.02 (Re 100), 0.03 (Re 400), 0.04 (Re 1000).
- ``poiseuille``, ``couette``: ``u_linf``: max over the snapshots with t > 0 of
  max_fluid |u - u_series(y, t)| / u_max(steady); tolerance 0.02.
- ``taylor_green``: ``decay_rate_error``: |b_fit - b| / b, b_fit the least-squares slope of
  log(max_speed) against t over the time series, b = 8 pi^2 nu / L^2; tolerance 0.05.
  ``velocity_l1_error``: mean_fluid |u - u_exact| / mean_fluid |u_exact| at the last
  snapshot; tolerance 0.05.
- ``hydrostatic``: ``pressure_error``: max |p - g (H - y)| / (g H) over the fluid particles
  deeper than 3h below the surface and farther than 3h from the walls, last snapshot;
  tolerance 0.02. ``max_speed``: max_fluid |u| / sqrt(g H) at the last snapshot; tolerance 0.01.
  ``gauge_error``: max |eta| / dx over the wave gauges and all rows; tolerance 0.1.
- ``standing_wave``: ``period_error``: |T - T_linear| / T_linear, T from the zero crossings of the
  first gauge, T_linear from w^2 = g k tanh(k H); tolerance 0.01. The damping rate (fit of the
  log of the crest heights) is reported in details.
- ``dam_break``: ``front_error``: max over the snapshots with T = t sqrt(2 g / a) <= 3 of
  |Z - Z_KO| / Z_KO, Z = x_front / a against Koshizuka & Oka (1996); tolerance 0.05.
"""

from __future__ import annotations

import json
import logging
import math
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..analytic import (couette_startup, hydrostatic_pressure, poiseuille_startup, taylor_green,
                        taylor_green_decay_rate)
from ..io import atomic_write_text
from ..rundir import open_run
from . import plots
from .cavity import (GHIA_PRIMARY_VORTEX, GHIA_TOLERANCE, centreline_profiles, ghia_errors, load_ghia,
                     match_ghia_reynolds, primary_vortex)
from .fields import interpolate_to_grid, vorticity

log = logging.getLogger("sphdfib")

__all__ = ["SCHEMA_VERSION", "TOLERANCES", "channel_solution", "post_process"]

SCHEMA_VERSION = 1

TOLERANCES: dict[str, Any] = {
    "ghia1982": dict(GHIA_TOLERANCE),
    "channel_u_linf": 0.02,
    "taylor_green_decay_rate": 0.05,
    "taylor_green_velocity_l1": 0.05,
    "hydrostatic_pressure": 0.02,
    "hydrostatic_max_speed": 0.01,
    "hydrostatic_gauge": 0.1,
    "standing_wave_period": 0.01,
    "dam_break_front": 0.05,
}


# ---------------------------------------------------------------------------- helpers
def _metric(value: float, tolerance: float, description: str) -> dict[str, Any]:
    value = float(value)
    ok = bool(math.isfinite(value) and value <= tolerance)
    return {"value": value, "tolerance": float(tolerance), "pass": ok, "description": description}


class _Metrics(dict):
    """name -> metric; a non-finite value is not stored (JSON has no NaN) but recorded as a
    failure in ``uncomputable`` and in the notes."""

    def __init__(self, notes: list[str]):
        super().__init__()
        self.notes = notes
        self.uncomputable: list[str] = []

    def __setitem__(self, name: str, metric: dict[str, Any]) -> None:
        if not math.isfinite(metric["value"]):
            self.uncomputable.append(name)
            self.notes.append(f"{name}: not computable (non-finite value) - counted as a failure")
            return
        super().__setitem__(name, metric)


def _jsonable(obj: Any) -> Any:
    """numpy scalars/arrays to Python, non-finite floats to None (strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


class _Context:
    """What the validators share: the run, its case, snapshots, figure list and notes."""

    def __init__(self, run, data_dir, figures: bool):
        self.run = run
        self.case = run.case
        self.data_dir = data_dir
        self.make_figures = figures
        self.fig_dir = run.path / "figures"
        self.figures: list[str] = []
        self.notes: list[str] = []
        self.metrics = _Metrics(self.notes)
        self.details: dict[str, Any] = {}
        self.ts: dict[str, np.ndarray] | None = None
        self.times: np.ndarray = np.zeros(0)
        self._snapshots: dict[int, tuple] = {}
        self._velocity_grids: dict[int, tuple] = {}
        self.spectra: dict[str, dict] = {}  # label -> amplitude_spectrum, for spectra.png
        self.gauge_series: dict[str, np.ndarray] | None = None

    def snapshot(self, index: int = -1):
        i = int(index) % len(self.times) if len(self.times) else int(index)
        if i not in self._snapshots:
            t, pts, data = self.run.snapshot(i)
            self._snapshots[i] = (float(t), np.asarray(pts, dtype=float), data)
        return self._snapshots[i]

    def velocity_grid(self, index: int = -1):
        """(x, y, velocity) of snapshot ``index`` on a grid of the particle spacing over the fluid
        box, Shepard-interpolated from the fluid particles (fields.interpolate_to_grid): made
        once, for the streamlines and for the validators that need it."""
        i = int(index) % len(self.times) if len(self.times) else int(index)
        if i not in self._velocity_grids:
            _, pts, data = self.snapshot(i)
            self._velocity_grids[i] = interpolate_to_grid(
                pts, _vel(data), data["mass"], data["density"], self.case.h, _fluid_bounds(self.case),
                spacing=self.case.dx, kind=data["kind"], kinds=(0,), period=_period(self.case))
        return self._velocity_grids[i]

    def figure(self, name: str, func, *args, **kwargs) -> None:
        if not self.make_figures:
            return
        try:
            path = func(*args, path=self.fig_dir / name, **kwargs)
            self.figures.append(str(Path(path).relative_to(self.run.path)))
        except Exception as exc:  # a figure must never stop the summary
            log.warning("figure %s failed: %s", name, exc, exc_info=True)
            self.notes.append(f"figure {name} not made: {type(exc).__name__}: {exc}")


def _fluid(data) -> np.ndarray:
    return np.asarray(data["kind"]).ravel() == 0


def _vel(data) -> np.ndarray:
    return np.asarray(data["velocity"], dtype=float)[:, :2]


def _read_timeseries(ctx: _Context) -> None:
    path = ctx.run.path / "timeseries.csv"
    if not path.is_file():
        ctx.notes.append("no timeseries.csv: time-series figure and fits skipped")
        return
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ts = ctx.run.timeseries()
    except Exception as exc:
        ctx.notes.append(f"timeseries.csv unreadable ({type(exc).__name__}: {exc})")
        return
    if "t" not in ts or np.asarray(ts["t"]).size == 0 or not np.isfinite(ts["t"]).any():
        ctx.notes.append("timeseries.csv has no rows")
        return
    ctx.ts = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in ts.items()}


def _read_times(ctx: _Context) -> None:
    try:
        ctx.times = np.asarray(ctx.run.snapshot_times(), dtype=float)
    except Exception as exc:
        ctx.times = np.zeros(0)
        ctx.notes.append(f"no particle snapshots ({type(exc).__name__}: {exc})")
        return
    if ctx.times.size == 0:
        ctx.notes.append("the particle file holds no snapshots")


def _fluid_bounds(case) -> tuple[float, float, float, float]:
    return (0.0, float(case.domain.length), 0.0, float(case.domain.height))


def _period(case) -> tuple[float, float]:
    d = case.domain
    return (float(d.length) if d.periodic_x else 0.0, float(d.height) if d.periodic_y else 0.0)


# ---------------------------------------------------------------------------- general figures
def _general_figures(ctx: _Context) -> None:
    case = ctx.case
    name = case.case.name
    uref = case.fluid.reference_velocity
    if ctx.ts is not None:
        ctx.figure("timeseries.png", plots.plot_timeseries, ctx.ts, case_name=name, reference_velocity=uref)
    if not len(ctx.times):
        return
    t, pts, data = ctx.snapshot(-1)
    ctx.figure("particles.png", plots.plot_particles, pts, _vel(data), data["kind"], case_name=name, t=t,
               dx=case.dx, reference_velocity=uref)
    if case.case.reference == "hydrostatic":
        return  # a fluid at rest: streamlines of the residual noise say nothing
    try:
        x, y, vel = ctx.velocity_grid(-1)
    except Exception as exc:
        ctx.notes.append(f"gridded velocity failed ({type(exc).__name__}: {exc}); streamlines skipped")
        return
    omega = vorticity(x, y, vel[..., 0], vel[..., 1])
    ctx.figure("streamlines.png", plots.plot_streamlines, x, y, vel[..., 0], vel[..., 1], case_name=name, t=t,
               omega=omega, reference_velocity=uref, reference_length=case.fluid.reference_length)


# ---------------------------------------------------------------------------- ghia1982
def _validate_ghia(ctx: _Context) -> None:
    case = ctx.case
    top = case.walls.top
    if top is None or top.velocity[0] == 0.0:
        ctx.notes.append("ghia1982: no moving lid (walls.top.velocity) - comparison skipped")
        return
    if not len(ctx.times):
        ctx.notes.append("ghia1982: no snapshot - comparison skipped")
        return
    lid = float(top.velocity[0])
    side = float(case.domain.length)
    if abs(case.domain.height - side) > 1e-9 * side:
        ctx.notes.append(f"ghia1982: the cavity is not square ({side:g} x {case.domain.height:g}); "
                         "x is scaled by the length")
    re = abs(lid) * side / case.nu
    re_tab = match_ghia_reynolds(re)
    t, pts, data = ctx.snapshot(-1)
    vel = _vel(data)
    mirrored = lid < 0.0
    if mirrored:  # mirror x -> side - x so that the lid moves in +x, as in Ghia et al.
        ctx.notes.append("ghia1982: the lid moves in -x; compared in the mirrored frame x -> side - x")
        pts = np.column_stack([side - pts[:, 0], pts[:, 1]])
        vel = np.column_stack([-vel[:, 0], vel[:, 1]])
        lid = -lid
    profile = centreline_profiles(pts, vel, data["mass"], data["density"], data["kind"], case.h,
                                  lid_speed=lid, side=side)
    ghia = None
    if re_tab is None:
        ctx.notes.append(f"ghia1982: Re = {re:.4g} is not tabulated (100, 400, 1000) - metrics skipped")
    else:
        ghia, data_dir = _load_ghia_or_packaged(ctx, re_tab)
    if ghia is not None:
        err = ghia_errors(pts, vel, data["mass"], data["density"], data["kind"], case.h, re_tab,
                          data_dir, lid_speed=lid, side=side)
        tol = TOLERANCES["ghia1982"][re_tab]
        ctx.metrics["u_rms"] = _metric(err["u_rms"], tol, f"RMS error of u/U_lid on x = 0.5 against Ghia et al. "
                                       f"(1982), Re = {re_tab}, {err['n_u']} interior points")
        ctx.metrics["v_rms"] = _metric(err["v_rms"], tol, f"RMS error of v/U_lid on y = 0.5 against Ghia et al. "
                                       f"(1982), Re = {re_tab}, {err['n_v']} interior points")
        ctx.details["ghia1982"] = {
            "re": re, "re_table": re_tab, "t": t, "lid_speed": lid,
            "u_max_error": err["u_max"], "v_max_error": err["v_max"], "n_u": err["n_u"], "n_v": err["n_v"],
            "y": err["y"], "u": err["u"], "u_ref": err["u_ref"], "x": err["x"], "v": err["v"], "v_ref": err["v_ref"],
        }
        if ctx.ts is not None and ctx.ts["t"].size > 2:
            ctx.details["ghia1982"]["kinetic_energy_change_last_10pct"] = _late_change(ctx.ts, "kinetic_energy")
        # the primary vortex, from the velocity on a grid of the particle spacing (reported beside
        # Ghia's Table III; the RMS metrics above are what is judged)
        try:
            gx, gy, gvel = ctx.velocity_grid(-1)  # the streamlines' grid, in the run's frame
            gu, gv = gvel[..., 0], gvel[..., 1]
            if mirrored:  # the cell-centred axis is symmetric: the mirror reverses the columns
                gu, gv = -gu[:, ::-1], gv[:, ::-1]
            xc, yc, psi = primary_vortex(gx, gy, gu, gv, side=side, lid_speed=lid)
        except Exception as exc:  # a report without the vortex rather than no report
            ctx.notes.append(f"ghia1982: primary vortex not found ({type(exc).__name__}: {exc})")
        else:
            gxc, gyc, gpsi = GHIA_PRIMARY_VORTEX[re_tab]
            ctx.details["ghia1982"]["primary_vortex"] = {
                "x": xc, "y": yc, "psi": psi, "ghia_x": gxc, "ghia_y": gyc, "ghia_psi": gpsi,
                "distance": math.hypot(xc - gxc, yc - gyc), "psi_error": psi / gpsi - 1.0}
    ctx.figure("cavity_centrelines.png", plots.plot_cavity_centrelines, profile, case_name=case.case.name, t=t,
               ghia=ghia, re=re)


def _load_ghia_or_packaged(ctx: _Context, re_tab: int):
    if ctx.data_dir is not None:
        try:
            return load_ghia(re_tab, ctx.data_dir), ctx.data_dir
        except FileNotFoundError as exc:
            ctx.notes.append(f"ghia1982: {exc}; using the packaged copy")
    try:
        return load_ghia(re_tab, None), None
    except FileNotFoundError as exc:
        ctx.notes.append(f"ghia1982: reference data missing ({exc}) - metrics skipped")
        return None, None


def _late_change(ts: dict, key: str) -> float | None:
    """Relative change of a time-series column over the last 10 % of the run (steadiness)."""
    if key not in ts:
        return None
    t, f = ts["t"], ts[key]
    sel = t >= t[-1] - 0.1 * (t[-1] - t[0])
    if sel.sum() < 2 or f[-1] == 0:
        return None
    return float((f[sel].max() - f[sel].min()) / abs(f[-1]))


# ---------------------------------------------------------------------------- channels
def _ramped_couette(y, t, width, speed, nu, ramp_time):
    """Start-up of a plate whose speed rises as U (1 - cos(pi s/T))/2 over T (Duhamel)."""
    if ramp_time <= 0.0:
        return couette_startup(y, t, width, speed, nu)
    s_end = min(t, ramp_time)
    s = np.linspace(0.0, s_end, 161)
    rate = speed * 0.5 * np.pi / ramp_time * np.sin(np.pi * s / ramp_time)  # dU/ds
    # u(y, t) = int_0^t U'(s) u_step(y, t - s) ds, u_step the unit impulsive start-up
    vals = np.array([couette_startup(y, max(t - si, 0.0), width, 1.0, nu) for si in s])
    if s_end <= 0:
        return np.zeros_like(np.asarray(y, dtype=float))
    f = rate[:, None] * vals
    return np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(s)[:, None], axis=0)  # trapezoid rule


def channel_solution(case, y, t):
    """u(y, t) of the periodic channel of a case started from rest: body force fluid.body_force[0]
    (Poiseuille series) plus the tangential speeds of the top and bottom walls (Couette series,
    the bottom one mirrored), superposed; walls at y = 0 and y = domain.height."""
    y = np.asarray(y, dtype=float)
    width, nu = float(case.domain.height), case.nu
    u = np.zeros_like(y)
    force = float(case.fluid.body_force[0])
    if force:
        u = u + poiseuille_startup(y, t, width, force, nu)
    for side, coord in (("top", y), ("bottom", width - y)):
        wall = getattr(case.walls, side)
        if wall is not None and wall.velocity[0]:
            u = u + _ramped_couette(coord, t, width, float(wall.velocity[0]), nu,
                                    float(getattr(wall, "ramp_time", 0.0) or 0.0))
    return u


def channel_steady_max(case) -> float:
    """max |u| of the steady channel profile F y(H - y)/(2 nu) + U_b (1 - y/H) + U_t y/H."""
    width = float(case.domain.height)
    y = np.linspace(0.0, width, 2001)
    u = case.fluid.body_force[0] * y * (width - y) / (2.0 * case.nu)
    if case.walls.top is not None:
        u = u + case.walls.top.velocity[0] * y / width
    if case.walls.bottom is not None:
        u = u + case.walls.bottom.velocity[0] * (1.0 - y / width)
    return float(np.max(np.abs(u)))


def _validate_channel(ctx: _Context) -> None:
    case, ref = ctx.case, ctx.case.case.reference
    if case.walls.top is None or case.walls.bottom is None:
        ctx.notes.append(f"{ref}: needs walls at the bottom and the top - comparison skipped")
        return
    if not case.domain.periodic_x:
        ctx.notes.append(f"{ref}: domain.periodic_x is false; the series assumes a fully developed channel")
    if case.fluid.gravity[0] != 0.0:
        ctx.notes.append(f"{ref}: fluid.gravity has an x component that the series ignores")
    u_ref = channel_steady_max(case)
    if u_ref <= 0.0:
        ctx.notes.append(f"{ref}: no body force and no wall motion: the steady u_max is 0 - skipped")
        return
    ramps = [getattr(w, "ramp_time", 0.0) for w in (case.walls.top, case.walls.bottom)]
    if any(r and r > 0 for r in ramps):
        ctx.notes.append(f"{ref}: wall speeds ramped in; the Couette series is convolved with the ramp")
    indices = [i for i, t in enumerate(ctx.times) if t > 0.0]
    if not indices:
        ctx.notes.append(f"{ref}: no snapshot with t > 0 - comparison skipped")
        return
    per_snapshot, profiles = [], []
    for i in indices:
        t, pts, data = ctx.snapshot(i)
        fluid = _fluid(data)
        y, u = pts[fluid, 1], _vel(data)[fluid, 0]
        err = float(np.max(np.abs(u - channel_solution(case, y, t)))) / u_ref if y.size else float("nan")
        per_snapshot.append({"t": t, "u_linf": err})
        profiles.append((t, y, u))
    worst = max((e["u_linf"] for e in per_snapshot), key=lambda v: v if math.isfinite(v) else math.inf)
    ctx.metrics["u_linf"] = _metric(
        worst, TOLERANCES["channel_u_linf"],
        f"max over {len(per_snapshot)} snapshots (t > 0) of max_fluid |u - u_{ref}(y, t)| / u_max, "
        f"u_max = {u_ref:.6g}")
    ctx.details[ref] = {"u_max_steady": u_ref, "snapshots": per_snapshot}
    label = {"poiseuille": "Poiseuille start-up series", "couette": "Couette start-up series"}.get(ref, ref)
    ctx.figure("velocity_profiles.png", plots.plot_channel_profiles, profiles,
               lambda yy, tt: channel_solution(case, yy, tt), float(case.domain.height),
               case_name=case.case.name, u_ref=u_ref, reference_name=label)


# ---------------------------------------------------------------------------- Taylor-Green
def _validate_taylor_green(ctx: _Context) -> None:
    case = ctx.case
    d = case.domain
    length = float(d.length)
    if abs(d.height - length) > 1e-9 * length:
        ctx.notes.append(f"taylor_green: the box is not square ({length:g} x {d.height:g}); L = length used")
    rate = float(taylor_green_decay_rate(length, case.nu))
    amp = float(case.fluid.taylor_green_amplitude)
    detail: dict[str, Any] = {"decay_rate_exact": rate}
    fit_rate = fit_amp = None
    if ctx.ts is None or "max_speed" not in ctx.ts:
        ctx.notes.append("taylor_green: no max_speed time series - decay-rate fit skipped")
    else:
        t, ms = ctx.ts["t"], ctx.ts["max_speed"]
        ok = np.isfinite(t) & np.isfinite(ms) & (ms > 0)
        if ok.sum() < 2 or np.ptp(t[ok]) <= 0:
            ctx.notes.append("taylor_green: fewer than two time-series rows - decay-rate fit skipped")
        else:
            slope, intercept = np.polyfit(t[ok], np.log(ms[ok]), 1)
            fit_rate, fit_amp = float(-slope), float(np.exp(intercept))
            ctx.metrics["decay_rate_error"] = _metric(
                abs(fit_rate - rate) / rate, TOLERANCES["taylor_green_decay_rate"],
                f"|b_fit - b| / b, b_fit from a least-squares fit of log(max_speed) over {int(ok.sum())} "
                f"time-series rows, b = 8 pi^2 nu / L^2 = {rate:.6g}")
            detail.update({"decay_rate_fit": fit_rate, "amplitude_fit": fit_amp, "rows": int(ok.sum())})
        ctx.figure("taylor_green_decay.png", plots.plot_taylor_green_decay, t, ms, case_name=case.case.name,
                   rate=rate, amplitude=amp, fitted_rate=fit_rate, fitted_amplitude=fit_amp)
    if len(ctx.times):
        t, pts, data = ctx.snapshot(-1)
        fluid = _fluid(data)
        if t <= 0.0:
            ctx.notes.append("taylor_green: the last snapshot is at t = 0 (the initial condition)")
        ue, ve, _ = taylor_green(pts[fluid, 0], pts[fluid, 1], t, length, amp, case.nu)
        vel = _vel(data)[fluid]
        denom = float(np.mean(np.hypot(ue, ve)))
        l1 = float(np.mean(np.hypot(vel[:, 0] - ue, vel[:, 1] - ve))) / denom if denom > 0 else float("nan")
        ctx.metrics["velocity_l1_error"] = _metric(
            l1, TOLERANCES["taylor_green_velocity_l1"],
            f"mean_fluid |u - u_exact| / mean_fluid |u_exact| at the last snapshot, t = {t:.6g}")
        detail.update({"t_last": t, "mean_speed_exact": denom})
    else:
        ctx.notes.append("taylor_green: no snapshot - velocity error skipped")
    ctx.details["taylor_green"] = detail


# ---------------------------------------------------------------------------- hydrostatic
def _validate_hydrostatic(ctx: _Context) -> None:
    case = ctx.case
    g, depth, h = case.g_magnitude, case.water_depth, case.h
    if g <= 0.0:
        ctx.notes.append("hydrostatic: fluid.gravity is zero - comparison skipped")
        return
    if not len(ctx.times):
        ctx.notes.append("hydrostatic: no snapshot - comparison skipped")
        return
    t, pts, data = ctx.snapshot(-1)
    fluid = _fluid(data)
    x, y = pts[fluid, 0], pts[fluid, 1]
    p = np.asarray(data["pressure"], dtype=float).ravel()[fluid] - case.numerics.background_pressure
    interior = y < depth - 3.0 * h
    walls = case.walls
    if walls.bottom is not None:
        interior &= y > 3.0 * h
    if walls.left is not None:
        interior &= x > 3.0 * h
    if walls.right is not None:
        interior &= x < case.domain.length - 3.0 * h
    scale = g * depth
    if interior.any():
        err = float(np.max(np.abs(p[interior] - hydrostatic_pressure(y[interior], depth, g)))) / scale
        ctx.metrics["pressure_error"] = _metric(
            err, TOLERANCES["hydrostatic_pressure"],
            f"max |p - g (H - y)| / (g H) over {int(interior.sum())} fluid particles deeper than 3h and "
            f"farther than 3h from the walls, t = {t:.6g}")
    else:
        ctx.notes.append("hydrostatic: no fluid particle deeper than 3h and 3h from the walls")
    vel = _vel(data)[fluid]
    umax = float(np.max(np.hypot(vel[:, 0], vel[:, 1]))) / math.sqrt(scale) if vel.size else float("nan")
    ctx.metrics["max_speed"] = _metric(umax, TOLERANCES["hydrostatic_max_speed"],
                                       f"max_fluid |u| / sqrt(g H) at t = {t:.6g}")
    ctx.details["hydrostatic"] = {"t": t, "depth": depth, "g": g, "interior_particles": int(interior.sum())}
    if ctx.gauge_series is not None:
        values = [np.asarray(v, dtype=float) for k, v in ctx.gauge_series.items() if k != "t"]
        # a dry (NaN) sample anywhere fails the metric: it is never the still level
        worst = float(np.max(np.abs(np.concatenate(values)))) if values else float("nan")
        ctx.metrics["gauge_error"] = _metric(
            float(worst) / case.dx, TOLERANCES["hydrostatic_gauge"],
            f"max |eta| / dx over every gauge and row of gauges.csv (the still level is the fill height; "
            f"dx = {case.dx:g})")
    ctx.figure("hydrostatic_pressure.png", plots.plot_hydrostatic_pressure, y, p, depth, g,
               case_name=case.case.name, t=t, interior=interior)


def _validate_dutsch(ctx: _Context) -> None:
    """Velocity profiles at 180/210/330 deg against Dütsch et al. (1998): RMS per station."""
    from . import dutsch

    case = ctx.case
    if ctx.data_dir is None:
        ctx.notes.append("dutsch1998: pass --data-dir (the folder holding dutsch_1998/); the data are not shipped")
        return
    try:
        reference = dutsch.load_dutsch(ctx.data_dir)
    except FileNotFoundError as exc:
        ctx.notes.append(f"dutsch1998: {exc}")
        return
    errors = dutsch.run_profile_errors(case, ctx.run.path, reference)
    if errors is None:
        ctx.notes.append("dutsch1998: no probe samples (probes along x/D = -0.6, 0, 0.6, 1.2 with phases)")
        return
    for key, e in errors.items():
        ctx.metrics[f"profile_{key}"] = _metric(e["rms"], dutsch.TOLERANCE,
                                                f"RMS of {e['component']}/U_m at phase {e['phase']} deg, x/D = "
                                                f"{e['x']:+.1f} against Dütsch et al. (1998), {e['points']} points")
    ctx.details["dutsch1998"] = {k: {kk: v for kk, v in e.items() if kk in ("rms", "max", "points", "t")}
                                 for k, e in errors.items()}
    ctx.figure("dutsch_profiles.png", dutsch.plot_profiles, errors, case_name=case.case.name)


_VALIDATORS = {
    "dutsch1998": _validate_dutsch,
    "ghia1982": _validate_ghia,
    "poiseuille": _validate_channel,
    "couette": _validate_channel,
    "taylor_green": _validate_taylor_green,
    "hydrostatic": _validate_hydrostatic,
}


# ---------------------------------------------------------------------------- body loads
def _body_loads(ctx: _Context) -> None:
    """Force-coefficient histories of every body and, for harmonic motions, the Morison fit."""
    case, ts = ctx.case, ctx.ts
    if not case.bodies or ts is None:
        return
    from .coefficients import morison

    loads = {}
    for name, spec in case.bodies.items():
        if f"{name}_Cx" not in ts:
            ctx.notes.append(f"bodies.{name}: no load columns in timeseries.csv")
            continue
        entry = {"cx_mean": float(np.mean(ts[f"{name}_Cx"])), "cy_mean": float(np.mean(ts[f"{name}_Cy"]))}
        m = spec.motion
        if m.type == "harmonic":
            size = spec.diameter or min(spec.width or np.inf, spec.height or np.inf)
            um = m.max_velocity or case.fluid.reference_velocity
            period = m.kc * size / um
            entry.update({"kc": m.kc, "period": period})
            # the in-line force is the component along the motion (C_x only for an x oscillation)
            ex, ey = np.asarray(m.direction, dtype=float) / np.hypot(*m.direction)
            inline = ex * np.asarray(ts[f"{name}_Cx"]) + ey * np.asarray(ts[f"{name}_Cy"])
            try:
                entry["morison"] = morison(ts["t"], inline, period, m.kc)
                entry["morison"]["direction"] = [float(ex), float(ey)]
            except ValueError as exc:
                ctx.notes.append(f"bodies.{name}: no Morison fit ({exc})")
            entry["spectra"] = _body_spectra(ctx, name, period)
        loads[name] = entry
        ctx.figure(f"forces_{name}.png", plots.plot_force_history, ts, name, case_name=case.case.name,
                   period=entry.get("period"))
        if m.type == "harmonic":
            entry["phase_snapshots"] = _phase_fields(ctx, name, spec, entry["period"], size)
        if m.type == "towing":
            entry["wake"] = _towed_wake(ctx, name, spec)
    if case.g_magnitude > 0:
        ctx.notes.append("C_y of bodies excludes the hydrostatic buoyancy rho0 V g (method.md section 6)")
    ctx.details["bodies"] = loads


def _body_spectra(ctx: _Context, name: str, period: float) -> dict:
    """Amplitude spectra of C_x and C_y over the whole periods after the third (post/spectra.py):
    mean, rms, rms about the mean and harmonics 1-4, into summary.json."""
    from .spectra import amplitude_spectrum, summary_of

    out = {}
    for comp in ("Cx", "Cy"):
        try:
            spec = amplitude_spectrum(ctx.ts["t"], ctx.ts[f"{name}_{comp}"], period)
        except ValueError as exc:
            ctx.notes.append(f"bodies.{name}: no {comp} spectrum ({exc})")
            continue
        if spec["periods"] < 10:
            ctx.notes.append(f"bodies.{name}: the {comp} spectrum covers {spec['periods']} whole periods "
                             "(method.md asks for at least 10)")
        ctx.spectra[f"{name} {comp}"] = spec
        out[comp.lower()] = summary_of(spec)
    return out


def _gauges(ctx: _Context) -> None:
    """Elevation histories of the wave gauges and, with a harmonic body, their spectra and the wave
    amplitude (half the mean peak-to-trough and the first harmonic) over whole periods."""
    case = ctx.case
    if not case.gauges:
        return
    try:
        gauges = ctx.run.gauges()
    except Exception as exc:
        ctx.notes.append(f"gauges.csv unreadable ({type(exc).__name__}: {exc})")
        return
    if gauges is None or np.atleast_1d(gauges["t"]).size == 0:
        ctx.notes.append("the case has gauges but gauges.csv has no rows")
        return
    gauges = {k: np.atleast_1d(v) for k, v in gauges.items()}
    period = None
    harmonic = [n for n, b in case.bodies.items() if b.motion.type == "harmonic"]
    if harmonic:
        b = case.bodies[case.output.phases_body if case.output.phases_body in harmonic else harmonic[0]]
        size = b.diameter or min(b.width or np.inf, b.height or np.inf)
        period = b.motion.kc * size / (b.motion.max_velocity or case.fluid.reference_velocity)
    detail = {}
    from .spectra import amplitude_spectrum, summary_of, wave_amplitude

    for name in case.gauges:
        if name not in gauges:
            ctx.notes.append(f"gauges.{name}: no column in gauges.csv")
            continue
        eta = gauges[name]
        finite = np.isfinite(eta)
        entry: dict[str, Any] = {"x": case.gauge_x(name), "max_abs": float(np.nanmax(np.abs(eta))) if finite.any()
                                 else None}
        if period is not None and finite.all():
            try:
                spec = amplitude_spectrum(gauges["t"], eta, period)
                ctx.spectra[f"eta {name}"] = spec
                entry["spectrum"] = summary_of(spec)
                entry["wave_amplitude"] = wave_amplitude(gauges["t"], eta, period)
            except ValueError as exc:
                ctx.notes.append(f"gauges.{name}: no spectrum ({exc})")
        elif not finite.all():
            ctx.notes.append(f"gauges.{name}: {int((~finite).sum())} dry samples (NaN): no spectrum")
        detail[name] = entry
    ctx.details["gauges"] = detail
    ctx.gauge_series = gauges
    ctx.figure("gauges.png", plots.plot_gauges, gauges, case_name=case.case.name, period=period,
               length_label="L_ref")


def _spectra_figure(ctx: _Context) -> None:
    if ctx.spectra:
        ctx.figure("spectra.png", plots.plot_spectra, ctx.spectra, case_name=ctx.case.case.name)


def _towed_wake(ctx: _Context, name: str, spec) -> dict:
    """Drag coefficient over the last 20 % of the record and the recirculation length L/D of
    every snapshot of the moving body, for a towed body (post/wake.py). The validated L/D is
    the mean over the snapshots in the drag's window."""
    from ..geometry import build_bodies
    from .wake import drag_coefficient, recirculation_length

    case, ts = ctx.case, ctx.ts
    body = {b.name: b for b in build_bodies(case)}[name]
    out: dict[str, Any] = {}
    velocity = spec.motion.velocity
    try:
        out.update(drag_coefficient(ts["t"], ts[f"{name}_Cx"], ts[f"{name}_Cy"], velocity))
    except (KeyError, ValueError, IndexError) as exc:
        ctx.notes.append(f"bodies.{name}: no drag coefficient ({type(exc).__name__}: {exc})")
    if spec.shape == "circle" and len(ctx.times):
        radius = 0.5 * spec.diameter
        history = []
        for i in range(len(ctx.times)):  # L/D of every snapshot: shows whether the bubble has settled
            try:
                t, pts, data = ctx.snapshot(i) if i == len(ctx.times) - 1 else ctx.run.snapshot(i)
                st = body.motion.state(float(t))
                if np.hypot(st.u, st.v) == 0.0:
                    continue
                history.append((float(t), recirculation_length(
                    pts, data["velocity"], data["mass"], data["density"], data["kind"], case.h,
                    centre=(st.x, st.y), body_velocity=(st.u, st.v), radius=radius, period=_period(case))))
            except Exception as exc:
                ctx.notes.append(f"bodies.{name}: no wake length at snapshot {i} ({type(exc).__name__}: {exc})")
        if history:
            out["wake_length_history"] = {"t": [h[0] for h in history], "L_over_D": [h[1] for h in history]}
            # L/D of one snapshot carries the particle noise (about +-0.05 here): average the
            # snapshots in the drag's window
            start = out.get("window", [ctx.times[-1]])[0]
            late = [L for t, L in history if t >= start - 1e-9 and np.isfinite(L)]
            out["wake_length"] = float("nan")  # no bubble (yet) in the window
            if late:
                out["wake_length"] = float(np.mean(late))
                out["wake_length_range"] = [float(min(late)), float(max(late))]
                out["wake_length_snapshots"] = len(late)
                out["wake_time"] = [float(start), float(history[-1][0])]
            if ctx.make_figures:
                last = history[-1][1] if history[-1][0] == float(ctx.times[-1]) else float("nan")
                _wake_figure(ctx, name, body, spec, last)
    d = case.domain
    across = d.height if abs(velocity[0]) >= abs(velocity[1]) else d.length
    out["blockage"] = (spec.diameter or 0.0) / across
    return out


def _wake_figure(ctx: _Context, name: str, body, spec, wake_length: float) -> None:
    """Body-frame streamlines and vorticity of the last snapshot, from 2 D ahead of the body to
    6 D behind it (or 1.5 D past the end of a longer bubble)."""
    case = ctx.case
    t, pts, data = ctx.snapshot(-1)
    st = body.motion.state(t)
    ub = np.array([st.u, st.v])
    e = ub / np.hypot(*ub)
    d = float(spec.diameter)
    corners = [(st.x + a * e[0] + b * e[1], st.y + a * e[1] - b * e[0])
               for a in (-max(6.0, (wake_length if np.isfinite(wake_length) else 0.0) + 2.0) * d, 2.0 * d)
               for b in (-2.5 * d, 2.5 * d)]
    xs, ys = zip(*corners)
    bounds = (min(xs), max(xs), min(ys), max(ys))
    try:
        x, y, vel = interpolate_to_grid(pts, _vel(data), data["mass"], data["density"], case.h, bounds,
                                        spacing=min(case.dx, d / 20.0), kind=data["kind"], kinds=(0,),
                                        period=_period(case))
    except Exception as exc:
        ctx.notes.append(f"bodies.{name}: no wake figure ({type(exc).__name__}: {exc})")
        return
    gx, gy = np.meshgrid(x, y)
    inside = np.hypot(gx - st.x, gy - st.y) < 0.5 * d
    u = np.where(inside, np.nan, vel[..., 0] - ub[0])
    v = np.where(inside, np.nan, vel[..., 1] - ub[1])
    ctx.figure(f"wake_{name}.png", plots.plot_towed_wake, x, y, u, v, case_name=case.case.name, t=t, body=name,
               centre=(st.x, st.y), radius=0.5 * d, direction=e, wake_length=wake_length,
               reference_velocity=float(np.hypot(*ub)), reference_length=d)


def _validate_towed_re40(ctx: _Context) -> None:
    """Drag and recirculation length of the cylinder towed at Re = 40 against the literature."""
    from .wake import RE40_DRAG, RE40_WAKE_LENGTH

    bodies = ctx.details.get("bodies", {})
    towed = [(n, b["wake"]) for n, b in bodies.items() if "wake" in b]
    if not towed:
        ctx.notes.append("towed_cylinder_re40: no towed body with a wake measurement")
        return
    name, wake = towed[0]
    cd_ref, l_ref = float(np.mean(RE40_DRAG)), float(np.mean(RE40_WAKE_LENGTH))
    if "cd" in wake:
        ctx.metrics["drag_coefficient_error"] = _metric(
            abs(wake["cd"] / cd_ref - 1.0), 0.05,
            f"|C_d/{cd_ref:.2f} - 1| (literature {RE40_DRAG[0]}-{RE40_DRAG[1]}); C_d = {wake['cd']:.4f}, "
            f"blockage {100 * wake['blockage']:.1f} %")
    if np.isfinite(wake.get("wake_length", np.nan)):
        ctx.metrics["wake_length_error"] = _metric(
            abs(wake["wake_length"] / l_ref - 1.0), 0.10,
            f"|L/D/{l_ref:.2f} - 1| (literature {RE40_WAKE_LENGTH[0]}-{RE40_WAKE_LENGTH[1]}); "
            f"L/D = {wake['wake_length']:.3f}, mean of {wake['wake_length_snapshots']} snapshots over t = "
            f"{wake['wake_time'][0]:.4g}-{wake['wake_time'][1]:.4g} (range {wake['wake_length_range'][0]:.3f}-"
            f"{wake['wake_length_range'][1]:.3f})")


_VALIDATORS["towed_cylinder_re40"] = _validate_towed_re40


# ---------------------------------------------------------------------------- standing wave
def _validate_standing_wave(ctx: _Context) -> None:
    """Period of the first gauge's elevation against the linear theory, and its damping rate."""
    from ..tank import standing_wave_period
    from .freesurface import oscillation_period

    case = ctx.case
    if ctx.gauge_series is None or not case.gauges:
        ctx.notes.append("standing_wave: no gauges.csv - comparison skipped")
        return
    name = next(iter(case.gauges))
    t, eta = ctx.gauge_series["t"], ctx.gauge_series[name]
    f = case.fluid
    theory = standing_wave_period(case.domain.length, case.water_depth, case.g_magnitude, f.wave_mode)
    try:
        fit = oscillation_period(t, eta)
    except ValueError as exc:
        ctx.notes.append(f"standing_wave: no period from gauges.{name} ({exc})")
        return
    ctx.metrics["period_error"] = _metric(
        abs(fit["period"] / theory - 1.0), TOLERANCES["standing_wave_period"],
        f"|T/T_linear - 1| at gauges.{name} over {fit['crossings']} zero crossings; T = {fit['period']:.5g}, "
        f"T_linear = {theory:.5g} (w^2 = g k tanh(k H))")
    ctx.details["standing_wave"] = {"gauge": name, "period": fit["period"], "period_linear": theory,
                                    "damping_rate": fit["damping_rate"], "crossings": fit["crossings"],
                                    "first_amplitude": fit["first_amplitude"]}


# ---------------------------------------------------------------------------- dam break
def _validate_dam_break(ctx: _Context) -> None:
    """Surge-front position Z = x/a against T = t sqrt(2 g/a), from the particle snapshots."""
    from .freesurface import front_positions, load_front_reference

    case = ctx.case
    a = case.domain.fill_length or case.domain.length
    g = case.g_magnitude
    if g <= 0 or not len(ctx.times):
        ctx.notes.append("dam_break: needs gravity and particle snapshots - comparison skipped")
        return
    times, fronts = [], []
    for i in range(len(ctx.times)):
        t, pts, data = ctx.snapshot(i)
        times.append(t)
        fronts.append(front_positions(pts, data["kind"], case.dx))
    T = np.asarray(times) * math.sqrt(2.0 * g / a)
    Z = np.asarray(fronts) / a
    detail: dict[str, Any] = {"T": T, "Z": Z, "a": a}
    refs = load_front_reference(ctx.data_dir) if ctx.data_dir is not None else {}
    if "koshizuka_oka_1996" in refs:
        Tr, Zr = refs["koshizuka_oka_1996"]
        use = (Tr > 0) & (Tr <= 3.0 + 1e-9) & (Tr <= T.max())
        if use.any():
            sph = np.interp(Tr[use], T, Z)
            err = np.abs(sph / Zr[use] - 1.0)
            ctx.metrics["front_error"] = _metric(
                float(err.max()), TOLERANCES["dam_break_front"],
                f"max |Z/Z_KO - 1| at the {int(use.sum())} points of Koshizuka & Oka (1996) with 0 < T <= 3")
            detail["koshizuka_oka_errors"] = err
    else:
        ctx.notes.append("dam_break: no Koshizuka & Oka (1996) front data under --data-dir/dam_break "
                         "(see validation/free_surface/README.md, 'Reference data') - front comparison skipped")
    detail["references"] = sorted(refs)
    ctx.details["dam_break"] = detail
    ctx.figure("dam_break_front.png", plots.plot_dam_break_front, T, Z, refs, case_name=case.case.name)


_VALIDATORS["standing_wave"] = _validate_standing_wave
_VALIDATORS["dam_break"] = _validate_dam_break

PHASE_WINDOW = 3.0  # half-width of the phase figures, in body sizes


def _phase_fields(ctx: _Context, name: str, spec, period: float, size: float) -> list[dict]:
    """Vorticity and streamlines around a harmonic body at the case's phases (the latest snapshot of each).

    The phases are ``output.particles_at_phases`` (snapshots written at exactly those phases), or,
    without them, the quarter periods found among the regular snapshots. For each phase the latest
    snapshot within max(0.5 deg, one step) of it is used; the velocity is Shepard-interpolated to a grid of
    spacing dx over +-3 body sizes around the mean centre. Returns [{phase, t}] of the panels.
    """
    case = ctx.case
    if not len(ctx.times):
        return []
    out = case.output
    wanted = list(out.particles_at_phases) if out.particles_at_phases and case.phase_body == name \
        else [0.0, 90.0, 180.0, 270.0]
    phase = (360.0 * ctx.times / period) % 360.0
    # a snapshot lands within one step of its scheduled time
    window = max(0.5, 1.01 * 360.0 * case.dt / period)
    chosen = []
    for ph in wanted:
        diff = np.abs((phase - ph + 180.0) % 360.0 - 180.0)
        hits = np.flatnonzero((diff < window) & (ctx.times > 0.0))
        if hits.size:
            chosen.append((ph, int(hits[-1])))
    if not chosen:
        ctx.notes.append(f"bodies.{name}: no particle snapshot at the phases {wanted} deg: phase figure skipped "
                         "(set output.particles_at_phases)")
        return []
    cx, cy = spec.centre
    half = PHASE_WINDOW * size
    d = case.domain
    bounds = (max(0.0, cx - half), min(d.length, cx + half), max(0.0, cy - half), min(d.height, cy + half))
    names = list(case.bodies)
    panels = []
    for ph, i in chosen:
        try:
            t, pts, data = ctx.snapshot(i)
            x, y, vel = interpolate_to_grid(pts, _vel(data), data["mass"], data["density"], case.h, bounds,
                                            spacing=case.dx, kind=data["kind"], kinds=(0,), period=_period(case))
        except Exception as exc:
            ctx.notes.append(f"bodies.{name}: gridded velocity at phase {ph:g} failed ({type(exc).__name__}: {exc})")
            continue
        kind = np.asarray(data["kind"]).ravel()
        solid = np.asarray(pts)[kind == 2][:, :2]
        if len(names) > 1 and "body" in data:
            solid = np.asarray(pts)[(kind == 2) & (np.asarray(data["body"]).ravel() == names.index(name))][:, :2]
        panels.append({"phase": ph, "t": t, "x": x, "y": y, "u": vel[..., 0], "v": vel[..., 1],
                       "omega": vorticity(x, y, vel[..., 0], vel[..., 1]), "solid": solid})
    if panels:
        ctx.figure(f"phases_{name}.png", plots.plot_phase_fields, panels, case_name=case.case.name, body=name,
                   reference_velocity=case.fluid.reference_velocity, reference_length=case.fluid.reference_length)
    return [{"phase": p["phase"], "t": p["t"]} for p in panels]


# ---------------------------------------------------------------------------- entry point
def post_process(run_dir: str | Path, data_dir: str | Path | None = None, figures: bool = True) -> dict[str, Any]:
    """Post-process a run directory: figures into ``run_dir/figures/`` and ``run_dir/summary.json``.

    ``data_dir``: folder with the reference data (``ghia_1982/``), default the packaged copy.
    ``figures=False`` writes only the summary. Returns the summary (the content of
    summary.json, see the module docstring). A reference that does not apply, or missing data,
    is skipped with a line in ``notes``; nothing is raised except for a path that is not a run
    directory (:class:`sphdfib.rundir.RunDirectoryError`).
    """
    run = open_run(run_dir)
    ctx = _Context(run, data_dir, figures)
    case = ctx.case
    ref = case.case.reference
    _read_timeseries(ctx)
    _read_times(ctx)
    final_time, steps = None, None
    if ctx.ts is not None:
        final_time = float(ctx.ts["t"][-1])
        steps = int(ctx.ts["step"][-1]) if "step" in ctx.ts and np.isfinite(ctx.ts["step"][-1]) else None
    if len(ctx.times):
        final_time = max(final_time, float(ctx.times[-1])) if final_time is not None else float(ctx.times[-1])
    _general_figures(ctx)
    _body_loads(ctx)
    _gauges(ctx)
    _spectra_figure(ctx)
    validator = _VALIDATORS.get(ref)
    if validator is None:
        ctx.notes.append(f"reference '{ref}': no validation against a reference solution")
    else:
        try:
            validator(ctx)
        except Exception as exc:  # report, do not lose the rest of the summary
            log.warning("validation against %s failed: %s", ref, exc, exc_info=True)
            ctx.notes.append(f"{ref}: validation failed ({type(exc).__name__}: {exc})")
    if ctx.metrics or ctx.metrics.uncomputable:
        passed = all(m["pass"] for m in ctx.metrics.values()) and not ctx.metrics.uncomputable
    else:
        passed = None
    summary = {
        "schema_version": SCHEMA_VERSION,
        "sphdfib_version": __version__,
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "case": case.case.name,
        "description": case.case.description,
        "reference": ref,
        "final_time": final_time,
        "steps": steps,
        "snapshots": int(len(ctx.times)),
        "validation": dict(ctx.metrics),
        "passed": passed,
        "details": ctx.details,
        "figures": ctx.figures,
        "notes": ctx.notes,
    }
    summary = _jsonable(summary)
    atomic_write_text(run.path / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return summary

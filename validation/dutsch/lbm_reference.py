"""Independent reference for the Dütsch case: the same flow by lattice Boltzmann (lbmpy).

    pip install '.[validation]'
    python validation/dutsch/lbm_reference.py --sph-run validation/dutsch/runs/d40
        # D = 40, 80 and 120 cells per D for 10 periods, and D = 40 at half the Mach number:
        # about 70 min on 2 cores; --run D[:PERIODS[:U_LAT]] for others

Why: three of the 24 profile stations of `compare.py` stay above 0.1 U_m at D/dx = 20 and 40.
Whether that is an error of SPH-DFIB or a difference between the measured flow and any
two-dimensional Navier-Stokes solution cannot be told from the SPH runs alone. An established
grid-based solver on the same problem can: where it agrees with SPH and both differ from the data,
the data are not the flow these equations give.

**The problem, in the cylinder's frame.** A cylinder oscillating as x_b(t) = -A sin(2 pi t/T)
through fluid at rest (Dütsch's convention, `cases/dutsch_kc5_re100.toml`) is, seen from the
cylinder, a fixed cylinder in a fluid that feels the uniform inertial force -a_b(t) per unit mass.
Pressure and viscous stress do not change under the translation, so the force on the fixed
cylinder is the force on the moving one, with nothing to subtract: lbmpy carries -a_b as a body
force (Guo's forcing), not as a pressure gradient. The velocity in the tank's frame is the
lattice velocity plus u_b(t); a station x/D in the tank's frame lies at x/D - x_b(t)/D from the
cylinder.

- D2Q9, single relaxation time, incompressible equilibrium; u_lat = U_m = 0.05 (Ma = 0.087);
  Re = U_m D/nu = 100; KC = U_m T/D = 5, so a period is KC D/u_lat steps (4,000 at D = 40
  cells).
- A periodic square of 16 D x 16 D (the SPH tank's size) with the cylinder at its centre, a
  bounce-back (staircase) surface, the force by momentum exchange.
- It starts as the SPH case does: at full speed, the fluid at rest in the tank's frame (uniform
  U_m in the cylinder's).
- In a periodic box the fluid's mean velocity would drift from -u_b by the momentum the cylinder
  takes out of it (0.85 % of U_m after the impulsive start alone, at D = 16 cells). The body
  force therefore carries, besides -a_b, the cylinder's last sampled force spread over the fluid
  and a correction that returns the mean velocity to -u_b(t) over the next sampling interval (1/200
  of a period), as in an unbounded fluid; the largest remaining error after the first period is
  recorded.

The profiles are sampled at 180, 210 and 330 deg in every period after the third (bilinear
interpolation of the cell-centred velocity, none inside the cylinder). They are compared with the
data averaged over those periods at each phase, because the impulsive start rings the periodic
box's sound modes, whose velocity (about 0.01-0.02 U_m) would otherwise ride on any one period's
profile; the last period alone and the spread between periods are reported beside the mean. The
Morison coefficients are fitted to the in-line force over the periods after the third by
`sphdfib.post.coefficients`, as for SPH. Each run is kept as JSON in `runs/lbm/` (git-ignored) and
reused.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from sphdfib.post.coefficients import morison_fourier, morison_least_squares, whole_cycles
from sphdfib import open_run
from sphdfib.post.dutsch import PHASES, STATIONS, load_dutsch, profile_errors, run_profile_errors, symmetric_floor

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
KC = 5.0
RE = 100.0
BOX = 16.0  # in D, as the SPH tank
PROFILE_HALF_SPAN = 2.0  # profiles over -2 D .. 2 D, as the SPH probes
PROFILE_POINTS = 321  # 0.0125 D apart: linear interpolation onto the data moves a station by < 0.001
START_PERIODS = 3  # skipped by the fits and the profile average, as for SPH


def oscillating_cylinder(cells_per_d: int, u_lat: float):
    """The lbmpy step (periodic box, cylinder at its centre), the cylinder boundary, the number of
    fluid cells, the box size N and the relaxation rate."""
    import pystencils as ps
    import sympy as sp
    from lbmpy import ForceModel, LBMConfig, LBStencil, Method, Stencil
    from lbmpy.boundaries import NoSlip
    from lbmpy.lbstep import LatticeBoltzmannStep

    n = int(round(BOX * cells_per_d))
    nu = u_lat * cells_per_d / RE
    omega = 1.0 / (3.0 * nu + 0.5)
    cfg = LBMConfig(stencil=LBStencil(Stencil.D2Q9), method=Method.SRT, relaxation_rate=omega,
                    force=(sp.Symbol("F_x"), 0), force_model=ForceModel.GUO, compressible=False)
    kernel_config = ps.CreateKernelConfig()
    threads = os.cpu_count() or 1
    if threads > 1:
        kernel_config.cpu.openmp.enable = True
        kernel_config.cpu.openmp.num_threads = threads
    step = LatticeBoltzmannStep(domain_size=(n, n), periodicity=(True, True), lbm_config=cfg, config=kernel_config,
                                kernel_params={"F_x": 0.0})
    cylinder = NoSlip("cylinder")
    c, r = 0.5 * n, 0.5 * cells_per_d
    # the mask callback sees the cell midpoints; the centre n/2 is a cell corner, so the
    # staircase is symmetric about both axes through it
    step.boundary_handling.set_boundary(cylinder, mask_callback=lambda x, y: (x - c) ** 2 + (y - c) ** 2 < r * r)
    ii, jj = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5, indexing="ij")
    solid = (ii - c) ** 2 + (jj - c) ** 2 < r * r
    return step, cylinder, int((~solid).sum()), n, omega, solid


def _velocity(step) -> np.ndarray:
    """The cell-centred velocity (n, n, 2), lattice units (after ``post_run``)."""
    for b in step.data_handling.iterate(ghost_layers=False):
        return np.array(b[step.velocity_data_name], dtype=float)
    raise RuntimeError("lbmpy gave no block")


def _profile(vel: np.ndarray, solid: np.ndarray, x_cells: float, y_cells: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of the cell-centred ``vel`` at (x_cells, y_cells) (cell units from the
    box's corner); NaN where any of the four cells with a weight is solid."""
    n = vel.shape[0]
    out = np.full((len(y_cells), 2), np.nan)
    fx = x_cells - 0.5
    i0 = int(math.floor(fx))
    wx = fx - i0
    for k, yc in enumerate(y_cells):
        fy = yc - 0.5
        j0 = int(math.floor(fy))
        wy = fy - j0
        idx = [(i0 % n, j0 % n), ((i0 + 1) % n, j0 % n), (i0 % n, (j0 + 1) % n), ((i0 + 1) % n, (j0 + 1) % n)]
        w = [(1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy]
        # a solid cell of zero weight does not count: a point on a row of cell centres would
        # otherwise be empty on one side of the axis and not on the other
        if any(solid[i, j] and wk > 0.0 for wk, (i, j) in zip(w, idx)):
            continue
        out[k] = sum(wk * vel[i, j] for wk, (i, j) in zip(w, idx))
    return out


def run_lbm(cells_per_d: int, periods: int = 10, u_lat: float = 0.05, samples_per_period: int = 200) -> dict:
    """Run the case; return the force history, the fitted Morison coefficients, the profiles of the
    last period in the tank's frame (in D and U_m) and what the run took."""
    step, cylinder, fluid_cells, n, omega, solid = oscillating_cylinder(cells_per_d, u_lat)
    period_steps = KC * cells_per_d / u_lat
    n_steps = int(round(periods * period_steps))
    omega_osc = 2.0 * math.pi / period_steps
    amplitude = KC * cells_per_d / (2.0 * math.pi)  # A in cells
    every = max(1, int(round(period_steps / samples_per_period)))
    # the steps nearest to the profile phases, in every period after the third (START_PERIODS)
    profile_steps = {int(round((k + ph / 360.0) * period_steps)): (k + 1, ph)
                     for k in range(START_PERIODS, periods) for ph in PHASES}
    # start at full speed: uniform u_lat in the cylinder's frame (u_b(0) = -U_m)
    for b in step.data_handling.iterate(ghost_layers=False):
        b[step.velocity_data_name][..., 0] = u_lat
        b[step.velocity_data_name][..., 1] = 0.0
    step.set_pdf_fields_from_macroscopic_values()
    step.pre_run()
    scale = 0.5 * u_lat**2 * cells_per_d  # 0.5 rho U^2 D, rho = 1
    t_hist, cx_hist, cy_hist, mean_err = [], [], [], []
    profiles: dict[str, dict] = {}
    drag = 0.0
    correction = 0.0
    t0 = time.perf_counter()
    for s in range(n_steps):
        t_mid = s + 0.5
        # -a_b at the step's midpoint; the momentum the cylinder took out of the fluid; and the
        # correction that brings the fluid's mean velocity back to -u_b over the next samples
        accel_b = amplitude * omega_osc**2 * math.sin(omega_osc * t_mid)
        step.kernel_params["F_x"] = -accel_b + drag / fluid_cells + correction
        step.time_step()
        done = s + 1
        if done % every == 0 or done in profile_steps:
            f = step.boundary_handling.force_on_boundary(cylinder)
            drag = float(f[0])
            step.post_run()
            vel = _velocity(step)
            target = u_lat * math.cos(omega_osc * done)  # -u_b in lattice units
            error = float(vel[~solid, 0].mean()) - target
            correction = -error / every
            if done % every == 0:
                t_hist.append(done / period_steps)
                cx_hist.append(float(f[0]) / scale)
                cy_hist.append(float(f[1]) / scale)
                if not np.isfinite(cx_hist[-1]):
                    raise FloatingPointError(f"lbmpy run diverged at step {done} (D = {cells_per_d} cells)")
                if done > period_steps:  # after the impulsive start's first period
                    mean_err.append(error / u_lat)
            if done in profile_steps:
                period, ph = profile_steps[done]
                x_b = -amplitude * math.sin(omega_osc * done)  # cells from the mean position
                u_b = -u_lat * math.cos(omega_osc * done)
                y = np.linspace(-PROFILE_HALF_SPAN, PROFILE_HALF_SPAN, PROFILE_POINTS)
                for x in STATIONS:
                    xc = 0.5 * n + x * cells_per_d - x_b
                    prof = _profile(vel, solid, xc, 0.5 * n + y * cells_per_d)
                    profiles[f"{period}_{ph}_{x:+.1f}"] = {
                        "period": period, "phase": ph, "x": x, "t": done / period_steps, "y": y.tolist(),
                        "u": ((prof[:, 0] + u_b) / u_lat).tolist(), "v": (prof[:, 1] / u_lat).tolist()}
    wall = time.perf_counter() - t0
    t = np.array(t_hist)
    cx = np.array(cx_hist)
    mask = whole_cycles(t, 1.0, float(START_PERIODS))
    phase = 2.0 * math.pi * t[mask]
    cd_ls, ci_ls = morison_least_squares(phase, cx[mask], KC)
    cd_f, ci_f = morison_fourier(phase, cx[mask], KC)
    acoustic = acoustic_residual(t[mask], cx[mask], samples_per_period)
    return {"cells_per_d": cells_per_d, "box_cells": n, "u_lat": u_lat, "omega": omega, "re": RE, "kc": KC,
            "periods": periods, "steps": n_steps, "wall_seconds": wall, "mlups": n * n * n_steps / wall / 1e6,
            "cd_least_squares": cd_ls, "ci_least_squares": ci_ls, "cd_fourier": cd_f, "ci_fourier": ci_f,
            "periods_fitted": int(round((t[mask][-1] - t[mask][0]))),
            "mean_velocity_error_max": float(np.max(np.abs(mean_err))) if mean_err else None,
            "cx_acoustic_rms_per_period": acoustic,
            "t": t_hist, "cx": cx_hist, "cy": cy_hist, "profiles": profiles}


def acoustic_residual(t: np.ndarray, cx: np.ndarray, samples_per_period: int, above: float = 6.0) -> list[float]:
    """RMS per period of the in-line force above ``above`` times the oscillation frequency.

    The impulsive start rings the periodic box's sound modes (the lowest at c_s P / N = 3.6
    cycles per period at u_lat = 0.05, whatever D); their force lies between the motion's harmonics
    and decays slowly. Measured here, on whole periods, so that their share in the sampled
    profiles can be judged (the profiles are also averaged over the periods for that reason)."""
    spectrum = np.fft.rfft(cx - cx.mean())
    cycles = len(cx) / samples_per_period
    freq = np.arange(len(spectrum)) / cycles  # in cycles per oscillation period
    spectrum[freq <= above] = 0.0
    high = np.fft.irfft(spectrum, n=len(cx))
    n = int(round(cycles))
    return [float(np.sqrt(np.mean(chunk**2))) for chunk in np.array_split(high, n)]


#: bump when run_lbm changes what it computes, so that older cached runs are not reused
CACHE_VERSION = 2


def cached_run(cells_per_d: int, periods: int, cache: Path, u_lat: float = 0.05) -> dict:
    """``run_lbm`` kept as JSON in ``cache`` (written whole, then renamed) and reused."""
    tag = "" if u_lat == 0.05 else f"_u{u_lat:g}"
    path = cache / f"lbm_v{CACHE_VERSION}_d{cells_per_d}_p{periods}{tag}.json"
    if path.exists():
        return json.loads(path.read_text())
    r = run_lbm(cells_per_d, periods, u_lat)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(r))
    os.replace(tmp, path)
    return r


def as_probes(r: dict, which: str = "mean") -> dict[float, dict[str, np.ndarray]]:
    """The LBM profiles as probe tables (the columns `profile_errors` reads), keyed by station:
    ``which`` = "last" for the last period's, "mean" for the average over the periods after the
    third at each phase (what the flow does every period, with the box's sound averaged out)."""
    probes = {}
    last = max(p["period"] for p in r["profiles"].values())
    for x in STATIONS:
        tables = []
        for ph in PHASES:
            rows = [p for p in r["profiles"].values() if abs(p["x"] - x) < 1e-9 and p["phase"] == ph]
            if which == "last":
                rows = [p for p in rows if p["period"] == last]
            if not rows:
                continue
            y = np.array(rows[0]["y"])
            tables.append({"t": np.full(len(y), max(p["t"] for p in rows)), "phase": np.full(len(y), float(ph)),
                           "y": y, "u": np.mean([p["u"] for p in rows], axis=0),
                           "v": np.mean([p["v"] for p in rows], axis=0)})
        probes[x] = {k: np.concatenate([tb[k] for tb in tables]) for k in ("t", "phase", "y", "u", "v")}
    return probes


def profile_spread(r: dict) -> dict[str, float]:
    """Per station, the largest RMS difference between one period's profile and the mean over the
    periods after the third: how much the sampled profile of any single period can be trusted."""
    mean = as_probes(r, "mean")
    out = {}
    for p in r["profiles"].values():
        m = mean[p["x"]]
        rows = m["phase"] == float(p["phase"])
        for comp in ("u", "v"):
            a, b = np.array(p[comp], dtype=float), m[comp][rows]
            ok = np.isfinite(a) & np.isfinite(b)
            key = f"{comp}_phi{p['phase']}_x{p['x']:+.1f}"
            if ok.any():
                out[key] = max(out.get(key, 0.0), float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2))))
    return out


def model_difference(a: dict, b: dict) -> dict[str, float]:
    """RMS difference between two models' profiles at the reference points (the points the data
    comparison uses), per station, from two `profile_errors` results."""
    out = {}
    for k, ea in a.items():
        eb = b.get(k)
        if eb is None:
            continue
        y = np.array(ea["y_ref"])
        va = np.interp(y, np.array(ea["y_sph"])[np.isfinite(ea["sph"])], np.array(ea["sph"])[np.isfinite(ea["sph"])],
                       left=np.nan, right=np.nan)
        vb = np.interp(y, np.array(eb["y_sph"])[np.isfinite(eb["sph"])], np.array(eb["sph"])[np.isfinite(eb["sph"])],
                       left=np.nan, right=np.nan)
        ok = np.isfinite(va) & np.isfinite(vb)
        if ok.sum() >= 2:
            out[k] = float(np.sqrt(np.mean((va[ok] - vb[ok]) ** 2)))
    return out


def run_name(r: dict) -> str:
    """lbm_d<cells per D>, with _p<periods> and _u<u_lat> where they are not the defaults."""
    name = f"lbm_d{r['cells_per_d']}"
    if r["periods"] != 10:
        name += f"_p{r['periods']}"
    if r["u_lat"] != 0.05:
        name += f"_u{r['u_lat']:g}"
    return name


def report(runs: list[dict], sph_dir: Path | None, data_dir: Path) -> tuple[dict, dict]:
    """Per station: every LBM run (its profiles averaged over the periods after the third) and the
    SPH run against the data (RMS in U_m), the finest LBM run's last period alone, the estimate of
    the floor that the data's asymmetry sets for a symmetric flow, SPH against the finest LBM
    run, the coarsest LBM run against the finest, and how far any single period of the finest run
    strays from its mean. Also returns the profile errors of SPH and the finest run, for the figure."""
    reference = load_dutsch(data_dir)
    floor = symmetric_floor(reference)
    out = {"lbm": {}, "stations": {}, "sph_run": str(sph_dir) if sph_dir else None}
    errors = {}
    for r in runs:
        errors[run_name(r)] = profile_errors(as_probes(r, "mean"), reference, 0.0, 1.0, 1.0)
        out["lbm"][run_name(r)] = {
            k: r[k] for k in ("cells_per_d", "box_cells", "u_lat", "omega", "periods", "steps", "wall_seconds", "mlups",
                              "cd_least_squares", "ci_least_squares", "cd_fourier", "ci_fourier", "periods_fitted",
                              "mean_velocity_error_max", "cx_acoustic_rms_per_period")}
    # the resolution ladder: the default u_lat, the longest run at each D
    ladder = {}
    for r in sorted(runs, key=lambda r: r["periods"]):
        if r["u_lat"] == 0.05:
            ladder[r["cells_per_d"]] = r
    by_d = [ladder[d] for d in sorted(ladder)] or sorted(runs, key=lambda r: r["cells_per_d"])
    finest, coarsest = run_name(by_d[-1]), run_name(by_d[0])
    errors[f"{finest}_last"] = profile_errors(as_probes(by_d[-1], "last"), reference, 0.0, 1.0, 1.0)
    spread = profile_spread(by_d[-1])
    if sph_dir is not None:
        sph = run_profile_errors(open_run(sph_dir).case, sph_dir, reference)
        if sph is None:
            raise SystemExit(f"error: {sph_dir} has no profile probes of the Dütsch case")
        errors["sph"] = sph
    for key in sorted(errors[finest]):
        row = {name: e[key]["rms"] for name, e in errors.items() if key in e}
        row["symmetric_floor"] = floor.get(key)
        row[f"{finest}_period_spread"] = spread.get(key)
        if "sph" in errors and key in errors["sph"]:
            row[f"sph_vs_{finest}"] = model_difference(errors["sph"], {key: errors[finest][key]}).get(key)
        if coarsest != finest:
            row[f"{coarsest}_vs_{finest}"] = model_difference(errors[coarsest], {key: errors[finest][key]}).get(key)
        out["stations"][key] = row
    out["below_0.1"] = {name: sum(e[k]["rms"] < 0.1 for k in e) for name, e in errors.items()}
    out["finest"] = finest
    shown = {"SPH": errors["sph"]} if "sph" in errors else {}
    shown[finest.replace("lbm_", "lbmpy ") + ", mean of periods 4-10"] = errors[finest]
    return out, shown


def plot_profiles(errors: dict[str, dict], path: Path, title: str) -> Path:
    """3 x 2 panels (phases x components): each model's profile as a line (SPH solid, LBM dashed),
    the data as circles, a colour per station; ``errors`` maps a model's name to its
    ``profile_errors`` result."""
    from sphdfib.post.plots import _figure, _save

    fig = _figure(11.0, 12.0)
    colours = dict(zip(STATIONS, ("C0", "C1", "C2", "C3")))
    styles = ["-", "--", ":", "-."]
    for row, ph in enumerate(PHASES):
        for col, comp in enumerate(("u", "v")):
            ax = fig.add_subplot(3, 2, 2 * row + col + 1)
            for x in STATIONS:
                key = f"{comp}_phi{ph}_x{x:+.1f}"
                for m, (name, errs) in enumerate(errors.items()):
                    e = errs.get(key)
                    if e is None:
                        continue
                    label = f"x/D = {x:+.1f}, {name} ({e['rms']:.3f})"
                    ax.plot(e["sph"], e["y_sph"], styles[m % len(styles)], color=colours[x], lw=1.1, label=label)
                e = next((errs[key] for errs in errors.values() if key in errs), None)
                if e is not None:
                    ax.plot(e["ref"], e["y_ref"], "o", mfc="none", color=colours[x], ms=4)
            ax.set_title(f"{comp}/U_m at {ph} deg; circles: Dütsch et al. (1998), (RMS in U_m)", fontsize=9)
            ax.set_xlabel(f"{comp} / U_m")
            ax.set_ylabel("y / D")
            ax.set_ylim(-2, 2)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=5.5, ncol=2)
    fig.suptitle(title)
    return _save(fig, path)


def markdown(rep: dict) -> str:
    seen = {k for row in rep["stations"].values() for k in row}
    first = ["symmetric_floor"] + list(rep["lbm"]) + [f"{rep['finest']}_last", "sph"]
    names = [k for k in first if k in seen] + sorted(seen - set(first))
    lines = ["| station | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key, row in rep["stations"].items():
        lines.append(f"| {key} | " + " | ".join(f"{row[n]:.3f}" if row.get(n) is not None else "" for n in names) + " |")
    lines.append("| stations below 0.1 | " + " | ".join(str(rep["below_0.1"].get(n, "")) for n in names) + " |")
    lines.append("")
    lines.append("| run | steps | wall (s) | C_d LSQ | C_d Fourier | C_i LSQ | C_i Fourier | mean-velocity error | "
                 "C_x above 6 f_osc, RMS in periods 4 / last |")
    lines.append("|---|---|---|---|---|---|---|---|---|")
    for key, r in rep["lbm"].items():
        lines.append(f"| {key} (D = {r['cells_per_d']} cells, u_lat {r['u_lat']:g}) | {r['steps']} | {r['wall_seconds']:.0f} | "
                     f"{r['cd_least_squares']:.3f} | {r['cd_fourier']:.3f} | {r['ci_least_squares']:.3f} | "
                     f"{r['ci_fourier']:.3f} | {r['mean_velocity_error_max']:.2e} | "
                     f"{r['cx_acoustic_rms_per_period'][0]:.3f} / {r['cx_acoustic_rms_per_period'][-1]:.3f} |")
    return "\n".join(lines) + "\n"


DEFAULT_RUNS = [(40, 10, 0.05), (80, 10, 0.05), (120, 10, 0.05), (40, 10, 0.025)]


def parse_run(spec: str) -> tuple[int, int, float]:
    """``D[:periods[:u_lat]]`` -> (cells per D, periods, u_lat); defaults 10 periods, u_lat 0.05."""
    parts = spec.split(":")
    if not 1 <= len(parts) <= 3:
        raise argparse.ArgumentTypeError(f"--run {spec!r}: expected D[:periods[:u_lat]], e.g. 80 or 120:6")
    try:
        d = int(parts[0])
        periods = int(parts[1]) if len(parts) > 1 else 10
        u_lat = float(parts[2]) if len(parts) > 2 else 0.05
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--run {spec!r}: {exc}") from exc
    if d < 8 or periods < 4 or not 0.0 < u_lat <= 0.1:
        raise argparse.ArgumentTypeError(f"--run {spec!r}: D >= 8 cells, periods >= 4 (three are start-up), "
                                         "0 < u_lat <= 0.1")
    return d, periods, u_lat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", action="append", type=parse_run, dest="runs", metavar="D[:PERIODS[:U_LAT]]",
                    help="one lbmpy run: D cells per diameter, periods (default 10), U_m in lattice units "
                         "(default 0.05, Ma = sqrt(3) u_lat); repeat for several (default: 40, 80 and 120, and 40 "
                         "with u_lat = 0.025)")
    ap.add_argument("--cache", type=Path, default=HERE / "runs" / "lbm")
    ap.add_argument("--sph-run", type=Path, default=None,
                    help="an SPH run directory of cases/dutsch_kc5_re100.toml (compare.py's runs/d40) to compare "
                         "with the LBM profiles")
    ap.add_argument("--data-dir", type=Path, default=ROOT.parent / "shared" / "data")
    args = ap.parse_args()
    if not (args.data_dir / "dutsch_1998").is_dir():
        raise SystemExit(f"error: no dutsch_1998/ in --data-dir {args.data_dir}: the reference profiles are needed")
    runs = []
    for d, periods, u_lat in args.runs or DEFAULT_RUNS:
        r = cached_run(d, periods, args.cache, u_lat)
        print(json.dumps({k: v for k, v in r.items() if k not in ("t", "cx", "cy", "profiles")}), flush=True)
        runs.append(r)
    rep, shown = report(runs, args.sph_run, args.data_dir)
    finest = rep["lbm"][rep["finest"]]
    plot_profiles(shown, HERE / "figures" / "lbm_profiles.png",
                  f"KC = 5, Re = 100: SPH-DFIB ({args.sph_run.name if args.sph_run else 'none'}) and lbmpy "
                  f"({finest['cells_per_d']} cells per D) against the data")
    (HERE / "lbm_reference.json").write_text(json.dumps(rep, indent=2) + "\n")
    (HERE / "lbm_reference.md").write_text(markdown(rep))
    print(markdown(rep))


if __name__ == "__main__":
    main()

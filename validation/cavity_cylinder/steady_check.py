"""More candidates for the Re = 1000 moment gap: the lid's start, the reference's Mach number, the
SPH background pressure, the body's treatment, the kernel's width, and the end time of the
comparison.

    python validation/cavity_cylinder/steady_check.py      # about 65 min on 2 cores after compare.py --re 1000

The recorded comparison (compare.py) stops both solvers at t = 50 and compares C_M over its last
10 %. The SPH moment at D/dx = 40 is 6.2 % below the reference there, and the flow within half a
radius of the cylinder about 5 % weaker at every spacing from 1/100 to 1/200 (README, "dx = 1/200
to t = 50"). What this script measures, each against the same solver without the change:

- **the lid's start.** The SPH lid ramps up over one time unit, u = (1 - cos(pi t))/2; lbmpy's
  starts impulsively. lbmpy with the SPH ramp (``lbm_reference.run_lbm(lid_ramp=1)``), 128^2,
  interpolated wall, to t = 50.
- **the reference's compressibility.** lbmpy's lid moves at u_lat = 0.05 (Ma = 0.087), the SPH's
  sound speed is 10 U (Ma = 0.1). lbmpy at u_lat = 0.025 (Ma = 0.043), 256^2, interpolated wall.
- **the SPH background pressure.** The mean density drifts up by about 1.4 % by t = 50, which
  puts a mean pressure of about 1.4 rho U^2 into the symmetric pressure gradient, whose
  zeroth-order error on disordered particles scales with it. dx = 1/100 with
  ``numerics.background_pressure = 3``.
- **the body's treatment.** dx = 1/100 with the body particles' viscous velocity extended
  through the surface with the fluid's fitted normal gradient (``numerics.body_viscous_velocity =
  "gradient"``) instead of Adami's mirror, and with the smoothed volume of solid
  (``numerics.body_eta = "smoothed"``), which also forces the fluid within dx/2 of the surface.
- **the kernel's width.** dx = 1/100 with h/dx = 1.5 instead of the case's 2 (a support of 3
  spacings instead of 4, about 27 neighbours instead of 50).
- **the end time.** Both solvers still creep at t = 50. Both continued to t = 100: lbmpy 256^2
  (interpolated wall) and SPH dx = 1/100, extended from a copy of the recorded run (the
  solver code is unchanged since that run, so the extension continues it as the recorded code
  would).

The mean swirl on circles about the cylinder (`diagnose.sph_swirl`, `diagnose.lbm_swirl`) and
C_M over the last 10 % of each run go to `steady_check.json` and `steady_check.md`. SPH runs go
to `runs/steady/`, lbmpy results to `runs/` (reused).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
from compare import coefficient_series, sph_coefficients
from diagnose import RADII, lbm_swirl, sph_swirl
from lbm_reference import cached_lbm_field, cached_run_lbm, run_lbm

from sphdfib import load_case, open_run
from sphdfib.io.atomic import atomic_write_text
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASE = ROOT / "cases" / "cavity_cylinder_re1000.toml"
DX = 0.01
WALL = "bouzidi"
#: the walls' continuity velocity these runs were made with (the case's until 2026-12-23, when it
#: became the normal mirror: lid_check.py); the baseline is this script's own run with it
MIRROR = "numerics.wall_continuity_velocity='mirror'"


def cached(path: Path, compute) -> dict:
    """``compute()`` kept as JSON at ``path`` and reused."""
    if path.exists():
        return json.loads(path.read_text())
    r = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(r))
    return r


def lbm_row(label: str, r: dict, field: dict) -> dict:
    return {"solver": "lbmpy", "label": label, "cells": r["cells"], "u_lat": r["u_lat"], "t_end": r["t_end"],
            "lid_ramp": r.get("lid_ramp", 0.0), "cm": r["cm"], "swirl": lbm_swirl(field),
            "wall_seconds": r["wall_seconds"]}


def lbm_variant(runs: Path, name: str, cells: int, t_end: float, **kw) -> tuple[dict, dict]:
    """An lbmpy run that the standard cache does not name (another u_lat or lid start): its result
    and its final field."""
    field_path = runs / "steady" / f"lbm_field_{name}.npz"
    r = cached(runs / "steady" / f"lbm_{name}.json",
               lambda: run_lbm(1000.0, cells, t_end, wall=WALL, field_path=field_path, **kw))
    with np.load(field_path) as d:
        return r, {"u": d["u"], "v": d["v"]}


def sph_row(label: str, out: Path) -> dict:
    t, swirl = sph_swirl(out)
    c = sph_coefficients(out)
    prov = open_run(out).provenance
    return {"solver": "SPH", "label": label, "t_end": t, "cm": c["cm"], "cm_standard_error": c["cm_standard_error"],
            "cx_std": c["cx_std"], "swirl": swirl, "wall_seconds": prov["wall_seconds"]}


def baseline(runs: Path) -> Path:
    """The case at dx = 1/100 with the full mirror, to t = 50: the run the variants are measured
    against (compare.py's run until the case took the normal mirror)."""
    out = runs / "steady" / f"dx{DX:g}_mirror"
    run_or_reuse(load_case(CASE, [f"numerics.spacing={DX!r}", MIRROR]), out, label="SPH dx = 0.01, full mirror")
    return out


def sph_extended(runs: Path, end: float) -> Path:
    """dx = 1/100 to ``end``: a copy of compare.py's run to t = 50, extended (run_or_reuse)."""
    out = runs / "steady" / f"dx{DX:g}_t{end:g}"
    recorded = baseline(runs)
    if not out.exists() and (recorded / "provenance.json").exists():
        # the post-processing of the run to t = 50 is left behind: it would describe the wrong run
        shutil.copytree(recorded, out, ignore=shutil.ignore_patterns("figures", "summary.json"))
    run_or_reuse(load_case(CASE, [f"numerics.spacing={DX!r}", MIRROR, f"time.end={end!r}"]), out,
                 label=f"SPH dx = {DX:g} to t = {end:g}")
    return out


def window_means(history_t, history_c, ends) -> list[float]:
    """The mean of a coefficient over the 10 % before each of ``ends``."""
    t, c = np.asarray(history_t), np.asarray(history_c)
    return [float(np.mean(c[(t > 0.9 * e) & (t <= e + 1e-9)])) for e in ends]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=HERE / "runs")
    args = ap.parse_args()
    runs = args.runs
    rows = []

    # the lid's start: lbmpy 128^2, impulsive (the recorded cache) and with the SPH ramp
    r = cached_run_lbm(1000.0, 128, 50.0, runs, WALL)
    rows.append(lbm_row("128^2, impulsive lid (as recorded)", r, cached_lbm_field(1000.0, 128, 50.0, runs, wall=WALL)))
    r, f = lbm_variant(runs, "n128_t50_ramp1", 128, 50.0, lid_ramp=1.0)
    rows.append(lbm_row("128^2, the SPH lid ramp (1 - cos(pi t))/2 over t < 1", r, f))

    # the reference's Mach number: lbmpy 256^2 at u_lat = 0.05 (recorded) and 0.025
    r = cached_run_lbm(1000.0, 256, 50.0, runs, WALL)
    rows.append(lbm_row("256^2, u_lat = 0.05 (as recorded)", r, cached_lbm_field(1000.0, 256, 50.0, runs, wall=WALL)))
    r, f = lbm_variant(runs, "n256_t50_ulat0.025", 256, 50.0, u_lat=0.025)
    rows.append(lbm_row("256^2, u_lat = 0.025", r, f))

    # the SPH background pressure at dx = 1/100
    rows.append(sph_row(f"dx = 1/{1 / DX:.0f} (as recorded)", baseline(runs)))
    out = runs / "steady" / f"dx{DX:g}_pb3"
    run_or_reuse(load_case(CASE, [f"numerics.spacing={DX!r}", MIRROR, "numerics.background_pressure=3.0"]), out,
                 label="SPH dx = 0.01, p_b = 3")
    rows.append(sph_row(f"dx = 1/{1 / DX:.0f}, background pressure 3 rho U^2", out))

    # the body's treatment at dx = 1/100: the viscous velocity of its particles, and its volume of
    # solid; and the kernel's width at the same spacing
    for overrides, label in ((["numerics.body_viscous_velocity='gradient'"],
                              "body particles' viscous velocity extended with the fitted normal gradient"),
                             (["numerics.body_eta='smoothed'"], "smoothed volume of solid (fluid within dx/2 forced)"),
                             (["numerics.h_over_dx=1.5"], "h/dx = 1.5 instead of 2")):
        name = overrides[0].split(".", 1)[1].replace("=", "_").replace("'", "")
        out = runs / "steady" / f"dx{DX:g}_{name}"
        run_or_reuse(load_case(CASE, [f"numerics.spacing={DX!r}", MIRROR, *overrides]), out,
                     label=f"SPH dx = 0.01, {name}")
        rows.append(sph_row(f"dx = 1/{1 / DX:.0f}, {label}", out))

    # the end time: both to t = 100
    lbm100 = cached_run_lbm(1000.0, 256, 100.0, runs, WALL)
    rows.append(lbm_row("256^2 to t = 100", lbm100, cached_lbm_field(1000.0, 256, 100.0, runs, wall=WALL)))
    out100 = sph_extended(runs, 100.0)
    rows.append(sph_row(f"dx = 1/{1 / DX:.0f} to t = 100", out100))
    ends = (50.0, 60.0, 70.0, 80.0, 90.0, 100.0)
    t, series = coefficient_series(out100)
    history = {"ends": ends,
               "lbm_256": window_means(lbm100["t"], lbm100["cm_history"], ends),
               "sph_dx0.01": window_means(t, series["cm"], ends)}

    (HERE / "steady_check.json").write_text(json.dumps({"radii_over_R": RADII, "rows": rows, "cm_history": history},
                                                        indent=2) + "\n")
    lines = ["Re = 1000 cavity with cylinder (lbmpy: interpolated wall). Mean swirl <u_theta>/U on circles about the "
             "cylinder at the run's end, and C_M over the last 10 % of the run.", "",
             "| solver | run | t | " + " | ".join(f"r = {r:g} R" for r in RADII) + " | C_M |",
             "|---|---|---|" + "---|" * len(RADII) + "---|"]
    for row in rows:
        cm = f"{row['cm']:.6f}" + (f" +- {row['cm_standard_error']:.6f}" if "cm_standard_error" in row else "")
        lines.append(f"| {row['solver']} | {row['label']} | {row['t_end']:g} | "
                     + " | ".join(f"{s:.4f}" for s in row["swirl"]) + f" | {cm} |")
    lines += ["", "C_M over the 10 % before each time, both runs to t = 100:", "",
              "| t | " + " | ".join(f"{e:g}" for e in ends) + " |", "|---|" + "---|" * len(ends),
              "| lbmpy 256^2 | " + " | ".join(f"{c:.6f}" for c in history["lbm_256"]) + " |",
              f"| SPH dx = 1/{1 / DX:.0f} | " + " | ".join(f"{c:.6f}" for c in history["sph_dx0.01"]) + " |",
              "| SPH / lbmpy - 1 | " + " | ".join(f"{s / lb - 1:+.1%}" for s, lb in zip(history["sph_dx0.01"],
                                                                                     history["lbm_256"])) + " |"]
    (HERE / "steady_check.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

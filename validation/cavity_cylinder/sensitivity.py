"""How the Re = 1000 vortex and moment respond to the scheme's numerical parameters, at one spacing.

    python validation/cavity_cylinder/sensitivity.py                 # about 50 min on 2 cores (dx = 1/70, t = 50)
    python validation/cavity_cylinder/sensitivity.py --only as_run c0_14

`diagnose.py` located the Re = 1000 moment gap in the strength of the primary vortex, and ruled
out the time step, the wall treatments and the smoothing length. This script varies, one at a time,
the parameters of the scheme that act on the whole flow and were not varied in the cavity before:
the sound speed (c0 = factor x U at a fixed CFL number), the density-diffusion coefficient delta,
the viscous truncation correction C_corr and the shifting coefficient C_shift. Each variant runs `cases/cavity_cylinder_re1000.toml`
at the same spacing to the case's end time into `runs/sensitivity_dx<dx>/<variant>/` (reused when
finished, resumed when interrupted). For each it records the mean swirl <u_theta> on circles about
the cylinder (`diagnose.sph_swirl`), C_M over the last 10 % of the run (`compare.sph_coefficients`),
the RMS of C_x about its mean over that window (the acoustic noise in the load), or, for a run
that stopped, its diagnosis. The swirl deficit is taken against lbmpy 512^2 as
`diagnose.py` recorded it in `diagnosis.json`.

The numbers go to `sensitivity.json` and `sensitivity.md`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from compare import sph_coefficients
from diagnose import RADII, path_velocities, sph_swirl

from sphdfib import load_case, open_run
from sphdfib.simulation import SimulationDiverged
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: name -> (overrides of the case, what the variant changes); the first is the case as run
VARIANTS: dict[str, tuple[list[str], str]] = {
    "as_run": ([], "the case as run (c0 = 10 U, delta = 0.1, C_shift = 1)"),
    "c0_7": (["numerics.sound_speed_factor=7.0"], "c0 = 7 U"),
    "c0_14": (["numerics.sound_speed_factor=14.0"], "c0 = 14 U"),
    "delta_0.05": (["numerics.delta=0.05"], "delta = 0.05"),
    "delta_0.2": (["numerics.delta=0.2"], "delta = 0.2"),
    "delta_0.4": (["numerics.delta=0.4"], "delta = 0.4"),
    "no_viscous_correction": (["numerics.viscous_correction=0.0"], "C_corr = 0 (plain Morris viscosity)"),
    "shift_0.25": (["numerics.shifting=0.25"], "C_shift = 0.25"),
    "shift_0.5": (["numerics.shifting=0.5"], "C_shift = 0.5"),
    "shift_0.7": (["numerics.shifting=0.7"], "C_shift = 0.7"),
    "shift_3": (["numerics.shifting=3.0"], "C_shift = 3"),
}


#: the walls' continuity velocity these variants ran with (the case's before 2026-12-23, when it
#: became the normal mirror: lid_check.py)
MIRROR = "numerics.wall_continuity_velocity='mirror'"


def run_variant(name: str, dx: float, runs: Path) -> dict:
    overrides, what = VARIANTS[name]
    # particle snapshots every 10 time units: the swirl needs only the last
    case = load_case(ROOT / "cases" / "cavity_cylinder_re1000.toml",
                     [f"numerics.spacing={dx!r}", "output.particles_every=10.0", MIRROR, *overrides])
    out = runs / f"sensitivity_dx{dx:g}" / name
    row = {"variant": name, "what": what, "overrides": overrides, "c0": case.c0, "dt": case.dt}
    try:
        run_or_reuse(case, out, label=f"{name}, dx = {dx:g}")
    except SimulationDiverged:
        pass  # the diagnosis is in provenance.json, whether it stopped now or in an earlier run
    prov = open_run(out).provenance
    row.update(status=prov["status"], t=prov["t"], steps=prov["steps"], wall_seconds=prov["wall_seconds"])
    if prov["status"] != "finished":
        row["error"] = prov.get("error", "")
        return row
    t, swirl = sph_swirl(out)
    c = sph_coefficients(out)
    # the RMS of C_x about its mean over the window: the acoustic noise in the load
    row.update(swirl=swirl, cm=c["cm"], cm_standard_error=c["cm_standard_error"], cx=c["cx"],
               cx_standard_error=c["cx_standard_error"], cx_std=c["cx_std"], cm_std=c["cm_std"],
               path=path_velocities(out))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spacing", type=float, default=1 / 70)
    ap.add_argument("--only", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    ap.add_argument("--runs", type=Path, default=HERE / "runs")
    args = ap.parse_args()
    rows = [run_variant(name, args.spacing, args.runs) for name in args.only]
    diagnosis = json.loads((HERE / "diagnosis.json").read_text())
    lbm = next(r for r in diagnosis["swirl"] if r["solver"] == "lbmpy" and r["resolution"] == "512^2")
    (HERE / "sensitivity.json").write_text(json.dumps(
        {"spacing": args.spacing, "radii_over_R": RADII, "lbmpy_512": lbm, "variants": rows}, indent=2))
    base = next((r for r in rows if r["variant"] == "as_run" and r["status"] == "finished"), None)
    lines = [f"Re = 1000 cavity with cylinder, dx = 1/{1 / args.spacing:.0f}, t = 50: mean swirl at 3.5 R and C_M "
             "(last 10 % of the run, +- batch-means standard error) per variant; lbmpy 512^2: swirl "
             f"{lbm['swirl'][-1]:.4f}, C_M {lbm['cm']:.5f}.", "",
             "| variant | c0 / U | dt | <u_theta>(3.5 R) | deficit vs lbmpy | change vs as run | C_M | "
             "C_M / <u_theta>(3.5 R) | RMS of C_x about its mean | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["status"] != "finished":
            lines.append(f"| {r['what']} | {r['c0']:g} | {r['dt']:.3g} | stopped at t = {r['t']:.2f}: "
                         f"{r['error'].split(';')[0].replace('|', chr(92) + '|')} | | | | | | {r['wall_seconds']:.0f} |")
            continue
        sw = r["swirl"][-1]
        change = f"{sw / base['swirl'][-1] - 1:+.1%}" if base else "n/a"
        lines.append(f"| {r['what']} | {r['c0']:g} | {r['dt']:.3g} | {sw:.4f} | {sw / lbm['swirl'][-1] - 1:+.1%} | "
                     f"{change} | {r['cm']:.5f} +- {r['cm_standard_error']:.5f} | {r['cm'] / sw:.5f} | "
                     f"{r['cx_std']:.3f} | {r['wall_seconds']:.0f} |")
    (HERE / "sensitivity.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

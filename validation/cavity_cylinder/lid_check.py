"""Where the Re = 1000 vortex deficit is made: the lid's corners, and the walls' continuity velocity there.

    python validation/cavity_cylinder/lid_check.py      # about 45 min on 2 cores; writes lid_check.md/.json

The SPH primary vortex was weaker than lbmpy's at Re = 1000 (8-11 % at 3.5 R for dx = 1/100-1/70,
4.4 % at 1/200), and the deficit fell with the spacing at less than first order (README, "Where
the Re = 1000 gap comes from"). The lid's two corners were a candidate: there the uniform lid's
velocity jumps from U to 0, the flow is singular, and each solver resolves the singularity only
to its own spacing. The regularised lid u = U 16 s^2 (1 - s)^2 (Shen 1991, J. Comput. Phys. 95,
228; s = x/L; ``walls.top.profile = "regularised"``) removes the jump and keeps the cavity, the
cylinder and the lid's peak speed. It is another flow, so each solver is compared with the other
on it:

- lbmpy (cumulant, interpolated wall, as steady_check.py) at 128^2 and 256^2 with that lid
  (``lbm_reference.run_lbm(lid_profile="regularised")``, impulsive start) and at 256^2 with the
  uniform lid (the recorded reference's flow);
- SPH with the walls' continuity velocity of the recorded runs (the full mirror 2 u_w - u~) at
  dx = 1/70 with the uniform lid and at dx = 1/70 and 1/100 with the regularised lid; the uniform
  lid at dx = 1/100 is steady_check.py's run of the same code;
- SPH at dx = 1/100 with the uniform lid and the walls' continuity velocity mirrored in its normal
  component only (``numerics.wall_continuity_velocity = "normal_mirror"``). The full mirror also
  reverses the tangential velocity, which puts a divergence of -2 du_t/dt into the fluid where the
  flow speeds up or slows down along a wall, as it does into and out of the lid's corners
  (README, "The continuity term's wall velocity"); at dx = 1/70 this had not moved the vortex.
  All to t = 50.

Also, from the recorded runs (diagnosis.json, wall_check.json, steady_check.json) and these: the
swirl profile's shape apart from the vortex's strength (the swirl at 1.35 R and 2 R over that at
3.5 R), and, for the uniform lid at dx = 1/70, when during the run the SPH vortex falls behind.
The mean swirl on circles about the cylinder (``diagnose.sph_swirl``, ``diagnose.lbm_swirl``) and C_M
over the last 10 % of each run go to ``lid_check.json`` and ``lid_check.md``. Runs go to
``runs/lid/`` (lbmpy with the uniform lid: ``runs/``, reused).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from compare import sph_coefficients
from diagnose import RADII, lbm_swirl, sph_swirl
from lbm_reference import cached_lbm_field, cached_run_lbm, run_lbm

from sphdfib import load_case, open_run
from sphdfib.io.atomic import atomic_write_text
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASE = ROOT / "cases" / "cavity_cylinder_re1000.toml"
WALL = "bouzidi"
T_END = 50.0
REGULARISED = "walls.top.profile='regularised'"
#: the walls' continuity velocity of the lid comparison (the case's until this script's finding)
MIRROR = "numerics.wall_continuity_velocity='mirror'"


def lbm_regularised(runs: Path, cells: int) -> tuple[dict, dict]:
    """lbmpy with the regularised lid at ``cells``^2 to T_END: its result and its final field (cached)."""
    path = runs / "lid" / f"lbm_n{cells}_regularised.json"
    field_path = runs / "lid" / f"lbm_field_n{cells}_regularised.npz"
    if path.exists() and field_path.exists():
        r = json.loads(path.read_text())
    else:
        r = run_lbm(1000.0, cells, T_END, wall=WALL, field_path=field_path, lid_profile="regularised")
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(r))
    with np.load(field_path) as d:
        return r, {"u": d["u"], "v": d["v"]}


#: the walls' treatments tried at the corners' spacing, with the uniform lid: (name, override, label)
WALL_VARIANTS = (
    ("normal_mirror", "numerics.wall_continuity_velocity='normal_mirror'",
     "walls' continuity velocity mirrored in its normal component only"),
)


def sph_run(runs: Path, dx: float, regularised: bool, variant: tuple[str, str, str] | None = None) -> dict:
    name = f"dx{dx:.6g}" + ("_regularised" if regularised else "_uniform") + (f"_{variant[0]}" if variant else "")
    out = runs / "lid" / name
    overrides = [f"numerics.spacing={dx!r}", MIRROR, *([REGULARISED] if regularised else []),
                 *([variant[1]] if variant else [])]
    run_or_reuse(load_case(CASE, overrides), out, label=f"SPH {name}")
    t, swirl = sph_swirl(out)
    c = sph_coefficients(out)
    return {"solver": "SPH", "lid": "regularised" if regularised else "uniform", "resolution": f"dx = 1/{1 / dx:.0f}",
            "variant": variant[2] if variant else "", "t_end": t, "cm": c["cm"],
            "cm_standard_error": c["cm_standard_error"], "cx_std": c["cx_std"], "swirl": swirl,
            "wall_seconds": open_run(out).provenance["wall_seconds"]}


def lbm_row(lid: str, r: dict, field: dict) -> dict:
    return {"solver": "lbmpy", "lid": lid, "resolution": f"{r['cells']}^2", "t_end": r["t_end"], "cm": r["cm"],
            "swirl": lbm_swirl(field), "wall_seconds": r["wall_seconds"]}


#: when the swirl's growth is compared (t in L/U; the SPH runs write a snapshot every 1.0)
HISTORY_TIMES = (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0)


def lbm_swirl_history(runs: Path, cells: int = 128, u_lat: float = 0.05) -> list[list[float]]:
    """lbmpy (uniform lid, interpolated wall): the mean swirl at RADII at each of HISTORY_TIMES (cached)."""
    path = runs / "lid" / f"lbm_swirl_history_n{cells}.json"
    if path.exists():
        return json.loads(path.read_text())
    from lbm_reference import cavity_with_cylinder

    step = cavity_with_cylinder(1000.0, cells, u_lat, WALL)[0]
    done, out = 0, []
    for t in HISTORY_TIMES:
        n = int(round(t * cells / u_lat))
        step.run(n - done)
        done = n
        vel = np.array(step.velocity[:, :, :]) / u_lat
        out.append(lbm_swirl({"u": vel[..., 0], "v": vel[..., 1]}))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(out))
    return out


def history_rows(runs: Path, dx: float) -> list[dict]:
    """When the SPH vortex falls behind: its swirl at 1.35 R and 3.5 R (uniform lid, ``dx``) against
    lbmpy 128^2's at each of HISTORY_TIMES."""
    out_dir = runs / "lid" / f"dx{dx:.6g}_uniform"
    lbm = lbm_swirl_history(runs)
    i135, i35 = RADII.index(1.35), RADII.index(3.5)
    rows = []
    for t, ref in zip(HISTORY_TIMES, lbm):
        ts, swirl = sph_swirl(out_dir, int(round(t)))  # snapshot k is at t = k
        if abs(ts - t) > 1e-6:
            raise RuntimeError(f"{out_dir}: snapshot {int(round(t))} is at t = {ts}, not {t}")
        rows.append({"t": t, "sph": swirl, "lbm": ref, "near_wall_vs_lbm": swirl[i135] / ref[i135] - 1,
                     "strength_vs_lbm": swirl[i35] / ref[i35] - 1})
    return rows


def shape_rows(rows: list[dict]) -> list[dict]:
    """The swirl profile's shape, apart from the vortex's strength: <u_theta>(r) / <u_theta>(3.5 R)
    at 1.35 R and 2 R, for the recorded runs (diagnosis.json, wall_check.json, steady_check.json:
    the uniform lid) and this script's, each against lbmpy's with the same lid (512^2 staircase
    for the recorded uniform-lid runs, as diagnose.py compares them; 256^2 interpolated here)."""
    diagnosis = json.loads((HERE / "diagnosis.json").read_text())["swirl"]
    wall = json.loads((HERE / "wall_check.json").read_text())["sph"]
    steady = json.loads((HERE / "steady_check.json").read_text())["rows"]
    lbm512 = next(r["swirl"] for r in diagnosis if r["solver"] == "lbmpy" and r["resolution"] == "512^2")
    recorded = [(f"SPH {r['resolution']}, h/dx = 2 (diagnosis.json)", r["swirl"], lbm512, "uniform")
                for r in diagnosis if r["solver"] == "SPH-DFIB"]
    recorded.append(("SPH dx = 1/200, h/dx = 2 (wall_check.json)", wall["swirl"], lbm512, "uniform"))
    recorded += [(f"SPH {r['label']} (steady_check.json)", r["swirl"], lbm512, "uniform") for r in steady
                 if r["solver"] == "SPH" and "h/dx = 1.5" in r["label"]]
    recorded.append(("lbmpy 256^2 staircase (diagnosis.json)",
                     next(r["swirl"] for r in diagnosis if r["solver"] == "lbmpy" and r["resolution"] == "256^2"),
                     lbm512, "uniform"))
    ref = {row["lid"]: row["swirl"] for row in rows if row["solver"] == "lbmpy" and row["resolution"] == "256^2"}
    recorded += [(f"{row['solver']} {row['resolution']}, {row['lid']} lid" + (f", {row['variant']}" if row.get("variant")
                                                                           else " (this script)"),
                  row["swirl"], ref[row["lid"]], row["lid"]) for row in rows]
    i135, i2, i35 = RADII.index(1.35), RADII.index(2.0), RADII.index(3.5)
    out = []
    for label, swirl, base, lid in recorded:
        shape = [swirl[i135] / swirl[i35], swirl[i2] / swirl[i35]]
        base_shape = [base[i135] / base[i35], base[i2] / base[i35]]
        out.append({"run": label, "lid": lid, "shape": shape, "shape_vs_lbm": [a / b - 1 for a, b in zip(shape, base_shape)],
                    "strength_vs_lbm": swirl[i35] / base[i35] - 1})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=HERE / "runs")
    ap.add_argument("--spacings", type=float, nargs="+", default=[1 / 70, 1 / 100],
                    help="SPH spacings with the regularised lid (the uniform lid runs at the first)")
    ap.add_argument("--variant-spacing", type=float, default=1 / 100,
                    help="the spacing of the WALL_VARIANTS runs (uniform lid)")
    args = ap.parse_args()
    runs = args.runs
    rows = []
    for cells in (128, 256):
        r, f = lbm_regularised(runs, cells)
        rows.append(lbm_row("regularised", r, f))
    r = cached_run_lbm(1000.0, 256, T_END, runs, WALL)
    rows.append(lbm_row("uniform", r, cached_lbm_field(1000.0, 256, T_END, runs, wall=WALL)))
    rows.append(sph_run(runs, args.spacings[0], regularised=False))
    for dx in args.spacings:
        rows.append(sph_run(runs, dx, regularised=True))
    # the uniform lid at the variants' spacing: steady_check.py's run of the same code (src/ unchanged since)
    base = next(r for r in json.loads((HERE / "steady_check.json").read_text())["rows"]
                if r["solver"] == "SPH" and r["label"] == "dx = 1/100 (as recorded)")
    if abs(args.variant_spacing - 0.01) < 1e-12:
        rows.append({"solver": "SPH", "lid": "uniform", "resolution": "dx = 1/100", "variant": "as recorded in steady_check.json",
                     **{k: base[k] for k in ("t_end", "cm", "cm_standard_error", "cx_std", "swirl", "wall_seconds")}})
    for v in WALL_VARIANTS:
        rows.append(sph_run(runs, args.variant_spacing, regularised=False, variant=v))

    ref = {lid: next(row for row in rows if row["solver"] == "lbmpy" and row["lid"] == lid
                     and row["resolution"] == "256^2") for lid in ("uniform", "regularised")}
    for row in rows:
        base = ref[row["lid"]]
        row["swirl_vs_lbm_256"] = [s / b - 1.0 for s, b in zip(row["swirl"], base["swirl"])]
        row["cm_vs_lbm_256"] = row["cm"] / base["cm"] - 1.0
    shapes = shape_rows(rows)
    history = history_rows(runs, args.spacings[0])
    atomic_write_text(HERE / "lid_check.json", json.dumps({"radii_over_R": RADII, "rows": rows, "shape": shapes,
                                                           "history": history}, indent=2) + "\n")
    lines = ["Re = 1000 cavity with cylinder, the uniform and the regularised lid (u = 16 s^2 (1 - s)^2), t = 50. "
             "Mean swirl <u_theta>/U on circles about the cylinder at the run's end and its difference from "
             "lbmpy 256^2 (interpolated wall) with the same lid; C_M over the last 10 % of the run.", "",
             "| solver | lid | resolution | " + " | ".join(f"r = {r:g} R" for r in RADII) + " | C_M | wall time (s) |",
             "|---|---|---|" + "---|" * len(RADII) + "---|---|"]
    for row in rows:
        cm = f"{row['cm']:.6f}" + (f" +- {row['cm_standard_error']:.6f}" if "cm_standard_error" in row else "")
        variant = f", {row['variant']}" if row.get("variant") else ""
        lines.append(f"| {row['solver']} | {row['lid']} | {row['resolution']}{variant} | "
                     + " | ".join(f"{s:.4f} ({d:+.1%})" for s, d in zip(row["swirl"], row["swirl_vs_lbm_256"]))
                     + f" | {cm} ({row['cm_vs_lbm_256']:+.1%}) | {row['wall_seconds']:.0f} |")
    lines += ["", "The profile's shape apart from the vortex's strength: the swirl at 1.35 R and 2 R over that at "
              "3.5 R, and its difference from lbmpy's with the same lid; and the strength, the swirl at 3.5 R "
              "against lbmpy's.", "",
              "| run | u(1.35 R) / u(3.5 R) | u(2 R) / u(3.5 R) | strength at 3.5 R |", "|---|---|---|---|"]
    for r in shapes:
        lines.append(f"| {r['run']} | {r['shape'][0]:.4f} ({r['shape_vs_lbm'][0]:+.1%}) | "
                     f"{r['shape'][1]:.4f} ({r['shape_vs_lbm'][1]:+.1%}) | {r['strength_vs_lbm']:+.1%} |")
    lines += ["", f"When the SPH vortex falls behind (uniform lid, dx = 1/{1 / args.spacings[0]:.0f}, against lbmpy "
              "128^2 with the interpolated wall; swirl at 3.5 R and at 1.35 R):", "",
              "| t | " + " | ".join(f"{r['t']:g}" for r in history) + " |", "|---|" + "---|" * len(history),
              "| lbmpy, 3.5 R | " + " | ".join(f"{r['lbm'][-1]:.4f}" for r in history) + " |",
              "| SPH, 3.5 R | " + " | ".join(f"{r['sph'][-1]:.4f}" for r in history) + " |",
              "| SPH / lbmpy - 1, 3.5 R | " + " | ".join(f"{r['strength_vs_lbm']:+.1%}" for r in history) + " |",
              "| SPH / lbmpy - 1, 1.35 R | " + " | ".join(f"{r['near_wall_vs_lbm']:+.1%}" for r in history) + " |"]
    atomic_write_text(HERE / "lid_check.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

"""Lid-driven cavity with a fixed cylinder: grid convergence of the SPH-DFIB force coefficients
and an independent lattice-Boltzmann reference (lbmpy) for the same geometry.

    python validation/cavity_cylinder/compare.py --re 100                     # about 35 min on 2 cores
    python validation/cavity_cylinder/compare.py --re 1000                    # about 1.5 h
    python validation/cavity_cylinder/compare.py --re 100 --spacing 0.04 0.02 0.01 --cells 64 128 256   # quicker

For each Re:

- SPH. `cases/cavity_cylinder_re<Re>.toml` runs at three spacings (ratio 2) into
  `validation/cavity_cylinder/runs/re<Re>_dx<dx>/`. A finished run is reused and an interrupted one
  resumed. C_x and C_y of the cylinder are averaged over the last 10 % of the run, and the drift over
  that window is recorded as evidence of the steady state. The observed order p, the Richardson
  extrapolation and the grid convergence index GCI_fine = 1.25 |e_21| / (r^p - 1) follow Celik et
  al. (2008), J. Fluids Eng. 130, 078001. An oscillating sequence (e_32 / e_21 < 0) is reported as
  such.
- Lattice Boltzmann (`lbm_reference.py`): lbmpy D2Q9 at three grids, extrapolated the same way,
  with the cylinder's no-slip wall as a bounce-back staircase (the recorded reference) or, with
  ``--lbm-wall bouzidi``, interpolated to the circle.
- Agreement. The finest SPH value and the extrapolated SPH value against the extrapolated LBM
  value, within 5 %, for the coefficient that carries the largest steady load (``CHECKED``): C_x
  at Re = 100, the moment coefficient C_M = M / (0.5 rho U^2 D^2) at Re = 1000. C_x, C_y and C_M
  are all reported, the SPH means with their batch-means standard errors.

The numbers go to `results.json` and `results.md`, and the streamlines of the finest SPH run to
`figures/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
from lbm_reference import WALLS, cached_run_lbm

from sphdfib import load_case, open_run
from sphdfib.geometry import build_bodies
from sphdfib.post.convergence import grid_convergence
from sphdfib.post.report import post_process
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TOLERANCE = 0.05
#: the coefficient that carries the tolerance at each Re: the largest steady load on the cylinder.
#: At Re = 100 that is the in-line force C_x. At Re = 1000 the cylinder sits in the core of the
#: primary vortex: the net force nearly cancels (|C_x| = 0.024 by LBM, against 0.31 at Re = 100),
#: far below the acoustic noise of the SPH force (RMS 0.06-0.1), while the moment is viscous, of a
#: circle about its centre free of pressure and so free of that noise.
CHECKED = {100: "cx", 1000: "cm"}
#: the SPH ladders. At Re = 1000, dx = 1/50 stopped at t = 20 (a particle at the lid corner
#: compressed by 20 %), and 1/200 to t = 50 alone costs about 1.8 h here; 1/70-1/140 (ratios 1.43 and
#: 1.40, whole numbers of spacings across the cavity) costs about 1 h.
DEFAULT_SPACINGS = {100: (0.02, 0.01, 0.005), 1000: (1 / 70, 1 / 100, 1 / 140)}
#: batches for the standard error of a windowed mean (the method of batch means)
BATCHES = 10


def batch_standard_error(c: np.ndarray, batches: int = BATCHES) -> float:
    """Standard error of the mean of a correlated series by the method of batch means: the
    standard deviation of ``batches`` contiguous batch means over sqrt(batches)."""
    n = c.size // batches
    if n < 1:
        return float("nan")
    means = c[: n * batches].reshape(batches, n).mean(axis=1)
    return float(np.std(means, ddof=1) / np.sqrt(batches))


def coefficient_series(out: Path) -> tuple[np.ndarray, dict]:
    """(t, {"cx", "cy", "cm"}): the cylinder's coefficient histories of the run in ``out``."""
    run = open_run(out)
    ts = run.timeseries()
    # C_M = M / (0.5 rho0 U^2 L^2) with the body's own reference velocity and length, those of its C_x
    body = next(b for b in build_bodies(run.case) if b.name == "cylinder")
    q = 0.5 * body.reference_velocity**2 * body.reference_length**2
    return np.asarray(ts["t"]), {"cx": np.asarray(ts["cylinder_Cx"]), "cy": np.asarray(ts["cylinder_Cy"]),
                                 "cm": np.asarray(ts["cylinder_Mz"]) / q}


def sph_coefficients(out: Path) -> dict:
    t, series = coefficient_series(out)
    last = t >= 0.9 * t[-1]
    res = {}
    for k, series_k in series.items():
        c = series_k[last]
        res[k] = float(np.mean(c))
        # drift: the change of the windowed mean between the two halves of the window
        half = c.size // 2
        res[f"{k}_drift"] = float(np.mean(c[half:]) - np.mean(c[:half]))
        res[f"{k}_std"] = float(np.std(c))
        res[f"{k}_standard_error"] = batch_standard_error(c)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--re", type=int, default=100, choices=[100, 1000])
    ap.add_argument("--spacing", nargs=3, type=float, default=None,
                    help="coarse to fine (default: 1/50, 1/100, 1/200 at Re 100; 1/70, 1/100, 1/140 at Re 1000)")
    ap.add_argument("--cells", nargs=3, type=int, default=[128, 256, 512], help="LBM grids, coarse to fine")
    ap.add_argument("--end", type=float, default=None, help="end time (default: the case's)")
    ap.add_argument("--lbm-wall", choices=WALLS, default="staircase",
                    help="the LBM cylinder's wall: bounce-back on the cells inside it (the recorded "
                         "reference) or interpolated to the circle (lbm_reference.py)")
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    args = ap.parse_args()
    if args.spacing is None:
        args.spacing = list(DEFAULT_SPACINGS[args.re])
    case_file = ROOT / "cases" / f"cavity_cylinder_re{args.re}.toml"
    results_path = HERE / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    sph = []
    for dx in args.spacing:
        overrides = [f"numerics.spacing={dx!r}"] + ([f"time.end={args.end!r}"] if args.end else [])
        case = load_case(case_file, overrides)
        out = args.out / f"re{args.re}_dx{dx:g}"
        if run_or_reuse(case, out, label=f"SPH Re = {args.re}, dx = {dx:g}") != "reused":
            post_process(out)
        prov = open_run(out).provenance
        c = sph_coefficients(out)
        c.update(spacing=dx, particles=prov["particles"], steps=prov["steps"], wall_seconds=prov["wall_seconds"])
        sph.append(c)
        print(json.dumps(c), flush=True)
    t_end = args.end or load_case(case_file).time.end
    lbm = []
    for n in args.cells:
        r = cached_run_lbm(float(args.re), n, t_end, args.out, args.lbm_wall)
        lbm.append({k: v for k, v in r.items() if not k.endswith("history") and k != "t"})
        print(json.dumps(lbm[-1]), flush=True)
    entry = {"re": args.re, "sph": sph, "lbm": lbm, "lbm_wall": args.lbm_wall, "tolerance": TOLERANCE}
    for k in ("cx", "cy", "cm"):
        if not all(k in x for x in sph + lbm):
            continue
        s = grid_convergence([x[k] for x in sph], args.spacing)
        lb = grid_convergence([x[k] for x in lbm], [1.0 / n for n in args.cells])
        ref = lb["extrapolated"] if lb["extrapolated"] is not None else lbm[-1][k]
        entry[k] = {"sph": s, "lbm": lb, "reference": ref,
                    "finest_vs_reference": sph[-1][k] / ref - 1.0 if ref else None,
                    "extrapolated_vs_reference": (s["extrapolated"] / ref - 1.0) if s["extrapolated"] and ref else None}
    checked = CHECKED[args.re]
    entry["checked"] = checked
    c = entry[checked]
    entry["pass"] = c["finest_vs_reference"] is not None and abs(c["finest_vs_reference"]) <= TOLERANCE
    results[f"re{args.re}"] = entry
    results_path.write_text(json.dumps(results, indent=2) + "\n")
    (HERE / "results.md").write_text(results_table(results))
    (HERE / "figures").mkdir(exist_ok=True)
    finest = args.out / f"re{args.re}_dx{args.spacing[-1]:g}"
    for name in ("streamlines", "forces_cylinder"):
        src = finest / "figures" / f"{name}.png"
        if src.exists():
            shutil.copy(src, HERE / "figures" / f"re{args.re}_{name}.png")
    print(results_table(results))


def results_table(results: dict) -> str:
    lines = []
    for key, e in sorted(results.items()):
        def g(d, k, fmt="{:.4f}"):
            return fmt.format(d[k]) if d.get(k) is not None else "n/a"

        lines += [f"### Re = {e['re']}", "",
                  "Means over the last 10 % of the run; for SPH +- the standard error of that mean (batch means), "
                  "and the drift is the change of the mean between the window's two halves.", "",
                  "| solver | resolution | C_x | C_y | C_M | C_x drift | C_M drift | wall time (s) |",
                  "|---|---|---|---|---|---|---|---|"]
        for s in e["sph"]:
            def pm(k):
                digits = 5 if k == "cm" else 4
                se = s.get(f"{k}_standard_error")
                return g(s, k, f"{{:.{digits}f}}") + (f" +- {se:.{digits}f}" if se is not None else "")

            lines.append(f"| SPH-DFIB | dx = 1/{1 / s['spacing']:.1f} (D/dx = {0.2 / s['spacing']:.1f}), "
                         f"{s['particles']} particles | {pm('cx')} | {pm('cy')} | {pm('cm')} | "
                         f"{s['cx_drift']:+.4f} | {g(s, 'cm_drift', '{:+.5f}')} | {s['wall_seconds']:.0f} |")
        for lb in e["lbm"]:
            lines.append(f"| lbmpy {lb['method']} | {lb['cells']}^2 cells (D = {0.2 * lb['cells']:.0f} cells) | "
                         f"{g(lb, 'cx')} | {g(lb, 'cy')} | {g(lb, 'cm', '{:.5f}')} | {lb['cx_drift_last_10pct']:+.4f} | "
                         f"{g(lb, 'cm_drift_last_10pct', '{:+.5f}')} | {lb['wall_seconds']:.0f} |")
        lines += ["", "| coefficient | SPH order p | SPH extrapolated | SPH GCI (fine) | LBM order p | LBM extrapolated "
                  "(reference) | finest SPH vs reference | extrapolated SPH vs reference |", "|---|---|---|---|---|---|---|---|"]
        for k in ("cx", "cy", "cm"):
            if k not in e:
                continue
            c = e[k]

            def f(v, fmt="{:.4f}"):
                return "n/a" if v is None else fmt.format(v)

            dig = "{:.5f}" if k == "cm" else "{:.4f}"
            lines.append(f"| {k} | {f(c['sph']['p'], '{:.2f}')} ({c['sph']['convergence']}) | {f(c['sph']['extrapolated'], dig)} | "
                         f"{f(c['sph']['gci_fine'], '{:.1%}')} | {f(c['lbm']['p'], '{:.2f}')} ({c['lbm']['convergence']}) | "
                         f"{f(c['reference'], dig)} | {f(c['finest_vs_reference'], '{:+.1%}')} | "
                         f"{f(c['extrapolated_vs_reference'], '{:+.1%}')} |")
        name = {"cx": "C_x", "cy": "C_y", "cm": "C_M"}[e.get("checked", "cx")]
        lines += ["", f"{name} of the finest SPH run within {e['tolerance']:.0%} of the reference: "
                  f"{'yes' if e['pass'] else 'NO'}", ""]
    return "\n".join(lines) + "\n"



if __name__ == "__main__":
    main()

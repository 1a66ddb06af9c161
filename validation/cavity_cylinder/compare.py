"""Lid-driven cavity with a fixed cylinder: grid convergence of the SPH-DFIB force coefficients
and an independent lattice-Boltzmann reference (lbmpy) for the same geometry.

    python validation/cavity_cylinder/compare.py --re 100                     # about 35 min on 2 cores
    python validation/cavity_cylinder/compare.py --re 100 --spacing 0.04 0.02 0.01 --cells 64 128 256   # quicker

For each Re:

- SPH. `cases/cavity_cylinder_re<Re>.toml` runs at three spacings (ratio 2) into
  `validation/cavity_cylinder/runs/re<Re>_dx<dx>/`. A finished run is reused and an interrupted one
  resumed. C_x and C_y of the cylinder are averaged over the last 10 % of the run, and the drift over
  that window is recorded as evidence of the steady state. The observed order p, the Richardson
  extrapolation and the grid convergence index GCI_fine = 1.25 |e_21| / (r^p - 1) follow Celik et
  al. (2008), J. Fluids Eng. 130, 078001. An oscillating sequence (e_32 / e_21 < 0) is reported as
  such.
- Lattice Boltzmann (`lbm_reference.py`): lbmpy D2Q9 at three grids, extrapolated the same way.
- Agreement. The finest SPH value and the extrapolated SPH value against the extrapolated LBM
  value, within 5 %.

The numbers go to `results.json` and `results.md`, and the streamlines of the finest SPH run to
`figures/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from sphdfib import load_case, open_run
from sphdfib.post.convergence import grid_convergence
from sphdfib.post.report import post_process
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TOLERANCE = 0.05


def sph_coefficients(out: Path) -> dict:
    ts = open_run(out).timeseries()
    t = np.asarray(ts["t"])
    last = t >= 0.9 * t[-1]
    res = {}
    for k in ("Cx", "Cy"):
        c = np.asarray(ts[f"cylinder_{k}"])[last]
        res[k.lower()] = float(np.mean(c))
        # drift: the change of the windowed mean between the two halves of the window
        half = c.size // 2
        res[f"{k.lower()}_drift"] = float(np.mean(c[half:]) - np.mean(c[:half]))
        res[f"{k.lower()}_std"] = float(np.std(c))
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--re", type=int, default=100, choices=[100, 1000])
    ap.add_argument("--spacing", nargs=3, type=float, default=[0.02, 0.01, 0.005], help="coarse to fine")
    ap.add_argument("--cells", nargs=3, type=int, default=[128, 256, 512], help="LBM grids, coarse to fine")
    ap.add_argument("--end", type=float, default=None, help="end time (default: the case's)")
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    args = ap.parse_args()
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
    from lbm_reference import cached_run_lbm

    t_end = args.end or load_case(case_file).time.end
    lbm = []
    for n in args.cells:
        r = cached_run_lbm(float(args.re), n, t_end, args.out)
        lbm.append({k: v for k, v in r.items() if not k.endswith("history") and k != "t"})
        print(json.dumps(lbm[-1]), flush=True)
    entry = {"re": args.re, "sph": sph, "lbm": lbm, "tolerance": TOLERANCE}
    for k in ("cx", "cy"):
        s = grid_convergence([x[k] for x in sph], args.spacing)
        lb = grid_convergence([x[k] for x in lbm], [1.0 / n for n in args.cells])
        ref = lb["extrapolated"] if lb["extrapolated"] is not None else lbm[-1][k]
        entry[k] = {"sph": s, "lbm": lb, "reference": ref,
                    "finest_vs_reference": sph[-1][k] / ref - 1.0 if ref else None,
                    "extrapolated_vs_reference": (s["extrapolated"] / ref - 1.0) if s["extrapolated"] and ref else None}
    cx = entry["cx"]
    entry["pass"] = cx["finest_vs_reference"] is not None and abs(cx["finest_vs_reference"]) <= TOLERANCE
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
        lines += [f"### Re = {e['re']}", "",
                  "| solver | resolution | C_x (last 10 %) | C_y | C_x drift over the window | wall time (s) |",
                  "|---|---|---|---|---|---|"]
        for s in e["sph"]:
            lines.append(f"| SPH-DFIB | dx = 1/{round(1 / s['spacing'])} (D/dx = {0.2 / s['spacing']:.0f}), "
                         f"{s['particles']} particles | {s['cx']:.4f} | {s['cy']:.4f} | {s['cx_drift']:+.4f} | "
                         f"{s['wall_seconds']:.0f} |")
        for lb in e["lbm"]:
            lines.append(f"| lbmpy {lb['method']} | {lb['cells']}^2 cells (D = {0.2 * lb['cells']:.0f} cells) | "
                         f"{lb['cx']:.4f} | {lb['cy']:.4f} | {lb['cx_drift_last_10pct']:+.4f} | {lb['wall_seconds']:.0f} |")
        lines += ["", "| coefficient | SPH order p | SPH extrapolated | SPH GCI (fine) | LBM order p | LBM extrapolated "
                  "(reference) | finest SPH vs reference | extrapolated SPH vs reference |", "|---|---|---|---|---|---|---|---|"]
        for k in ("cx", "cy"):
            c = e[k]

            def f(v, fmt="{:.4f}"):
                return "n/a" if v is None else fmt.format(v)

            lines.append(f"| {k} | {f(c['sph']['p'], '{:.2f}')} ({c['sph']['convergence']}) | {f(c['sph']['extrapolated'])} | "
                         f"{f(c['sph']['gci_fine'], '{:.1%}')} | {f(c['lbm']['p'], '{:.2f}')} ({c['lbm']['convergence']}) | "
                         f"{f(c['reference'])} | {f(c['finest_vs_reference'], '{:+.1%}')} | "
                         f"{f(c['extrapolated_vs_reference'], '{:+.1%}')} |")
        lines += ["", f"C_x within {e['tolerance']:.0%} of the reference: {'yes' if e['pass'] else 'NO'}", ""]
    return "\n".join(lines) + "\n"



if __name__ == "__main__":
    main()

"""Is the Re = 1000 gap the reference's staircase? lbmpy with the cylinder's no-slip wall
interpolated to the circle, against the staircase reference and the finest SPH run.

    python validation/cavity_cylinder/wall_check.py     # about 1.5 h (lbmpy, single-threaded) from an empty runs/, which it reuses

The recorded lbmpy reference puts the cylinder's wall on a staircase of cells (half-way
bounce-back, first order in the wall position). `lbm_reference.py --wall bouzidi` interpolates
each link's bounce-back to where it crosses the circle (Bouzidi, Firdaouss & Lallemand 2001),
second order, with the same lattice, collision operator and lid. If the staircase biased the
flow next to the cylinder, the two walls would disagree there. For both walls at 128^2, 256^2 and
512^2, at t = 50:

- the moment C_M over t = 45-50 (Re = 1000) and C_x over t = 18-20 (Re = 100), with their
  extrapolation (Celik et al. 2008);
- the mean swirl <u_theta> on circles about the cylinder centre at r = 1.35 R to 3.5 R
  (`diagnose.py`), Re = 1000;

and, where the run is on disk (`compare.py`), the SPH run at dx = 1/200 beside them. Written to
`wall_check.json`, `wall_check.md` and `figures/wall_check.png` (C_M against resolution, with
the SPH moments of `results.json`; the swirl's difference from the staircase at 512^2).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from compare import CHECKED, sph_coefficients
from diagnose import RADII, lbm_swirl, sph_swirl
from lbm_reference import WALL_LABELS, WALLS, cached_lbm_field, cached_run_lbm

from sphdfib import load_case, open_run
from sphdfib.post.convergence import grid_convergence

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=HERE / "runs")
    ap.add_argument("--cells", nargs=3, type=int, default=[128, 256, 512], help="LBM grids, coarse to fine")
    ap.add_argument("--sph", type=Path, default=None,
                    help="the SPH run at Re = 1000 to set beside them (default: runs/re1000_dx0.005, if there)")
    args = ap.parse_args()
    report: dict = {"cells": args.cells, "radii_over_R": RADII, "lbm": {}, "convergence": {}}
    for re_int, checked in CHECKED.items():
        re = float(re_int)
        end = load_case(ROOT / "cases" / f"cavity_cylinder_re{re_int}.toml").time.end
        for wall in WALLS:
            rows = []
            for n in args.cells:
                r = cached_run_lbm(re, n, end, args.runs, wall)
                row = {"cells": n, "cx": r["cx"], "cy": r["cy"], "cm": r["cm"]}
                if re == 1000.0:
                    row["swirl"] = lbm_swirl(cached_lbm_field(re, n, end, args.runs, wall=wall))
                rows.append(row)
                print(json.dumps({"re": re, "wall": wall, **row}), flush=True)
            key = f"re{re:g}_{wall}"
            report["lbm"][key] = rows
            report["convergence"][key] = grid_convergence([x[checked] for x in rows], [1.0 / n for n in args.cells])
    sph_dir = args.sph or args.runs / "re1000_dx0.005"
    if (sph_dir / "particles.vtkhdf").exists():
        t, swirl = sph_swirl(sph_dir)
        report["sph"] = {"run": sph_dir.name, "spacing": open_run(sph_dir).case.numerics.spacing, "t": t,
                         "swirl": swirl, "cm": sph_coefficients(sph_dir)["cm"]}
    (HERE / "wall_check.json").write_text(json.dumps(report, indent=2) + "\n")
    (HERE / "wall_check.md").write_text(markdown(report))
    figure(report, HERE / "figures" / "wall_check.png")
    print(markdown(report))


def figure(rep: dict, path: Path) -> None:
    """C_M at Re = 1000 against cells (LBM) or particles (SPH) per diameter, with the two LBM
    extrapolations; and the swirl's difference from the staircase at the finest grid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"staircase": ("tab:blue", "s"), "bouzidi": ("tab:orange", "o")}
    for wall, (colour, marker) in styles.items():
        rows = rep["lbm"][f"re1000_{wall}"]
        a.plot([0.2 * x["cells"] for x in rows], [-x["cm"] for x in rows], marker=marker, color=colour,
               label=f"lbmpy, {WALL_LABELS[wall]} wall")
        ext = rep["convergence"][f"re1000_{wall}"]["extrapolated"]
        if ext is not None:
            a.axhline(-ext, color=colour, lw=0.8, ls="--")
    # SPH moments by particle spacings per diameter: the ladder of results.json, and this report's run
    sph = {}
    results = HERE / "results.json"
    if results.exists():
        sph = {round(0.2 / s["spacing"], 6): s["cm"] for s in json.loads(results.read_text()).get("re1000", {}).get("sph", [])}
    if "sph" in rep:
        sph[round(0.2 / rep["sph"]["spacing"], 6)] = rep["sph"]["cm"]
    if sph:
        a.plot(sorted(sph), [-sph[d] for d in sorted(sph)], marker="^", color="tab:green", label="SPH-DFIB")
    ref = rep["convergence"]["re1000_staircase"]["extrapolated"]
    a.fill_between([0, 110], -0.95 * ref, -1.05 * ref, color="0.85", label="reference +- 5 %")
    a.set_xlim(0, 110)
    a.set_xlabel("cells or particle spacings per diameter")
    a.set_ylabel("-C_M (t = 45-50)")
    a.set_title("Cavity cylinder, Re = 1000: moment")
    a.legend(fontsize=8, loc="lower right")
    radii = rep["radii_over_R"]
    stair = rep["lbm"]["re1000_staircase"][-1]["swirl"]
    for name, rows, colour in ((f"lbmpy, {WALL_LABELS['bouzidi']} wall", rep["lbm"]["re1000_bouzidi"], "tab:orange"),
                               (f"lbmpy, {WALL_LABELS['staircase']} wall", rep["lbm"]["re1000_staircase"][:-1], "tab:blue")):
        for x, ls in zip(rows[::-1], ("-", "--", ":")):
            b.plot(radii, [100 * (s / r - 1) for s, r in zip(x["swirl"], stair)], ls=ls, color=colour,
                   label=f"{name}, {x['cells']}^2")
    if "sph" in rep:
        b.plot(radii, [100 * (s / r - 1) for s, r in zip(rep["sph"]["swirl"], stair)], marker="^", color="tab:green",
               label=f"SPH-DFIB, D/dx = {0.2 / rep['sph']['spacing']:.0f}")
    b.axhline(0.0, color="k", lw=0.5)
    b.set_xlabel("r / R")
    b.set_ylabel(f"swirl difference from the staircase at {rep['cells'][-1]}^2 (%)")
    b.set_title("Mean swirl on circles about the cylinder, t = 50")
    b.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def markdown(rep: dict) -> str:
    cells = rep["cells"]
    lines = ["# The LBM reference with a staircase and with an interpolated cylinder wall", "",
             "Re = 100, C_x over the last 10 % of t = 20; Re = 1000, C_M over the last 10 % of t = 50:", "",
             "| Re | wall | " + " | ".join(f"{n}^2" for n in cells) + " | order | extrapolated | GCI fine |",
             "|---|---|" + "---|" * len(cells) + "---|---|---|"]
    for key, rows in rep["lbm"].items():
        re, wall = key.split("_", 1)
        k = CHECKED[int(re[2:])]
        g = rep["convergence"][key]
        values = " | ".join(f"{x[k]:.6g}" for x in rows)
        if g["p"] is None:
            lines.append(f"| {re[2:]} | {WALL_LABELS[wall]} | {values} | {g['convergence']} | | |")
        else:
            lines.append(f"| {re[2:]} | {WALL_LABELS[wall]} | {values} | {g['p']:.2f} | {g['extrapolated']:.6g} "
                         f"| {g['gci_fine']:.2%} |")
    ref = rep["lbm"]["re1000_staircase"][-1]["swirl"]
    lines += ["", f"Re = 1000: mean swirl <u_theta>/U at t = 50 on circles about the cylinder centre, and its "
              f"difference from the staircase at {cells[-1]}^2:", "",
              "| solver | " + " | ".join(f"r = {r:g} R" for r in rep["radii_over_R"]) + " | C_M |",
              "|---|" + "---|" * len(rep["radii_over_R"]) + "---|"]
    rows = [(f"lbmpy {WALL_LABELS[wall]}, {x['cells']}^2", x["swirl"], x["cm"])
            for wall in WALLS for x in rep["lbm"][f"re1000_{wall}"]]
    if "sph" in rep:
        rows.append((f"SPH-DFIB, dx = 1/{1 / rep['sph']['spacing']:.0f}", rep["sph"]["swirl"], rep["sph"]["cm"]))
    for name, sw, cm in rows:
        lines.append(f"| {name} | " + " | ".join(f"{s:.4f} ({s / r - 1:+.1%})" for s, r in zip(sw, ref))
                     + f" | {cm:.6f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()

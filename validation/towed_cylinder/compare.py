"""Cylinder towed at constant speed through fluid at rest, Re = 40, against the literature.

    # the resolution ladder, towed 29.5 D in a 44 D x 24 D tank: about 1.5 h on 2 cores
    python validation/towed_cylinder/compare.py --resolution 10 12.5 15 --set time.end=30 \\
        --set domain.length=44 --set "bodies.cylinder.centre=[6.0, 12.0]" --set output.particles_every=2.5
    # the case as shipped at D/dx = 10, towed 44.5 D in 64 D x 24 D: about 32 min
    python validation/towed_cylinder/compare.py --resolution 10 --set output.particles_every=2.5 \\
        --out validation/towed_cylinder/runs/long --record validation/towed_cylinder/long_tow.json

Each D/dx runs `cases/towed_cylinder_re40.toml` with `--set numerics.spacing=1/(D/dx)` (and the
further `--set` overrides, recorded with the result) into `validation/towed_cylinder/runs/d<D/dx>/`
(a finished run is reused, an interrupted one resumed), is post-processed by `sphdfib post` and
compared with the steady Re = 40 wake of an unbounded domain (post/wake.py):

- the drag coefficient, mean of -F_x/(0.5 rho0 U^2 D) over the last 20 % of the record, against
  C_d = 1.50-1.58 (Dennis & Chang 1970, Fornberg 1980, Ye et al. 1999, Taira & Colonius 2007):
  within 5 % of the middle of that range, 1.54;
- the recirculation length L/D behind the body, the mean over the snapshots in the drag's window
  (one snapshot's L/D carries the particle noise, about +-0.05 at D/dx = 10), against L/D = 2.13-2.35
  (Coutanceau & Bouard 1977, Fornberg 1980, Taira & Colonius 2007): within 10 % of 2.24.

The tank has walls all round with blockage D/H = 4.2 %; the literature values are unbounded, and a
blockage of 4 % raises C_d by a few per cent, so the comparison states it. The wake length is also
measured at every snapshot, to show whether the bubble has stopped growing, and C_d is also
averaged over a window common to all the runs (``--common-window``, default t = 24-30), so that
runs of different lengths compare at the same tow distance.

The numbers go to `results.json` and `results.md`, and the figures to `figures/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from sphdfib import load_case, open_run
from sphdfib.post.convergence import grid_convergence
from sphdfib.post.plots import _figure, _save, lowpass
from sphdfib.post.report import post_process
from sphdfib.post.wake import RE40_DRAG, RE40_WAKE_LENGTH
from sphdfib.sweep import run_or_reuse, run_status

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASE = ROOT / "cases" / "towed_cylinder_re40.toml"

#: tolerances of the comparison, relative to the middle of the literature range
TOLERANCE = {"cd": 0.05, "wake_length": 0.10}
REFERENCE = {"cd": float(np.mean(RE40_DRAG)), "wake_length": float(np.mean(RE40_WAKE_LENGTH))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolution", nargs="+", type=float, default=[10.0], help="D/dx values")
    ap.add_argument("--set", action="append", default=[], dest="overrides", metavar="KEY=VALUE",
                    help="further case overrides (recorded with the result)")
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    ap.add_argument("--record", type=Path, default=HERE / "results.json",
                    help="results file (JSON; the Markdown table goes beside it, and the figures to figures/ "
                         "under its stem when it is not results.json)")
    ap.add_argument("--common-window", nargs=2, type=float, default=[24.0, 30.0], metavar=("T0", "T1"),
                    help="times over which C_d of every run is also averaged")
    args = ap.parse_args()
    results_path = args.record
    prefix = "" if results_path.stem == "results" else f"{results_path.stem}_"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    for res in sorted(args.resolution):
        overrides = [f"numerics.spacing={1.0 / res!r}"] + args.overrides
        case = load_case(CASE, overrides)
        out = args.out / f"d{res:g}"
        run_or_reuse(case, out, label=f"D/dx = {res:g}")
        results[f"d{res:g}"] = evaluate(out, res, args.overrides, tuple(args.common_window))
        results.pop("convergence", None)
        if len(resolutions := sorted(float(k[1:]) for k in results if k.startswith("d"))) >= 3:
            results["convergence"] = convergence(results, resolutions[-3:])
        print(json.dumps({k: v for k, v in results[f"d{res:g}"].items() if k != "wake_length_history"}), flush=True)
        results_path.write_text(json.dumps(results, indent=2) + "\n")
        results_path.with_suffix(".md").write_text(results_table(results))
    runs = {float(k[1:]): args.out / k for k in results if k.startswith("d") and (args.out / k / "summary.json").exists()}
    if runs:
        (HERE / "figures").mkdir(exist_ok=True)
        plot_histories(runs, results, HERE / "figures" / f"{prefix}towed_drag_and_wake.png")
        finest = max(runs)
        src = runs[finest] / "figures" / "wake_cylinder.png"
        if src.exists():
            shutil.copy(src, HERE / "figures" / f"{prefix}d{finest:g}_wake_cylinder.png")


def evaluate(out: Path, res: float, overrides: list[str], common_window: tuple[float, float]) -> dict:
    """Post-process one run and compare its drag and recirculation length with the literature."""
    summary = post_process(out)
    data = open_run(out)
    prov, case = data.provenance, data.case
    wake = summary["details"]["bodies"]["cylinder"]["wake"]
    ts = data.timeseries()
    t = np.asarray(ts["t"])
    in_window = (t >= common_window[0]) & (t <= common_window[1])
    covered = t.size and t[0] <= common_window[0] and t[-1] >= common_window[1]
    cd_common = float(np.mean(-np.asarray(ts["cylinder_Cx"])[in_window])) if covered else float("nan")
    entry = {
        "d_over_dx": float(res), "h_over_dx": case.numerics.h_over_dx, "overrides": overrides,
        "tank": [case.domain.length, case.domain.height], "end_time": case.time.end,
        "body_viscous_velocity": case.numerics.body_viscous_velocity,
        "particles": prov["particles"], "steps": prov["steps"], "wall_seconds": prov["wall_seconds"],
        "threads": prov.get("threads"), "commit": prov.get("git_commit"), "status": run_status(out),
        "blockage": wake["blockage"], "cd_window": wake.get("window"), "cd_drift": wake.get("cd_drift"),
        "cl": wake.get("cl"), "wake_time": wake.get("wake_time"),
        "wake_length_range": wake.get("wake_length_range"), "wake_length_snapshots": wake.get("wake_length_snapshots"),
        "cd_common_window": {"window": list(common_window), "value": cd_common},
        "wake_length_history": wake.get("wake_length_history"),
    }
    ok = True
    for key, value in (("cd", wake.get("cd")), ("wake_length", wake.get("wake_length"))):
        value = float("nan") if value is None else float(value)
        err = value / REFERENCE[key] - 1.0
        lo, hi = RE40_DRAG if key == "cd" else RE40_WAKE_LENGTH
        entry[key] = {"value": value, "error": err, "in_literature_range": bool(lo <= value <= hi),
                      "pass": bool(abs(err) <= TOLERANCE[key])}
        ok &= entry[key]["pass"]
    entry["pass"] = bool(ok)
    return entry


def convergence(results: dict, resolutions: list[float]) -> dict:
    """Observed order, extrapolation and GCI (post/convergence.py) of the three given D/dx, for C_d
    over the common window (all runs cover it) and for L/D."""
    runs = [results[f"d{r:g}"] for r in resolutions]
    spacings = [1.0 / r for r in resolutions]
    out = {"d_over_dx": resolutions,
           "cd_common_window": grid_convergence([r["cd_common_window"]["value"] for r in runs], spacings),
           "wake_length": grid_convergence([r["wake_length"]["value"] for r in runs], spacings)}
    for key in ("cd_common_window", "wake_length"):
        ext = out[key]["extrapolated"]
        ref = REFERENCE["cd" if key.startswith("cd") else "wake_length"]
        out[key]["extrapolated_vs_reference"] = None if ext is None else ext / ref - 1.0
    return out


def results_table(results: dict) -> str:
    """Markdown table: one line per resolution."""
    lines = ["| D/dx | tank | t_end | particles | steps | wall time (s) | C_d (1.54 +-5 %) | C_d drift | "
             "C_d over the common window | L/D (2.24 +-10 %) | pass |", "|---" * 11 + "|"]
    runs = {k: v for k, v in results.items() if k.startswith("d")}
    for r in sorted(runs.values(), key=lambda r: r["d_over_dx"]):
        cd, wl = r["cd"], r["wake_length"]
        lines.append(
            f"| {r['d_over_dx']:g} | {r['tank'][0]:g} x {r['tank'][1]:g} | {r['end_time']:g} | {r['particles']} | "
            f"{r['steps']} | {r['wall_seconds']:.0f} | {cd['value']:.4f} ({100 * cd['error']:+.1f} %) | "
            f"{r['cd_drift']:+.4f} | {r['cd_common_window']['value']:.4f} (t = {r['cd_common_window']['window'][0]:g}-"
            f"{r['cd_common_window']['window'][1]:g}) | {wl['value']:.3f} ({100 * wl['error']:+.1f} %; "
            f"{r['wake_length_snapshots']} snapshots, {r['wake_length_range'][0]:.3f}-{r['wake_length_range'][1]:.3f}) | "
            f"{'yes' if r['pass'] else 'NO'} |")
    lines += ["", f"C_d literature {RE40_DRAG[0]:.2f}-{RE40_DRAG[1]:.2f}, L/D literature {RE40_WAKE_LENGTH[0]:.2f}-"
              f"{RE40_WAKE_LENGTH[1]} (unbounded); blockage D/H of the tank "
              f"{100 * next(iter(runs.values()))['blockage']:.1f} %. C_d drift: mean of the second half of "
              "the averaging window minus that of the first."]
    if "convergence" in results:
        conv = results["convergence"]
        lines += ["", f"Grid convergence over D/dx = {', '.join(f'{d:g}' for d in conv['d_over_dx'])} (Celik et al. 2008):", "",
                  "| quantity | values | convergence | observed order | extrapolated | vs literature middle (%) | GCI fine (%) |",
                  "|---|---|---|---|---|---|---|"]
        for key, label in (("cd_common_window", "C_d, common window"), ("wake_length", "L/D")):
            g = conv[key]

            def num(v, fmt):
                return "-" if v is None else format(v, fmt)

            lines.append(f"| {label} | {', '.join(f'{v:.4f}' for v in g['values'])} | {g['convergence']} | "
                         f"{num(g['p'], '.2f')} | {num(g['extrapolated'], '.4f')} | "
                         f"{num(None if g['extrapolated_vs_reference'] is None else 100 * g['extrapolated_vs_reference'], '+.1f')} | "
                         f"{num(None if g['gci_fine'] is None else 100 * g['gci_fine'], '.2f')} |")
    for r in sorted(runs.values(), key=lambda r: r["d_over_dx"]):
        hist = r.get("wake_length_history") or {}
        if hist:
            lines += ["", f"L/D against time at D/dx = {r['d_over_dx']:g}: " + ", ".join(
                f"{t:g}: {v:.3f}" for t, v in zip(hist["t"], hist["L_over_D"]))]
    return "\n".join(lines) + "\n"


def plot_histories(runs: dict[float, Path], results: dict, path: Path) -> Path:
    """C_d(t) (low-passed at f D/U = 0.5, raw underneath) and L/D(t) of every resolution, over the
    literature bands."""
    fig = _figure(10.0, 4.0)
    ax1, ax2 = fig.subplots(1, 2)
    for i, (res, out) in enumerate(sorted(runs.items())):
        ts = open_run(out).timeseries()
        t, cd = np.asarray(ts["t"]), -np.asarray(ts["cylinder_Cx"])
        colour = f"C{i}"
        smooth = lowpass(t, cd, 0.5)
        ax1.plot(t, cd, lw=0.4, alpha=0.3, color=colour)
        ax1.plot(t, cd if smooth is None else smooth, lw=1.4, color=colour, label=f"D/dx = {res:g}")
        hist = results[f"d{res:g}"].get("wake_length_history") or {}
        if hist:
            ax2.plot(hist["t"], hist["L_over_D"], "o-", color=colour, ms=3, label=f"D/dx = {res:g}")
    ax1.axhspan(*RE40_DRAG, color="0.8", label=f"literature {RE40_DRAG[0]:.2f}-{RE40_DRAG[1]:.2f}")
    ax2.axhspan(*RE40_WAKE_LENGTH, color="0.8", label=f"literature {RE40_WAKE_LENGTH[0]}-{RE40_WAKE_LENGTH[1]}")
    ax1.set_ylim(0.0, 4.0)
    ax1.set_xlabel("t U / D")
    ax1.set_ylabel(r"$C_d$ = -F_x / (0.5 rho0 U^2 D)")
    ax1.set_title("drag coefficient (low-pass f D/U = 0.5, zero-phase; raw underneath)", fontsize=9)
    ax2.set_xlabel("t U / D")
    ax2.set_ylabel("recirculation length L / D")
    ax2.set_title("recirculation length behind the cylinder", fontsize=9)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Cylinder towed at Re = 40 (tank with walls, blockage 4.2 %)", fontsize=10)
    return _save(fig, path)


if __name__ == "__main__":
    main()

"""Lid-driven cavity against Ghia, Ghia & Shin (1982): runs, compares, records.

    python validation/cavity/compare.py                       # Re 100 and 1000 at dx = 1/50, 1/100
    python validation/cavity/compare.py --re 1000 --spacing 0.005 --end 40

Each (Re, dx) runs `cases/cavity_re<Re>.toml` with `--set numerics.spacing=dx` into
`validation/cavity/runs/re<Re>_dx<dx>/` (a finished run is reused, an interrupted one resumed),
is post-processed by `sphdfib post` (RMS over Ghia's interior table points), and the numbers go
to `results.json` and the figures of the finest run per Re to `figures/`. Reference data are read
from `--data-dir` (default ../shared/data beside the checkout, else the copy shipped in sphdfib).
A run that goes unstable (Re = 1000 at dx = 1/50 does) is recorded as a failure with the solver's
diagnosis, and the other runs go on; it is reused as it is: remove its directory to retry.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from sphdfib import load_case, open_run
from sphdfib.post.cavity import ghia_errors
from sphdfib.post.report import post_process
from sphdfib.simulation import SimulationDiverged
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--re", nargs="+", type=int, default=[100, 1000])
    ap.add_argument("--spacing", nargs="+", type=float, default=[0.02, 0.01])
    ap.add_argument("--end", type=float, default=None, help="end time (default: the case's)")
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    ap.add_argument("--data-dir", type=Path, default=ROOT.parent / "shared" / "data")
    args = ap.parse_args()
    results_path = HERE / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    data_dir = args.data_dir if args.data_dir.is_dir() else None
    for re in args.re:
        for dx in sorted(args.spacing, reverse=True):
            overrides = [f"numerics.spacing={dx!r}"] + ([f"time.end={args.end!r}"] if args.end else [])
            case = load_case(ROOT / "cases" / f"cavity_re{re}.toml", overrides)
            out = args.out / f"re{re}_dx{dx:g}"
            try:
                run_or_reuse(case, out, label=f"Re = {re}, dx = {dx:g}")
            except SimulationDiverged as exc:
                print(f"Re = {re}, dx = {dx:g}: the run went unstable ({exc.diagnosis})", flush=True)
            prov = open_run(out).provenance
            if prov["status"] == "diverged":
                results[f"re{re}_dx{dx:g}"] = {
                    "re": re, "spacing": dx, "h_over_dx": case.numerics.h_over_dx, "t_end": case.time.end,
                    "particles": prov["particles"], "steps": prov["steps"], "wall_seconds": prov["wall_seconds"],
                    "status": "diverged", "t_stopped": prov.get("t"), "error": prov.get("error"), "pass": False,
                }
                print(json.dumps(results[f"re{re}_dx{dx:g}"]), flush=True)
                results_path.write_text(json.dumps(results, indent=2) + "\n")
                (HERE / "results.md").write_text(results_table(results))
                continue
            summary = post_process(out, data_dir=data_dir)
            v = summary["validation"]
            results[f"re{re}_dx{dx:g}"] = {
                "re": re, "spacing": dx, "h_over_dx": case.numerics.h_over_dx, "t_end": case.time.end,
                "particles": prov["particles"], "steps": prov["steps"], "wall_seconds": prov["wall_seconds"],
                "u_rms": v["u_rms"]["value"], "v_rms": v["v_rms"]["value"],
                "u_max_error": summary["details"]["ghia1982"]["u_max_error"],
                "v_max_error": summary["details"]["ghia1982"]["v_max_error"],
                "ke_change_last_10pct": summary["details"]["ghia1982"].get("kinetic_energy_change_last_10pct"),
                "primary_vortex": summary["details"]["ghia1982"].get("primary_vortex"),
                "rms_late_snapshots": late_rms(out, re, data_dir),
                "tolerance": v["u_rms"]["tolerance"], "pass": bool(v["u_rms"]["pass"] and v["v_rms"]["pass"]),
            }
            print(json.dumps(results[f"re{re}_dx{dx:g}"]), flush=True)
            results_path.write_text(json.dumps(results, indent=2) + "\n")
            (HERE / "results.md").write_text(results_table(results))
        # the figures shown are those of the finest resolution recorded so far for this Re
        done = [r["spacing"] for r in results.values() if r["re"] == re and "u_rms" in r
                and (args.out / f"re{re}_dx{r['spacing']:g}" / "summary.json").exists()]
        if not done:
            continue
        finest = args.out / f"re{re}_dx{min(done):g}"
        (HERE / "figures").mkdir(exist_ok=True)
        for name in ("cavity_centrelines", "streamlines"):
            src = finest / "figures" / f"{name}.png"
            if src.exists():
                shutil.copy(src, HERE / "figures" / f"re{re}_{name}.png")


def late_rms(run_dir: Path, re: int, data_dir, fraction: float = 0.4) -> dict:
    """u and v RMS against Ghia at each snapshot of the last ``fraction`` of the run (the recorded
    RMS is the final snapshot's): their range shows how steady the comparison is."""
    run = open_run(run_dir)
    times = np.asarray(run.snapshot_times(), dtype=float)
    out = {"t": [], "u_rms": [], "v_rms": []}
    for i in np.flatnonzero(times >= (1.0 - fraction) * times[-1]):
        t, pts, data = run.snapshot(int(i))
        err = ghia_errors(np.asarray(pts), np.asarray(data["velocity"])[:, :2], data["mass"], data["density"],
                          data["kind"], run.case.h, re, data_dir)
        out["t"].append(float(t))
        out["u_rms"].append(err["u_rms"])
        out["v_rms"].append(err["v_rms"])
    return out


def results_table(results: dict) -> str:
    """Markdown table of the recorded runs, by Re and then from coarse to fine."""
    lines = ["| Re | dx | particles | steps | wall time (s) | u RMS | v RMS | u max err | v max err | "
             "KE change, last 10 % of t | u, v RMS at the snapshots of the last 40 % of t | "
             "primary vortex (x, y), psi: against Ghia | tolerance | pass |", "|---" * 14 + "|"]
    for r in sorted(results.values(), key=lambda r: (r["re"], -r["spacing"])):
        if r.get("status") == "diverged":
            lines.append(
                f"| {r['re']} | 1/{round(1 / r['spacing'])} | {r['particles']} | {r['steps']} | {r['wall_seconds']:.0f} | "
                f"went unstable at t = {r['t_stopped']:.3g}: {r['error'].replace('|', '&#124;')} | | | | | | | | NO |")
            continue
        ke = r.get("ke_change_last_10pct")
        lines.append(
            f"| {r['re']} | 1/{round(1 / r['spacing'])} | {r['particles']} | {r['steps']} | {r['wall_seconds']:.0f} | "
            f"{r['u_rms']:.4f} | {r['v_rms']:.4f} | {r['u_max_error']:.4f} | {r['v_max_error']:.4f} | "
            f"{'n/a' if ke is None else f'{100 * ke:.2f} %'} | {_late(r.get('rms_late_snapshots'))} | "
            f"{_vortex(r.get('primary_vortex'))} | "
            f"{r['tolerance']} | {'yes' if r['pass'] else 'NO'} |")
    return "\n".join(lines) + "\n"


def _late(late: dict | None) -> str:
    if not late or not late["t"]:
        return "n/a"
    return (f"{min(late['u_rms']):.4f}-{max(late['u_rms']):.4f}, {min(late['v_rms']):.4f}-{max(late['v_rms']):.4f} "
            f"(t = {late['t'][0]:g}-{late['t'][-1]:g}, {len(late['t'])} snapshots)")


def _vortex(v: dict | None) -> str:
    """The primary vortex against Ghia's Table III, for the table (n/a for a run recorded before)."""
    if not v:
        return "n/a"
    return (f"({v['x']:.4f}, {v['y']:.4f}), {v['psi']:.4f}: {v['distance']:.4f} from ({v['ghia_x']}, {v['ghia_y']}), "
            f"psi {100 * v['psi_error']:+.1f} %")



if __name__ == "__main__":
    main()

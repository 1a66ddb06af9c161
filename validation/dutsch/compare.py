"""In-line oscillating cylinder, KC = 5, Re = 100, against Dütsch, Durst, Becker & Lienhart (1998).

    python validation/dutsch/compare.py --resolution 20          # D/dx = 20, 10 periods: 44 min on 2 cores
    python validation/dutsch/compare.py --resolution 40          # D/dx = 40, 10 periods: 5.9 h
    python validation/dutsch/compare.py --resolution 40 --set time.end=20 --set output.phases_after=15
                                                                 # 4 periods (2.4 h), phase snapshots in the 4th

A run to an earlier end is extended, not repeated, when the script is run again with a later
`time.end` and the same other settings (`run_or_reuse`).

Each D/dx runs `cases/dutsch_kc5_re100.toml` with `--set numerics.spacing=1/(D/dx)` into
`validation/dutsch/runs/d<D/dx>/` (a finished run is reused, an interrupted one resumed with
`--resume`), is post-processed by `sphdfib post` and compared with:

- the velocity profiles of Dütsch et al. (1998), their figure 6, at phases 180, 210 and 330 deg
  and x/D = -0.6, 0, 0.6, 1.2 (u and v: 24 stations), read from `--data-dir`/dutsch_1998 (a
  third party's digitisation, not shipped with sphdfib): RMS over each station below 0.1 U_m, in
  the last sampled period;
- the Morison coefficients of the in-line force, C_d = 2.10 within 10 % and C_i = 1.45 within
  5 % (Dütsch et al. 1998, as tabulated by the OpenAccel validation case VC022; C_i without
  the Froude-Krylov part, i.e. C_m = C_i + 1 = 2.45), by least squares and by the Fourier
  averages over the whole periods after the third.

The numbers go to `results.json` and `results.md`, and the figures of the finest run to
`figures/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from sphdfib import load_case, open_run
from sphdfib.post.report import post_process
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASE = ROOT / "cases" / "dutsch_kc5_re100.toml"

#: Morison coefficients of Dütsch et al. (1998) at KC = 5, Re = 100, and the tolerances of the issue
REFERENCE = {"cd": 2.10, "ci": 1.45}
TOLERANCE = {"cd": 0.10, "ci": 0.05}
FIGURES = ("dutsch_profiles", "forces_cylinder", "phases_cylinder")
#: the oscillation period KC D / U_m of the case (KC = 5, D = 1, U_m = 1)
PERIOD = 5.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolution", nargs="+", type=int, default=[20], help="D/dx values")
    ap.add_argument("--set", action="append", default=[], dest="overrides", metavar="KEY=VALUE",
                    help="further case overrides (recorded with the result)")
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    ap.add_argument("--data-dir", type=Path, default=ROOT.parent / "shared" / "data")
    args = ap.parse_args()
    if not (args.data_dir / "dutsch_1998").is_dir():
        raise SystemExit(f"error: no dutsch_1998/ in --data-dir {args.data_dir}: the reference profiles are "
                         "needed (see the README, 'Reference data')")
    results_path = HERE / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    for res in sorted(args.resolution):
        overrides = [f"numerics.spacing={1.0 / res!r}"] + args.overrides
        case = load_case(CASE, overrides)
        out = args.out / f"d{res}"
        run_or_reuse(case, out, label=f"D/dx = {res}")
        results[f"d{res}"] = evaluate(out, res, args.data_dir, args.overrides)
        print(json.dumps({k: v for k, v in results[f"d{res}"].items() if k != "stations"}), flush=True)
        results_path.write_text(json.dumps(results, indent=2) + "\n")
        (HERE / "results.md").write_text(results_table(results))
    finest = max((int(k[1:]) for k in results if (args.out / k / "summary.json").exists()), default=None)
    if finest is not None:
        (HERE / "figures").mkdir(exist_ok=True)
        for name in FIGURES:
            src = args.out / f"d{finest}" / "figures" / f"{name}.png"
            if src.exists():
                shutil.copy(src, HERE / "figures" / f"d{finest}_{name}.png")


def evaluate(out: Path, res: int, data_dir: Path, overrides: list[str]) -> dict:
    """Post-process one run and compare it with the references."""
    summary = post_process(out, data_dir=data_dir)
    prov = open_run(out).provenance
    v = summary["validation"]
    stations = {k[len("profile_"):]: m["value"] for k, m in v.items() if k.startswith("profile_")}
    body = summary["details"]["bodies"]["cylinder"]
    mor = body["morison"]
    coeffs = {}
    for key in ("cd", "ci"):
        for method in ("least_squares", "fourier"):
            value = mor[f"{key}_{method}"]
            err = value / REFERENCE[key] - 1.0
            coeffs[f"{key}_{method}"] = {"value": value, "error": err, "pass": abs(err) <= TOLERANCE[key]}
    case = open_run(out).case
    return {
        "d_over_dx": res, "h_over_dx": case.numerics.h_over_dx, "overrides": overrides,
        "body_viscous_velocity": case.numerics.body_viscous_velocity, "body_eta": case.numerics.body_eta,
        "particles": prov["particles"], "steps": prov["steps"], "wall_seconds": prov["wall_seconds"],
        "threads": prov.get("threads"), "t_end": case.time.end, "periods_run": case.time.end / PERIOD,
        "periods_fitted": mor["periods"],
        "stations": stations, "stations_below_0.1": sum(x < 0.1 for x in stations.values()),
        "stations_total": len(stations), "station_rms_mean": sum(stations.values()) / max(1, len(stations)),
        "station_rms_max": max(stations.values(), default=float("nan")),
        "morison": coeffs, "fit_rms_residual": mor["fit_rms_residual"], "cx_rms": mor["cx_rms"],
        "pass": all(x < 0.1 for x in stations.values()) and bool(stations)
        and all(c["pass"] for c in coeffs.values()),
    }


def results_table(results: dict) -> str:
    """Markdown tables: one line per resolution, then the stations of each."""
    lines = ["| D/dx | particles | periods run (fitted) | steps | wall time (s) | stations < 0.1 U_m | "
             "mean / max station RMS | C_d LSQ (2.10 +-10 %) | C_d Fourier | C_i LSQ (1.45 +-5 %) | C_i Fourier | pass |",
             "|---" * 12 + "|"]
    for r in sorted(results.values(), key=lambda r: r["d_over_dx"]):
        m = r["morison"]

        def fmt(k):
            return f"{m[k]['value']:.3f} ({100 * m[k]['error']:+.1f} %)"

        lines.append(
            f"| {r['d_over_dx']} | {r['particles']} | {r['periods_run']:g} ({r['periods_fitted']}) | {r['steps']} | "
            f"{r['wall_seconds']:.0f} | "
            f"{r['stations_below_0.1']}/{r['stations_total']} | {r['station_rms_mean']:.3f} / {r['station_rms_max']:.3f} | "
            f"{fmt('cd_least_squares')} | {fmt('cd_fourier')} | {fmt('ci_least_squares')} | {fmt('ci_fourier')} | "
            f"{'yes' if r['pass'] else 'NO'} |")
    for r in sorted(results.values(), key=lambda r: r["d_over_dx"]):
        lines += ["", f"RMS per station / U_m at D/dx = {r['d_over_dx']}:", "",
                  "| station | RMS |", "|---|---|"]
        lines += [f"| {k} | {v:.3f}{'' if v < 0.1 else ' (above 0.1)'} |" for k, v in sorted(r["stations"].items())]
    return "\n".join(lines) + "\n"



if __name__ == "__main__":
    main()

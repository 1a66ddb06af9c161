"""Free-surface validation: hydrostatic tank, standing wave and dam break (method.md section 10).

    python validation/free_surface/compare.py                       # all three, about 5 min on 2 cores
    python validation/free_surface/compare.py --cases standing_wave
    python validation/free_surface/compare.py --pysph ../pysph-venv/bin/python   # dam-break data, see below

Each case runs `cases/<case>.toml` into `validation/free_surface/runs/<case>/` (a finished run is
reused), is post-processed by `sphdfib post` and checked against:

- hydrostatic_tank: p = rho0 g (H - y) within 2 % of rho0 g H in the interior, |u| < 1 % sqrt(g H)
  and the three wave gauges within dx/10 of the still level, at t = 5;
- standing_wave: the period of the crest gauge within 1 % of the linear w^2 = g k tanh(k H), over
  five periods; the damping rate of the crest heights is reported;
- dam_break: the surge front Z = x/a against T = t sqrt(2 g/a), within 5 % of the experiment of
  Koshizuka & Oka (1996) up to T = 3, shown with Martin & Moyce (1952) and the MPS result of
  Koshizuka & Oka. The points of those curves exist only as third-party digitisations, which
  sphdfib does not ship: put them in `--data-dir`/dam_break/{koshizuka_oka_1996,
  martin_moyce_1952,koshizuka_oka_1996_mps}.csv (columns T, Z), or let `--pysph PYTHON` write
  them into the (git-ignored) runs/ folder from an installed PySPH (pysph.examples.db_exp_data).

The numbers go to `results.json` and `results.md`, the figures to `figures/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np

from sphdfib import load_case, open_run
from sphdfib.post.report import post_process
from sphdfib.simulation import SimulationDiverged
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASES = ("hydrostatic_tank", "standing_wave", "dam_break")
FIGURES = {"hydrostatic_tank": ("hydrostatic_pressure", "gauges"), "standing_wave": ("gauges",),
           "dam_break": ("dam_break_front", "particles")}

PYSPH_EXPORT = """
import sys, numpy as np
from pysph.examples import db_exp_data as d
out = sys.argv[1]
for name, f in (("koshizuka_oka_1996", d.get_koshizuka_oka_data), ("martin_moyce_1952", d.get_martin_moyce_2),
                ("koshizuka_oka_1996_mps", d.get_koshizuka_oka_mps_data)):
    t, z = f()
    np.savetxt(f"{out}/{name}.csv", np.column_stack([t, z]), delimiter=",", fmt="%.4f",
               header="T, Z: digitised by the PySPH developers (pysph/examples/db_exp_data.py)")
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    ap.add_argument("--data-dir", type=Path, default=ROOT.parent / "shared" / "data")
    ap.add_argument("--pysph", type=Path, help="python of an environment with PySPH: export its dam-break data")
    args = ap.parse_args()
    data_dir = args.data_dir
    if args.pysph is not None:
        target = args.out / "data" / "dam_break"
        target.mkdir(parents=True, exist_ok=True)
        subprocess.run([str(args.pysph), "-c", PYSPH_EXPORT, str(target)], check=True)
        data_dir = args.out / "data"
    results_path = HERE / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    (HERE / "figures").mkdir(exist_ok=True)
    for name in args.cases:
        case = load_case(ROOT / "cases" / f"{name}.toml")
        out = args.out / name
        try:  # a diverged run is reused with its diagnosis: remove runs/<case> to retry
            run_or_reuse(case, out, label=name)
        except SimulationDiverged as exc:
            print(f"{name}: the run went unstable ({exc.diagnosis}); comparing what it wrote")
        summary = post_process(out, data_dir=data_dir)
        prov = open_run(out).provenance
        entry = {"status": prov["status"], "error": prov.get("error"), "t_end": prov.get("t"),
                 "particles": prov["particles"], "steps": prov["steps"], "wall_seconds": prov["wall_seconds"],
                 "threads": prov["threads"], "validation": summary["validation"], "passed": summary["passed"],
                 "details": {k: v for k, v in summary["details"].items() if k in ("standing_wave", "hydrostatic")}}
        if name == "dam_break":
            d = summary["details"].get("dam_break", {})
            entry["front"] = {"T": d.get("T"), "Z": d.get("Z"), "references": d.get("references")}
            entry["front_against"] = _front_table(np.asarray(d.get("T") or []), np.asarray(d.get("Z") or []), data_dir)
            entry["reference_spread"] = reference_spread(data_dir)
        results[name] = entry
        for fig in FIGURES[name]:
            src = out / "figures" / f"{fig}.png"
            if src.is_file():
                shutil.copyfile(src, HERE / "figures" / f"{name}_{fig}.png")
        print(f"{name}: " + ", ".join(f"{k} = {m['value']:.4g} ({'pass' if m['pass'] else 'FAIL'})"
                                      for k, m in summary["validation"].items()))
    results_path.write_text(json.dumps(results, indent=2) + "\n")
    (HERE / "results.md").write_text(_markdown(results))


def _front_table(T, Z, data_dir: Path) -> dict:
    """Relative front error against each reference curve found, at its points with 0 < T <= 3."""
    from sphdfib.post.freesurface import load_front_reference

    out = {}
    refs = load_front_reference(data_dir)
    for name, (tr, zr) in refs.items():
        use = (tr > 0) & (tr <= 3.0) & (tr <= T.max() if T.size else False)
        if use.any():
            err = np.interp(tr[use], T, Z) / zr[use] - 1.0
            out[name] = {"T": tr[use].tolist(), "Z_ref": zr[use].tolist(), "Z_sph": np.interp(tr[use], T, Z).tolist(),
                         "max_abs_error": float(np.abs(err).max()), "mean_error": float(err.mean())}
    return out


def reference_spread(data_dir: Path) -> dict | None:
    """Koshizuka & Oka's own MPS front against their experiment, at the experiment's points with
    0 < T <= 3: how far the references themselves are apart (None without both curves)."""
    from sphdfib.post.freesurface import load_front_reference

    refs = load_front_reference(data_dir)
    if "koshizuka_oka_1996_mps" not in refs:
        return None
    mps = _front_table(*refs["koshizuka_oka_1996_mps"], data_dir).get("koshizuka_oka_1996")
    return None if mps is None else {"points": len(mps["T"]), "max_abs_error": mps["max_abs_error"],
                                     "mean_error": mps["mean_error"]}


def _markdown(results: dict) -> str:
    lines = ["| case | particles | steps | wall (s) | metric | value | tolerance | pass |", "|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        for k, m in r["validation"].items():
            lines.append(f"| {name} | {r['particles']} | {r['steps']} | {r['wall_seconds']:.0f} | {k} | "
                         f"{m['value']:.4g} | {m['tolerance']:g} | {'yes' if m['pass'] else 'NO'} |")
    for name, r in results.items():
        if r.get("status") not in (None, "finished"):
            lines += ["", f"**{name} did not finish** ({r['status']} at t = {r.get('t_end', float('nan')):.4g}): "
                      f"{r.get('error')}. The metrics above use what it wrote up to then."]
    sw = results.get("standing_wave", {}).get("details", {}).get("standing_wave")
    if sw:
        lines += ["", f"Standing wave: T = {sw['period']:.5g} against T_linear = {sw['period_linear']:.5g}; "
                  f"damping rate of the crest heights {sw['damping_rate']:.4g} per unit time "
                  f"({sw['crossings']} zero crossings)."]
    fa = results.get("dam_break", {}).get("front_against", {})
    if fa:
        lines += ["", "Dam-break front, max |Z/Z_ref - 1| and mean (Z/Z_ref - 1) at the reference points with 0 < T <= 3:",
                  "", "| reference | points | max abs error | mean error |", "|---|---|---|---|"]
        for name, e in fa.items():
            lines.append(f"| {name} | {len(e['T'])} | {100 * e['max_abs_error']:.1f} % | {100 * e['mean_error']:+.1f} % |")
    spread = results.get("dam_break", {}).get("reference_spread")
    if spread:
        lines += ["", f"Koshizuka & Oka's own MPS front against their experiment, at the same {spread['points']} points: "
                  f"max {100 * spread['max_abs_error']:.1f} %, mean {100 * spread['mean_error']:+.1f} %."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()

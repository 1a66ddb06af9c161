"""Side-by-side throughput of sphdfib and PySPH on the Taylor-Green vortex (same machine, same run).

PySPH lives in its own environment (it pins its own Cython and compiles its kernels at run time):

    python3.11 -m venv ../pysph-venv && ../pysph-venv/bin/pip install pysph     # PySPH 1.0b2
    python benchmarks/compare_pysph.py --pysph ../pysph-venv/bin/pysph

For each lattice size the script runs, alternately and ``--repeat`` times each,

- PySPH:   ``pysph run taylor_green --scheme wcsph --delta-sph --kernel WendlandQuintic --hdx 1.5
  --nx N --max-steps S --disable-output --openmp`` with OMP_NUM_THREADS threads;
- sphdfib: ``cases/taylor_green.toml`` with spacing 1/N, h/dx = 1.5, S steps, in a fresh process
  with NUMBA_NUM_THREADS threads,

and prints particle-steps per second of each (best of the repeats: the least disturbed run) and
their ratio. ``--set KEY=VALUE`` changes sphdfib's case: ``--set numerics.shifting=0`` runs it
without the delta+-SPH particle shifting that is on by default and that PySPH's wcsph scheme does
not have (sphdfib keeps its other extra terms: the renormalised velocity gradient and the
viscous truncation correction). Both count the N^2 fluid particles only: PySPH's periodic ghosts are overhead of its
method, as sphdfib's minimum-image search is of ours. PySPH's time is its own "Run took"
(integration only, after its kernel compilation); sphdfib's excludes the first step (the numba
cache load). Both codes run in double precision on the CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SPHDFIB_RUN = textwrap.dedent("""
    import json, sys, time
    from sphdfib.case import load_case
    from sphdfib.simulation import Simulation
    nx, steps, hdx = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    case = load_case(sys.argv[4], [f"numerics.spacing={1.0 / nx!r}", f"numerics.h_over_dx={hdx}",
                                   "time.end=1000.0", *sys.argv[5:]])
    sim = Simulation(case)
    sim.advance()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    wall = time.perf_counter() - t0
    print(json.dumps({"particles": sim.ps.n, "wall": wall}))
""")


def run_sphdfib(nx: int, steps: int, hdx: float, threads: int, sets: tuple[str, ...] = ()) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", SPHDFIB_RUN, str(nx), str(steps), str(hdx),
                          str(ROOT / "cases" / "taylor_green.toml"), *sets],
                         env=env, capture_output=True, text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return {"particles": r["particles"], "wall": r["wall"], "rate": r["particles"] * steps / r["wall"]}


def run_pysph(pysph: str, nx: int, steps: int, hdx: float, threads: int) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [pysph, "run", "taylor_green", "--scheme", "wcsph", "--delta-sph", "--kernel", "WendlandQuintic",
               "--hdx", str(hdx), "--nx", str(nx), "--max-steps", str(steps), "--disable-output",
               "--openmp", "-d", str(Path(tmp) / "out")]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tmp)
        if out.returncode != 0:
            raise RuntimeError(f"PySPH failed ({' '.join(cmd)}):\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
        text = out.stdout + out.stderr
    wall = float(re.search(r"Run took:\s*([0-9.eE+-]+)", text).group(1))
    total = int(re.search(r"fluid:\s*(\d+)", text).group(1))  # real particles plus periodic ghosts
    return {"particles": nx * nx, "with_ghosts": total, "wall": wall, "rate": nx * nx * steps / wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pysph", default=os.environ.get("PYSPH", shutil.which("pysph") or "pysph"),
                    help="the pysph executable of its own environment (default: $PYSPH or pysph on PATH)")
    ap.add_argument("--nx", nargs="+", type=int, default=[100, 316], help="particles per side")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--hdx", type=float, default=1.5)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="a change to sphdfib's Taylor-Green case, as for `sphdfib run --set` (repeatable)")
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    if shutil.which(args.pysph) is None and not Path(args.pysph).is_file():
        sys.exit(f"error: PySPH executable {args.pysph!r} not found; install it in its own venv "
                 "(see this script's docstring) and pass --pysph PATH")
    if os.sep in args.pysph:  # PySPH runs in a scratch folder: a relative path must not be read from there
        args.pysph = str(Path(args.pysph).resolve())
    rows = []
    print(f"# Taylor-Green, h/dx = {args.hdx}, {args.steps} steps, {args.threads} threads, best of {args.repeat}"
          + (f"; sphdfib with {' '.join(args.sets)}" if args.sets else ""))
    for nx in args.nx:
        runs = {"sphdfib": [], "pysph": []}
        for _ in range(args.repeat):  # alternate, so a slow spell of the machine hits both
            runs["sphdfib"].append(run_sphdfib(nx, args.steps, args.hdx, args.threads, tuple(args.sets)))
            runs["pysph"].append(run_pysph(args.pysph, nx, args.steps, args.hdx, args.threads))
        best = {k: max(v, key=lambda r: r["rate"]) for k, v in runs.items()}
        row = {"nx": nx, "particles": nx * nx, "steps": args.steps, "threads": args.threads, "sphdfib_set": args.sets,
               "sphdfib_rate": best["sphdfib"]["rate"], "pysph_rate": best["pysph"]["rate"],
               "pysph_with_ghosts": best["pysph"]["with_ghosts"],
               "ratio": best["sphdfib"]["rate"] / best["pysph"]["rate"],
               "all": runs}
        rows.append(row)
        print(f"N = {nx * nx:>7d}  sphdfib {row['sphdfib_rate']:.3e}  PySPH {row['pysph_rate']:.3e} "
              f"particle-steps/s  ratio {row['ratio']:.1f}x", flush=True)
    print("\n| particles | sphdfib (particle-steps/s) | PySPH wcsph + delta-SPH | ratio |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['particles']} | {r['sphdfib_rate']:.3g} | {r['pysph_rate']:.3g} | {r['ratio']:.1f}x |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()

"""Cold-start cost: seconds from an empty numba cache to the first step, per compiled function.

Each case runs twice in fresh processes that share a new, empty NUMBA_CACHE_DIR: the first
compiles everything the first step needs (a cold start, as after an install), the second loads it
from the cache (every later run). Import, case building and the first step are timed apart, and
numba's compile events (``numba.core.event``, "numba:compile") give the seconds spent compiling each
function, exclusive of the functions it compiles in turn. Usage:

    python benchmarks/compile_profile.py                       # Taylor-Green and the quick start
    python benchmarks/compile_profile.py --case cases/dutsch_kc5_re100.toml --top 25

Compilation is single-threaded: run it on an otherwise idle machine for wall-clock figures
(the CPU seconds are printed too, and are much less sensitive to a busy machine).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CASES = [ROOT / "cases" / "taylor_green.toml", ROOT / "cases" / "quickstart.toml"]

CHILD = r"""
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
from numba.core import event
from sphdfib.compilation import CompileTimer  # importing sphdfib compiles nothing
timer = CompileTimer()
event.register("numba:compile", timer.listener())
from sphdfib import load_case
from sphdfib.compilation import precompile
from sphdfib.simulation import Simulation
parallel = sys.argv[1] == "1"
case = load_case(sys.argv[2], sys.argv[3:])
t1, c1 = time.perf_counter(), time.process_time()
report = precompile(case) if parallel else {"processes": 0, "kernels": 0}
tp, cp = time.perf_counter(), time.process_time()
sim = Simulation(case, precompile=False)  # precompiled above, or not at all (--serial)
t2, c2 = time.perf_counter(), time.process_time()
sim.advance()
t3, c3 = time.perf_counter(), time.process_time()
print(json.dumps({"import": [t1 - t0, c1 - c0], "precompile": [tp - t1, cp - c1], "build": [t2 - tp, c2 - cp],
                  "first_step": [t3 - t2, c3 - c2], "particles": sim.ps.n,
                  "functions": {k.split(":")[1]: v for k, v in timer.seconds.items()},
                  "processes": report["processes"], "kernels_ahead": report["kernels"]}))
"""


def profile(case: Path, overrides: list[str], cache_dir: str, parallel: bool) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", CHILD, "1" if parallel else "0", str(case), *overrides], env=env,
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", type=Path, action="append", help="case files (default: Taylor-Green, quick start)")
    ap.add_argument("--set", action="append", default=None, dest="overrides", metavar="KEY=VALUE",
                    help="case overrides (default: numerics.spacing=0.05, a small case)")
    ap.add_argument("--top", type=int, default=12, help="functions to list")
    ap.add_argument("--serial", action="store_true", help="without compilation.precompile (as before it existed)")
    ap.add_argument("--compare", action="store_true", help="both ways, one after the other")
    args = ap.parse_args()
    overrides = ["numerics.spacing=0.05"] if args.overrides is None else args.overrides
    for case in args.case or DEFAULT_CASES:
        for parallel in ((False, True) if args.compare else (not args.serial,)):
            with tempfile.TemporaryDirectory(prefix="sphdfib-numba-") as cache:
                cold = profile(case, overrides, cache, parallel)
                warm = profile(case, overrides, cache, parallel)
            how = (f"precompile over {cold['processes']} processes ({cold['kernels_ahead']} kernels ahead)"
                   if parallel else "compiled at first call, one process")
            print(f"\n{case.name} ({cold['particles']} particles), {how}; seconds wall (CPU of this process),"
                  " import including the case file:")
            for label, r in (("cold", cold), ("cached", warm)):
                phases = ("import", "precompile", "build", "first_step")
                total = [sum(r[k][i] for k in phases) for i in (0, 1)]
                print(f"  {label:7s} " + "  ".join(f"{k.replace('_', ' ')} {r[k][0]:.2f} ({r[k][1]:.2f})" for k in phases)
                      + f"  total {total[0]:.2f} ({total[1]:.2f})")
            funcs = sorted(cold["functions"].items(), key=lambda kv: -kv[1])
            print(f"  compile in this process, exclusive seconds: {sum(cold['functions'].values()):.2f} "
                  f"in {len(funcs)} functions")
            for name, sec in funcs[: args.top]:
                print(f"    {sec:6.2f}  {name}")

if __name__ == "__main__":
    main()

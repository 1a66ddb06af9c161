"""What the immersed body costs, and how long the Dütsch case takes, at the Dütsch resolution.

Runs ``cases/dutsch_kc5_re100.toml`` (16 D x 16 D closed tank, D/dx = 40 by default) three ways for
the same number of steps and compares the time per particle-step:

- without the cylinder (the same tank of fluid at rest, walls only): the bare step;
- with the cylinder, ``numerics.body_viscous_velocity = "forced"``;
- with the cylinder, ``"extrapolated"`` (the wall pass also runs over the body's particles).

The body's share is the rise of the time per particle-step over the bare step: placing the forced
particles, their solid velocity, the virtual force and the load sums. The estimated time of the
whole case (10 periods) is its step count times the measured time per step, without output (the
particle snapshots every T/8 and the time series add a few per cent). Usage:

    python benchmarks/body_cost.py                            # D/dx = 40: about 2 minutes
    python benchmarks/body_cost.py --set numerics.spacing=0.05 --steps 200   # D/dx = 20
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numba

from sphdfib.case import apply_overrides, parse_case, read_toml
from sphdfib.scheme import PHASES
from sphdfib.simulation import Simulation

CASE = Path(__file__).resolve().parents[1] / "cases" / "dutsch_kc5_re100.toml"


def timed(data: dict, steps: int) -> dict:
    case = parse_case(data, str(CASE))
    sim = Simulation(case)
    sim.advance()  # cache load and first touch
    sim.scheme.timer.enabled = True
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.advance()
    wall = time.perf_counter() - t0
    return {"particles": sim.ps.n, "per_step": wall / steps, "ns_per_particle_step": 1e9 * wall / (steps * sim.ps.n),
            "shares": {k: v / wall for k, v in sim.scheme.timer.seconds.items()}, "n_steps": case.n_steps,
            "dt": case.dt}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--set", action="append", default=[], dest="overrides", metavar="KEY=VALUE")
    args = ap.parse_args()
    base = apply_overrides(read_toml(CASE), args.overrides)
    bare = {k: v for k, v in base.items() if k not in ("bodies", "probes")}
    # the snapshots at phases need the harmonic body, which the bare tank has not
    bare["output"] = {k: v for k, v in base.get("output", {}).items() if k not in ("particles_at_phases", "phases_after")}
    variants = {
        "no body": bare,
        "body, forced": apply_overrides(base, ["numerics.body_viscous_velocity=forced"]),
        "body, extrapolated": apply_overrides(base, ["numerics.body_viscous_velocity=extrapolated"]),
    }
    print(f"# {CASE.name} {' '.join(args.overrides)}: {args.steps} steps, {numba.get_num_threads()} numba threads")
    results = {}
    for name, data in variants.items():
        r = results[name] = timed(data, args.steps)
        share = "  ".join(f"{k} {100 * r['shares'][k]:.0f}%" for k in PHASES)
        print(f"{name:>20}: {r['particles']} particles, {r['ns_per_particle_step']:.0f} ns per particle-step, "
              f"{r['per_step']:.3f} s per step\n{'':>22}{share}", flush=True)
    ref = results["no body"]["ns_per_particle_step"]
    n_steps = results["body, forced"]["n_steps"]  # the bare tank has no body speed in its dt
    print(f"\n| variant | particles | ns per particle-step | cost over the bare step | {n_steps} steps (h) |")
    print("|---|---|---|---|---|")
    for name, r in results.items():
        hours = r["per_step"] * n_steps / 3600
        print(f"| {name} | {r['particles']} | {r['ns_per_particle_step']:.0f} | "
              f"{100 * (r['ns_per_particle_step'] / ref - 1):+.1f} % | {hours:.2f} |")
    r = results["body, forced"]
    print(f"\nwhole case: {r['n_steps']} steps of dt = {r['dt']:.4g}")


if __name__ == "__main__":
    main()

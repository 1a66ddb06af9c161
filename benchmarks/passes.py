"""Time of each pair pass alone, in ns per particle, on the Taylor-Green vortex.

The pair passes are 90 % of the step (throughput.py prints the shares); this times each of them
on its own, from the state after three steps, as the best of ``--repeat`` blocks of 10 calls, so
that a change to one pass can be measured without the rest of the step around it. Compare two
versions of the code by running this script from each (for example the older one from a
``git worktree`` with ``PYTHONPATH=<worktree>/src``), alternately, in fresh processes: the same
code varies by up to 10 % from one process to the next (where its code and buffers land).

    python benchmarks/passes.py                                  # 316^2 particles, h/dx = 1.5
    python benchmarks/passes.py --n-side 316 --hdx 2 --set numerics.shifting=0
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from sphdfib.case import load_case
from sphdfib.physics.rates import continuity_pass, momentum_pass
from sphdfib.physics.renormalise import renormalisation_pass
from sphdfib.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]


def pass_calls(sim: Simulation) -> dict:
    """The three pair passes of ``sim``'s step as argument-free calls, with the arguments the
    scheme gives them (scheme.py)."""
    s, ps, g = sim.scheme, sim.ps, sim.scheme.grid

    def pass1():
        renormalisation_pass(
            ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.vol, ps.cell_start, ps.occupied, ps.n_occupied,
            ps.trims, ps.candidates, g.ncx, g.ncy, g.period_x, g.period_y, s.inv_h, s.alpha, s.c_corr,
            s.renormalise_density, s.shift_coef, s.inv_w_dx, ps.kind, ps.surface, ps.surface_next,
            ps.grad_rho_x, ps.grad_rho_y, ps.visc_corr_x, ps.visc_corr_y, ps.shift_x, ps.shift_y)

    def pass2():
        momentum_pass(
            ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.mass, ps.vol, ps.pterm, ps.grad_rho_x, ps.grad_rho_y,
            ps.visc_corr_x, ps.visc_corr_y, ps.cell_start, ps.occupied, ps.n_occupied, ps.trims, ps.candidates,
            g.ncx, g.ncy, g.period_x, g.period_y, s.inv_h, s.alpha, s.delta_h_c0, s.hydro_coef[0],
            s.hydro_coef[1], s.nu, s.accel[0], s.accel[1], ps.kind, not s.adami_walls,
            ps.density_rate, ps.ax, ps.ay)

    def pass3():
        continuity_pass(
            ps.x, ps.y, ps.u, ps.v, ps.mass, ps.cell_start, ps.occupied, ps.n_occupied, ps.trims, ps.candidates,
            g.ncx, g.ncy, g.period_x, g.period_y, s.inv_h, s.alpha, ps.density_rate, ps.density_rate)

    return {"pass1": pass1, "pass2": pass2, "pass3": pass3}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-side", type=int, default=316, help="particles per side of the periodic square")
    ap.add_argument("--hdx", type=float, default=1.5, help="h/dx")
    ap.add_argument("--repeat", type=int, default=5, help="blocks of 10 calls; the best is kept")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="a change to the Taylor-Green case, as for `sphdfib run --set` (repeatable)")
    args = ap.parse_args()
    case = load_case(ROOT / "cases" / "taylor_green.toml",
                     [f"numerics.spacing={1.0 / args.n_side!r}", f"numerics.h_over_dx={args.hdx}",
                      "time.end=1000.0", *args.sets])
    sim = Simulation(case)
    for _ in range(3):
        sim.advance()
    out = []
    for name, call in pass_calls(sim).items():
        call()
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for _ in range(10):
                call()
            best = min(best, (time.perf_counter() - t0) / 10)
        out.append(f"{name} {best / sim.ps.n * 1e9:6.1f}")
    print(f"N = {sim.ps.n}  h/dx = {args.hdx}  ns per particle:  " + "  ".join(out)
          + (f"  ({' '.join(args.sets)})" if args.sets else ""))


if __name__ == "__main__":
    main()

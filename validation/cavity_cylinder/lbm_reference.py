"""Independent reference: the lid-driven cavity with a fixed cylinder by lattice Boltzmann (lbmpy).

lbmpy (pip install lbmpy; Bauer et al. 2021, Comput. Math. Appl. 81, 492) generates and compiles
the LBM kernels. The geometry is that of `cases/cavity_cylinder_re*.toml`:

- an N x N cell cavity whose top wall moves at u_lat (lattice units);
- the other three walls are no-slip;
- a cylinder of diameter 0.2 N at the centre, by bounce-back, with the force from momentum
  exchange;
- Re = u_lat N / nu_lat.

D2Q9: the single-relaxation-time operator at Re = 100; the cumulant operator at Re = 1000, where
tau would be too close to 1/2 for SRT. The coefficients are C = F / (0.5 rho u_lat^2 D), sampled
every 1 % of the run and averaged over its last 10 %. The no-slip surface of a bounce-back
cylinder is a staircase, so the value converges at first order in 1/N; the compare script runs
three N and extrapolates.

    python validation/cavity_cylinder/lbm_reference.py --re 100 --cells 128 256
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

DIAMETER = 0.2  # of the cavity side


def _moment_about(step, boundary, centre: float) -> float:
    """Moment about (centre, centre) of the momentum-exchange force on ``boundary``.

    The same link sums as lbmpy's own ``force_on_boundary`` for a no-slip boundary (twice the
    outgoing population along each boundary link), each link's force applied at the midpoint of
    its link. Call it right after ``force_on_boundary``, which runs the boundary kernel first."""
    from lbmpy.advanced_streaming.utility import AccessPdfValues, Timestep

    bh = step.boundary_handling
    dh = bh._data_handling
    ghost = dh.ghost_layers_of_field(bh.flag_interface.flag_field_name)
    stencil = np.array(bh._lb_method.stencil)
    moment = 0.0
    for b in dh.iterate(ghost_layers=ghost):
        links = b[bh._index_array_name].boundary_object_to_index_list.get(boundary)
        if links is None:
            continue
        acc = AccessPdfValues(bh._lb_method.stencil, streaming_pattern=bh._streaming_pattern,
                              timestep=Timestep.BOTH, streaming_dir="out")
        force = stencil[links["dir"]] * (2.0 * acc.collect_from_index_list(b[bh._field_name], links))[:, None]
        # cell midpoints are at index - ghost + 1/2 (as the mask callback sees them)
        rx = links["x"] - ghost + 0.5 + 0.5 * stencil[links["dir"], 0] - centre
        ry = links["y"] - ghost + 0.5 + 0.5 * stencil[links["dir"], 1] - centre
        moment += float(np.sum(rx * force[:, 1] - ry * force[:, 0]))
    return moment


def cavity_with_cylinder(re: float, cells: int, u_lat: float = 0.05):
    """The lbmpy time step of the cavity with its bounce-back cylinder, the cylinder boundary
    object, and the centre (in cells); with the relaxation rate and method used."""
    from lbmpy import LBMConfig, Method, Stencil
    from lbmpy.boundaries import NoSlip
    from lbmpy.scenarios import create_lid_driven_cavity

    nu = u_lat * cells / re
    omega = 1.0 / (3.0 * nu + 0.5)
    method = Method.SRT if re <= 200 else Method.CUMULANT
    # the cumulant operator exists only in its compressible form (lbmpy 2 refuses the default
    # incompressible one); SRT keeps the incompressible equilibrium of the Re = 100 results
    cfg = LBMConfig(stencil=Stencil.D2Q9, method=method, relaxation_rate=omega,
                    compressible=method == Method.CUMULANT)
    step = create_lid_driven_cavity(domain_size=(cells, cells), lbm_config=cfg, lid_velocity=u_lat)
    cylinder = NoSlip("cylinder")
    r, c = 0.5 * DIAMETER * cells, 0.5 * cells
    step.boundary_handling.set_boundary(cylinder, mask_callback=lambda x, y: (x - c) ** 2 + (y - c) ** 2 < r * r)
    return step, cylinder, c, omega, method


def run_lbm(re: float, cells: int, t_end: float, u_lat: float = 0.05) -> dict:
    """Steady force and moment coefficients on the cylinder; ``t_end`` in units of L/U (cavity
    side, lid speed). C = F / (0.5 rho u^2 D), C_M = M / (0.5 rho u^2 D^2), M about the centre,
    counter-clockwise positive."""
    step, cylinder, c, omega, method = cavity_with_cylinder(re, cells, u_lat)
    n_steps = int(round(t_end * cells / u_lat))
    chunk = max(1, n_steps // 100)
    scale = 0.5 * u_lat**2 * DIAMETER * cells
    scale_moment = scale * DIAMETER * cells
    t, cx, cy, cm = [], [], [], []
    t0 = time.perf_counter()
    done = 0
    while done < n_steps:
        n = min(chunk, n_steps - done)
        step.run(n)
        done += n
        f = step.boundary_handling.force_on_boundary(cylinder)
        t.append(done * u_lat / cells)
        cx.append(float(f[0]) / scale)
        cy.append(float(f[1]) / scale)
        cm.append(_moment_about(step, cylinder, c) / scale_moment)
        if not np.isfinite(cx[-1]):
            raise FloatingPointError(f"lbmpy run diverged at t = {t[-1]:.3g} (Re {re}, N {cells})")
    last = slice(int(0.9 * len(t)), None)
    return {"re": re, "cells": cells, "u_lat": u_lat, "omega": omega, "method": method.name,
            "steps": done, "t_end": t[-1], "wall_seconds": time.perf_counter() - t0,
            "cx": float(np.mean(cx[last])), "cy": float(np.mean(cy[last])), "cm": float(np.mean(cm[last])),
            "cx_drift_last_10pct": float(cx[-1] - cx[last][0]), "cm_drift_last_10pct": float(cm[-1] - cm[last][0]),
            "t": t, "cx_history": cx, "cy_history": cy, "cm_history": cm}


def cached_run_lbm(re: float, cells: int, t_end: float, cache_dir: Path) -> dict:
    """``run_lbm`` with its result kept as JSON in ``cache_dir`` (written whole, then renamed),
    so that a rerun of the comparison, or a reference computed in a separate process beside the
    SPH runs, is reused rather than recomputed."""
    path = Path(cache_dir) / f"lbm_re{re:g}_n{cells}_t{t_end:g}.json"
    if path.exists():
        return json.loads(path.read_text())
    r = run_lbm(re, cells, t_end)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(r))
    os.replace(tmp, path)
    return r


def cached_lbm_field(re: float, cells: int, t_end: float, cache_dir: Path, u_lat: float = 0.05) -> dict:
    """The velocity field at ``t_end`` in units of the lid speed, on the cell centres
    ((i + 1/2)/N, (j + 1/2)/N), indexed [x, y]: arrays ``u``, ``v`` (zero inside the cylinder),
    kept as ``lbm_field_re<Re>_n<N>_t<t>.npz`` in ``cache_dir`` and reused."""
    path = Path(cache_dir) / f"lbm_field_re{re:g}_n{cells}_t{t_end:g}.npz"
    if not path.exists():
        step, _, _, _, _ = cavity_with_cylinder(re, cells, u_lat)
        step.run(int(round(t_end * cells / u_lat)))
        vel = np.array(step.velocity[:, :, :]) / u_lat
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + ".tmp.npz")
        np.savez(tmp, u=vel[..., 0], v=vel[..., 1])
        os.replace(tmp, path)
    with np.load(path) as d:
        return {"u": d["u"], "v": d["v"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--re", type=float, default=100.0)
    ap.add_argument("--cells", nargs="+", type=int, default=[128, 256, 512])
    ap.add_argument("--end", type=float, default=None, help="t_end in L/U (default 20 at Re 100, 50 at Re 1000)")
    ap.add_argument("--cache", type=Path, default=None,
                    help="keep each result as JSON in this folder and reuse it (compare.py uses runs/)")
    args = ap.parse_args()
    end = args.end or (20.0 if args.re <= 200 else 50.0)
    for n in args.cells:
        r = cached_run_lbm(args.re, n, end, args.cache) if args.cache else run_lbm(args.re, n, end)
        print(json.dumps({k: v for k, v in r.items() if not k.endswith("history") and k != "t"}), flush=True)


if __name__ == "__main__":
    main()

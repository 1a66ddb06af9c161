"""Independent reference: the lid-driven cavity with a fixed cylinder by lattice Boltzmann (lbmpy).

lbmpy (pip install lbmpy; Bauer et al. 2021, Comput. Math. Appl. 81, 492) generates and compiles
the LBM kernels. The geometry is that of `cases/cavity_cylinder_re*.toml`:

- an N x N cell cavity whose top wall moves at u_lat (lattice units);
- the other three walls are no-slip;
- a cylinder of diameter 0.2 N at the centre, with the force from momentum exchange;
- Re = u_lat N / nu_lat.

D2Q9: the single-relaxation-time operator at Re = 100; the cumulant operator at Re = 1000, where
tau would be too close to 1/2 for SRT. The coefficients are C = F / (0.5 rho u_lat^2 D), sampled
every 1 % of the run and averaged over its last 10 %.

Two treatments of the cylinder's wall (``--wall``):

- ``staircase``: lbmpy's ``NoSlip``, half-way bounce-back on the cells whose centres lie inside
  the circle. The no-slip surface is a staircase, first order in the wall position; the compare
  script runs three N and extrapolates.
- ``bouzidi``: lbmpy's ``NoSlipLinearBouzidi`` (Bouzidi, Firdaouss & Lallemand 2001, Phys.
  Fluids 13, 3452), the same cells, but each link's bounce-back interpolated to where the link
  crosses the circle (the fraction q of the link, from ``_wall_distance``): second order in the
  wall position, a body-fitted no-slip surface on a Cartesian grid.

The lid starts impulsively, as lbmpy's scenario has it. ``lid_ramp`` > 0 (``--lid-ramp``) gives it the
SPH case's start instead, u = u_lat (1 - cos(pi t / T))/2 up to t = T (its ``ramp_time``): the lid
speed is then a kernel parameter of the boundary, set every step of the ramp. At Re = 1000 the
start does not matter by t = 50 (`steady_check.py`), so the recorded results keep lbmpy's own.

    python validation/cavity_cylinder/lbm_reference.py --re 100 --cells 128 256
    python validation/cavity_cylinder/lbm_reference.py --re 1000 --wall bouzidi --cache validation/cavity_cylinder/runs
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

DIAMETER = 0.2  # of the cavity side


WALLS = ("staircase", "bouzidi")
#: how tables and figures name each wall
WALL_LABELS = {"staircase": "staircase", "bouzidi": "interpolated"}


def _wall_distance(centre: float, radius: float):
    """The ``init_wall_distance`` callback of ``NoSlipLinearBouzidi``: for each link from a fluid
    cell centre x_f along c_i into the cylinder, the fraction q in (0, 1] of the link at which it
    crosses the circle |x - (centre, centre)| = radius (the smaller root of
    |x_f + q c_i - centre|^2 = radius^2). Cell centres are at index - ghost + 1/2, as the mask
    callback of ``set_boundary`` sees them."""

    def init(boundary_data, **_):
        links = boundary_data.index_array
        g = boundary_data.ghost_layers
        c = np.asarray(boundary_data.stencil)[links["dir"]].astype(float)
        x = links["x"] - g + 0.5 - centre
        y = links["y"] - g + 0.5 - centre
        a = c[:, 0] ** 2 + c[:, 1] ** 2
        b = 2.0 * (x * c[:, 0] + y * c[:, 1])
        with np.errstate(invalid="ignore"):  # a link that misses the circle is refused below
            q = (-b - np.sqrt(b * b - 4.0 * a * (x * x + y * y - radius**2))) / (2.0 * a)
        missed = ~((q > 0.0) & (q <= 1.0))  # NaN (no crossing) counts as missed
        if missed.any():
            raise RuntimeError(f"{int(missed.sum())} of {q.size} cylinder links miss the circle "
                               "(no crossing with q in (0, 1])")
        boundary_data["q"] = q

    return init


def _loads_on(step, boundary, centre: float) -> tuple[float, float, float]:
    """Force (x, y) and moment about (centre, centre) on ``boundary`` by momentum exchange.

    Per link from fluid cell x_f along c_i: c_i (f_i^out(x_f) + f_inv(i)^in(x_f)), the population
    leaving the fluid towards the wall plus the one the boundary returns, as lbmpy's own
    ``force_on_boundary`` sums them (for ``NoSlip`` the two are equal: 2 f_i^out). Each link's force
    acts where the link meets the wall, x_f + q c_i (q = 1/2 for the staircase). Runs the boundary
    kernel first, so the returned populations are those of the current step. (lbmpy's
    ``force_on_boundary`` cannot read a 2D index list that carries q, hence this sum.)"""
    import numpy.lib.recfunctions as rfn
    from lbmpy.advanced_streaming.utility import AccessPdfValues, Timestep

    bh = step.boundary_handling
    bh(**step.kernel_params)  # the lid speed, where it is a parameter (lid_ramp)
    dh = bh._data_handling
    ghost = dh.ghost_layers_of_field(bh.flag_interface.flag_field_name)
    stencil = bh._lb_method.stencil
    offsets = np.array(stencil)
    inverse = np.array([stencil.index(tuple(-d for d in direction)) for direction in stencil])
    fx = fy = moment = 0.0
    for b in dh.iterate(ghost_layers=ghost):
        links = b[bh._index_array_name].boundary_object_to_index_list.get(boundary)
        if links is None:
            continue
        q = links["q"] if "q" in links.dtype.names else np.full(len(links), 0.5)
        out_links = rfn.repack_fields(links[["x", "y", "dir"]])
        in_links = out_links.copy()
        in_links["dir"] = inverse[in_links["dir"]]
        pdfs = b[bh._field_name]
        out = AccessPdfValues(stencil, streaming_pattern=bh._streaming_pattern, timestep=Timestep.BOTH,
                              streaming_dir="out").collect_from_index_list(pdfs, out_links)
        back = AccessPdfValues(stencil, streaming_pattern=bh._streaming_pattern, timestep=Timestep.BOTH,
                               streaming_dir="in").collect_from_index_list(pdfs, in_links)
        c = offsets[links["dir"]]
        force = c * (out + back)[:, None]
        rx = links["x"] - ghost + 0.5 + q * c[:, 0] - centre
        ry = links["y"] - ghost + 0.5 + q * c[:, 1] - centre
        fx += float(force[:, 0].sum())
        fy += float(force[:, 1].sum())
        moment += float(np.sum(rx * force[:, 1] - ry * force[:, 0]))
    return fx, fy, moment


#: the boundary kernel parameter that holds the lid speed during a ramp
LID_SPEED = "u_lid"
#: the lid's velocity along it (as ``walls.top.profile`` of the SPH case)
LID_PROFILES = ("uniform", "regularised")


def _regularised_lid(u_lat: float, cells: int):
    """The velocity callback of the lid's ``UBB`` for the regularised profile
    u = u_lat 16 s^2 (1 - s)^2 (Shen 1991), s = x/N taken where each link from a fluid cell
    centre x_f along c_i crosses the lid, x_f + c_i/2, from ``sphdfib.case.Wall.profile_factor``,
    which gives the SPH lid its profile."""

    from sphdfib.case import Wall

    def init(boundary_data, **_):
        links = boundary_data.index_array
        g = boundary_data.ghost_layers
        c = np.asarray(boundary_data.stencil)[links["dir"]].astype(float)
        s = (links["x"] - g + 0.5 + 0.5 * c[:, 0]) / cells
        boundary_data["vel_0"] = u_lat * Wall(profile="regularised").profile_factor(s)
        boundary_data["vel_1"] = 0.0

    return init


def cavity_with_cylinder(re: float, cells: int, u_lat: float = 0.05, wall: str = "staircase",
                         lid_ramp: float = 0.0, lid_profile: str = "uniform"):
    """The lbmpy time step of the cavity with its cylinder (``wall``: one of WALLS), the cylinder
    boundary object, and the centre (in cells); with the relaxation rate and method used. With
    ``lid_ramp`` > 0 the lid speed is the kernel parameter LID_SPEED (set to u_lat here), which
    ``run_lbm`` ramps. ``lid_profile`` (one of LID_PROFILES): the lid's velocity along it; the
    regularised one starts impulsively (its velocities are per link, set once)."""
    if wall not in WALLS:
        raise ValueError(f"wall must be one of {', '.join(WALLS)}, not {wall!r}")
    if not lid_ramp >= 0.0:
        raise ValueError(f"lid_ramp must be >= 0 (in L/U; 0 starts the lid impulsively), not {lid_ramp!r}")
    if lid_profile not in LID_PROFILES:
        raise ValueError(f"lid_profile must be one of {', '.join(LID_PROFILES)}, not {lid_profile!r}")
    if lid_profile != "uniform" and lid_ramp > 0.0:
        raise ValueError(f"lid_profile = {lid_profile!r} starts impulsively; lid_ramp must be 0, not {lid_ramp!r}")
    # lbmpy is imported only here: it is the [validation] extra, and loading its kernels
    # (compiled with -Ofast) sets flush-to-zero for the whole process
    from lbmpy import LBMConfig, Method, Stencil
    from lbmpy.boundaries import UBB, NoSlip, NoSlipLinearBouzidi
    from lbmpy.scenarios import create_lid_driven_cavity
    from pystencils.slicing import slice_from_direction
    import sympy as sp

    nu = u_lat * cells / re
    omega = 1.0 / (3.0 * nu + 0.5)
    method = Method.SRT if re <= 200 else Method.CUMULANT
    # the cumulant operator exists only in its compressible form (lbmpy 2 refuses the default
    # incompressible one); SRT keeps the incompressible equilibrium of the Re = 100 results
    cfg = LBMConfig(stencil=Stencil.D2Q9, method=method, relaxation_rate=omega,
                    compressible=method == Method.CUMULANT)
    lid = sp.Symbol(LID_SPEED) if lid_ramp > 0.0 else u_lat
    step = create_lid_driven_cavity(domain_size=(cells, cells), lbm_config=cfg, lid_velocity=lid)
    if lid_ramp > 0.0:
        step.kernel_params[LID_SPEED] = u_lat
    if lid_profile == "regularised":
        # the scenario's lid row again, with per-link velocities; then its side walls again, which
        # take the two corner cells as in the scenario
        step.boundary_handling.set_boundary(UBB(_regularised_lid(u_lat, cells), dim=2), slice_from_direction("N", 2))
        for direction in ("W", "E"):
            step.boundary_handling.set_boundary(NoSlip(), slice_from_direction(direction, 2))
    r, c = 0.5 * DIAMETER * cells, 0.5 * cells
    cylinder = NoSlip("cylinder") if wall == "staircase" else NoSlipLinearBouzidi(
        "cylinder", init_wall_distance=_wall_distance(c, r))
    step.boundary_handling.set_boundary(cylinder, mask_callback=lambda x, y: (x - c) ** 2 + (y - c) ** 2 < r * r)
    return step, cylinder, c, omega, method


def _suffix(wall: str) -> str:
    # the staircase runs keep the names they were first cached under
    return "" if wall == "staircase" else f"_{wall}"


def run_lbm(re: float, cells: int, t_end: float, u_lat: float = 0.05, wall: str = "staircase",
            field_path: Path | None = None, lid_ramp: float = 0.0, lid_profile: str = "uniform") -> dict:
    """Force and moment coefficients on the cylinder; ``t_end`` in units of L/U (cavity side, lid
    speed). C = F / (0.5 rho u^2 D), C_M = M / (0.5 rho u^2 D^2), M about the centre,
    counter-clockwise positive. With ``field_path``, the velocity field at ``t_end`` is written
    there as well (the ``cached_lbm_field`` format). ``lid_ramp``: the lid's start (module
    docstring); ``lid_profile``: its velocity along it (``cavity_with_cylinder``)."""
    step, cylinder, c, omega, method = cavity_with_cylinder(re, cells, u_lat, wall, lid_ramp, lid_profile)
    n_steps = int(round(t_end * cells / u_lat))
    chunk = max(1, n_steps // 100)
    # the ramp, one step at a time, at the speed of the step's middle (as the SPH lid's)
    ramp_steps = min(int(math.ceil(lid_ramp * cells / u_lat)), n_steps) if lid_ramp > 0.0 else 0
    scale = 0.5 * u_lat**2 * DIAMETER * cells
    scale_moment = scale * DIAMETER * cells
    t, cx, cy, cm = [], [], [], []
    t0 = time.perf_counter()
    done = 0
    while done < n_steps:
        n = min(chunk - done % chunk, n_steps - done)
        if done < ramp_steps:
            t_mid = (done + 0.5) * u_lat / cells
            step.kernel_params[LID_SPEED] = u_lat * 0.5 * (1.0 - math.cos(math.pi * min(t_mid / lid_ramp, 1.0)))
            n = 1
        elif ramp_steps:
            step.kernel_params[LID_SPEED] = u_lat
        step.run(n)
        done += n
        if done % chunk and done < n_steps:
            continue
        fx, fy, moment = _loads_on(step, cylinder, c)
        t.append(done * u_lat / cells)
        cx.append(fx / scale)
        cy.append(fy / scale)
        cm.append(moment / scale_moment)
        if not np.isfinite(cx[-1]):
            raise FloatingPointError(f"lbmpy run diverged at t = {t[-1]:.3g} (Re {re}, N {cells})")
    if field_path is not None:
        _write_field(step, u_lat, field_path)
    last = slice(int(0.9 * len(t)), None)
    return {"re": re, "cells": cells, "u_lat": u_lat, "omega": omega, "method": method.name, "wall": wall,
            "lid_ramp": lid_ramp, "lid_profile": lid_profile,
            "steps": done, "t_end": t[-1], "wall_seconds": time.perf_counter() - t0,
            "cx": float(np.mean(cx[last])), "cy": float(np.mean(cy[last])), "cm": float(np.mean(cm[last])),
            "cx_drift_last_10pct": float(cx[-1] - cx[last][0]), "cm_drift_last_10pct": float(cm[-1] - cm[last][0]),
            "t": t, "cx_history": cx, "cy_history": cy, "cm_history": cm}


def _write_field(step, u_lat: float, path: Path) -> None:
    vel = np.array(step.velocity[:, :, :]) / u_lat
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, u=vel[..., 0], v=vel[..., 1])
    os.replace(tmp, path)


def _field_path(re: float, cells: int, t_end: float, cache_dir: Path, wall: str) -> Path:
    return Path(cache_dir) / f"lbm_field_re{re:g}_n{cells}_t{t_end:g}{_suffix(wall)}.npz"


def cached_run_lbm(re: float, cells: int, t_end: float, cache_dir: Path, wall: str = "staircase") -> dict:
    """``run_lbm`` with its result kept as JSON in ``cache_dir`` (written whole, then renamed),
    so that a rerun of the comparison, or a reference computed in a separate process beside the
    SPH runs, is reused rather than recomputed. The run's final field is kept beside it."""
    path = Path(cache_dir) / f"lbm_re{re:g}_n{cells}_t{t_end:g}{_suffix(wall)}.json"
    if path.exists():
        return json.loads(path.read_text())
    field = _field_path(re, cells, t_end, cache_dir, wall)
    r = run_lbm(re, cells, t_end, wall=wall, field_path=None if field.exists() else field)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(r))
    os.replace(tmp, path)
    return r


def cached_lbm_field(re: float, cells: int, t_end: float, cache_dir: Path, u_lat: float = 0.05,
                     wall: str = "staircase") -> dict:
    """The velocity field at ``t_end`` in units of the lid speed, on the cell centres
    ((i + 1/2)/N, (j + 1/2)/N), indexed [x, y]: arrays ``u``, ``v`` (zero inside the cylinder),
    kept as ``lbm_field_re<Re>_n<N>_t<t>[_<wall>].npz`` in ``cache_dir`` and reused."""
    path = _field_path(re, cells, t_end, cache_dir, wall)
    if not path.exists():
        step, _, _, _, _ = cavity_with_cylinder(re, cells, u_lat, wall)
        step.run(int(round(t_end * cells / u_lat)))
        _write_field(step, u_lat, path)
    with np.load(path) as d:
        return {"u": d["u"], "v": d["v"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--re", type=float, default=100.0)
    ap.add_argument("--cells", nargs="+", type=int, default=[128, 256, 512])
    ap.add_argument("--end", type=float, default=None, help="t_end in L/U (default 20 at Re 100, 50 at Re 1000)")
    ap.add_argument("--wall", choices=WALLS, default="staircase",
                    help="the cylinder's no-slip treatment (module docstring)")
    ap.add_argument("--cache", type=Path, default=None,
                    help="keep each result as JSON in this folder and reuse it (compare.py uses runs/)")
    ap.add_argument("--lid-ramp", type=float, default=0.0,
                    help="start the lid over this time (L/U) as the SPH case does; 0: impulsively (module docstring)")
    args = ap.parse_args()
    if args.lid_ramp and args.cache:
        ap.error("--lid-ramp runs are not cached (the cache names the impulsive start); leave out --cache")
    end = args.end or (20.0 if args.re <= 200 else 50.0)
    for n in args.cells:
        r = (cached_run_lbm(args.re, n, end, args.cache, args.wall) if args.cache
             else run_lbm(args.re, n, end, wall=args.wall, lid_ramp=args.lid_ramp))
        print(json.dumps({k: v for k, v in r.items() if not k.endswith("history") and k != "t"}), flush=True)


if __name__ == "__main__":
    main()

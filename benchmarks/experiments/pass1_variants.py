"""Pass 1 against variants of itself, in one process, on the same state (benchmarks/README.md,
2026-12-24). None of the variants is on main; this script makes them from the source of
``renormalise.renormalisation_cells`` at run time (so that they follow it), into a scratch folder,
and times each against the pass as it is, alternating, after checking its outputs.

    python benchmarks/experiments/pass1_variants.py breakdown          # the pass with parts removed
    python benchmarks/experiments/pass1_variants.py split --hdx 2      # the pair loop in two loops
    python benchmarks/experiments/pass1_variants.py float32            # the pair loop in float32
    python benchmarks/experiments/pass1_variants.py lean --hdx 2       # without the surface count, and leaner

The fourth variant, pass 1 over half the pairs, changes four modules; it is kept as a patch on
main at 1becc98. From a worktree with the patch applied:

    git worktree add /tmp/half 1becc98 && git -C /tmp/half apply $PWD/benchmarks/experiments/pass1_half_pairs.patch
    PYTHONPATH=/tmp/half/src python benchmarks/experiments/pass1_variants.py half

Figures are ns per particle (the minimum and the median of ``--rounds`` rounds of 5 calls).
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sphdfib.case import load_case
from sphdfib.physics import renormalise
from sphdfib.simulation import Simulation

ROOT = Path(__file__).resolve().parents[2]
OUTPUTS = ("grad_rho_x", "grad_rho_y", "visc_corr_x", "visc_corr_y", "shift_x", "shift_y")
SHIFTING_CALL = """                sums = renormalisation_pair_sums(xi, yi, u_visc[i], v_visc[i], rhoi, m, bx, by, bu, bv, brho, bvol,
                                                 bsurf, inv_h, alpha, inv_w_dx, support, True)"""
PLAIN_CALL = """                sums = renormalisation_pair_sums(xi, yi, u_visc[i], v_visc[i], rhoi, m, bx, by, bu, bv, brho, bvol,
                                                 bsurf, inv_h, alpha, inv_w_dx, support, False)"""
CUTS = "        cell_trims(x, y, cell_start, c, ranges, shifts, reach2, trims[k])\n"
COPY = "            for j in range(lo, hi):\n                slot = off + j"
HEADER = """import numpy as np
from numba import njit
from sphdfib.kernels import wendland_c2_f
from sphdfib.neighbours import *
from sphdfib.physics.renormalise import *
from sphdfib.physics.renormalise import invert_renormalisation, renormalisation_pair_sums, shifting_tensile_pair
from sphdfib.shares import on_shares, share_kernel
"""
# the pair loop in two: M, the density-difference sum and S; then G, the tensile sum and the count
SPLIT_SUMS = '''
@njit(cache=True, inline="always")
def sums_a(xi, yi, rhoi, m, bx, by, brho, bvol, inv_h, alpha):
    mxx = 0.0; mxy = 0.0; myy = 0.0; drx = 0.0; dry = 0.0; sx = 0.0; sy = 0.0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        fv = wendland_c2_f(np.sqrt(dx * dx + dy * dy), inv_h, alpha) * bvol[q]
        gwx = fv * dx
        gwy = fv * dy
        mxx -= gwx * dx
        mxy -= gwx * dy
        myy -= gwy * dy
        drho = brho[q] - rhoi
        drx += drho * gwx
        dry += drho * gwy
        sx += gwx
        sy += gwy
    return mxx, mxy, myy, drx, dry, sx, sy


@njit(cache=True, inline="always")
def sums_b(xi, yi, ui, vi, m, bx, by, bu, bv, bvol, bsurf, inv_h, alpha, inv_w_dx, support):
    gxx = 0.0; gxy = 0.0; gyx = 0.0; gyy = 0.0; cx = 0.0; cy = 0.0; near = 0.0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        rr = np.sqrt(dx * dx + dy * dy)
        fv = wendland_c2_f(rr, inv_h, alpha) * bvol[q]
        gwx = fv * dx
        gwy = fv * dy
        du = bu[q] - ui
        dv = bv[q] - vi
        gxx += du * gwx
        gxy += du * gwy
        gyx += dv * gwx
        gyy += dv * gwy
        tx, ty = shifting_tensile_pair(rr, gwx, gwy, inv_h, alpha, inv_w_dx)
        cx += tx
        cy += ty
        near += bsurf[q] * (rr < support)
    return gxx, gxy, gyx, gyy, cx, cy, near
'''
SPLIT_CALL = """                mxx, mxy, myy, drx, dry, sx, sy = sums_a(xi, yi, rhoi, m, bx, by, brho, bvol, inv_h, alpha)
                gxx, gxy, gyx, gyy, cx, cy, near = sums_b(xi, yi, u_visc[i], v_visc[i], m, bx, by, bu, bv, bvol,
                                                          bsurf, inv_h, alpha, inv_w_dx, support)
                sums = (mxx, mxy, myy, drx, dry, gxx, gxy, gyx, gyy, sx, sy, cx, cy, near)"""

# without the count of surface particles (13 sums): exact where the previous step flagged none, as
# in a closed tank or a periodic box; "lean" also takes rho_i, u_i and v_i out of the pair loop
# (sum_j a_j g_j - a_i S, which is no longer exactly zero for a uniform field) and shares
# (1 - q/2) between F and W
LEAN_SUMS = '''
@njit(cache=True, inline="always")
def sums_nonear(xi, yi, ui, vi, rhoi, m, bx, by, bu, bv, brho, bvol, inv_h, alpha, inv_w_dx):
    mxx = 0.0; mxy = 0.0; myy = 0.0; drx = 0.0; dry = 0.0; gxx = 0.0; gxy = 0.0; gyx = 0.0; gyy = 0.0
    sx = 0.0; sy = 0.0; cx = 0.0; cy = 0.0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        rr = np.sqrt(dx * dx + dy * dy)
        fv = wendland_c2_f(rr, inv_h, alpha) * bvol[q]
        gwx = fv * dx
        gwy = fv * dy
        mxx -= gwx * dx
        mxy -= gwx * dy
        myy -= gwy * dy
        drho = brho[q] - rhoi
        drx += drho * gwx
        dry += drho * gwy
        du = bu[q] - ui
        dv = bv[q] - vi
        gxx += du * gwx
        gxy += du * gwy
        gyx += dv * gwx
        gyy += dv * gwy
        sx += gwx
        sy += gwy
        tx, ty = shifting_tensile_pair(rr, gwx, gwy, inv_h, alpha, inv_w_dx)
        cx += tx
        cy += ty
    return mxx, mxy, myy, drx, dry, gxx, gxy, gyx, gyy, sx, sy, cx, cy, 0.0


@njit(cache=True, inline="always")
def sums_lean(xi, yi, ui, vi, rhoi, m, bx, by, bu, bv, brho, bvol, inv_h, c_f, c_w):
    mxx = 0.0; mxy = 0.0; myy = 0.0; drx = 0.0; dry = 0.0; gxx = 0.0; gxy = 0.0; gyx = 0.0; gyy = 0.0
    sx = 0.0; sy = 0.0; cx = 0.0; cy = 0.0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        qq = np.sqrt(dx * dx + dy * dy) * inv_h
        t = max(0.0, 1.0 - 0.5 * qq)
        t3 = t * t * t
        fv = c_f * t3 * bvol[q]
        gwx = fv * dx
        gwy = fv * dy
        mxx -= gwx * dx
        mxy -= gwx * dy
        myy -= gwy * dy
        drx += brho[q] * gwx
        dry += brho[q] * gwy
        gxx += bu[q] * gwx
        gxy += bu[q] * gwy
        gyx += bv[q] * gwx
        gyy += bv[q] * gwy
        sx += gwx
        sy += gwy
        wr = c_w * t3 * t * (2.0 * qq + 1.0)
        wr2 = wr * wr
        tens = wr2 * wr2
        cx += tens * gwx
        cy += tens * gwy
    return (mxx, mxy, myy, drx - rhoi * sx, dry - rhoi * sy, gxx - ui * sx, gxy - ui * sy, gyx - vi * sx,
            gyy - vi * sy, sx, sy, SHIFT_R * cx, SHIFT_R * cy, 0.0)
'''
NONEAR_CALL = """                sums = sums_nonear(xi, yi, u_visc[i], v_visc[i], rhoi, m, bx, by, bu, bv, brho, bvol, inv_h, alpha,
                                   inv_w_dx)"""
LEAN_CALL = """                sums = sums_lean(xi, yi, u_visc[i], v_visc[i], rhoi, m, bx, by, bu, bv, brho, bvol, inv_h,
                                 -5.0 * alpha * inv_h * inv_h, alpha * inv_w_dx)"""
SURF_COPY = "            if shifting:\n                for j in range(lo, hi):\n                    bsurf[off + j] = surface[j]\n"
# float32: the candidates relative to the cell's first particle, rho - 1, in a float32 buffer
F32_SUMS = '''
F0 = np.float32(0.0)
F1 = np.float32(1.0)
FH = np.float32(0.5)
F2 = np.float32(2.0)
FR = np.float32(SHIFT_R)


@njit(cache=True, inline="always")
def sums_f32(xi, yi, ui, vi, rhoi, m, bx, by, bu, bv, brho, bvol, bsurf, inv_h, c_f, alpha_w, support):
    mxx = F0; mxy = F0; myy = F0; drx = F0; dry = F0; gxx = F0; gxy = F0; gyx = F0; gyy = F0
    sx = F0; sy = F0; cx = F0; cy = F0; near = F0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        rr = np.sqrt(dx * dx + dy * dy)
        qq = rr * inv_h
        t = max(F0, F1 - FH * qq)
        t3 = t * t * t
        fv = c_f * t3 * bvol[q]
        gwx = fv * dx
        gwy = fv * dy
        mxx -= gwx * dx
        mxy -= gwx * dy
        myy -= gwy * dy
        drho = brho[q] - rhoi
        drx += drho * gwx
        dry += drho * gwy
        du = bu[q] - ui
        dv = bv[q] - vi
        gxx += du * gwx
        gxy += du * gwy
        gyx += dv * gwx
        gyy += dv * gwy
        sx += gwx
        sy += gwy
        wr = alpha_w * t3 * t * (F2 * qq + F1)
        wr2 = wr * wr
        tens = FR * wr2 * wr2
        cx += tens * gwx
        cy += tens * gwy
        near += bsurf[q] * (rr < support)
    return (np.float64(mxx), np.float64(mxy), np.float64(myy), np.float64(drx), np.float64(dry), np.float64(gxx),
            np.float64(gxy), np.float64(gyx), np.float64(gyy), np.float64(sx), np.float64(sy), np.float64(cx),
            np.float64(cy), np.float64(near))
'''
F32_COPY = """                bx[slot] = x[j] + shx
                by[slot] = y[j] + shy
                bu[slot] = u_visc[j]
                bv[slot] = v_visc[j]
                brho[slot] = rho[j]
                bvol[slot] = vol[j]"""
F32_COPY_NEW = """                bx[slot] = np.float32(x[j] + shx - x0)
                by[slot] = np.float32(y[j] + shy - y0)
                bu[slot] = np.float32(u_visc[j])
                bv[slot] = np.float32(v_visc[j])
                brho[slot] = np.float32(rho[j] - 1.0)
                bvol[slot] = np.float32(vol[j])"""
F32_CALL = """                sums = sums_f32(np.float32(xi - x0), np.float32(yi - y0), np.float32(u_visc[i]), np.float32(v_visc[i]),
                                np.float32(rhoi - 1.0), m, bx, by, bu, bv, brho, bvol, bsurf, np.float32(inv_h),
                                np.float32(-5.0 * alpha * inv_h * inv_h), np.float32(alpha * inv_w_dx),
                                np.float32(support))"""


def variant_source(name: str) -> str:
    """The source of renormalisation_cells changed into the variant ``name``."""
    src = inspect.getsource(renormalise.renormalisation_cells.py_func)
    src = "@share_kernel(fastmath=True)\n" + src[src.index("def "):]
    for must in (SHIFTING_CALL, PLAIN_CALL, CUTS, COPY):
        if must not in src:
            sys.exit(f"renormalisation_cells no longer has the line the variants replace:\n{must}")
    if name == "nopairs":
        src = src.replace(SHIFTING_CALL, "                sums = (xi, yi, rhoi, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(m))")
        src = src.replace(PLAIN_CALL, "                sums = (xi, yi, rhoi, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(m))")
    elif name == "nocuts":
        src = variant_source("nopairs").split("\n", 1)[1].replace(CUTS, "")
        src = "@share_kernel(fastmath=True)\n" + src
    elif name == "nocopy":
        src = variant_source("nocuts").split("\n", 1)[1].replace(COPY, "            for j in range(lo, lo):\n                slot = off + j")
        src = "@share_kernel(fastmath=True)\n" + src
    elif name == "split":
        src = SPLIT_SUMS + "\n\n" + src.replace(SHIFTING_CALL, SPLIT_CALL)
    elif name in ("nonear", "lean"):
        if SURF_COPY not in src:
            sys.exit("renormalisation_cells no longer copies the surface flags as the variants expect")
        call = NONEAR_CALL if name == "nonear" else LEAN_CALL
        src = LEAN_SUMS + "\n\n" + src.replace(SHIFTING_CALL, call).replace(SURF_COPY, "")
    elif name == "float32":
        src = src.replace(F32_COPY, F32_COPY_NEW).replace(SHIFTING_CALL, F32_CALL)
        src = src.replace("        m = 0\n", "        x0 = x[cell_start[c]]\n        y0 = y[cell_start[c]]\n        m = 0\n", 1)
        src = F32_SUMS + "\n\n" + src
    return src.replace("def renormalisation_cells(", "def variant_cells(")


def load_variant(name: str, folder: Path):
    path = folder / f"pass1_{name}.py"
    path.write_text(HEADER + variant_source(name) + '\n\nvariant_pass = on_shares(variant_cells, "variant_pass", "n_occupied")\n')
    sys.path.insert(0, str(folder))
    return importlib.import_module(path.stem).variant_pass


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", choices=["breakdown", "split", "float32", "half", "lean"])
    ap.add_argument("--n-side", type=int, default=316)
    ap.add_argument("--hdx", type=float, default=1.5)
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    case = load_case(ROOT / "cases" / "taylor_green.toml",
                     [f"numerics.spacing={1.0 / args.n_side!r}", f"numerics.h_over_dx={args.hdx}", "time.end=1000.0",
                      *args.sets])
    sim = Simulation(case)
    for _ in range(3):
        sim.advance()
    sc, ps, g = sim.scheme, sim.ps, sim.scheme.grid

    def gather_call(fn, buffer):
        return lambda: fn(ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.vol, ps.cell_start, ps.occupied, ps.n_occupied,
                          ps.trims, buffer, g.ncx, g.ncy, g.period_x, g.period_y, sc.inv_h, sc.alpha, sc.c_corr,
                          sc.renormalise_density, sc.shift_coef, sc.inv_w_dx, ps.kind, ps.surface, ps.surface_next,
                          *(getattr(ps, k) for k in OUTPUTS))

    calls = {"pass 1": gather_call(renormalise.renormalisation_pass, ps.candidates)}
    check = True
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if args.variant == "breakdown":
            check = False  # the parts removed make the outputs meaningless
            for name in ("nopairs", "nocuts", "nocopy"):
                calls[name] = gather_call(load_variant(name, folder), ps.candidates)
        elif args.variant == "lean":
            for name in ("nonear", "lean"):
                calls[name] = gather_call(load_variant(name, folder), ps.candidates)
        elif args.variant == "half":
            if not hasattr(renormalise, "renormalisation_half_pass"):
                sys.exit("run with the patch applied (see the docstring)")
            calls["half pairs"] = lambda: renormalise.renormalisation_half_pass(
                ps.x, ps.y, ps.u_visc, ps.v_visc, ps.rho, ps.vol, ps.cell_start, ps.occupied, ps.band_bounds,
                ps.trims, ps.candidates, ps.pair_sums, g.ncx, g.ncy, g.period_x, g.period_y, sc.inv_h, sc.alpha,
                sc.c_corr, sc.renormalise_density, sc.shift_coef, sc.inv_w_dx, ps.kind, ps.surface,
                ps.surface_next, ps.pass1_work(), *(getattr(ps, k) for k in OUTPUTS))
        else:
            buffer = ps.candidates
            if args.variant == "float32":
                buffer = ps.candidates.astype(np.float32)
            calls[args.variant] = gather_call(load_variant(args.variant, folder), buffer)
        surface = ps.surface.copy()
        calls["pass 1"]()
        reference = {k: getattr(ps, k).copy() for k in OUTPUTS + ("surface_next",)}
        for name, call in calls.items():
            ps.surface[:] = surface
            call()
            if check and name != "pass 1":
                for k, want in reference.items():
                    got = getattr(ps, k)
                    scale = max(float(np.abs(want).max()), 1e-300)
                    print(f"{name}: {k} differs by {np.abs(got - want).max() / scale:.2e} of its largest value")
        times = {name: [] for name in calls}
        for r in range(args.rounds):
            for name in (list(calls) if r % 2 == 0 else list(calls)[::-1]):
                ps.surface[:] = surface
                t0 = time.perf_counter()
                for _ in range(5):
                    calls[name]()
                times[name].append((time.perf_counter() - t0) / 5 / ps.n * 1e9)
    base = min(times["pass 1"])
    for name, t in times.items():
        print(f"{name:>12}: min {min(t):6.1f}  median {float(np.median(t)):6.1f} ns per particle  ({min(t) / base:.2f}x)")


if __name__ == "__main__":
    main()

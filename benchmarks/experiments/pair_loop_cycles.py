"""Pass 1's pair loop alone, in clock cycles per candidate, on one thread (benchmarks/README.md).

The whole-pass experiments of pass1_variants.py time the loop together with the copy, the cuts
and each particle's epilogue, in a machine whose speed drifts. This times the loop by itself: a
fixed buffer of ``--candidates`` candidates (a lattice about the particle, h/dx = 2, most of it
within the support, as a cell's buffer is), run for many particles in a row. A multiple of 8
candidates leaves no scalar remainder to either the float64 (4 wide) or the float32 (8 wide)
loop; ``--candidates 75`` shows what the remainder costs.

There are no hardware counters in this virtual machine, so the clock is measured: a chain of
dependent multiply-adds, x = x a + b without fastmath (a multiply and an add, 3 + 3 cycles of
latency on Zen 3), gives the cycles per nanosecond. The instructions per vector iteration are
counted in the assembly (every basic block that jumps back to itself with packed 256-bit
arithmetic: the driver's own loop over the particles is not one). Their ratio, the
instructions per cycle, says whether a loop is bound by its instruction count (near the core's
issue width) or by something else, such as the sums that live on the stack and are carried from
one iteration to the next through a store and a load.

    python benchmarks/experiments/pair_loop_cycles.py
    python benchmarks/experiments/pair_loop_cycles.py --candidates 75
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pass1_variants as variants  # noqa: E402  (the float32 and split loops, as text)

DRIVERS = '''
from sphdfib.kernels import wendland_c2
from sphdfib.physics.renormalise import SHIFT_R, renormalisation_pair_sums, shifting_tensile_pair
from sphdfib.shares import share_kernel


@njit(cache=False)
def clock_chain(n, a, b):
    x = 1.0
    for _ in range(n):
        x = x * a + b
    return x


@njit(cache=False, inline="always")
def sums_two_phase(xi, yi, ui, vi, rhoi, m, bx, by, bu, bv, brho, bvol, bsurf, inv_h, alpha, inv_w_dx, support,
                   bf, bt, kernel_first):
    """The fourteen sums in two loops: first what depends on r alone (r itself, or with
    ``kernel_first`` V_j F(r) and the tensile factor), into scratch rows, then the sums from
    them, so that the square root's latency is off the second loop's dependency chains."""
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        rr = np.sqrt(dx * dx + dy * dy)
        if kernel_first:
            bf[q] = wendland_c2_f(rr, inv_h, alpha) * bvol[q]
            wr = wendland_c2(rr, inv_h, alpha) * inv_w_dx
            wr2 = wr * wr
            bt[q] = SHIFT_R * wr2 * wr2
        else:
            bf[q] = rr
    mxx = 0.0; mxy = 0.0; myy = 0.0; drx = 0.0; dry = 0.0; gxx = 0.0; gxy = 0.0; gyx = 0.0; gyy = 0.0
    sx = 0.0; sy = 0.0; cx = 0.0; cy = 0.0; near = 0.0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        if kernel_first:
            fv = bf[q]
            tens = bt[q]
            inside = bt[q] > 0.0
        else:
            rr = bf[q]
            fv = wendland_c2_f(rr, inv_h, alpha) * bvol[q]
            wr = wendland_c2(rr, inv_h, alpha) * inv_w_dx
            wr2 = wr * wr
            tens = SHIFT_R * wr2 * wr2
            inside = rr < support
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
        cx += tens * gwx
        cy += tens * gwy
        near += bsurf[q] * inside
    return mxx, mxy, myy, drx, dry, gxx, gxy, gyx, gyy, sx, sy, cx, cy, near


@njit(cache=False, inline="always")
def sums_sqrt_mode(xi, yi, ui, vi, rhoi, m, bx, by, bu, bv, brho, bvol, bsurf, inv_h, alpha, inv_w_dx, support, mode):
    """renormalisation_pair_sums (shifting on) with r taken otherwise: ``mode`` 1 not at all
    (r = r^2: wrong sums, the cost of the square root), 2 the float32 square root of r^2,
    widened (r to 1e-7)."""
    mxx = 0.0; mxy = 0.0; myy = 0.0; drx = 0.0; dry = 0.0; gxx = 0.0; gxy = 0.0; gyx = 0.0; gyy = 0.0
    sx = 0.0; sy = 0.0; cx = 0.0; cy = 0.0; near = 0.0
    for q in range(m):
        dx = xi - bx[q]
        dy = yi - by[q]
        r2 = dx * dx + dy * dy
        if mode == 1:
            rr = r2
        else:
            rr = np.float64(np.sqrt(np.float32(r2)))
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
        near += bsurf[q] * (rr < support)
    return mxx, mxy, myy, drx, dry, gxx, gxy, gyx, gyy, sx, sy, cx, cy, near


'''
#: the timed drivers, one per loop: each runs ``reps`` particles over the buffer, m = ms[k & 1023]
#: candidates each, and keeps every sum alive in ``out``; (name, set-up lines, the call)
DRIVER = """

@share_kernel(fastmath=True)
def {name}(reps, jitter, ms, bx, by, bu, bv, brho, bvol, bsurf, inv_h, alpha, inv_w_dx, support, out):
    acc = 0.0
{setup}
    for k in range(reps):
        e = jitter[k & 1023]
        m = ms[k & 1023]
        s = {call}
        for value in s:
            acc += value
    out[0] = acc
"""
ARGS = "m, bx, by, bu, bv, brho, bvol, bsurf, inv_h, alpha, inv_w_dx, support"
I = "e, -e, 0.1 + e, 0.2, 1.0 + e"
SCRATCH = "    bf = np.empty(ms.max())\n    bt = np.empty(ms.max())"
F32 = "    c_f = np.float32(-5.0 * alpha * inv_h * inv_h)\n    c_w = np.float32(alpha * inv_w_dx)"
DRIVER_CALLS = (
    ("loop_shifting", "", f"renormalisation_pair_sums({I}, {ARGS}, True)"),
    ("loop_plain", "", f"renormalisation_pair_sums({I}, {ARGS}, False)"),
    ("loop_seven", "", "sums_a(e, -e, 1.0 + e, m, bx, by, brho, bvol, inv_h, alpha)"),
    ("loop_float32", F32, "sums_f32(np.float32(e), np.float32(-e), np.float32(0.1 + e), np.float32(0.2), "
                          "np.float32(e), m, bx, by, bu, bv, brho, bvol, bsurf, np.float32(inv_h), c_f, c_w, "
                          "np.float32(support))"),
    ("loop_r_first", SCRATCH, f"sums_two_phase({I}, {ARGS}, bf, bt, False)"),
    ("loop_kernel_first", SCRATCH, f"sums_two_phase({I}, {ARGS}, bf, bt, True)"),
    ("loop_no_sqrt", "", f"sums_sqrt_mode({I}, {ARGS}, 1)"),
    ("loop_sqrt_f32", "", f"sums_sqrt_mode({I}, {ARGS}, 2)"),
)
DRIVERS += "".join(DRIVER.format(name=n, setup=setup or "    pass", call=call) for n, setup, call in DRIVER_CALLS)
#: (name, driver, sums per candidate, lanes per vector iteration, float type)
LOOPS = (("float64, shifting (14 sums)", "loop_shifting", 14, 4, np.float64),
         ("float64, no shifting (11 sums)", "loop_plain", 11, 4, np.float64),
         ("float64, M, drho and S only (7 sums)", "loop_seven", 7, 4, np.float64),
         ("float32, shifting (14 sums)", "loop_float32", 14, 8, np.float32),
         ("float64, shifting, r in a first loop", "loop_r_first", 14, 4, np.float64),
         ("float64, shifting, F and W in a first loop", "loop_kernel_first", 14, 4, np.float64),
         ("float64, shifting, no square root (wrong)", "loop_no_sqrt", 14, 4, np.float64),
         ("float64, shifting, float32 square root", "loop_sqrt_f32", 14, 4, np.float64))


def lattice_buffer(m: int, h: float, dtype) -> tuple:
    """The m lattice points (spacing 1) nearest the origin, as the candidate rows; h = 2 dx."""
    side = np.arange(-6, 7, dtype=float)
    gx, gy = np.meshgrid(side, side)
    order = np.argsort(np.hypot(gx, gy).ravel() + 1e-6 * gx.ravel(), kind="stable")[:m]
    x, y = gx.ravel()[order], gy.ravel()[order]
    rng = np.random.default_rng(0)
    rows = [x + 0.05 * rng.standard_normal(m), y + 0.05 * rng.standard_normal(m),
            0.1 * rng.standard_normal(m), 0.1 * rng.standard_normal(m), 1.0 + 0.01 * rng.standard_normal(m),
            np.ones(m), (rng.random(m) < 0.1).astype(float)]
    if dtype == np.float32:
        rows[4] = rows[4] - 1.0  # the float32 loop takes rho - 1 (pass1_variants.py)
    return tuple(np.ascontiguousarray(r, dtype=dtype) for r in rows)


def vector_loops(asm: str) -> list[int]:
    """Instructions of each vectorised loop body: a basic block that ends in a jump back to its
    own label and holds a packed 256-bit floating-point instruction."""
    lines = asm.split("\n")
    sizes = []
    label, body = None, []
    for line in lines:
        m = re.match(r"^(\.LBB\S+):", line)
        if m:
            label, body = m.group(1), []
            continue
        text = line.strip()
        if not text or text.startswith((".", "#")):
            continue
        body.append(text)
        if label and re.search(r"\bj\w+\s+" + re.escape(label) + r"\b", text):
            if any(re.search(r"p[sd]\s+.*%ymm", b) for b in body):
                sizes.append(len(body))
            label = None
    return sizes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--candidates", type=int, default=80)
    ap.add_argument("--reps", type=int, default=200_000, help="particles per timing")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--vary", type=int, default=1, metavar="K",
                    help="trip counts cycling over candidates - 0 .. K - 1 from one particle to the next, as a "
                         "pass's cells differ (1: all the same, so the loop exits are always predicted)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "pair_loop_drivers.py"
        path.write_text(variants.HEADER + variants.SPLIT_SUMS + variants.F32_SUMS + DRIVERS)
        sys.path.insert(0, tmp)
        mod = importlib.import_module(path.stem)
        n_chain = 50_000_000
        mod.clock_chain(10, 1.0000001, 1e-9)
        chain = []
        for _ in range(5):
            t0 = time.perf_counter()
            mod.clock_chain(n_chain, 1.0000001, 1e-9)
            chain.append((time.perf_counter() - t0) / n_chain * 1e9)
        ghz = 6.0 / min(chain)  # a multiply and an add of 3 cycles each per link
        print(f"clock from the dependent chain: {ghz:.2f} GHz (6 cycles in {min(chain):.3f} ns)")
        h = 2.0
        alpha = 7.0 / (4.0 * np.pi * h * h)
        inv_w_dx = 1.0 / (alpha * (1.0 - 0.25) ** 4 * 2.0)
        jitter = np.random.default_rng(1).uniform(-0.5, 0.5, 1024)
        out = np.zeros(1)
        m = args.candidates
        ms = m - np.arange(1024) % max(1, args.vary)
        mean_m = float(ms.mean())
        print(f"{ms.min()}-{m} candidates (mean {mean_m:g}), {args.reps} particles per timing, min of {args.rounds} "
              "rounds, one thread")
        for name, driver, sums, lanes, dtype in LOOPS:
            fn = getattr(mod, driver)
            buf = lattice_buffer(m, h, dtype)
            call = (lambda f=fn, b=buf: f(args.reps, jitter, ms, *b, 1.0 / h, alpha, inv_w_dx, 2.0 * h, out))
            call()
            times = []
            for _ in range(args.rounds):
                t0 = time.perf_counter()
                call()
                times.append((time.perf_counter() - t0) / (args.reps * mean_m) * 1e9)
            ns = min(times)
            asm = next(iter(fn.inspect_asm().values()))
            sizes = vector_loops(asm)
            size = sum(sizes)
            cycles_iter = ns * ghz * lanes
            print(f"  {name:<44} {ns:6.3f} ns = {ns * ghz:5.2f} cycles per candidate; {cycles_iter:5.1f} cycles per "
                  f"{lanes} candidates, vector loops of {' + '.join(map(str, sizes))} instructions "
                  f"({size / cycles_iter:.2f} per cycle)")


if __name__ == "__main__":
    main()

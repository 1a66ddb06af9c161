"""Where the Re = 1000 moment gap comes from: the strength of the primary vortex, and the
numerical viscosity of the SPH scheme in the bulk (one candidate for what weakens it).

    python validation/cavity_cylinder/diagnose.py          # after compare.py --re 1000; about 10 min

Two measurements, written to `diagnosis.json` and `diagnosis.md`:

1. **Vortex strength.** The azimuthal mean of the swirl velocity u_theta(r) on circles about the
   cylinder centre, r = 1.35 R to 3.5 R, at t = 50: for the finished SPH runs of
   `compare.py --re 1000` (Shepard interpolation of the fluid particles, h of the run) and for
   lbmpy at 256^2 and 512^2 (bilinear on the cell centres; the fields are computed once and kept
   in `runs/`). 2 pi r <u_theta> is the circulation inside r, so this measures the vortex that
   drives the cylinder, whatever the position of its centre. Alongside: the moment per unit swirl,
   C_M / <u_theta>(3.5 R), which separates the wall's share of the gap from the vortex's.
2. **Where the vortex is weak.** The velocity component along the primary circulation at points
   on its path (the lid's flow, its turn down the right wall, the downward jet, the return along
   the bottom, the rise up the left wall), SPH against lbmpy 512^2 at t = 50.
3. **Is it a lower Reynolds number?** lbmpy at 256^2 with Re = 950 and 900 (``--lower-re``): if the
   SPH flow were the Re = 1000 flow with a larger effective viscosity, it would look like one of
   these, in swirl, in C_M and along the path.
4. **Numerical viscosity.** The Taylor-Green vortex at Re = 1000 (`cases/taylor_green.toml`) at
   the same spacings to t = 3: nu_eff = (decay rate of the kinetic energy)/(16 pi^2) over
   0.5 < t <= 3, against nu = 1e-3. The excess nu_eff/nu - 1 is the scheme's own dissipation.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from compare import sph_coefficients

from sphdfib import analytic, load_case, open_run
from sphdfib.io.vtkhdf import read_step
from sphdfib.post.fields import interpolate
from sphdfib.sweep import run_or_reuse

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RADIUS, CENTRE = 0.1, 0.5
RADII = (1.35, 1.5, 2.0, 2.5, 3.0, 3.5)  # in R; nearer the wall the Shepard sum is truncated by the body
SPACINGS = (1 / 70, 1 / 100, 1 / 140)
TG_END, TG_FIT_FROM = 3.0, 0.5


def circle(r: float, n: int = 720) -> np.ndarray:
    th = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([CENTRE + r * np.cos(th), CENTRE + r * np.sin(th)])


def mean_swirl(points: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
    """Mean of u_theta = (x - c) x u / |x - c| over points on a circle about the centre."""
    dx, dy = points[:, 0] - CENTRE, points[:, 1] - CENTRE
    return float(np.mean((dx * v - dy * u) / np.hypot(dx, dy)))


def sph_swirl(run_dir: Path, index: int = -1) -> tuple[float, list[float]]:
    """(t, the mean swirl at RADII) of the run's particle snapshot ``index`` (the last by default)."""
    t, pts, pd = read_step(run_dir / "particles.vtkhdf", index)
    h = open_run(run_dir).case.h
    out = []
    for r in RADII:
        tg = circle(r * RADIUS)
        u = interpolate(tg, pts[:, :2], pd["velocity"][:, 0], pd["mass"], pd["density"], h, kind=pd["kind"])
        v = interpolate(tg, pts[:, :2], pd["velocity"][:, 1], pd["mass"], pd["density"], h, kind=pd["kind"])
        out.append(mean_swirl(tg, u, v))
    return float(t), out


def lbm_swirl(field: dict) -> list[float]:
    from scipy.interpolate import RegularGridInterpolator

    n = field["u"].shape[0]
    axis = (np.arange(n) + 0.5) / n
    fu = RegularGridInterpolator((axis, axis), field["u"])
    fv = RegularGridInterpolator((axis, axis), field["v"])
    return [mean_swirl(circle(r * RADIUS), fu(circle(r * RADIUS)), fv(circle(r * RADIUS))) for r in RADII]


#: (label, x, y, component) on the path of the primary vortex, clockwise from the lid
PATH_POINTS = (
    ("under the lid", 0.5, 0.95, "u"), ("under the lid, right", 0.75, 0.95, "u"),
    ("turning down, top right", 0.95, 0.95, "v"), ("jet down the right wall", 0.95, 0.8, "v"),
    ("jet down the right wall", 0.9, 0.5, "v"), ("jet down the right wall", 0.95, 0.5, "v"),
    ("return along the bottom", 0.5, 0.15, "u"), ("return along the bottom", 0.5, 0.1, "u"),
    ("return along the bottom", 0.25, 0.2, "u"), ("rise up the left wall", 0.1, 0.5, "v"),
    ("rise up the left wall", 0.15, 0.5, "v"), ("top left", 0.15, 0.8, "v"),
)


def path_velocities(run_dir: Path | None, lbm_field: dict | None = None) -> list[float]:
    """The PATH_POINTS components of an SPH run (Shepard interpolation of the fluid) or of an
    lbmpy field (bilinear on the cell centres)."""
    pts = np.array([[x, y] for _, x, y, _ in PATH_POINTS])
    comp = [0 if c == "u" else 1 for *_, c in PATH_POINTS]
    if lbm_field is not None:
        from scipy.interpolate import RegularGridInterpolator

        n = lbm_field["u"].shape[0]
        axis = (np.arange(n) + 0.5) / n
        both = [RegularGridInterpolator((axis, axis), lbm_field[c])(pts) for c in ("u", "v")]
    else:
        _, p, pd = read_step(run_dir / "particles.vtkhdf", -1)
        h = open_run(run_dir).case.h
        both = [interpolate(pts, p[:, :2], pd["velocity"][:, k], pd["mass"], pd["density"], h, kind=pd["kind"])
                for k in (0, 1)]
    return [float(both[c][i]) for i, c in enumerate(comp)]


def taylor_green_viscosity(dx: float, out: Path) -> dict:
    case = load_case(ROOT / "cases" / "taylor_green.toml",
                     ["fluid.reynolds=1000.0", f"numerics.spacing={dx!r}", f"time.end={TG_END!r}",
                      "output.particles_every=5.0"])
    run_or_reuse(case, out, label=f"Taylor-Green Re = 1000, dx = {dx:g}")
    ts = open_run(out).timeseries()
    t, ke = np.asarray(ts["t"]), np.asarray(ts["kinetic_energy"])
    fit = t > TG_FIT_FROM
    rate = -np.polyfit(t[fit], np.log(ke[fit]), 1)[0]
    # the kinetic energy decays at twice the rate of the velocity, which is linear in nu
    nu_eff = case.nu * rate / (2.0 * analytic.taylor_green_decay_rate(case.domain.length, case.nu))
    return {"spacing": dx, "particles": int(open_run(out).provenance["particles"]), "nu": case.nu,
            "nu_eff": float(nu_eff), "excess": float(nu_eff / case.nu - 1.0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=HERE / "runs")
    ap.add_argument("--cells", nargs="+", type=int, default=[256, 512])
    ap.add_argument("--lower-re", nargs="*", type=float, default=[950.0, 900.0],
                    help="lbmpy runs at these Re on the coarsest --cells grid (about 3 min each)")
    args = ap.parse_args()
    from lbm_reference import cached_lbm_field, cached_run_lbm

    end = load_case(ROOT / "cases" / "cavity_cylinder_re1000.toml").time.end
    rows = []
    for dx in SPACINGS:
        run_dir = args.runs / f"re1000_dx{dx:g}"
        t, swirl = sph_swirl(run_dir)
        cm = sph_coefficients(run_dir)["cm"]
        rows.append({"solver": "SPH-DFIB", "resolution": f"dx = 1/{1 / dx:.0f}", "t": t, "swirl": swirl, "cm": cm})
    for n in args.cells:
        swirl = lbm_swirl(cached_lbm_field(1000.0, n, end, args.runs))
        cm = cached_run_lbm(1000.0, n, end, args.runs)["cm"]
        rows.append({"solver": "lbmpy", "resolution": f"{n}^2", "t": end, "swirl": swirl, "cm": cm})
    ref = rows[-1]["swirl"]  # the finest lbmpy at Re = 1000 (the lower-Re rows come after)
    path = {"points": [{"where": w, "x": x, "y": y, "component": c} for w, x, y, c in PATH_POINTS],
            f"lbmpy {args.cells[-1]}^2": path_velocities(None, cached_lbm_field(1000.0, args.cells[-1], end, args.runs))}
    for dx in SPACINGS:
        path[f"SPH dx = 1/{1 / dx:.0f}"] = path_velocities(args.runs / f"re1000_dx{dx:g}")
    for re in args.lower_re:
        n = args.cells[0]
        field = cached_lbm_field(re, n, end, args.runs)
        rows.append({"solver": f"lbmpy, Re = {re:g}", "resolution": f"{n}^2", "t": end, "swirl": lbm_swirl(field),
                     "cm": cached_run_lbm(re, n, end, args.runs)["cm"]})
        path[f"lbmpy {n}^2, Re = {re:g}"] = path_velocities(None, field)
    tg = [taylor_green_viscosity(dx, args.runs / f"taylor_green_re1000_dx{dx:g}") for dx in SPACINGS]
    (HERE / "diagnosis.json").write_text(json.dumps({"radii_over_R": RADII, "swirl": rows, "path": path,
                                                     "taylor_green": tg}, indent=2))
    lines = ["Mean swirl <u_theta>/U on circles about the cylinder centre at t = 50, and the moment per unit "
             "swirl at 3.5 R:", "",
             "| solver | resolution | " + " | ".join(f"r = {r:g} R" for r in RADII)
             + " | deficit at 3.5 R vs finest lbmpy | C_M | C_M / <u_theta>(3.5 R) |",
             "|---|---|" + "---|" * len(RADII) + "---|---|---|"]
    for row in rows:
        sw = row["swirl"]
        lines.append(f"| {row['solver']} | {row['resolution']} | " + " | ".join(f"{x:.4f}" for x in sw)
                     + f" | {sw[-1] / ref[-1] - 1:+.1%} | {row['cm']:.5f} | {row['cm'] / sw[-1]:.5f} |")
    ref_path = path[f"lbmpy {args.cells[-1]}^2"]
    sph_keys = [k for k in path if k.startswith("SPH") or "Re =" in k]
    lines += ["", f"Velocity along the primary circulation at t = 50, and each column's difference from "
              f"lbmpy {args.cells[-1]}^2 at Re = 1000, relative to that value:", "",
              "| where | (x, y) | component | lbmpy, Re = 1000 | " + " | ".join(sph_keys) + " |",
              "|---|---|---|---|" + "---|" * len(sph_keys)]
    for i, p in enumerate(path["points"]):
        lines.append(f"| {p['where']} | ({p['x']:g}, {p['y']:g}) | {p['component']} | {ref_path[i]:.4f} | "
                     + " | ".join(f"{path[k][i]:.4f} ({path[k][i] / ref_path[i] - 1:+.1%})" for k in sph_keys) + " |")
    lines += ["", f"Taylor-Green vortex, Re = 1000, kinetic-energy decay over {TG_FIT_FROM:g} < t <= {TG_END:g}:", "",
              "| dx | particles | nu_eff / nu | excess |", "|---|---|---|---|"]
    for r in tg:
        lines.append(f"| 1/{1 / r['spacing']:.0f} | {r['particles']} | {r['nu_eff'] / r['nu']:.3f} | "
                     f"{r['excess']:+.1%} |")
    if len(tg) >= 2:
        p = [math.log(a["excess"] / b["excess"]) / math.log(a["spacing"] / b["spacing"]) for a, b in zip(tg, tg[1:])]
        lines += ["", "Observed order of the excess: " + ", ".join(f"{x:.2f}" for x in p)]
    (HERE / "diagnosis.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

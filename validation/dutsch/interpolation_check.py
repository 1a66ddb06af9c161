"""Is the interpolation of the profiles the cause of the failing Dütsch stations?

    python validation/dutsch/interpolation_check.py                  # the D/dx = 40 run; about 30 s

The probes interpolate the fluid particles only, with the Shepard form and the run's h. Near the
cylinder that average is one-sided and covers 2h = 0.1 D at D/dx = 40, so a profile through the
Stokes layer could be flattened by the interpolation rather than by the flow. This script takes
the particle snapshots of the last period at 180, 210 and 330 deg and evaluates every station at
the reference points in four ways:

- Shepard over the fluid, h (what the probes do);
- Shepard over the fluid and the body particles, which carry the body's rigid velocity, the
  no-slip value (two-sided at the surface);
- moving least squares with a linear basis over the fluid, h (exact for a linear field, also at
  the surface);
- Shepard over the fluid with h/2 (a narrower average).

It prints the RMS per station in U_m and writes `interpolation_check.json` beside the run.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from sphdfib import open_run
from sphdfib.io.vtkhdf import read_step, read_times
from sphdfib.geometry import build_bodies
from sphdfib.kernels import wendland_c2_np
from sphdfib.particles import BODY, FLUID
from sphdfib.post.dutsch import PHASES, STATIONS, load_dutsch
from sphdfib.post.fields import interpolate

HERE = Path(__file__).resolve().parent


def mls_linear(targets: np.ndarray, pos: np.ndarray, values: np.ndarray, vol: np.ndarray, h: float) -> np.ndarray:
    """A(x) from a weighted least-squares fit of a + b.(x_j - x), weights V_j W(x - x_j, h)."""
    tree = cKDTree(pos)
    out = np.full((len(targets), values.shape[1]), np.nan)
    for k, p in enumerate(targets):
        idx = tree.query_ball_point(p, 2.0 * h)
        if len(idx) < 3:
            continue
        d = pos[idx] - p
        w = vol[idx] * wendland_c2_np(np.hypot(d[:, 0], d[:, 1]), h)
        basis = np.column_stack([np.ones(len(idx)), d])
        m = (basis * w[:, None]).T @ basis
        if np.linalg.cond(m) < 1e8:
            out[k] = np.linalg.solve(m, (basis * w[:, None]).T @ values[idx])[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", type=Path, default=HERE / "runs" / "d40")
    ap.add_argument("--data-dir", type=Path, default=HERE.parents[2] / "shared" / "data")
    args = ap.parse_args()
    reference = load_dutsch(args.data_dir)
    run = open_run(args.run)
    case = run.case
    body = {b.name: b for b in build_bodies(case)}["cylinder"]
    h, motion, diameter = case.h, body.motion, case.bodies["cylinder"].diameter
    period, (x0, y0) = motion.period, motion.centre
    times = np.asarray(read_times(args.run / "particles.vtkhdf"))
    last = math.floor(case.time.end / period - 1e-9)
    variants = ("Shepard, fluid, h (the probes)", "Shepard, fluid and body, h", "MLS linear, fluid, h",
                "Shepard, fluid, h/2")
    rms: dict[str, dict[str, float]] = {v: {} for v in variants}
    for phase in PHASES:
        t = (last + phase / 360.0) * period
        i = int(np.argmin(np.abs(times - t)))
        if abs(times[i] - t) > 1e-3 * period:
            raise SystemExit(f"no snapshot at phase {phase} deg of the last period (t = {t:.4f}) in {args.run}")
        t, pts, pd = read_step(args.run / "particles.vtkhdf", i)
        xc = motion.state(t).x
        kind, vel = pd["kind"], pd["velocity"][:, :2]
        fluid = kind == FLUID
        vol = pd["mass"] / pd["density"]
        for x in STATIONS:
            for c, comp in enumerate("uv"):
                if (comp, phase, x) not in reference:
                    continue
                yref, vref = reference[(comp, phase, x)]
                tg = np.column_stack([np.full_like(yref, x0 + x * diameter), y0 + yref * diameter])
                outside = np.hypot(tg[:, 0] - xc, tg[:, 1] - y0) >= 0.5 * diameter
                got = {
                    variants[0]: interpolate(tg, pts[:, :2], vel[:, c], pd["mass"], pd["density"], h, kind=kind),
                    variants[1]: interpolate(tg, pts[:, :2], vel[:, c], pd["mass"], pd["density"], h, kind=kind,
                                             kinds=(FLUID, BODY)),
                    variants[2]: mls_linear(tg, pts[fluid, :2], vel[fluid][:, [c]], vol[fluid], h)[:, 0],
                    variants[3]: interpolate(tg, pts[:, :2], vel[:, c], pd["mass"], pd["density"], 0.5 * h,
                                             kind=kind),
                }
                for name, value in got.items():
                    ok = outside & np.isfinite(value)
                    rms[name][f"{comp}_phi{phase}_x{x:+.1f}"] = float(np.sqrt(np.mean((value[ok] - vref[ok]) ** 2)))
    keys = list(rms[variants[0]])
    print("| station | " + " | ".join(variants) + " |")
    print("|---|" + "---|" * len(variants))
    for k in keys:
        print(f"| {k} | " + " | ".join(f"{rms[v][k]:.3f}" for v in variants) + " |")
    print("| stations below 0.1 | " + " | ".join(f"{sum(x < 0.1 for x in rms[v].values())}/{len(keys)}"
                                                 for v in variants) + " |")
    (args.run / "interpolation_check.json").write_text(json.dumps(rms, indent=2))


if __name__ == "__main__":
    main()

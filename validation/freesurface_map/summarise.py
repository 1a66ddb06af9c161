"""Summarise the free-surface study (studies/freesurface_map.toml) into results.md and figures/.

    sphdfib sweep studies/freesurface_map.toml -o validation/freesurface_map/runs/sweep
    python validation/freesurface_map/summarise.py [--sweep validation/freesurface_map/runs/sweep]

Reads sweep.nc and fundamentals.csv of the sweep directory (re-aggregating first, so a sweep that
is still running is summarised as far as it got), copies figures/map.png and figures/trends.png,
and writes per point: status, wall time, the wave amplitude 6 D from the cylinder (half the mean
peak-to-trough), mean and rms C_y, the dominant harmonic of C_x, C_y and the elevation above the
cylinder and 3 D away, and a particle-distribution check over the last snapshot: the share of
fluid particles deeper than 2h whose nearest neighbour is closer than dx/2 (clustering) and whose
Shepard kernel sum is below 0.9 (voids).

Run output is not kept in the repository, so a point that is not finished in the sweep directory
but is recorded as finished in results.json keeps its recorded row (with the date and commit it
was run at): the study can be completed over several sessions, and the table says which rows came
from which. ``--no-recorded`` summarises the sweep directory alone.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def distribution_check(run_dir: Path) -> dict:
    from scipy.spatial import cKDTree

    from sphdfib import open_run
    from sphdfib.post.fields import kernel_sum

    run = open_run(run_dir)
    case = run.case
    t, pts, data = run.snapshot(-1)
    pts = np.asarray(pts, dtype=float)[:, :2]
    kind = np.asarray(data["kind"]).ravel()
    fluid = kind == 0
    deep = fluid & (pts[:, 1] < case.water_depth - 2.0 * case.h) & (pts[:, 1] > 2.0 * case.h)
    d, _ = cKDTree(pts).query(pts[deep], k=2)
    near = d[:, 1] < 0.5 * case.dx
    s = kernel_sum(pts[deep], pts, np.asarray(data["mass"]), np.asarray(data["density"]), case.h)
    return {"t": float(t), "deep_particles": int(deep.sum()), "clustered_share": float(near.mean()),
            "void_share": float((np.asarray(s) < 0.9).mean())}


def plot_trends(results: dict, path: Path) -> Path:
    """Wave amplitude 6 D away, mean C_y and rms C_y (about the mean) against H/D per KC, from
    every finished point of the table (this sweep's and the recorded ones)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("wave_amplitude_6D", "wave amplitude at 6 D (/D)"), ("cy_mean", "mean C_y (buoyancy excluded)"),
              ("cy_rms_about_mean", "rms C_y about the mean"))
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), constrained_layout=True)
    kcs = sorted({r["kc"] for r in results.values()})
    for ax, (key, label) in zip(axes, panels):
        for kc, marker in zip(kcs, "osD^v"):
            pts = sorted((r["h_over_d"], r[key]) for r in results.values()
                         if r["kc"] == kc and r["status"] == "finished" and np.isfinite(r[key]))
            if pts:
                hd, val = zip(*pts)
                ax.plot(hd, val, marker=marker, label=f"KC = {kc:g}")
        ax.set_xlabel("H/D (still surface to the top of the cylinder)")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    axes[1].axhline(0.0, color="0.5", lw=0.8)
    axes[0].legend(fontsize=8)
    n = sum(r["status"] == "finished" for r in results.values())
    fig.suptitle(f"Cylinder beneath a free surface, Fr = 0.35, Re = 100, D/dx = 8: {n} of {len(results)} points",
                 fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _row(r: dict) -> str:
    check = r.get("distribution") or {}
    when = f"{r['run_on']} ({r['git_commit']})" if r.get("run_on") else "-"
    return (f"| {r['kc']:g} | {r['h_over_d']:g} | {r['status']} | {when} | {r['wall_seconds']:.0f} | "
            f"{r['wave_amplitude_6D']:.3g} | {r['cy_mean']:.3g} | {r['cy_rms']:.3g} ({r['cy_rms_about_mean']:.3g}) | "
            f"{r['dominant']['cx'][:2]} | {r['dominant']['cy']} | {r['dominant']['eta_above']} | "
            f"{r['dominant']['eta_right3']} | {100 * check.get('clustered_share', np.nan):.2f} % | "
            f"{100 * check.get('void_share', np.nan):.2f} % |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", type=Path, default=HERE / "runs" / "sweep")
    ap.add_argument("--study", type=Path, default=ROOT / "studies" / "freesurface_map.toml")
    ap.add_argument("--no-recorded", action="store_true", help="ignore the rows recorded in results.json")
    args = ap.parse_args()
    recorded = {}
    if not args.no_recorded and (HERE / "results.json").is_file():
        recorded = {k: v for k, v in json.loads((HERE / "results.json").read_text()).items()
                    if v.get("status") == "finished"}
    import xarray as xr

    from sphdfib.sweep import aggregate, load_sweep

    sw = load_sweep(args.study)
    aggregate(sw, args.sweep)
    ds = xr.open_dataset(args.sweep / "sweep.nc", engine="h5netcdf")
    (HERE / "figures").mkdir(exist_ok=True)
    for name in ("map.png", "trends.png"):
        if (args.sweep / "figures" / name).is_file():
            shutil.copyfile(args.sweep / "figures" / name, HERE / "figures" / name)
    rows = ["| KC | H/D | status | run on (commit) | wall (s) | wave amplitude at 6 D | mean C_y | rms C_y (about mean) | "
            "C_x dominant | C_y dominant (h1, h2) | eta above (h1, h2) | eta 3 D (h1, h2) | clustered | voids |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    results = {}
    for p in sw.points:
        kc, hd = p.values["bodies.cylinder.motion.kc"], p.values["tank.gap_over_diameter"]
        sel = {"tank_gap_over_diameter": hd, "bodies_cylinder_motion_kc": kc}
        status = str(ds["status"].sel(sel).values)

        def v(name):
            return float(ds[name].sel(sel).values) if name in ds else float("nan")

        def dom(prefix):
            amps = [v(f"{prefix}_h{n}") for n in range(1, 5)]
            if not np.isfinite(amps).any():
                return "-"
            return f"{int(np.nanargmax(amps)) + 1}f ({amps[0]:.3g}, {amps[1]:.3g})"

        if status != "finished" and p.name in recorded:
            results[p.name] = r = recorded[p.name]
            rows.append(_row(r))
            continue
        check = {}
        if status == "finished":
            try:
                check = distribution_check(p.run_dir(args.sweep))
            except Exception as exc:  # a summary must not stop on one point
                check = {"error": f"{type(exc).__name__}: {exc}"}
        results[p.name] = {"kc": kc, "h_over_d": hd, "status": status, "wall_seconds": v("wall_seconds"),
                           "wave_amplitude_6D": v("eta_right6_amplitude_half_peak_to_trough"),
                           "cy_mean": v("cylinder_spectrum_cy_mean"), "cy_rms": v("cylinder_spectrum_cy_rms"),
                           "cy_rms_about_mean": v("cylinder_spectrum_cy_rms_about_mean"),
                           "dominant": {k: dom(pre) for k, pre in (("cx", "cylinder_spectrum_cx"),
                                                                   ("cy", "cylinder_spectrum_cy"),
                                                                   ("eta_above", "eta_above"),
                                                                   ("eta_right3", "eta_right3"))},
                           "distribution": check}
        if status == "finished":
            prov = json.loads((p.run_dir(args.sweep) / "provenance.json").read_text())
            results[p.name].update(run_on=prov["start_time"][:10], git_commit=(prov.get("git_commit") or "")[:7])
        rows.append(_row(results[p.name]))
    plot_trends(results, HERE / "figures" / "trends_all.png")
    (HERE / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (HERE / "results.md").write_text("\n".join(rows) + "\n")
    print("\n".join(rows))


if __name__ == "__main__":
    main()

"""Figures of a sweep: trends of the scalar results over the axes, and a map of the flow fields.

    figures/trends.png   each scalar result against the first axis, one line per combination of
                         the other axes (finished points only)
    figures/map.png      vorticity of every point at the sweep's map_phase (or its last snapshot),
                         laid out over the first two axes (a flow-pattern map); with map_window,
                         a window of that many body sizes round the harmonic body
    fundamentals.csv/.md the spectral fundamentals of every point: amplitudes of harmonics 1-4 and the
                         dominant one, of each body's C_x and C_y and of each gauge's elevation
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np

import logging

from ..io import atomic_write_text
from .plots import _figure, _save

log = logging.getLogger(__name__)

#: results shown first in the trends, when present
PREFERRED = ("amplitude_half_peak_to_trough", "spectrum_cy_mean", "spectrum_cy_rms", "spectrum_cy_rms_about_mean",
             "morison_cd_least_squares", "morison_ci_least_squares", "cx_mean", "cy_mean",
             "final_kinetic_energy", "final_max_speed", "final_density_error")
MAX_TRENDS = 8
THUMB_CELLS = 64


def _trend_variables(ds) -> list[str]:
    names = [k for k in ds.data_vars if k != "status" and np.isfinite(ds[k].values).any()
             and k not in ("steps", "wall_seconds") and not re.search(r"_h\d$|dominant_harmonic$", k)]
    first = [k for p in PREFERRED for k in names if k.endswith(p)]
    rest = [k for k in names if k not in first]
    return (first + rest)[:MAX_TRENDS]


def plot_trends(ds, path: Path, title: str) -> Path:
    names = _trend_variables(ds)
    if not names:
        raise ValueError("no finished point has scalar results")
    dims = list(ds["status"].dims)
    x_dim, others = dims[0], dims[1:]
    ncol = min(3, len(names))
    nrow = math.ceil(len(names) / ncol)
    fig = _figure(4.2 * ncol, 3.2 * nrow + 0.4)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    x = ds[x_dim].values
    combos = list(itertools.product(*[range(ds.sizes[d]) for d in others])) or [()]
    for ax, name in zip(axes, names):
        for combo in combos:
            sel = dict(zip(others, combo))
            y = ds[name].isel(sel).values if sel else ds[name].values
            label = ", ".join(f"{d} = {ds[d].values[i]:g}" if np.issubdtype(ds[d].dtype, np.number)
                              else f"{d} = {ds[d].values[i]}" for d, i in sel.items()) or None
            ax.plot(x, y, "o-", ms=4, lw=1.2, label=label)
        ax.set_xlabel(ds[x_dim].attrs.get("case_field", x_dim))
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
        if len(combos) > 1:
            ax.legend(fontsize=7)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: results against {ds[x_dim].attrs.get('case_field', x_dim)}", fontsize=10)
    return _save(fig, path)


def plot_flow_map(sweep, root: Path, ds, path: Path) -> Path:
    """Vorticity thumbnails of the last snapshot of each point over the first two axes."""
    from ..rundir import open_run
    from .fields import interpolate_to_grid, vorticity

    dims = list(sweep.axes)
    rows_dim = dims[1] if len(dims) > 1 else None
    cols = sweep.axes[dims[0]]
    rows = sweep.axes[rows_dim] if rows_dim else [None]
    fig = _figure(2.2 * len(cols) + 0.6, 2.2 * len(rows) + 0.6)
    axes = np.atleast_2d(fig.subplots(len(rows), len(cols), squeeze=False))
    drawn = 0
    for p in sweep.points:
        if len(dims) > 2 and any(p.values[d] != sweep.axes[d][0] for d in dims[2:]):
            continue  # the map shows the first value of any further axis
        c = cols.index(p.values[dims[0]])
        r = rows.index(p.values[rows_dim]) if rows_dim else 0
        ax = axes[r, c]
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(", ".join(f"{k.split('.')[-1]} {v:g}" if isinstance(v, (int, float)) else f"{k} {v}"
                               for k, v in p.values.items()), fontsize=7)
        if not (p.run_dir(root) / "case.toml").is_file():
            ax.text(0.5, 0.5, "not run", transform=ax.transAxes, ha="center", va="center", fontsize=7)
            continue
        try:
            run = open_run(p.run_dir(root))
            case = run.case
            index, bounds, label = _map_view(run, case, sweep)
            t, pts, data = run.snapshot(index)
            d = case.domain
            spacing = max(bounds[1] - bounds[0], bounds[3] - bounds[2]) / THUMB_CELLS
            x, y, vel = interpolate_to_grid(np.asarray(pts, float), np.asarray(data["velocity"], float)[:, :2],
                                            data["mass"], data["density"], case.h, bounds,
                                            spacing=spacing, kind=data["kind"], kinds=(0,),
                                            period=(d.length if d.periodic_x else 0.0, d.height if d.periodic_y else 0.0))
            om = vorticity(x, y, vel[..., 0], vel[..., 1]) * case.fluid.reference_length / case.fluid.reference_velocity
            finite = om[np.isfinite(om)]
            vmax = float(np.percentile(np.abs(finite), 98)) if finite.size else 0.0
            vmax = vmax if vmax > 0.0 else 1.0  # a fluid at rest (a run's first snapshot): a blank panel
            ax.contourf(x, y, np.clip(om, -vmax, vmax), levels=np.linspace(-vmax, vmax, 17), cmap="RdBu_r")
            kind = np.asarray(data["kind"]).ravel()
            solid = np.asarray(pts)[kind == 2]
            if solid.size:
                ax.plot(solid[:, 0], solid[:, 1], ",", color="0.3")
            ax.set_xlim(bounds[0], bounds[1])
            ax.set_ylim(bounds[2], bounds[3])
            ax.set_aspect("equal")
            if label:
                ax.text(0.02, 0.03, label, transform=ax.transAxes, fontsize=6)
            drawn += 1
        except Exception as exc:
            log.warning("map panel of %s not drawn: %s: %s", p.name, type(exc).__name__, exc)
            ax.text(0.5, 0.5, f"no field\n({type(exc).__name__})", transform=ax.transAxes, ha="center",
                    va="center", fontsize=7)
    if not drawn:
        raise ValueError("no point has a particle snapshot")
    when = f"at phase {sweep.map_phase:g} deg of the last period" if sweep.map_phase is not None else "of the last snapshot"
    fig.suptitle(f"{sweep.name}: vorticity {when} (each panel on its own scale)", fontsize=9)
    return _save(fig, path)


def _map_view(run, case, sweep) -> tuple[int, tuple[float, float, float, float], str]:
    """(snapshot index, bounds, label) of one map panel: the latest snapshot within a step of the
    sweep's map_phase of the harmonic body (else the last), in a window round the body."""
    from ..geometry import build_bodies

    d = case.domain
    bounds = (0.0, d.length, 0.0, d.height)
    bodies = [b for b in build_bodies(case) if hasattr(b.motion, "period")]
    if not bodies:
        return -1, bounds, ""
    body = bodies[0]
    index, label = -1, ""
    if sweep.map_phase is not None:
        times = np.asarray(run.snapshot_times(), dtype=float)
        period = body.motion.period
        phase = (360.0 * times / period) % 360.0
        window = max(0.5, 1.01 * 360.0 * case.dt / period)
        hits = np.flatnonzero((np.abs((phase - sweep.map_phase + 180.0) % 360.0 - 180.0) < window) & (times > 0))
        if hits.size:
            index = int(hits[-1])
            label = f"t/T = {times[index] / period:.2f}"
    if sweep.map_window > 0:
        cx, cy = body.motion.centre
        half = sweep.map_window * body.shape.size
        reach = getattr(body.motion, "amplitude", 0.0)
        top = d.fill_height + 0.5 * body.shape.size if d.fill_height is not None else cy + half
        bounds = (max(0.0, cx - reach - half), min(d.length, cx + reach + half), max(0.0, cy - half),
                  min(d.height, top))
    return index, bounds, label


def write_fundamentals(ds, root: Path) -> list[Path]:
    """fundamentals.csv and fundamentals.md: per point, the harmonic amplitudes (1-4) of every
    spectrum in the sweep and which harmonic dominates."""
    prefixes = sorted({k[: -len("_h1")] for k in ds.data_vars if k.endswith("_h1")})
    if not prefixes:
        raise ValueError("no spectra in the sweep results")
    dims = list(ds["status"].dims)
    header = [ds[d].attrs.get("case_field", d) for d in dims]
    rows = []
    for idx in itertools.product(*[range(ds.sizes[d]) for d in dims]):
        sel = dict(zip(dims, idx))
        row = [f"{ds[d].values[i]:g}" if np.issubdtype(ds[d].dtype, np.number) else str(ds[d].values[i])
               for d, i in sel.items()]
        for pre in prefixes:
            amps = [float(ds[f"{pre}_h{n}"].isel(sel)) if f"{pre}_h{n}" in ds else float("nan") for n in range(1, 5)]
            dom = int(np.nanargmax(amps)) + 1 if np.isfinite(amps).any() else 0
            row += [f"{a:.4g}" for a in amps] + [f"{dom}f" if dom else "-"]
        rows.append(row)
    cols = header + [f"{pre}_{c}" for pre in prefixes for c in ("h1", "h2", "h3", "h4", "dominant")]
    csv_path = root / "fundamentals.csv"
    atomic_write_text(csv_path, "\n".join(",".join(r) for r in [cols] + rows) + "\n")
    md = ["| " + " | ".join(header + [f"{pre} dominant (h1, h2)" for pre in prefixes]) + " |",
          "|" + "---|" * (len(header) + len(prefixes))]
    for r in rows:
        cells = r[: len(header)]
        for k in range(len(prefixes)):
            block = r[len(header) + 5 * k: len(header) + 5 * (k + 1)]
            cells.append(f"{block[4]} ({block[0]}, {block[1]})")
        md.append("| " + " | ".join(cells) + " |")
    md_path = root / "fundamentals.md"
    atomic_write_text(md_path, "\n".join(md) + "\n")
    return [csv_path, md_path]


def sweep_figures(ds, sweep, root: Path) -> list[Path]:
    out = root / "figures"
    out.mkdir(exist_ok=True)
    made = []
    for func, args in ((plot_trends, (ds, out / "trends.png", sweep.name)),
                       (plot_flow_map, (sweep, root, ds, out / "map.png"))):
        try:
            made.append(func(*args))
        except ValueError:
            pass
    try:
        made += write_fundamentals(ds, root)
    except ValueError:
        pass
    return made

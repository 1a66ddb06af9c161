"""In-line oscillating cylinder against Dütsch et al. (1998): velocity profiles at phases.

The reference profiles are the LDA data of Dütsch, Durst, Becker & Lienhart (1998), J. Fluid
Mech. 360, 249-271, as digitised by O. Mesnard from Cai et al. (2016), Figs. 9-10 (public
repository barbagroup/petibm-examples). They are read from ``<data_dir>/dutsch_1998``
(files ``{u,v}_phi={phase}_x={x}.csv``, columns value, y; coordinates relative to the mean
cylinder position in D, velocities in U_m) and never copied into sphdfib.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

PHASES = (180, 210, 330)
STATIONS = (-0.6, 0.0, 0.6, 1.2)
TOLERANCE = 0.1  # RMS per station in units of U_m (method.md section 10)


def load_dutsch(data_dir: str | Path) -> dict[tuple[str, int, float], tuple[np.ndarray, np.ndarray]]:
    """{(component, phase, x): (y, value)} of every reference profile found."""
    root = Path(data_dir)
    if (root / "dutsch_1998").is_dir():
        root = root / "dutsch_1998"
    out = {}
    for comp in ("u", "v"):
        for ph in PHASES:
            for x in STATIONS:
                f = root / f"{comp}_phi={ph}_x={x:.1f}.csv"
                if f.is_file():
                    data = np.loadtxt(f, delimiter=",", comments="#")
                    order = np.argsort(data[:, 1])
                    out[(comp, ph, x)] = (data[order, 1], data[order, 0])
    if not out:
        raise FileNotFoundError(f"no Dütsch et al. (1998) profiles under {root}")
    return out


def reference_asymmetry(reference) -> dict[str, float]:
    """RMS difference between each reference profile and its own mirror image about y = 0.

    At KC = 5, Re = 100 the flow is symmetric about the line of motion (Dütsch et al. 1998 report
    no symmetry breaking), so u(x, -y) = u(x, y) and v(x, -y) = -v(x, y). The data need not be:
    the difference between a profile and its reflection measures the scatter of the measurement
    and its digitisation, in the same units (U_m) and on the same kind of interpolation as the
    SPH comparison. Evaluated at the reference points whose mirror lies inside the profile's
    range and not in a gap of the data (an interval more than three times the median spacing,
    such as the cylinder itself, across which interpolation would mix the two sides); the keys
    are those of ``profile_errors``."""
    result = {}
    for (comp, ph, x), (y, v) in reference.items():
        sign = 1.0 if comp == "u" else -1.0
        inside = (-y >= y.min()) & (-y <= y.max())
        if len(y) > 2:
            spacing = np.diff(y)
            right = np.clip(np.searchsorted(y, -y), 1, len(y) - 1)
            inside &= spacing[right - 1] <= 3.0 * np.median(spacing)
        if inside.sum() < 2:
            continue
        mirror = sign * np.interp(-y[inside], y, v)
        result[f"{comp}_phi{ph}_x{x:+.1f}"] = float(np.sqrt(np.mean((v[inside] - mirror) ** 2)))
    return result


def symmetric_floor(reference) -> dict[str, float]:
    """An estimate of how close a flow symmetric about the line of motion can come to each
    reference profile: half the data's asymmetry.

    For a symmetric profile s (s(-y) = s(y) for u, -s(y) for v) and the data d, the differences
    at a point and at its mirror image add up to the data's own asymmetry, d(y) - sign d(-y) =
    (d(y) - s(y)) - sign (d(-y) - s(-y)); so the RMS error at the data points and the RMS error at
    their mirror images (against the interpolated data) sum to at least ``reference_asymmetry``
    (the triangle inequality), and the symmetrised data are exactly half of it away from the data.
    Where the data points come in exact mirror pairs, half the asymmetry is therefore a strict
    floor of the station error for any symmetric profile. Measured points are never exact pairs,
    and a symmetric profile wiggly enough to pass through every point can score anything, so for
    real data it is an estimate of the error that a smooth symmetric solution should not expect to
    beat, not a bound. Same keys as ``profile_errors``."""
    return {k: 0.5 * v for k, v in reference_asymmetry(reference).items()}


def read_probe(path: Path) -> dict[str, np.ndarray]:
    """Columns of a probes/<name>.csv file (the run-directory format) as float arrays."""
    data = np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True, dtype=float))
    return {k: np.asarray(data[k]) for k in data.dtype.names}


def run_profile_errors(case, run_path: Path, reference) -> dict | None:
    """``profile_errors`` of a run's body-following probes (probes/<name>.csv of the probes with a
    ``body``), keyed by their station x/D, about that body's mean centre in its D and U_m; None
    when the run has no such probe samples."""
    probes = {}
    body_name = None
    for name, spec in case.probes.items():
        path = Path(run_path) / "probes" / f"{name}.csv"
        if spec.body is not None and path.is_file():
            body_name = spec.body
            probes[round(spec.start[0], 3)] = read_probe(path)
    if not probes:
        return None
    body = case.bodies[body_name]
    um = body.motion.max_velocity or case.fluid.reference_velocity
    return profile_errors(probes, reference, body.centre[1], body.diameter, um)


def profile_errors(probes: dict[float, dict[str, np.ndarray]], reference, centre_y: float, diameter: float,
                   velocity: float) -> dict:
    """RMS error per (component, phase, station) of the last sampled period of each probe.

    ``probes`` maps the station x/D to the probe table. The SPH profile is interpolated onto the
    reference y points where it is defined (NaN inside the cylinder is skipped)."""
    result = {}
    for (comp, ph, x), (yref, vref) in reference.items():
        table = probes.get(x)
        if table is None:
            continue
        near = np.abs(((table["phase"] - ph + 180.0) % 360.0) - 180.0) < 5.0
        if not near.any():
            continue
        t_last = table["t"][near].max()
        rows = near & (table["t"] == t_last)
        y = (table["y"][rows] - centre_y) / diameter
        val = table[comp][rows] / velocity
        ok = np.isfinite(val)
        if ok.sum() < 2:
            continue
        sph = np.interp(yref, y[ok], val[ok], left=np.nan, right=np.nan)
        valid = np.isfinite(sph)
        err = sph[valid] - vref[valid]
        result[f"{comp}_phi{ph}_x{x:+.1f}"] = {
            "rms": float(np.sqrt(np.mean(err**2))), "max": float(np.abs(err).max()), "points": int(valid.sum()),
            "t": float(t_last), "y_ref": yref.tolist(), "ref": vref.tolist(), "y_sph": y.tolist(),
            "sph": np.where(ok, val, np.nan).tolist(), "component": comp, "phase": ph, "x": x}
    return result


def plot_profiles(errors: dict, path: Path, case_name: str) -> Path:
    """3 x 2 panels: u and v at the three phases, all stations, SPH lines against the data."""
    from .plots import _figure, _save

    fig = _figure(11.0, 12.0)
    colours = dict(zip(STATIONS, ("C0", "C1", "C2", "C3")))
    for row, ph in enumerate(PHASES):
        for col, comp in enumerate(("u", "v")):
            ax = fig.add_subplot(3, 2, 2 * row + col + 1)
            for key, e in errors.items():
                if e["phase"] != ph or e["component"] != comp:
                    continue
                c = colours[e["x"]]
                ax.plot(e["sph"], e["y_sph"], color=c, lw=1.2, label=f"x/D = {e['x']:+.1f} (RMS {e['rms']:.3f})")
                ax.plot(e["ref"], e["y_ref"], "o", mfc="none", color=c, ms=4)
            ax.set_title(f"{comp}/U_m at phase {ph} deg (lines: SPH, circles: Dütsch et al. 1998)", fontsize=9)
            ax.set_xlabel(f"{comp} / U_m")
            ax.set_ylabel("y / D")
            ax.set_ylim(-2, 2)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle(f"{case_name}: velocity profiles against Dütsch et al. (1998)")
    return _save(fig, path)

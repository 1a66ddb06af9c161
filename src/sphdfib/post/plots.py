"""Report figures (PNG, 150 dpi) of a run: time series, particles, streamlines and vorticity,
and the comparisons with the reference solutions.

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, never
through ``pyplot``: no global backend is selected, no window opens, nothing is kept alive
after a figure is saved. Quantities are non-dimensional as in the case file (rho0 = 1,
lengths in units of the reference length, velocities of the reference velocity) and the axis
labels say how each is normalised. Every function returns the path it wrote.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = [
    "DPI",
    "plot_cavity_centrelines",
    "plot_gauges",
    "plot_spectra",
    "plot_channel_profiles",
    "plot_dam_break_front",
    "plot_hydrostatic_pressure",
    "plot_particles",
    "plot_phase_fields",
    "plot_streamlines",
    "plot_taylor_green_decay",
    "plot_timeseries",
    "plot_towed_wake",
]

DPI = 150
WALL_GREY = "0.6"


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    fig.clear()
    return path


def _panel_size(bounds: Sequence[float], max_width: float = 6.5, max_height: float = 5.5,
                min_side: float = 1.5) -> tuple[float, float]:
    """(width, height) in inches of an equal-aspect data panel fitting max_width x max_height."""
    x0, x1, y0, y1 = bounds
    ratio = (y1 - y0) / max(x1 - x0, 1e-300)
    width = min(max_width, max_height / ratio)
    height = width * ratio
    return max(width, min_side), max(height, min_side)


# ---------------------------------------------------------------------------- time series
def plot_timeseries(ts: dict[str, np.ndarray], path: str | Path, case_name: str, *,
                    reference_velocity: float = 1.0) -> Path:
    """Max speed, kinetic energy and density error against time, three stacked panels."""
    t = np.asarray(ts["t"], dtype=float)
    fig = _figure(6.4, 7.0)
    axes = fig.subplots(3, 1, sharex=True)
    rows = [
        ("max_speed", r"max $|\mathbf{u}|$ / $U_{ref}$", 1.0 / reference_velocity, "C0"),
        ("kinetic_energy", r"kinetic energy $\frac{1}{2}\sum m |\mathbf{u}|^2$", 1.0, "C1"),
        ("density_error", r"max $|\rho - \rho_0|$ / $\rho_0$", 1.0, "C3"),
    ]
    for ax, (key, label, scale, colour) in zip(axes, rows):
        if key in ts:
            ax.plot(t, np.asarray(ts[key], dtype=float) * scale, color=colour, lw=1.2, label=key.replace("_", " "))
            ax.legend(loc="best", fontsize=8)
        else:
            ax.text(0.5, 0.5, f"no column '{key}'", transform=ax.transAxes, ha="center", va="center")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
    axes[-1].set_xlabel("time t (non-dimensional)")
    axes[0].set_title(f"{case_name}: time series of the fluid diagnostics")
    return _save(fig, path)


# ---------------------------------------------------------------------------- particles
def plot_particles(points, velocity, kind, path: str | Path, case_name: str, t: float, *,
                   dx: float | None = None, bounds: Sequence[float] | None = None,
                   reference_velocity: float = 1.0) -> Path:
    """Particles coloured by speed |u| / U_ref (fluid), walls in grey, bodies in dark grey."""
    pts = np.asarray(points, dtype=float)
    vel = np.asarray(velocity, dtype=float)
    kind = np.asarray(kind).ravel()
    speed = np.hypot(vel[:, 0], vel[:, 1]) / reference_velocity
    if bounds is None:
        bounds = (pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max())
    pw, ph = _panel_size(bounds)
    fig = _figure(pw + 2.2, ph + 1.5)
    ax = fig.add_subplot()
    span = max(bounds[1] - bounds[0], 1e-300)
    if dx is None:
        dx = span / max(np.sqrt(pts.shape[0]), 1.0)
    dx_points = pw * 72.0 * dx / span
    size = float(np.clip((0.9 * dx_points) ** 2, 0.05, 40.0))
    fluid = kind == 0
    for k, colour, label in ((1, WALL_GREY, "wall"), (2, "0.3", "body")):
        sel = kind == k
        if sel.any():
            ax.scatter(pts[sel, 0], pts[sel, 1], s=size, c=colour, marker="s", linewidths=0, label=label)
    if fluid.any():
        sc = ax.scatter(pts[fluid, 0], pts[fluid, 1], s=size, c=speed[fluid], cmap="viridis", marker="o",
                        linewidths=0, vmin=0.0, label="fluid")
        fig.colorbar(sc, ax=ax, label=r"$|\mathbf{u}|$ / $U_{ref}$", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L_ref")
    ax.set_ylabel("y / L_ref")
    ax.set_title(f"{case_name}: particles at t = {t:.4g}")
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=len(handles),
                  fontsize=8, markerscale=max(1.0, 6.0 / np.sqrt(size)), frameon=False)
    return _save(fig, path)


# ---------------------------------------------------------------------------- streamlines
def plot_streamlines(x, y, u, v, path: str | Path, case_name: str, t: float, *,
                     omega: np.ndarray | None = None, reference_velocity: float = 1.0,
                     reference_length: float = 1.0) -> Path:
    """Two panels: streamlines of the gridded velocity coloured by speed, vorticity contours.

    ``u``, ``v`` (and ``omega``) have shape (ny, nx) on the axes ``x`` (nx,), ``y`` (ny,);
    NaN marks cells outside the fluid. Vorticity is shown as omega L_ref / U_ref.
    """
    from .fields import vorticity

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    if omega is None:
        omega = vorticity(x, y, u, v)
    omega = omega * reference_length / reference_velocity
    speed = np.hypot(u, v) / reference_velocity
    bounds = (x[0], x[-1], y[0], y[-1])
    pw, ph = _panel_size(bounds, max_width=4.8, max_height=4.8)
    fig = _figure(2.0 * (pw + 1.9), ph + 1.2)
    ax1, ax2 = fig.subplots(1, 2, sharey=True)
    valid = np.isfinite(u) & np.isfinite(v)
    um = np.ma.array(np.where(valid, u, 0.0), mask=~valid)
    vm = np.ma.array(np.where(valid, v, 0.0), mask=~valid)
    sm = np.ma.array(np.where(valid, speed, 0.0), mask=~valid)
    if valid.any() and np.nanmax(speed) > 0:
        strm = ax1.streamplot(x, y, um, vm, color=sm, cmap="viridis", density=1.4, linewidth=0.8,
                              arrowsize=0.8)
        fig.colorbar(strm.lines, ax=ax1, label=r"$|\mathbf{u}|$ / $U_{ref}$", shrink=0.85)
    else:
        ax1.text(0.5, 0.5, "fluid at rest", transform=ax1.transAxes, ha="center", va="center")
    ax1.set_title(f"{case_name}: streamlines, t = {t:.4g}")
    finite = omega[np.isfinite(omega)]
    if finite.size and np.max(np.abs(finite)) > 0:
        vmax = float(np.percentile(np.abs(finite), 99.0)) or float(np.max(np.abs(finite)))
        from matplotlib.ticker import MaxNLocator

        levels = MaxNLocator(20, symmetric=True).tick_values(-vmax, vmax)  # round, symmetric levels
        cf = ax2.contourf(x, y, np.clip(omega, -vmax, vmax), levels=levels, cmap="RdBu_r", extend="both")
        ax2.contour(x, y, omega, levels=levels[::2], colors="k", linewidths=0.4)
        fig.colorbar(cf, ax=ax2, label=r"vorticity $\omega_z L_{ref} / U_{ref}$", shrink=0.85)
    else:
        ax2.text(0.5, 0.5, "no vorticity", transform=ax2.transAxes, ha="center", va="center")
    ax2.set_title(f"{case_name}: vorticity contours, t = {t:.4g}")
    for ax in (ax1, ax2):
        ax.set_xlim(bounds[0], bounds[1])
        ax.set_ylim(bounds[2], bounds[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x / L_ref")
    ax1.set_ylabel("y / L_ref")
    return _save(fig, path)


# ---------------------------------------------------------------------------- cavity
def plot_cavity_centrelines(profile: dict, path: str | Path, case_name: str, t: float, *,
                            ghia: dict | None = None, re: float | None = None) -> Path:
    """u(y) on x = 0.5 and v(x) on y = 0.5 (lid-speed units) against Ghia et al. (1982)."""
    fig = _figure(11.0, 5.0)
    ax1, ax2 = fig.subplots(1, 2)
    re_txt = f", Re = {re:.4g}" if re is not None else ""
    ax1.plot(profile["u"], profile["y"], "C0-", lw=1.5, label=f"SPH, t = {t:.4g}")
    ax2.plot(profile["x"], profile["v"], "C0-", lw=1.5, label=f"SPH, t = {t:.4g}")
    if ghia is not None:
        ax1.plot(ghia["u"], ghia["y"], "ks", mfc="none", ms=5, label="Ghia et al. (1982)")
        ax2.plot(ghia["x"], ghia["v"], "ks", mfc="none", ms=5, label="Ghia et al. (1982)")
    ax1.set_xlabel(r"$u / U_{lid}$")
    ax1.set_ylabel("y / side")
    ax1.set_ylim(0.0, 1.0)
    ax1.set_title("u on the vertical centreline x = 0.5")
    ax2.set_xlabel("x / side")
    ax2.set_ylabel(r"$v / U_{lid}$")
    ax2.set_xlim(0.0, 1.0)
    ax2.set_title("v on the horizontal centreline y = 0.5")
    fig.suptitle(f"{case_name}: lid-driven cavity centreline velocities{re_txt}, t = {t:.4g}")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


# ---------------------------------------------------------------------------- channel flows
def plot_channel_profiles(snapshots: Sequence[tuple[float, np.ndarray, np.ndarray]],
                          analytic: Callable[[np.ndarray, float], np.ndarray], width: float,
                          path: str | Path, case_name: str, *, u_ref: float = 1.0,
                          reference_name: str = "analytic") -> Path:
    """u(y) of the fluid particles at each snapshot (dots) against the start-up series (lines).

    ``snapshots``: (t, y, u) per snapshot; ``analytic(y, t)`` the series; velocities are shown
    as u / u_ref (the steady maximum) and heights as y / width.
    """
    from matplotlib import colormaps

    fig = _figure(6.4, 5.2)
    ax = fig.add_subplot()
    cmap = colormaps["viridis"]
    yy = np.linspace(0.0, width, 201)
    n = max(len(snapshots), 1)
    for k, (t, y, u) in enumerate(snapshots):
        colour = cmap(0.1 + 0.8 * k / max(n - 1, 1))
        ax.plot(analytic(yy, t) / u_ref, yy / width, "-", color=colour, lw=1.0, alpha=0.8, label=f"t = {t:.4g}")
        ax.plot(np.asarray(u) / u_ref, np.asarray(y) / width, "o", color=colour, ms=3.0, mfc="none", mew=0.6)
    ax.plot([], [], "ko", ms=3.0, mfc="none", mew=0.6, label="SPH fluid particles")
    ax.plot([], [], "k-", lw=1.0, label=reference_name)
    ax.set_xlabel(r"$u / u_{max}$ (steady maximum)")
    ax.set_ylabel("y / channel width")
    ax.set_ylim(0.0, 1.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{case_name}: u(y) against the {reference_name}", fontsize=10)
    return _save(fig, path)


# ---------------------------------------------------------------------------- Taylor-Green
def plot_taylor_green_decay(t, max_speed, path: str | Path, case_name: str, *, rate: float,
                            amplitude: float = 1.0, fitted_rate: float | None = None,
                            fitted_amplitude: float | None = None) -> Path:
    """max |u| / U against t on a log axis, with exp(-8 pi^2 nu t / L^2) and the fitted decay."""
    t = np.asarray(t, dtype=float)
    ms = np.asarray(max_speed, dtype=float)
    fig = _figure(6.4, 4.8)
    ax = fig.add_subplot()
    ok = np.isfinite(ms) & (ms > 0)
    ax.semilogy(t[ok], ms[ok] / amplitude, "C0-", lw=1.5, label="SPH max |u|")
    tt = np.linspace(t.min() if t.size else 0.0, t.max() if t.size else 1.0, 200)
    ax.semilogy(tt, np.exp(-rate * tt), "k--", lw=1.2,
                label=rf"analytic $e^{{-8\pi^2\nu t/L^2}}$, rate {rate:.4g}")
    if fitted_rate is not None and np.isfinite(fitted_rate):
        a0 = fitted_amplitude if fitted_amplitude is not None else amplitude
        ax.semilogy(tt, a0 / amplitude * np.exp(-fitted_rate * tt), "C3:", lw=1.2,
                    label=f"least-squares fit, rate {fitted_rate:.4g}")
    ax.set_xlabel("time t (non-dimensional)")
    ax.set_ylabel(r"max $|\mathbf{u}|$ / U")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{case_name}: Taylor-Green decay of the maximum speed")
    return _save(fig, path)


# ---------------------------------------------------------------------------- hydrostatic
def plot_hydrostatic_pressure(y, p, depth: float, g: float, path: str | Path, case_name: str, t: float,
                              *, interior: np.ndarray | None = None) -> Path:
    """Particle pressure p / (rho0 g H) against height y / H, with p = rho0 g (H - y)."""
    y = np.asarray(y, dtype=float)
    p = np.asarray(p, dtype=float)
    scale = g * depth
    fig = _figure(6.0, 5.2)
    ax = fig.add_subplot()
    if interior is None:
        interior = np.ones(y.size, dtype=bool)
    ax.plot(p[~interior] / scale, y[~interior] / depth, ".", color=WALL_GREY, ms=2.5,
            label="fluid particles near walls or surface")
    ax.plot(p[interior] / scale, y[interior] / depth, "C0.", ms=2.5, label="interior fluid particles")
    yy = np.linspace(0.0, depth, 50)
    ax.plot((depth - yy) / depth, yy / depth, "k-", lw=1.3, label=r"$p = \rho_0 g (H - y)$")
    ax.set_xlabel(r"pressure $p / (\rho_0 g H)$")
    ax.set_ylabel("height y / H (H: water depth)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{case_name}: hydrostatic pressure at t = {t:.4g}")
    return _save(fig, path)


def lowpass(t: np.ndarray, y: np.ndarray, cutoff: float) -> np.ndarray | None:
    """Zero-phase 4th-order Butterworth low-pass of a uniformly sampled signal (None if it cannot
    be applied: too few samples, or a cutoff above the Nyquist frequency).

    The ends are padded by odd extension over three periods of the cutoff (scipy's default pads
    15 samples): with the short pad the filter's start-up transient lands on the last samples,
    which are the last period that the force figures and fits look at."""
    from scipy.signal import butter, filtfilt

    t = np.asarray(t, dtype=float)
    if t.size < 30:
        return None
    fs = 1.0 / float(np.median(np.diff(t)))
    if not 0.0 < cutoff < 0.45 * fs:
        return None
    b, a = butter(4, cutoff / (0.5 * fs))
    pad = min(t.size - 1, max(15, int(round(3.0 * fs / cutoff))))
    return filtfilt(b, a, np.asarray(y, dtype=float), padlen=pad)


def plot_force_history(ts: dict[str, np.ndarray], body: str, path: str | Path, case_name: str, *,
                       period: float | None = None, cutoff_harmonics: float = 10.0) -> Path:
    """In-line and transverse force coefficients of one body against time (or periods).

    The raw signal carries the acoustic noise of weak compressibility (method.md section 9); for a
    periodic motion a zero-phase low-pass at ``cutoff_harmonics`` x f_osc is drawn over it, and
    both are labelled.
    """
    fig = _figure(8.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    t = np.asarray(ts["t"])
    x = t / period if period else t
    for key, colour in (("Cx", "C0"), ("Cy", "C1")):
        y = np.asarray(ts[f"{body}_{key}"])
        smooth = lowpass(t, y, cutoff_harmonics / period) if period else None
        label = f"$C_{key[1]}$ (F_dyn)"
        if smooth is None:
            ax.plot(x, y, lw=1.0, color=colour, label=f"{label}, raw")
        else:
            ax.plot(x, y, lw=0.5, color=colour, alpha=0.35, label=f"{label}, raw")
            ax.plot(x, smooth, lw=1.5, color=colour, label=f"{label}, low-pass {cutoff_harmonics:g} f_osc (zero-phase)")
    raw = np.abs(np.concatenate([np.asarray(ts[f"{body}_{k}"], dtype=float) for k in ("Cx", "Cy")]))
    raw = raw[np.isfinite(raw)]
    if raw.size > 100:  # keep the start-up impulse from flattening the rest of the record
        lim = 1.15 * float(np.percentile(raw, 99.5))
        if lim > 0:
            ax.set_ylim(-lim, lim)
    ax.set_xlabel("t / T" if period else "t U_ref / L_ref")
    ax.set_ylabel("force coefficient F / (0.5 rho0 U^2 L)")
    ax.set_title(f"{case_name}: force coefficients of {body}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


# ---------------------------------------------------------------------------- fields at phases
def plot_phase_fields(panels: Sequence[dict], path: str | Path, case_name: str, *, body: str,
                      reference_velocity: float = 1.0, reference_length: float = 1.0) -> Path:
    """Vorticity contours with streamlines over them, one panel per oscillation phase.

    Each panel is a dict with ``phase`` (degrees), ``t``, the grid axes ``x`` (nx,), ``y`` (ny,),
    ``u``, ``v``, ``omega`` (ny, nx; NaN outside the fluid) and ``solid`` (M, 2), the positions of the
    body's particles at that time (drawn grey). Vorticity is omega L_ref / U_ref, on one colour
    scale for all panels.
    """
    from matplotlib.ticker import MaxNLocator

    n = len(panels)
    if n == 0:
        raise ValueError("no panels to plot")
    b = (panels[0]["x"][0], panels[0]["x"][-1], panels[0]["y"][0], panels[0]["y"][-1])
    pw, ph = _panel_size(b, max_width=3.6, max_height=3.6)
    fig = _figure(n * (pw + 0.4) + 1.4, ph + 1.3)
    fig.set_layout_engine("constrained")  # a colour bar shared by all panels
    axes = np.atleast_1d(fig.subplots(1, n, sharey=True))
    scale = reference_length / reference_velocity
    finite = np.concatenate([p["omega"][np.isfinite(p["omega"])].ravel() * scale for p in panels])
    vmax = float(np.percentile(np.abs(finite), 99.0)) if finite.size else 1.0
    vmax = vmax or 1.0
    levels = MaxNLocator(20, symmetric=True).tick_values(-vmax, vmax)
    cf = None
    for ax, p in zip(axes, panels):
        om = p["omega"] * scale
        cf = ax.contourf(p["x"], p["y"], np.clip(om, -vmax, vmax), levels=levels, cmap="RdBu_r", extend="both")
        valid = np.isfinite(p["u"]) & np.isfinite(p["v"])
        um = np.ma.array(np.where(valid, p["u"], 0.0), mask=~valid)
        vm = np.ma.array(np.where(valid, p["v"], 0.0), mask=~valid)
        if valid.any():
            ax.streamplot(p["x"], p["y"], um, vm, color="k", density=1.0, linewidth=0.5, arrowsize=0.6)
        solid = np.asarray(p["solid"])
        if solid.size:
            ax.scatter(solid[:, 0], solid[:, 1], s=1.0, c=WALL_GREY, linewidths=0)
        ax.set_xlim(b[0], b[1])
        ax.set_ylim(b[2], b[3])
        ax.set_aspect("equal")
        ax.set_title(f"phase {p['phase']:.0f} deg (t = {p['t']:.4g})", fontsize=9)
        ax.set_xlabel("x")
    axes[0].set_ylabel("y")
    fig.colorbar(cf, ax=list(axes), label=r"$\omega_z L_{ref} / U_{ref}$", shrink=0.85)
    fig.suptitle(f"{case_name}: vorticity and streamlines around {body}", fontsize=10)
    return _save(fig, path)


def plot_towed_wake(x, y, u, v, path: str | Path, case_name: str, t: float, *, body: str, centre,
                    radius: float, direction=(1.0, 0.0), wake_length: float | None = None, reference_velocity: float = 1.0,
                    reference_length: float = 1.0) -> Path:
    """Body-frame streamlines over vorticity contours around a towed body.

    ``u``, ``v`` (ny, nx) are the body-frame velocity u - U_b on the axes ``x``, ``y`` (NaN outside
    the fluid); the body is drawn as a grey disc of ``radius`` at ``centre`` and, when given, the
    rear end of the recirculation bubble, ``wake_length`` diameters behind the body (against its
    direction of motion ``direction``), is marked.
    """
    from matplotlib.patches import Circle
    from matplotlib.ticker import MaxNLocator

    from .fields import vorticity

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    omega = vorticity(x, y, u, v) * reference_length / reference_velocity
    bounds = (x[0], x[-1], y[0], y[-1])
    pw, ph = _panel_size(bounds, max_width=7.0, max_height=4.5)
    fig = _figure(pw + 1.8, ph + 1.0)
    ax = fig.add_subplot(1, 1, 1)
    finite = omega[np.isfinite(omega)]
    if finite.size and np.max(np.abs(finite)) > 0:
        vmax = float(np.percentile(np.abs(finite), 99.0)) or float(np.max(np.abs(finite)))
        levels = MaxNLocator(20, symmetric=True).tick_values(-vmax, vmax)
        cf = ax.contourf(x, y, np.clip(omega, -vmax, vmax), levels=levels, cmap="RdBu_r", extend="both")
        fig.colorbar(cf, ax=ax, label=r"$\omega_z D / U$", shrink=0.85)
    valid = np.isfinite(u) & np.isfinite(v)
    if valid.any():
        um = np.ma.array(np.where(valid, u, 0.0), mask=~valid)
        vm = np.ma.array(np.where(valid, v, 0.0), mask=~valid)
        ax.streamplot(x, y, um, vm, color="k", density=1.6, linewidth=0.5, arrowsize=0.6)
    cx, cy = map(float, centre)
    ax.add_patch(Circle((cx, cy), radius, facecolor=WALL_GREY, edgecolor="k", lw=0.6, zorder=3))
    if wake_length is not None and np.isfinite(wake_length):
        e = np.asarray(direction, dtype=float) / np.hypot(*direction)
        s_end = radius + 2.0 * radius * wake_length
        ax.plot([cx - s_end * e[0]], [cy - s_end * e[1]], marker="x", color="C2", ms=8, mew=2, zorder=4,
                label=f"end of the recirculation in this snapshot, L/D = {wake_length:.3f}")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{case_name}: body-frame streamlines around {body}, t = {t:.4g}", fontsize=10)
    return _save(fig, path)


# ---------------------------------------------------------------------------- spectra and gauges
def plot_spectra(spectra: dict[str, dict], path: str | Path, case_name: str, *, max_harmonic: float = 6.0,
                 title: str = "") -> Path:
    """One panel per signal: the one-sided amplitude spectrum against f/f_osc (post/spectra.py),
    with the harmonics 1-4 marked and the mean and rms in the legend."""
    n = len(spectra)
    fig = _figure(7.0, 2.3 * max(n, 1) + 0.6)
    for k, (label, spec) in enumerate(spectra.items()):
        ax = fig.add_subplot(n, 1, k + 1)
        f, a = np.asarray(spec["f_over_fosc"]), np.asarray(spec["amplitude"])
        keep = f <= max_harmonic
        ax.plot(f[keep], a[keep], color="C0", lw=1.2,
                label=f"mean {spec['mean']:.3g}, rms {spec['rms']:.3g}, rms about mean {spec['rms_about_mean']:.3g}")
        for h, amp in enumerate(spec["harmonics"], start=1):
            ax.plot([h], [amp], "o", color="C3", ms=4)
        ax.set_ylabel(f"|{label}|")
        ax.set_xlim(0, max_harmonic)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
        if k == n - 1:
            ax.set_xlabel("f / f_osc")
    p0 = next(iter(spectra.values())) if spectra else {}
    fig.suptitle(title or f"{case_name}: amplitude spectra over {p0.get('periods', '?')} whole periods after "
                 f"{p0.get('skip_periods', '?')} (boxcar, mean removed; dots: harmonics 1-4)", fontsize=9)
    return _save(fig, path)


def plot_gauges(gauges: dict[str, np.ndarray], path: str | Path, case_name: str, *,
                period: float | None = None, length_label: str = "D") -> Path:
    """Free-surface elevation against time at every wave gauge (t / T when a period is given)."""
    fig = _figure(7.5, 3.6)
    ax = fig.add_subplot(1, 1, 1)
    t = np.asarray(gauges["t"])
    tt = t / period if period else t
    for name, eta in gauges.items():
        if name != "t":
            ax.plot(tt, eta, lw=1.0, label=name)
    ax.set_xlabel("t / T" if period else "t")
    ax.set_ylabel(f"elevation eta / {length_label}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4)
    ax.set_title(f"{case_name}: free-surface elevation at the wave gauges")
    return _save(fig, path)


def plot_dam_break_front(T, Z, references: dict, path: str | Path, case_name: str) -> Path:
    """Surge-front position Z = x/a against T = t sqrt(2g/a), with the experiments."""
    fig = _figure(6.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(T, Z, "-", color="C0", lw=1.5, label="sphdfib")
    styles = {"koshizuka_oka_1996": ("o", "Koshizuka & Oka (1996), experiment"),
              "martin_moyce_1952": ("s", "Martin & Moyce (1952), experiment"),
              "koshizuka_oka_1996_mps": ("x", "Koshizuka & Oka (1996), MPS")}
    t_max = max(3.5, float(np.nanmax(T)) if len(T) else 3.5)
    for name, (tr, zr) in references.items():
        marker, label = styles.get(name, ("^", name))
        keep = np.asarray(tr) <= t_max
        ax.plot(np.asarray(tr)[keep], np.asarray(zr)[keep], marker, mfc="none", ms=5, label=label)
    ax.axvline(3.0, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("T = t sqrt(2 g / a)")
    ax.set_ylabel("Z = x_front / a")
    ax.set_xlim(0, t_max)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{case_name}: surge front of the collapsing column")
    return _save(fig, path)

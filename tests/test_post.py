"""Tests of sphdfib.post: Shepard interpolation, vorticity, Ghia comparison, post_process.

Run directories are written by hand with the sphdfib.io writers (no solver run), with
particle fields set from the exact solutions, so every metric has a known value.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from sphdfib.analytic import poiseuille_startup, taylor_green
from sphdfib.case import parse_case
from sphdfib.io import CSVSeriesWriter, ParticleWriter, atomic_write_text
from sphdfib.post import ghia_errors, interpolate, interpolate_to_grid, load_ghia, post_process, vorticity
from sphdfib.post.cavity import GHIA_REYNOLDS
from sphdfib.post.fields import kernel_sum, shepard_interpolate


# ---------------------------------------------------------------------------- helpers
def lattice(x0, x1, y0, y1, dx):
    nx, ny = int(round((x1 - x0) / dx)), int(round((y1 - y0) / dx))
    gx, gy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dx)
    return np.column_stack([gx.ravel(), gy.ravel()])


def particles(case):
    """Fluid lattice in the box plus wall layers outside it (the geometry convention)."""
    d, dx = case.domain, case.dx
    t = case.wall_layers * dx
    fluid = lattice(0.0, d.length, 0.0, case.water_depth if d.fill_height else d.height, dx)
    walls = []
    w = case.walls
    y_lo = -t if w.bottom else 0.0
    y_hi = d.height + t if w.top else d.height
    if w.bottom:
        walls.append(lattice(0.0, d.length, -t, 0.0, dx))
    if w.top:
        walls.append(lattice(0.0, d.length, d.height, d.height + t, dx))
    if w.left:
        walls.append(lattice(-t, 0.0, y_lo, y_hi, dx))
    if w.right:
        walls.append(lattice(d.length, d.length + t, y_lo, y_hi, dx))
    pts = np.vstack([fluid] + walls)
    kind = np.concatenate([np.zeros(len(fluid), np.int32)] + [np.ones(len(b), np.int32) for b in walls])
    return pts, kind


def write_run(path, case, snapshots, rows):
    """case.toml, timeseries.csv and particles.vtkhdf of a hand-made run.

    ``snapshots``: list of (t, points (N, 2), velocity (N, 2), pressure (N,), kind (N,)).
    """
    path.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path / "case.toml", case.to_toml())
    with CSVSeriesWriter(path / "timeseries.csv",
                         ["step", "t", "dt", "max_speed", "density_error", "kinetic_energy"]) as ts:
        for row in rows:
            ts.append(row)
    with ParticleWriter(path / "particles.vtkhdf") as pw:
        for t, pts, vel, p, kind in snapshots:
            n = len(pts)
            pw.write(t, pts, {"velocity": vel, "density": np.ones(n), "pressure": p,
                              "mass": np.full(n, case.dx**2), "kind": kind, "id": np.arange(n, dtype=np.int64)})
    return path


def rows_from(times, max_speed, dt=0.01):
    return [{"step": k, "t": t, "dt": dt, "max_speed": m, "density_error": 1e-4 * k, "kinetic_energy": 0.5 * m * m}
            for k, (t, m) in enumerate(zip(times, max_speed))]


def case_of(reference, **sections):
    data = {"case": {"name": f"test_{reference}", "reference": reference}, "fluid": {"reynolds": 10.0},
            "numerics": {"spacing": 0.05}, "time": {"end": 1.0}}
    for key, value in sections.items():
        data.setdefault(key, {}).update(value)
    return parse_case(data)


def strict_json(path):
    def bad(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(path.read_text(), parse_constant=bad)


def ghia_field(re, pts):
    """u = U(y), v = V(x): cubic splines through Ghia's own table, boundary points included."""
    g = load_ghia(re)
    return np.column_stack([CubicSpline(g["y"], g["u"])(pts[:, 1]), CubicSpline(g["x"], g["v"])(pts[:, 0])])


# ---------------------------------------------------------------------------- fields
def test_shepard_reproduces_linear_field_in_lattice_interior():
    dx, h = 0.05, 0.1
    pts = lattice(0.0, 1.0, 0.0, 1.0, dx)
    f = lambda x, y: 1.0 + 2.0 * x - 3.0 * y  # noqa: E731
    vals = np.column_stack([f(pts[:, 0], pts[:, 1]), -f(pts[:, 1], pts[:, 0])])
    m, rho = np.full(len(pts), dx * dx), np.ones(len(pts))
    inner = pts[(np.abs(pts - 0.5) < 0.25).all(axis=1)]
    # particle positions, cell corners and edge midpoints: the lattice is symmetric about them
    for shift in ((0.0, 0.0), (dx / 2, dx / 2), (dx / 2, 0.0), (0.0, dx / 2)):
        tg = inner + shift
        out = interpolate(tg, pts, vals, m, rho, h)
        np.testing.assert_allclose(out[:, 0], f(tg[:, 0], tg[:, 1]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[:, 1], -f(tg[:, 1], tg[:, 0]), rtol=0, atol=1e-12)
    # arbitrary interior points: only the lattice quadrature error of the first moment remains
    tg = 0.25 + 0.5 * np.random.default_rng(1).random((300, 2))
    err = np.abs(interpolate(tg, pts, vals[:, 0], m, rho, h) - f(tg[:, 0], tg[:, 1]))
    assert err.max() < 1e-3 * 3.0


def test_shepard_constant_near_walls_nan_outside_kinds_and_periodic():
    dx, h = 0.05, 0.1
    pts = lattice(0.0, 1.0, 0.0, 1.0, dx)
    wall = lattice(0.0, 1.0, -0.15, 0.0, dx)
    allp = np.vstack([pts, wall])
    kind = np.r_[np.zeros(len(pts)), np.ones(len(wall))]
    vals = np.r_[np.full(len(pts), 2.5), np.full(len(wall), -7.0)]
    m, rho = np.full(len(allp), dx * dx), np.ones(len(allp))
    tg = np.array([[0.5, 0.01], [0.5, 0.99], [0.02, 0.5], [0.5, 1.5], [-1.0, -1.0]])
    out, s = interpolate(tg, allp, vals, m, rho, h, kind=kind, return_weight=True)  # fluid only
    np.testing.assert_allclose(out[:3], 2.5, rtol=1e-14)  # Shepard keeps constants, even on the faces
    assert np.isnan(out[3:]).all() and s[3] == 0.0
    both = interpolate(tg[:1], allp, vals, m, rho, h, kind=kind, kinds=(0, 1))
    assert -7.0 < both[0] < 2.5  # walls now contribute
    # periodic images: the kernel sum on the face x = 0 is that of the interior
    s_open = kernel_sum([[0.0, 0.5]], pts, m[: len(pts)], rho[: len(pts)], h)
    s_per = kernel_sum([[0.0, 0.5], [1.0, 0.5]], pts, m[: len(pts)], rho[: len(pts)], h, period=(1.0, 0.0))
    assert s_open[0] < 0.7 and abs(s_per[0] - 1.0) < 0.02 and abs(s_per[1] - s_per[0]) < 1e-12
    g = np.sin(2 * np.pi * pts[:, 0])
    per = shepard_interpolate([[0.0, 0.5], [0.999, 0.5]], pts, g, m[: len(pts)], h, period=(1.0, 0.0))
    assert abs(per[0]) < 1e-12 and abs(per[1] - math.sin(2 * math.pi * 0.999)) < 0.02


def test_vorticity_of_solid_body_rotation_is_twice_omega():
    omega = 1.7
    x, y = np.linspace(-1, 1, 41), np.linspace(-0.5, 0.8, 27)
    gx, gy = np.meshgrid(x, y)
    np.testing.assert_allclose(vorticity(x, y, -omega * gy, omega * gx), 2 * omega, rtol=1e-12)
    # through the particles: Shepard grid (cell centres of the lattice) then numpy.gradient
    dx = 0.05
    pts = lattice(0.0, 1.0, 0.0, 1.0, dx)
    vel = np.column_stack([-omega * (pts[:, 1] - 0.5), omega * (pts[:, 0] - 0.5)])
    xs, ys, grid = interpolate_to_grid(pts, vel, np.full(len(pts), dx * dx), np.ones(len(pts)), 2 * dx,
                                       (0.0, 1.0, 0.0, 1.0), spacing=dx)
    assert grid.shape == (20, 20, 2)
    w = vorticity(xs, ys, grid[..., 0], grid[..., 1])
    np.testing.assert_allclose(w[5:-5, 5:-5], 2 * omega, rtol=1e-10)


# ---------------------------------------------------------------------------- Ghia
def test_load_ghia_tables(data_dir):
    for re in GHIA_REYNOLDS:
        g = load_ghia(re)
        assert len(g["y"]) == len(g["u"]) == 17 and len(g["x"]) == len(g["v"]) == 17
        assert g["y"][0] == 0.0 and g["y"][-1] == 1.0 and g["u"][-1] == 1.0 and g["v"][-1] == 0.0
        shared = load_ghia(re, data_dir)  # the shared copy is the packaged one
        for key in ("y", "u", "x", "v"):
            np.testing.assert_array_equal(shared[key], g[key])
    with pytest.raises(ValueError):
        load_ghia(250)


def test_ghia_errors_zero_for_ghia_field_and_positive_when_perturbed():
    dx = 0.01
    pts = lattice(0.0, 1.0, 0.0, 1.0, dx)
    lid = lattice(0.0, 1.0, 1.0, 1.04, dx)
    allp = np.vstack([pts, lid])
    kind = np.r_[np.zeros(len(pts), int), np.ones(len(lid), int)]
    vel = np.vstack([ghia_field(100, pts), np.tile([5.0, 0.0], (len(lid), 1))])  # walls must not count
    m, rho = np.full(len(allp), dx * dx), np.ones(len(allp))
    err = ghia_errors(allp, vel, m, rho, kind, 2 * dx, 100)
    assert err["n_u"] == 15 and err["n_v"] == 15  # the boundary points 0 and 1 are excluded
    assert np.all((err["y"] > 0) & (err["y"] < 1)) and np.all((err["x"] > 0) & (err["x"] < 1))
    # only the O(h^2 u'') smoothing of the kernel remains
    assert err["u_rms"] < 2e-3 and err["v_rms"] < 2e-3 and err["u_max"] < 5e-3 and err["v_max"] < 5e-3
    bad = vel.copy()
    bad[: len(pts), 0] += 0.05 * np.sin(np.pi * pts[:, 1])
    bad[: len(pts), 1] -= 0.03
    worse = ghia_errors(allp, bad, m, rho, kind, 2 * dx, 100)
    assert worse["u_rms"] > 0.02 and worse["v_rms"] > 0.025
    # lid speed and cavity size scale out
    scaled = ghia_errors(allp * 2.0, vel * 3.0, m * 4.0, rho, kind, 4 * dx, 100, lid_speed=3.0, side=2.0)
    assert abs(scaled["u_rms"] - err["u_rms"]) < 1e-12 and abs(scaled["v_rms"] - err["v_rms"]) < 1e-12


# ---------------------------------------------------------------------------- post_process
def test_post_process_ghia_run(tmp_path):
    case = case_of("ghia1982", fluid={"reynolds": 100.0}, numerics={"spacing": 0.02},
                   walls={"bottom": {}, "left": {}, "right": {}, "top": {"velocity": [1.0, 0.0]}})
    pts, kind = particles(case)
    vel = np.zeros((len(pts), 2))
    fluid = kind == 0
    vel[fluid] = ghia_field(100, pts[fluid])
    vel[pts[:, 1] > 1.0, 0] = 1.0
    snaps = [(0.0, pts, np.zeros_like(vel), np.zeros(len(pts)), kind),
             (1.0, pts, vel, np.zeros(len(pts)), kind)]
    run = write_run(tmp_path / "cavity", case, snaps, rows_from([0.0, 0.5, 1.0], [0.0, 0.9, 1.0]))
    s = post_process(run)
    on_disk = strict_json(run / "summary.json")
    assert on_disk == json.loads(json.dumps(s))
    assert s["case"] == "test_ghia1982" and s["reference"] == "ghia1982" and s["final_time"] == 1.0
    assert set(s["validation"]) == {"u_rms", "v_rms"}
    for m in s["validation"].values():
        assert m["tolerance"] == 0.02 and m["pass"] and m["value"] < 0.015
    assert s["passed"] is True and s["snapshots"] == 2
    assert s["details"]["ghia1982"]["n_u"] == 15
    vortex = s["details"]["ghia1982"]["primary_vortex"]  # reported beside Ghia's Table III
    assert set(vortex) == {"x", "y", "psi", "ghia_x", "ghia_y", "ghia_psi", "distance", "psi_error"}
    assert 0.0 < vortex["x"] < 1.0 and 0.0 < vortex["y"] < 1.0 and vortex["psi"] < 0.0
    assert (vortex["ghia_x"], vortex["ghia_y"]) == (0.6172, 0.7344)
    for name in ("timeseries", "particles", "streamlines", "cavity_centrelines"):
        png = run / "figures" / f"{name}.png"
        assert f"figures/{name}.png" in s["figures"] and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_post_process_ghia_run_with_the_lid_in_minus_x_is_compared_mirrored(tmp_path):
    """A lid moving in -x over the mirror image of the +x flow gives the same RMS errors and the
    same primary vortex, in the mirrored frame (the vortex from the mirrored gridded velocity)."""
    results = []
    for sign in (1.0, -1.0):
        case = case_of("ghia1982", fluid={"reynolds": 100.0}, numerics={"spacing": 0.02},
                       walls={"bottom": {}, "left": {}, "right": {}, "top": {"velocity": [sign, 0.0]}})
        pts, kind = particles(case)
        assert np.allclose(np.sort(pts[:, 0]), np.sort(1.0 - pts[:, 0]))  # a lattice symmetric in x
        vel = np.zeros((len(pts), 2))
        fluid = kind == 0
        seen = pts[fluid] if sign > 0 else np.column_stack([1.0 - pts[fluid, 0], pts[fluid, 1]])
        vel[fluid] = ghia_field(100, seen) * np.array([sign, 1.0])
        vel[pts[:, 1] > 1.0, 0] = sign
        snaps = [(0.0, pts, np.zeros_like(vel), np.zeros(len(pts)), kind),
                 (1.0, pts, vel, np.zeros(len(pts)), kind)]
        run = write_run(tmp_path / f"cavity{sign:+.0f}", case, snaps, rows_from([0.0, 0.5, 1.0], [0.0, 0.9, 1.0]))
        results.append(post_process(run, figures=False))
    plus, minus = results
    for name in ("u_rms", "v_rms"):
        assert minus["validation"][name]["value"] == pytest.approx(plus["validation"][name]["value"], abs=1e-12)
    vp, vm = plus["details"]["ghia1982"]["primary_vortex"], minus["details"]["ghia1982"]["primary_vortex"]
    for key in ("x", "y", "psi"):
        assert vm[key] == pytest.approx(vp[key], abs=1e-9)


def test_post_process_poiseuille_run(tmp_path):
    case = case_of("poiseuille", domain={"length": 0.5, "height": 1.0, "periodic_x": True},
                   walls={"bottom": {}, "top": {}}, fluid={"reynolds": 10.0, "body_force": [0.8, 0.0]},
                   numerics={"spacing": 0.025})
    pts, kind = particles(case)
    fluid = kind == 0
    times = [0.0, 0.1, 0.3]
    snaps = []
    for t in times:
        vel = np.zeros((len(pts), 2))
        vel[fluid, 0] = poiseuille_startup(pts[fluid, 1], t, 1.0, 0.8, case.nu)
        snaps.append((t, pts, vel, np.zeros(len(pts)), kind))
    run = write_run(tmp_path / "pois", case, snaps, rows_from(times, [0.0, 0.08, 0.23]))
    s = post_process(run)
    m = s["validation"]["u_linf"]
    assert m["tolerance"] == 0.02 and m["value"] < 1e-6 and m["pass"] and s["passed"] is True
    assert [e["t"] for e in s["details"]["poiseuille"]["snapshots"]] == [0.1, 0.3]  # t > 0 only
    assert abs(s["details"]["poiseuille"]["u_max_steady"] - 1.0) < 1e-12  # F L^2 / (8 nu)
    assert {"figures/velocity_profiles.png", "figures/timeseries.png"} <= set(s["figures"])
    assert all((run / f).is_file() for f in s["figures"])
    strict_json(run / "summary.json")
    # a perturbed run fails, and figures=False writes only the summary
    snaps[-1][2][fluid, 0] += 0.05
    bad = write_run(tmp_path / "bad", case, snaps, rows_from(times, [0.0, 0.08, 0.23]))
    s2 = post_process(bad, figures=False)
    assert abs(s2["validation"]["u_linf"]["value"] - 0.05) < 1e-6 and s2["passed"] is False
    assert s2["figures"] == [] and not (bad / "figures").exists() and (bad / "summary.json").is_file()


def test_post_process_taylor_green_and_hydrostatic(tmp_path):
    tg = case_of("taylor_green", domain={"periodic_x": True, "periodic_y": True},
                 fluid={"reynolds": 100.0, "initial_condition": "taylor_green"})
    pts, kind = particles(tg)
    rate = 8 * math.pi**2 * tg.nu
    times = np.linspace(0.0, 1.0, 11)
    u, v, _ = taylor_green(pts[:, 0], pts[:, 1], 1.0, 1.0, 1.0, tg.nu)
    snaps = [(1.0, pts, np.column_stack([u, v]), np.zeros(len(pts)), kind)]
    run = write_run(tmp_path / "tg", tg, snaps, rows_from(times, np.exp(-rate * times)))
    s = post_process(run)
    assert "figures/taylor_green_decay.png" in s["figures"] and all((run / f).is_file() for f in s["figures"])
    assert s["validation"]["decay_rate_error"]["value"] < 1e-9
    assert s["validation"]["velocity_l1_error"]["value"] < 1e-12 and s["passed"] is True

    hs = case_of("hydrostatic", domain={"height": 1.2, "fill_height": 1.0},
                 walls={"bottom": {}, "left": {}, "right": {}}, fluid={"gravity": [0.0, -2.0]})
    pts, kind = particles(hs)
    p = np.where(kind == 0, 2.0 * (1.0 - pts[:, 1]), 0.0)
    snaps = [(0.5, pts, np.zeros((len(pts), 2)), p, kind)]
    run = write_run(tmp_path / "hs", hs, snaps, rows_from([0.0, 0.5], [0.0, 0.0]))
    s = post_process(run)
    assert "figures/hydrostatic_pressure.png" in s["figures"] and all((run / f).is_file() for f in s["figures"])
    assert s["validation"]["pressure_error"]["value"] < 1e-12 and s["validation"]["max_speed"]["value"] == 0.0
    assert s["validation"]["pressure_error"]["tolerance"] == 0.02 and s["validation"]["max_speed"]["tolerance"] == 0.01
    assert s["passed"] is True


def test_post_process_skips_gracefully(tmp_path):
    # no reference; no time series
    case = case_of("none", walls={"bottom": {}})
    pts, kind = particles(case)
    run = write_run(tmp_path / "none", case, [(0.0, pts, np.zeros((len(pts), 2)), np.zeros(len(pts)), kind)], [])
    (run / "timeseries.csv").unlink()
    s = post_process(run, figures=False)
    assert s["validation"] == {} and s["passed"] is None and s["notes"]
    assert s["final_time"] == 0.0
    # a cavity at an untabulated Re, and a data_dir without the table: notes, no exception
    cav = case_of("ghia1982", fluid={"reynolds": 250.0}, numerics={"spacing": 0.05},
                  walls={"bottom": {}, "left": {}, "right": {}, "top": {"velocity": [1.0, 0.0]}})
    pts, kind = particles(cav)
    run = write_run(tmp_path / "cav", cav, [(1.0, pts, np.zeros((len(pts), 2)), np.zeros(len(pts)), kind)],
                    rows_from([0.0, 1.0], [0.0, 1.0]))
    s = post_process(run, figures=False)
    assert s["validation"] == {} and any("not tabulated" in n for n in s["notes"])
    strict_json(run / "summary.json")
    # a data_dir without the table falls back to the packaged copy, with a note
    cav = case_of("ghia1982", fluid={"reynolds": 100.0}, numerics={"spacing": 0.05},
                  walls={"bottom": {}, "left": {}, "right": {}, "top": {"velocity": [1.0, 0.0]}})
    run = write_run(tmp_path / "cav100", cav, [(1.0, pts, np.zeros((len(pts), 2)), np.zeros(len(pts)), kind)],
                    rows_from([0.0, 1.0], [0.0, 1.0]))
    s = post_process(run, data_dir=tmp_path / "nowhere", figures=False)
    assert set(s["validation"]) == {"u_rms", "v_rms"} and s["passed"] is False  # fluid at rest
    assert any("packaged copy" in n for n in s["notes"])


def test_post_process_non_finite_metric_is_a_failure_not_nan_json(tmp_path):
    case = case_of("couette", domain={"length": 0.5, "height": 1.0, "periodic_x": True},
                   walls={"bottom": {}, "top": {"velocity": [1.0, 0.0]}}, numerics={"spacing": 0.025})
    pts, kind = particles(case)
    vel = np.zeros((len(pts), 2))
    vel[0, 0] = np.nan  # a diverged particle
    run = write_run(tmp_path / "nan", case, [(0.5, pts, vel, np.zeros(len(pts)), kind)],
                    rows_from([0.0, 0.5], [0.0, 1.0]))
    s = post_process(run, figures=False)
    assert "u_linf" not in s["validation"] and s["passed"] is False
    assert any("u_linf" in n and "not computable" in n for n in s["notes"])
    strict_json(run / "summary.json")


def test_lowpass_keeps_the_harmonics_below_the_cutoff_up_to_the_end_of_the_record():
    """A Morison-shaped force plus noise at 37 f_osc, low-passed at 10 f_osc: the noise goes and
    the signal stays, to 0.5 % of its amplitude, in the last period as well as in the middle
    (the default 15-sample pad of filtfilt left an end transient of 16 % there)."""
    from sphdfib.post.plots import lowpass

    t = np.arange(0, 35201, 5) * (0.25 * 0.05 / 22)  # the Dütsch D/dx = 40 record to t = 20
    phase = 2 * np.pi * t / 5.0
    signal = 2.1 * np.abs(np.cos(phase)) * np.cos(phase) - 2.86 * np.sin(phase)
    smooth = lowpass(t, signal + 0.5 * np.sin(37 * phase), 10.0 / 5.0)
    error = np.abs(smooth - signal) / np.max(np.abs(signal))
    assert error[t > 15.0].max() < 0.005
    assert error[(t > 5.0) & (t < 15.0)].max() < 0.005
    assert lowpass(t[:20], signal[:20], 2.0) is None  # too few samples
    assert lowpass(t, signal, 1e6) is None  # above the Nyquist frequency

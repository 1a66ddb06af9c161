"""Immersed bodies: shapes, motions, forcing and loads (method.md sections 1 and 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sphdfib.bodies import Circle, Harmonic, Polygon, Rectangle, Rotation, Tabulated, Towing, UserMotion
from sphdfib.case import CaseError, parse_case
from sphdfib.geometry import build_particles
from sphdfib.particles import BODY
from sphdfib.simulation import Simulation

BOX = {
    "case": {"name": "body"},
    "domain": {"length": 8.0, "height": 8.0, "periodic_x": True, "periodic_y": True},
    "fluid": {"reynolds": 100.0},
    "numerics": {"spacing": 0.1, "h_over_dx": 1.5},
    "time": {"end": 0.3},
}


def _case(body=None, **sections):
    data = {k: dict(v) for k, v in BOX.items()}
    for k, v in sections.items():
        data[k] = {**data.get(k, {}), **v}
    data["bodies"] = {"cyl": body or {"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0]}}
    return parse_case(data)


# ------------------------------------------------------------------ shapes
@pytest.mark.parametrize("radius, dx", [(0.5, 0.05), (0.5, 0.03), (1.3, 0.1)])
def test_circle_rings_have_exact_volume_and_stay_inside(radius, dx):
    x, y, vol = Circle(radius).fill(dx)
    assert vol.sum() == pytest.approx(math.pi * radius**2, rel=1e-12)
    r = np.hypot(x, y)
    assert r.max() == pytest.approx(radius - 0.5 * dx)
    assert np.all(vol > 0.3 * dx * dx) and np.all(vol < 2.0 * dx * dx)


def test_rectangle_and_polygon_fill_and_signed_distance():
    x, y, vol = Rectangle(1.0, 0.5).fill(0.05)
    assert vol.sum() == pytest.approx(0.5) and np.abs(x).max() < 0.5 and np.abs(y).max() < 0.25
    rect = Rectangle(1.0, 0.5)
    np.testing.assert_allclose(rect.signed_distance(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.5])),
                               [-0.25, 0.5, 0.25])
    tri = Polygon(((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)))
    assert tri.area == pytest.approx(0.5)
    x, y, vol = tri.fill(0.02)
    assert vol.sum() == pytest.approx(0.5) and np.all(tri.signed_distance(x, y) < 0)
    assert tri.signed_distance(np.array([2.0]), np.array([0.0]))[0] == pytest.approx(1.0)
    circ = Circle(0.5)
    np.testing.assert_allclose(circ.signed_distance(np.array([0.0, 1.0]), np.array([0.0, 0.0])), [-0.5, 0.5])


@pytest.mark.parametrize("shape", [Circle(0.5), Rectangle(1.0, 0.4),
                                   Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (1.0, 2.0), (1.0, 1.0), (0.0, 1.0)))])
def test_surface_offset_reaches_the_nearest_surface_point(shape):
    """From every body particle, the offset lands on the boundary (signed distance 0) and is as
    long as the particle is deep (the nearest point)."""
    x, y, _ = shape.fill(0.05)
    ox, oy = shape.surface_offset(x, y)
    depth = -shape.signed_distance(x, y)
    off = np.hypot(ox, oy)
    centre = np.hypot(x, y) == 0.0 if isinstance(shape, Circle) else np.zeros(x.size, bool)
    np.testing.assert_allclose(shape.signed_distance(x + ox, y + oy)[~centre], 0.0, atol=1e-12)
    np.testing.assert_allclose(off[~centre], depth[~centre], rtol=1e-12)


def test_surface_offset_of_a_shape_given_only_by_its_signed_distance():
    """A user shape without ``surface_offset`` gets -phi grad(phi) from its signed distance."""
    from sphdfib.bodies import surface_offset

    class Disk:  # only what the Shape protocol requires for placement
        size = 1.0

        def signed_distance(self, x, y):
            return np.hypot(x, y) - 0.5

    x, y, _ = Circle(0.5).fill(0.05)
    ox, oy = surface_offset(Disk(), x, y)
    ex, ey = Circle(0.5).surface_offset(x, y)
    np.testing.assert_allclose(ox, ex, atol=1e-8)
    np.testing.assert_allclose(oy, ey, atol=1e-8)


@pytest.mark.parametrize("vertices", [((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)),
                                      ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (1.0, 2.0), (1.0, 1.0), (0.0, 1.0))])
def test_polygon_layers_conform_to_every_edge_and_keep_the_area(vertices):
    """The outermost forced particles sit dx/2 inside every edge, the slanted hypotenuse and the
    L's re-entrant corner included (a lattice cut by the boundary leaves them anywhere in 0..dx),
    the volumes are about dx^2, and they sum to the area."""
    poly, dx = Polygon(vertices), 0.05
    x, y, vol = poly.fill(dx)
    depth = -poly.signed_distance(x, y)
    assert vol.sum() == pytest.approx(poly.area, rel=1e-12)
    assert depth.min() == pytest.approx(0.5 * dx, rel=1e-9)
    assert np.all(vol > 0.9 * dx * dx) and np.all(vol < 1.1 * dx * dx)
    # every layer k sits (k + 1/2) dx deep (the arcs round a re-entrant corner are polygons of 32
    # segments a quarter: 0.3 % of dx), except the last, central particles
    layer = np.round(depth / dx - 0.5)
    assert np.mean(np.abs(depth / dx - 0.5 - layer) < 0.005) > 0.97


# ------------------------------------------------------------------ motions
def _numerical_derivatives(motion, t, h=1e-5):
    s0, sp, sm = motion.state(t), motion.state(t + h), motion.state(t - h)
    return ((sp.x - sm.x) / (2 * h), (sp.y - sm.y) / (2 * h), (sp.u - sm.u) / (2 * h), (sp.v - sm.v) / (2 * h),
            (sp.theta - sm.theta) / (2 * h), (sp.omega - sm.omega) / (2 * h)), s0


def test_harmonic_kc_and_dutsch_phase_convention():
    kc, d, um = 5.0, 1.0, 1.0
    m = Harmonic.from_kc((4.0, 4.0), kc, d, um)
    assert m.amplitude == pytest.approx(kc * d / (2 * math.pi))
    assert m.period == pytest.approx(kc * d / um)  # T = KC in units of D/U_m
    assert m.max_velocity == pytest.approx(um)
    t180 = 0.5 * m.period  # phase 180 deg: at x0 moving in +x at U_m
    s = m.state(t180)
    assert s.x == pytest.approx(4.0) and s.u == pytest.approx(um) and s.ax == pytest.approx(0.0, abs=1e-12)
    s = m.state(0.25 * m.period)  # 90 deg: x0 - A, at rest, a = A w^2
    assert s.x == pytest.approx(4.0 - m.amplitude) and s.u == pytest.approx(0.0, abs=1e-12)
    assert s.ax == pytest.approx(m.amplitude * (2 * math.pi / m.period) ** 2)
    for t in (0.1, 1.3, 3.7):
        (dx, dy, du, dv, _, _), s = _numerical_derivatives(m, t)
        assert dx == pytest.approx(s.u, abs=1e-8) and du == pytest.approx(s.ax, abs=1e-6)


@pytest.mark.parametrize("motion", [Towing((1.0, 2.0), (1.5, -0.5), ramp_time=1.0), Rotation((0.0, 0.0), 2.0, 0.7),
                                    UserMotion(lambda t: (math.sin(t), t * t, 0.1 * t))])
def test_motions_are_consistent_and_smooth(motion):
    for t in (0.2, 0.69, 0.71, 1.0, 2.5):
        (dx, dy, du, dv, dth, dom), s = _numerical_derivatives(motion, t)
        assert dx == pytest.approx(s.u, abs=1e-6) and dy == pytest.approx(s.v, abs=1e-6)
        assert du == pytest.approx(s.ax, abs=1e-4) and dv == pytest.approx(s.ay, abs=1e-4)
        assert dth == pytest.approx(s.omega, abs=1e-6) and dom == pytest.approx(s.alpha, abs=1e-4)
    s = motion.state(0.0)
    if not isinstance(motion, UserMotion):  # smooth start: at rest, no jump in acceleration
        assert s.u == s.v == s.omega == 0.0 and s.ax == s.ay == s.alpha == 0.0


def test_tabulated_motion_and_its_errors(tmp_path):
    t = np.linspace(0, 2, 201)
    f = tmp_path / "motion.csv"
    np.savetxt(f, np.column_stack([t, np.sin(t), 0 * t]), delimiter=",", header="t,x,y", comments="")
    m = Tabulated(f, offset=(1.0, 1.0))
    s = m.state(1.0)
    assert s.x == pytest.approx(1.0 + math.sin(1.0), abs=1e-8) and s.u == pytest.approx(math.cos(1.0), abs=1e-5)
    assert s.ax == pytest.approx(-math.sin(1.0), abs=1e-3)
    with pytest.raises(ValueError, match="does not exist"):
        Tabulated(tmp_path / "missing.csv")
    f.write_text("t,x,y\n0,0,0\n1,0,0\n0.5,0,0\n2,0,0\n")
    with pytest.raises(ValueError, match="not strictly increasing"):
        Tabulated(f)
    f.write_text("t,x\n0,0\n1,0\n2,0\n3,0\n")
    with pytest.raises(ValueError, match="needs the columns t, x, y"):
        Tabulated(f)


# ------------------------------------------------------------------ forcing and loads
def test_body_at_rest_in_fluid_at_rest_feels_no_load():
    sim = Simulation(_case())
    for _ in range(30):
        sim.advance()
        ld = sim.scheme.loads[0]
        assert ld.fx == 0.0 and ld.fy == 0.0 and ld.moment == 0.0
    assert sim.ps.count(BODY) > 0


def test_body_moving_with_uniform_periodic_flow_feels_no_force():
    body = {"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0],
            "motion": {"type": "towing", "velocity": [1.0, 0.5], "ramp_time": 0.0}}
    sim = Simulation(_case(body, fluid={"initial_condition": "uniform", "initial_velocity": [1.0, 0.5]}))
    for _ in range(60):  # crosses cell boundaries and, for some particles, the periodic edge
        sim.advance()
        ld = sim.scheme.loads[0]
        assert abs(ld.fx) < 1e-12 and abs(ld.fy) < 1e-12


@pytest.mark.parametrize("body_velocity, body_eta", [("forced", "sharp"), ("extrapolated", "sharp"),
                                                     ("forced", "smoothed")])
def test_load_balance_and_enclosed_fluid_inertia(body_velocity, body_eta):
    """Sum_i m_i (u_i^{n+1} - u_i^n)/dt = -F_virtual to round-off (every pair term is
    antisymmetric; checked with the non-conservative viscous correction off), and
    F_dyn - F_virtual = M_int (U^{n+1} - U^n)/dt exactly."""
    body = {"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0], "motion": {"type": "harmonic", "kc": 5.0}}
    case = _case(body, numerics={"viscous_correction": 0.0, "body_viscous_velocity": body_velocity,
                                 "body_eta": body_eta})
    sim = Simulation(case)
    motion = sim.scheme.bodies[0].motion
    worst = 0.0
    for _ in range(150):
        ps = sim.ps
        p0 = np.array([np.sum(ps.mass * ps.u), np.sum(ps.mass * ps.v)])
        t0 = sim.t
        sim.advance()
        ps = sim.ps
        p1 = np.array([np.sum(ps.mass * ps.u), np.sum(ps.mass * ps.v)])
        ld = sim.scheme.loads[0]
        residual = (p1 - p0) / sim.dt + np.array([ld.fx_virtual, ld.fy_virtual])
        worst = max(worst, np.abs(residual).max() / max(abs(ld.fx_virtual), 1e-3))
        inertia = math.pi * 0.25 * (motion.state(sim.t).u - motion.state(t0).u) / sim.dt
        assert ld.fx - ld.fx_virtual == pytest.approx(inertia, rel=1e-12, abs=1e-12)
    assert worst < 1e-9
    assert abs(sim.scheme.loads[0].fx) > 0.05  # the check is not vacuous: the body is loaded


def test_smoothed_eta_follows_the_signed_distance_of_the_moving_body():
    """eta = clip(0.5 - phi/dx, 0, 1) on fluid particles, with the rigid velocity and the body tag."""
    from sphdfib.dfib import smoothed_fluid_eta, state_array
    from sphdfib.particles import FLUID

    body = {"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0],
            "motion": {"type": "towing", "velocity": [0.5, 0.0], "ramp_time": 0.0}}
    sim = Simulation(_case(body, numerics={"body_eta": "smoothed"}))
    ps, bodies = sim.ps, sim.scheme.bodies
    t = 0.13  # the body has moved by 0.065 = 0.65 dx from where the lattice was carved
    states, _ = state_array(bodies, t)
    n = smoothed_fluid_eta(ps.kind, ps.x, ps.y, ps.eta, ps.body, ps.us, ps.vs, bodies, states, 0.1)
    fluid = ps.kind == FLUID
    phi = np.hypot(ps.x - states[0, 0], ps.y - states[0, 1]) - 0.5
    expected = np.clip(0.5 - phi / 0.1, 0.0, 1.0)
    np.testing.assert_allclose(ps.eta[fluid], expected[fluid], atol=1e-12)
    forced = fluid & (expected > 0)
    assert n == forced.sum() > 10
    assert np.all(ps.body[forced] == 0) and np.all(ps.body[fluid & ~forced] == -1)
    np.testing.assert_allclose(ps.us[forced], 0.5)
    assert np.all(ps.eta[ps.kind == BODY] == 1.0)
    # the front of the moved body overlaps fluid (eta up to 1), its back leaves a gap (eta < 0.5)
    assert ps.eta[fluid].max() > 0.9


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("body, sections, message", [
    ({"shape": "circle", "diameter": 0.5, "centre": [4.0, 4.0]}, {}, "at least 8"),
    ({"shape": "circle", "centre": [4.0, 4.0]}, {}, "diameter is required"),
    ({"shape": "circle", "diameter": 1.0, "centre": [0.6, 4.0]},
     {"domain": {"periodic_x": False}, "walls": {"left": {}, "right": {}}}, "overlaps a wall"),
    ({"shape": "circle", "diameter": 1.0, "centre": [9.0, 4.0]}, {"domain": {"periodic_x": False}}, "leaves the domain"),
    ({"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0], "motion": {"type": "harmonic", "kc": 30.0}},
     {"domain": {"periodic_x": False}, "walls": {"left": {}, "right": {}}, "time": {"end": 40.0}}, "overlaps a wall"),
    # the same motion over 200 periods (T = 30): 401 evenly spaced instants would all fall where
    # the displacement is zero
    ({"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0], "motion": {"type": "harmonic", "kc": 30.0}},
     {"domain": {"periodic_x": False}, "walls": {"left": {}, "right": {}}, "time": {"end": 6000.0}}, "overlaps a wall"),
    # a tow into the right wall
    ({"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0], "motion": {"type": "towing", "velocity": [1.0, 0.0]}},
     {"domain": {"periodic_x": False}, "walls": {"left": {}, "right": {}}, "time": {"end": 20.0}}, "overlaps a wall"),
    ({"shape": "polygon", "vertices": [[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]], "centre": [4.0, 4.0]}, {}, "at least 8"),
    ({"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0], "motion": {"type": "harmonic"}}, {}, "motion.kc"),
    ({"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0], "motion": {"type": "tabulated", "file": "nope.csv"}},
     {}, "does not exist"),
])
def test_bad_bodies_are_rejected_before_compute(body, sections, message):
    with pytest.raises(CaseError, match=message):
        build_particles(_case(body, **sections))


def test_bodies_that_collide_only_during_their_motion_are_rejected_however_long_the_run():
    """b oscillates in-line towards a fixed a: clear at t = 0, they meet at a quarter period. At
    end = 3000 (200 periods of T = 15) 401 evenly spaced instants would fall every half period,
    where b passes its centre, and miss the collision."""
    for end in (10.0, 3000.0):
        data = {k: dict(v) for k, v in BOX.items()}
        data["time"] = {"end": end}
        data["bodies"] = {"a": {"shape": "circle", "diameter": 1.0, "centre": [2.0, 4.0]},
                          "b": {"shape": "circle", "diameter": 1.0, "centre": [5.0, 4.0],
                                "motion": {"type": "harmonic", "kc": 15.0}}}
        with pytest.raises(CaseError, match="bodies.a and bodies.b overlap"):
            build_particles(parse_case(data))


def test_placement_samples_follow_the_fastest_body():
    from sphdfib.geometry import build_bodies, placement_times

    case = _case({"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0],
                  "motion": {"type": "harmonic", "kc": 5.0}}, time={"end": 500.0})
    times = placement_times(case, build_bodies(case))
    assert times[-1] == pytest.approx(5.0)  # one period: the path repeats
    assert np.diff(times).max() * 1.0 <= 0.5 * case.dx + 1e-12  # U_m = 1: at most dx/2 per sample
    fixed = _case(time={"end": 500.0})
    assert placement_times(fixed, build_bodies(fixed)).size == 1


def test_relative_motion_file_is_found_from_the_case_file_wherever_it_runs(tmp_path, monkeypatch):
    """motion.csv next to the case file: the case loads from another working directory, and the
    path it stores (the run directory's case.toml) is absolute."""
    from sphdfib.case import load_case

    folder = tmp_path / "study"
    folder.mkdir()
    t = np.linspace(0.0, 1.0, 11)
    np.savetxt(folder / "motion.csv", np.column_stack([t, 0.1 * t, 0 * t]), delimiter=",", header="t,x,y",
               comments="")
    (folder / "case.toml").write_text(
        '[domain]\nlength = 8.0\nheight = 8.0\nperiodic_x = true\nperiodic_y = true\n'
        '[fluid]\nreynolds = 100.0\n[numerics]\nspacing = 0.1\nh_over_dx = 1.5\n[time]\nend = 0.3\n'
        '[bodies.cyl]\nshape = "circle"\ndiameter = 1.0\ncentre = [4.0, 4.0]\n'
        '[bodies.cyl.motion]\ntype = "tabulated"\nfile = "motion.csv"\n')
    monkeypatch.chdir(tmp_path)
    case = load_case("study/case.toml")
    assert Path(case.bodies["cyl"].motion.file) == (folder / "motion.csv").resolve()
    build_particles(case)  # finds the file
    again = parse_case(__import__("tomllib").loads(case.to_toml()))
    assert again.bodies["cyl"].motion.file == case.bodies["cyl"].motion.file


def test_overlapping_bodies_are_rejected():
    data = {k: dict(v) for k, v in BOX.items()}
    data["bodies"] = {"a": {"shape": "circle", "diameter": 1.0, "centre": [3.0, 4.0]},
                      "b": {"shape": "circle", "diameter": 1.0, "centre": [3.8, 4.0]}}
    with pytest.raises(CaseError, match="bodies.a and bodies.b overlap"):
        build_particles(parse_case(data))


def test_a_user_motion_through_the_python_api_runs_like_the_same_law_from_the_case(tmp_path):
    """The quick-start cylinder's harmonic law given as a UserMotion (position, velocity,
    acceleration) through run(..., motions=): the loads are those of the case's own harmonic
    motion, bit for bit; the run records the motion, refuses a resume without it, and a user
    motion into a wall is refused before any compute."""
    import json

    from sphdfib.case import load_case
    from sphdfib.geometry import build_bodies
    from sphdfib.rundir import RunDirectoryError, open_run
    from sphdfib.runner import run_case

    cases = Path(__file__).resolve().parents[1] / "cases"
    over = ["numerics.spacing=0.125", "time.end=0.1"]
    harmonic = load_case(cases / "quickstart.toml", over)
    law = build_bodies(harmonic)[0].motion

    def position(t):
        s = law.state(t)
        return s.x, s.y, s.theta

    def velocity(t):
        s = law.state(t)
        return s.u, s.v, s.omega

    def acceleration(t):
        s = law.state(t)
        return s.ax, s.ay, s.alpha

    user = UserMotion(position, velocity, acceleration)
    fixed = load_case(cases / "quickstart.toml", over + ['bodies.cylinder.motion.type="fixed"',
                                                         "output.particles_at_phases=[]"])
    with pytest.raises(CaseError, match="numerics.max_expected_speed >= 2"):
        run_case(fixed, tmp_path / "slow_sound", progress=False, motions={"cylinder": user})
    # the sound speed of the harmonic case, c0 = 10 x 2 U_m
    fixed = load_case(cases / "quickstart.toml", over + ['bodies.cylinder.motion.type="fixed"',
                                                         "output.particles_at_phases=[]",
                                                         "numerics.max_expected_speed=2.0"])
    assert fixed.dt == harmonic.dt
    run_case(harmonic, tmp_path / "case_law", progress=False)
    run_case(fixed, tmp_path / "user_law", progress=False, motions={"cylinder": user})
    a, b = open_run(tmp_path / "case_law").timeseries(), open_run(tmp_path / "user_law").timeseries()
    for col in ("cylinder_Fx", "cylinder_Fy", "cylinder_x", "cylinder_u"):
        np.testing.assert_array_equal(a[col], b[col], err_msg=col)
    assert np.abs(b["cylinder_u"]).max() > 0.5  # it moved
    prov = json.loads((tmp_path / "user_law" / "provenance.json").read_text())
    assert "UserMotion(position=" in prov["user_motions"]["cylinder"]
    with pytest.raises(RunDirectoryError, match="Python-API motions"):
        run_case(fixed, tmp_path / "user_law", resume=True, progress=False)
    with pytest.raises(CaseError, match="no body named 'other'"):
        run_case(fixed, tmp_path / "x", progress=False, motions={"other": user})
    into_wall = UserMotion(lambda t: (7.2 + 0.5 * t, 4.0, 0.0))  # the case's centre is (4, 4)
    with pytest.raises(CaseError, match="overlaps a wall"):
        run_case(fixed, tmp_path / "y", progress=False, motions={"cylinder": into_wall})


def test_several_bodies_of_every_shape_and_motion_in_one_run(tmp_path):
    """A rotating circle, a rectangle oscillating transversely and a triangle on a tabulated path,
    in one periodic box: the fluid's momentum balances the sum of the three virtual forces to
    round-off every step, each body is loaded, the moving ones along their motion, and the
    rotor's moment opposes its rotation."""
    t = np.linspace(0.0, 1.0, 21)
    np.savetxt(tmp_path / "wedge.csv", np.column_stack([t, 0.3 * t**2, 0.0 * t, 0.5 * t]), delimiter=",",
               header="t,x,y,theta", comments="")
    data = {k: dict(v) for k, v in BOX.items()}
    data["numerics"] = {**data["numerics"], "viscous_correction": 0.0, "max_expected_speed": 2.0}
    data["bodies"] = {
        "rotor": {"shape": "circle", "diameter": 1.0, "centre": [2.0, 4.0],
                  "motion": {"type": "rotation", "omega": 2.0, "ramp_time": 0.05}},
        "plate": {"shape": "rectangle", "width": 1.2, "height": 0.8, "centre": [5.5, 2.0],
                  "motion": {"type": "harmonic", "kc": 2.0, "direction": [0.0, 1.0]}},
        "wedge": {"shape": "polygon", "vertices": [[-0.8, -0.6], [1.0, -0.6], [-0.8, 1.0]], "centre": [5.5, 5.5],
                  "motion": {"type": "tabulated", "file": str(tmp_path / "wedge.csv")}},
    }
    sim = Simulation(parse_case(data))
    assert [b.name for b in sim.scheme.bodies] == ["rotor", "plate", "wedge"]
    worst, peak = 0.0, np.zeros((3, 3))
    for _ in range(80):
        ps = sim.ps
        p0 = np.array([np.sum(ps.mass * ps.u), np.sum(ps.mass * ps.v)])
        sim.advance()
        ps = sim.ps
        p1 = np.array([np.sum(ps.mass * ps.u), np.sum(ps.mass * ps.v)])
        virtual = sum(np.array([ld.fx_virtual, ld.fy_virtual]) for ld in sim.scheme.loads)
        scale = max(np.abs(virtual).max(), max(abs(ld.fx_virtual) + abs(ld.fy_virtual) for ld in sim.scheme.loads))
        worst = max(worst, np.abs((p1 - p0) / sim.dt + virtual).max() / scale)
        for i, ld in enumerate(sim.scheme.loads):
            peak[i] = np.maximum(peak[i], np.abs([ld.fx, ld.fy, ld.moment]))
    assert worst < 1e-9
    rotor, plate, wedge = sim.scheme.loads
    assert rotor.moment < 0.0  # omega = +2: the fluid resists the rotation
    assert peak[0, 2] > 1e-3
    assert peak[1, 1] > 10 * peak[1, 0]  # the transverse plate is loaded along y
    assert peak[2, 0] > 1e-3 and peak[2, 2] > 1e-4  # the wedge translates in x and turns
    st = sim.scheme.bodies[2].motion.state(sim.t)
    assert st.x == pytest.approx(5.5 + 0.3 * sim.t**2, rel=1e-9) and st.theta == pytest.approx(0.5 * sim.t)


# ------------------------------------------------------------------ torque: circular Couette
@dataclass(frozen=True)
class _Annulus:
    """Forced-particle ring r_in < r < r_in + layers dx: the outer cylinder of a Couette cell
    (a shape through the Shape protocol, for this test)."""

    inner: float
    dx: float
    layers: int = 4

    @property
    def outer(self) -> float:
        return self.inner + self.layers * self.dx

    @property
    def area(self) -> float:
        return math.pi * (self.outer**2 - self.inner**2)

    @property
    def size(self) -> float:
        return self.layers * self.dx

    @property
    def bounding_radius(self) -> float:
        return self.outer

    @property
    def radius_of_gyration_sq(self) -> float:
        return 0.5 * (self.outer**2 + self.inner**2)

    def signed_distance(self, x, y):
        r = np.hypot(x, y)
        return np.maximum(self.inner - r, r - self.outer)

    def surface_offset(self, x, y):
        r = np.hypot(x, y)
        k = np.where(r - self.inner < self.outer - r, self.inner / r, self.outer / r) - 1.0
        return k * x, k * y

    def fill(self, dx: float):
        rings = [self.inner + (k + 0.5) * dx for k in range(self.layers)]
        n = [int(round(2.0 * math.pi * r / dx)) for r in rings]
        th = [(np.arange(m) + 0.5 * (k % 2)) * 2.0 * math.pi / m for k, m in enumerate(n)]
        return (np.concatenate([r * np.cos(t) for r, t in zip(rings, th)]),
                np.concatenate([r * np.sin(t) for r, t in zip(rings, th)]),
                np.concatenate([np.full(m, 2.0 * math.pi * r * dx / m) for r, m in zip(rings, n)]))


def _couette_torque(monkeypatch, turning: str, d_over_dx: float = 20.0, viscous: str = "extrapolated"):
    """Steady torques on the inner cylinder (R1 = 0.5) and the outer ring (R2 = 1), one of them
    turning at omega = 1, nu = 0.05 (Re = omega R1 (R2 - R1)/nu = 5), at t = 4-5 (the slowest
    mode decays as exp(-2 t)); the exact torque on the inner cylinder, per unit span, is
    -+ 4 pi mu omega R1^2 R2^2 / (R2^2 - R1^2)."""
    import sphdfib.geometry as geometry
    from sphdfib.geometry import build_bodies

    r1, r2, dx = 0.5, 1.0, 1.0 / d_over_dx
    side = math.ceil((2.0 * r2 + 12.0 * dx) / dx - 1e-9) * dx
    spin = {"type": "rotation", "omega": 1.0, "ramp_time": 0.5}
    centre = [0.5 * side, 0.5 * side]
    data = {
        "case": {"name": "couette_torque"},
        "domain": {"length": side, "height": side, "periodic_x": True, "periodic_y": True},
        "fluid": {"viscosity": 0.05},
        "numerics": {"spacing": dx, "body_viscous_velocity": viscous, "max_expected_speed": 1.0},
        "time": {"end": 5.0},
        "bodies": {"inner": {"shape": "circle", "diameter": 2 * r1, "centre": centre},
                   "outer": {"shape": "circle", "diameter": 2 * r1, "centre": centre}},  # shape replaced below
    }
    data["bodies"][turning]["motion"] = spin
    case = parse_case(data)
    bodies = build_bodies(case)
    bodies[1].shape = _Annulus(r2, dx)
    # the placement check sees two concentric bounding circles as an overlap
    monkeypatch.setattr(geometry, "check_body_placement", lambda *a: None)
    sim = Simulation(case, particles=build_particles(case, bodies))
    sim.scheme.bodies[1].shape = bodies[1].shape
    torques = []
    while sim.t < case.time.end - 0.5 * sim.dt:
        sim.advance()
        if sim.t > 4.0:
            torques.append([ld.moment for ld in sim.scheme.loads])
    inner, outer = np.mean(torques, axis=0)
    exact = 4.0 * math.pi * case.nu * r1**2 * r2**2 / (r2**2 - r1**2)
    return inner, outer, (-exact if turning == "inner" else exact)


def test_torque_on_a_turning_cylinder_in_circular_couette_flow(monkeypatch):
    """The moment of the virtual force on a cylinder turning inside a fixed ring matches the
    exact Couette torque. Measured at D/dx = 20: +1.0 % (inner), +0.5 % (ring); at D/dx = 40
    +0.2 % and -0.1 %. Before the wall pass mirrored the surface velocity of a turning body
    (physics/walls.py) these were -5.2 % and -6.3 % (-3.0 % and -3.5 % at D/dx = 40)."""
    inner, outer, exact = _couette_torque(monkeypatch, "inner")
    assert inner == pytest.approx(exact, rel=0.025)
    assert -outer == pytest.approx(exact, rel=0.025)


def test_torque_on_a_fixed_cylinder_inside_a_turning_ring(monkeypatch):
    """The fixed convex wall of the cavity-cylinder case, loaded by a known shear: measured
    +0.01 % at D/dx = 20 and -0.5 % at D/dx = 40. (The ring's own torque also carries the fluid
    outside it, so only the cylinder is checked.)"""
    inner, _, exact = _couette_torque(monkeypatch, "outer")
    assert inner == pytest.approx(exact, rel=0.02)


def test_torque_with_the_gradient_extension_on_the_body(monkeypatch):
    """body_viscous_velocity = "gradient" (the fluid's velocity extended through the surface with
    its fitted normal gradient, about each body particle's nearest surface point, with the
    surface velocity of the turning body): measured +1.4 % at D/dx = 20, the mirror +1.0 %."""
    inner, outer, exact = _couette_torque(monkeypatch, "inner", viscous="gradient")
    assert inner == pytest.approx(exact, rel=0.025)
    assert -outer == pytest.approx(exact, rel=0.025)

"""The lattice-Boltzmann reference of validation/cavity_cylinder (lbm_reference.py): the wall
distances of its interpolated bounce-back cylinder, and (with lbmpy installed, -m slow) its own
momentum-exchange loads against lbmpy's."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "validation" / "cavity_cylinder" / "lbm_reference.py"
#: lbmpy's D2Q9 ordering
D2Q9 = ((0, 0), (0, 1), (0, -1), (-1, 0), (1, 0), (-1, 1), (1, 1), (-1, -1), (1, -1))


def _module():
    spec = importlib.util.spec_from_file_location("cavity_lbm_reference", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


class _BoundaryData:
    """What pystencils hands an ``init_wall_distance`` callback: the index list of the links from
    fluid cells into the boundary, with the ghost layers and the stencil."""

    def __init__(self, index_array, ghost_layers, stencil):
        self.index_array, self.ghost_layers, self.stencil = index_array, ghost_layers, np.array(stencil)

    def __setitem__(self, key, value):
        self.index_array[key] = value


def _cylinder_links(n, centre, radius, ghost=1):
    """Every link from a fluid cell centre to a cell centre inside the circle, as pystencils lists
    them (indices include the ghost layers; cell centres at index - ghost + 1/2)."""
    rows = []
    for i in range(n):
        for j in range(n):
            xf, yf = i + 0.5 - centre, j + 0.5 - centre
            if xf * xf + yf * yf < radius * radius:
                continue
            for d, (cx, cy) in enumerate(D2Q9[1:], start=1):
                xb, yb = xf + cx, yf + cy
                if xb * xb + yb * yb < radius * radius:
                    rows.append((i + ghost, j + ghost, d, -1.0))
    return np.array(rows, dtype=[("x", np.int32), ("y", np.int32), ("dir", np.int32), ("q", np.float64)])


def test_wall_distance_puts_each_link_crossing_on_the_circle():
    lbm = _module()
    n, centre, radius = 48, 24.0, 9.6
    links = _cylinder_links(n, centre, radius)
    assert len(links) > 100
    lbm._wall_distance(centre, radius)(_BoundaryData(links, 1, D2Q9))
    q = links["q"]
    assert np.all((q > 0.0) & (q <= 1.0))
    c = np.array(D2Q9)[links["dir"]]
    x = links["x"] - 1 + 0.5 + q * c[:, 0] - centre
    y = links["y"] - 1 + 0.5 + q * c[:, 1] - centre
    assert np.allclose(np.hypot(x, y), radius, rtol=0, atol=1e-12)
    # a straight link: about a centre at 24.5 the fluid cell 34 (centre 34.5, so 10 cells right of
    # it) looks left (dir 3) and meets the circle at x = R, 0.4 of the way along
    one = np.array([(34 + 1, 24 + 1, 3, -1.0)], dtype=links.dtype)
    lbm._wall_distance(24.5, radius)(_BoundaryData(one, 1, D2Q9))
    assert one["q"][0] == pytest.approx(0.4, abs=1e-12)


def test_wall_distance_refuses_a_link_that_misses_the_circle():
    lbm = _module()
    links = np.array([(40, 40, 4, -1.0)], dtype=[("x", np.int32), ("y", np.int32), ("dir", np.int32), ("q", np.float64)])
    with pytest.raises(RuntimeError, match="1 of 1 cylinder links miss the circle"):
        lbm._wall_distance(24.0, 9.6)(_BoundaryData(links, 1, D2Q9))


def test_an_unknown_wall_treatment_is_refused():
    lbm = _module()
    with pytest.raises(ValueError, match="wall must be one of staircase, bouzidi"):
        lbm.cavity_with_cylinder(100.0, 32, wall="curved")


@pytest.mark.slow
def test_the_link_sums_give_lbmpys_force_and_the_interpolated_wall_runs(lbm_in_child):
    pytest.importorskip("lbmpy")
    r = lbm_in_child(
        "import json, lbm_reference as lbm\n"
        "step, cyl, c, _, _ = lbm.cavity_with_cylinder(100.0, 64, wall='staircase')\n"
        "step.run(2000)\n"
        "fx, fy, _ = lbm._loads_on(step, cyl, c)\n"
        "ref = step.boundary_handling.force_on_boundary(cyl)\n"
        "bz = lbm.run_lbm(100.0, 64, 10.0, wall='bouzidi')\n"
        "print(json.dumps({'fx': fx, 'fy': fy, 'ref': [float(ref[0]), float(ref[1])], 'cx': bz['cx']}))\n",
        SCRIPT.parent)
    assert r["fx"] == pytest.approx(r["ref"][0], rel=1e-12) and r["fy"] == pytest.approx(r["ref"][1], rel=1e-12)
    # the interpolated wall at 64^2 (D = 13 cells) to t = 10: the Re = 100 C_x of the staircase
    # at 512^2 (-0.3239, validation/cavity_cylinder/README.md) within 3 %
    assert abs(r["cx"] / -0.3239 - 1) < 0.03


def test_a_negative_lid_ramp_is_refused():
    lbm = _module()
    with pytest.raises(ValueError, match="lid_ramp must be >= 0"):
        lbm.cavity_with_cylinder(1000.0, 32, lid_ramp=-1.0)


@pytest.mark.slow
def test_the_ramped_lid_follows_the_sph_lid_speed_then_holds(lbm_in_child):
    """Every step of the ramp runs alone at u_lat (1 - cos(pi t_mid / T))/2, t_mid its middle; after
    it the lid holds u_lat and the runs go back to the 1 % chunks at which the loads are sampled."""
    pytest.importorskip("lbmpy")
    r = lbm_in_child(
        "import json, lbm_reference as lbm\n"
        "calls = []\n"
        "build = lbm.cavity_with_cylinder\n"
        "def recording(*a, **k):\n"
        "    step, *rest = build(*a, **k)\n"
        "    run = step.run\n"
        "    def run_and_record(n):\n"
        "        calls.append((n, step.kernel_params[lbm.LID_SPEED]))\n"
        "        run(n)\n"
        "    step.run = run_and_record\n"
        "    return (step, *rest)\n"
        "lbm.cavity_with_cylinder = recording\n"
        "res = lbm.run_lbm(100.0, 32, 2.5, lid_ramp=1.0)\n"
        "print(json.dumps({'calls': calls, 't': res['t'], 'steps': res['steps']}))\n",
        SCRIPT.parent)
    u_lat, per_unit = 0.05, 32 / 0.05  # 640 steps per unit time
    ramp = r["calls"][:640]
    expected = [0.5 * u_lat * (1 - math.cos(math.pi * (k + 0.5) / per_unit)) for k in range(640)]
    assert [n for n, _ in ramp] == [1] * 640
    assert [u for _, u in ramp] == pytest.approx(expected, rel=1e-14, abs=1e-18)
    assert r["calls"][640:] == [[16, u_lat]] * 60 and r["steps"] == 1600
    assert r["t"] == pytest.approx([0.025 * (k + 1) for k in range(100)], rel=1e-12)


def test_the_regularised_lid_sets_each_link_where_it_crosses_the_lid():
    """u_lat 16 s^2 (1 - s)^2 at s = x/N of the point where a link from a fluid cell centre meets
    the lid (half-way along it: the bounce-back's wall), as the SPH lid's profile."""
    lbm = _module()
    n, ghost = 16, 1
    rows = [(i + ghost, n - 1 + ghost, d, 0.0, 0.0) for i in range(n)
            for d, (cx, cy) in enumerate(D2Q9) if cy == 1 and 0 <= i + cx < n]
    links = np.array(rows, dtype=[("x", np.int32), ("y", np.int32), ("dir", np.int32), ("vel_0", np.float64),
                                  ("vel_1", np.float64)])
    lbm._regularised_lid(0.05, n)(_BoundaryData(links, ghost, D2Q9))
    s = (links["x"] - ghost + 0.5 + 0.5 * np.array(D2Q9)[links["dir"], 0]) / n
    assert links["vel_0"] == pytest.approx(0.05 * 16.0 * s**2 * (1.0 - s) ** 2, rel=1e-14)
    assert np.all(links["vel_1"] == 0.0)
    # the straight link from the middle cells: s = (7.5, 8.5)/16, and the diagonals that meet at x = 8
    middle = links[(links["x"] - ghost == 8) & (links["dir"] == 5)]  # (-1, 1): crosses at s = 8/16
    assert middle["vel_0"] == pytest.approx([0.05])


def test_an_unknown_or_ramped_lid_profile_is_refused():
    lbm = _module()
    with pytest.raises(ValueError, match="lid_profile must be one of uniform, regularised"):
        lbm.cavity_with_cylinder(1000.0, 32, lid_profile="parabolic")
    with pytest.raises(ValueError, match="starts impulsively; lid_ramp must be 0"):
        lbm.cavity_with_cylinder(1000.0, 32, lid_ramp=1.0, lid_profile="regularised")


def test_the_regularised_lid_is_the_lid_row_of_lbmpys_boundary(lbm_in_child):
    """Built by lbmpy: the lid's links carry the profile, and the corner cells stay no-slip (the
    side walls own them, as in lbmpy's own scenario)."""
    pytest.importorskip("lbmpy")
    r = lbm_in_child(
        "import json, numpy as np, lbm_reference as lbm\n"
        "step, *_ = lbm.cavity_with_cylinder(1000.0, 32, lid_profile='regularised')\n"
        "bh = step.boundary_handling\n"
        "bh.prepare()\n"
        "b = next(iter(bh._data_handling.iterate(ghost_layers=1)))\n"
        "lists = b[bh._index_array_name].boundary_object_to_index_list\n"
        "ubb = [k for k in lists if type(k).__name__ == 'UBB']\n"
        "links = lists[ubb[0]]\n"
        "flags = np.asarray(b[bh.flag_interface.flag_field_name])\n"
        "print(json.dumps({'n_ubb': len(ubb), 'x': links['x'].tolist(), 'y': links['y'].tolist(),\n"
        "                  'dir': links['dir'].tolist(), 'vel_0': links['vel_0'].tolist(),\n"
        "                  'corner_flags': [int(flags[0, -1]), int(flags[-1, -1]), int(flags[0, 0])]}))\n",
        SCRIPT.parent)
    assert r["n_ubb"] == 1
    x, y, d, vel = (np.array(r[k]) for k in ("x", "y", "dir", "vel_0"))
    assert np.all(y == 32)  # the top fluid row (ghost layer 1)
    s = (x - 1 + 0.5 + 0.5 * np.array(D2Q9)[d, 0]) / 32
    assert 0.0 <= s.min() and s.max() <= 1.0 and vel == pytest.approx(0.05 * 16 * s**2 * (1 - s) ** 2, rel=1e-12)
    assert len(vel) == 3 * 32 - 2  # three links per top cell, less the two diagonals into the corners
    assert r["corner_flags"][0] == r["corner_flags"][2] and r["corner_flags"][1] == r["corner_flags"][2]

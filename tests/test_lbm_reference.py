"""The lattice-Boltzmann reference of validation/dutsch (lbm_reference.py): its sampling of the
cell-centred field, and (with lbmpy installed, -m slow) the cylinder-frame problem itself."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "validation" / "dutsch" / "lbm_reference.py"


def _module():
    spec = importlib.util.spec_from_file_location("lbm_reference", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_profile_is_exact_for_a_linear_field_and_empty_next_to_the_solid():
    lbm = _module()
    n = 32
    i, j = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5, indexing="ij")
    vel = np.stack([0.3 * i - 0.1 * j + 2.0, 0.05 * j], axis=-1)
    solid = np.zeros((n, n), dtype=bool)
    y = np.linspace(4.0, 20.0, 17) + 0.37
    prof = lbm._profile(vel, solid, 10.2, y)
    assert np.allclose(prof[:, 0], 0.3 * 10.2 - 0.1 * y + 2.0, rtol=0, atol=1e-12)
    assert np.allclose(prof[:, 1], 0.05 * y, rtol=0, atol=1e-12)
    solid[10, 12] = True  # the cell centred at (10.5, 12.5)
    prof = lbm._profile(vel, solid, 10.2, np.array([12.0, 13.2, 14.0]))
    assert np.isnan(prof[0]).all() and np.isnan(prof[1]).all() and np.isfinite(prof[2]).all()


@pytest.mark.slow
def test_the_fluid_follows_the_cylinder_frame_and_the_flow_stays_symmetric(lbm_in_child):
    pytest.importorskip("lbmpy")
    r = lbm_in_child("import json, lbm_reference as lbm; "
                     "print(json.dumps(lbm.run_lbm(8, periods=4, samples_per_period=100)))", SCRIPT.parent)
    # the mean velocity is -u_b(t) to within 1e-3 U_m: the fluid is at rest in the tank's frame
    assert r["mean_velocity_error_max"] < 1e-3
    for p in r["profiles"].values():
        u, v = np.array(p["u"]), np.array(p["v"])
        assert np.allclose(u, u[::-1], equal_nan=True, atol=1e-12)
        assert np.allclose(v, -v[::-1], equal_nan=True, atol=1e-12)
    # the phases are those asked for, in the last period
    assert sorted(p["phase"] for p in r["profiles"].values())[::4] == [180.0, 210.0, 330.0]
    assert all(3.0 < p["t"] < 4.0 for p in r["profiles"].values())
    # a coarse but sensible in-line force: C_d and C_i within 30 % of Dütsch et al.'s
    assert abs(r["cd_least_squares"] / 2.10 - 1) < 0.3 and abs(r["ci_least_squares"] / 1.45 - 1) < 0.3
    assert math.isfinite(r["cd_fourier"])

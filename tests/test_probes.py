"""Line probes at times and at oscillation phases, and the Dütsch comparison."""

from __future__ import annotations

import numpy as np
import pytest

from sphdfib import open_run, run
from sphdfib.case import CaseError, parse_case
from sphdfib.post.dutsch import load_dutsch, profile_errors
from sphdfib.probes import read_probe_table

BASE = {
    "case": {"name": "probe"},
    "domain": {"length": 8.0, "height": 8.0, "periodic_x": True, "periodic_y": True},
    "bodies": {"cyl": {"shape": "circle", "diameter": 1.0, "centre": [4.0, 4.0],
                       "motion": {"type": "harmonic", "kc": 0.5}}},
    "fluid": {"reynolds": 100.0},
    "numerics": {"spacing": 0.1, "h_over_dx": 1.5},
    "time": {"end": 0.65},
    "probes": {"line": {"start": [0.0, -1.5], "end": [0.0, 1.5], "points": 31, "body": "cyl",
                        "phases": [90.0, 180.0]},
               "fixed": {"start": [1.0, 1.0], "end": [2.0, 1.0], "points": 5, "times": [0.1, 0.3]}},
}


def test_probes_sample_at_phases_and_times(tmp_path):
    case = parse_case(BASE)
    run(case, tmp_path / "r", progress=False)
    line = read_probe_table(tmp_path / "r" / "probes" / "line.csv")
    period = 0.5  # T = KC D / U_m
    times = np.unique(line["t"])
    np.testing.assert_allclose(times, [0.25 * period, 0.5 * period, 1.25 * period][:len(times)], atol=case.dt)
    assert len(times) == 3 and line["t"].size == 3 * 31
    # first step at or after each phase: off by at most 360 dt/T (1.2 deg here, 0.04 deg for Dütsch)
    target = np.where(line["phase"] < 135.0, 90.0, 180.0)
    assert np.all((line["phase"] - target >= 0) & (line["phase"] - target <= 360 * case.dt / period + 1e-9))
    np.testing.assert_allclose(line["x"][:31], 4.0)  # relative to the mean centre
    inside = np.abs(line["y"][:31] - 4.0) < 0.45  # the cylinder is at x = 4 at phase 180: NaN there
    at_180 = np.isclose(line["t"], times[1])
    assert np.all(np.isnan(line["u"][at_180][inside])) and np.all(np.isfinite(line["u"][at_180][~inside]))
    fixed = read_probe_table(tmp_path / "r" / "probes" / "fixed.csv")
    assert fixed["t"].size == 10
    assert open_run(tmp_path / "r").provenance["status"] == "finished"


def test_probe_errors():
    bad = {**BASE, "probes": {"p": {"start": [0, 0], "end": [1, 0], "phases": [10.0]}}}
    with pytest.raises(CaseError, match="need the harmonic body"):
        parse_case(bad)
    bad = {**BASE, "probes": {"p": {"start": [0, 0], "end": [1, 0], "body": "nope", "phases": [10.0]}}}
    with pytest.raises(CaseError, match="no body named 'nope'"):
        parse_case(bad)
    bad = {**BASE, "probes": {"p": {"start": [0, 0], "end": [1, 0]}}}
    with pytest.raises(CaseError, match="give probe phases"):
        parse_case(bad)


def test_dutsch_reference_loads_and_scores_itself(data_dir):
    ref = load_dutsch(data_dir)
    assert len(ref) == 24
    y, u = ref[("u", 180, 0.0)]
    assert np.all(np.diff(y) >= 0) and np.abs(y).max() < 2.5
    # a probe table that reproduces the reference exactly scores ~0
    tables = {}
    for x in (-0.6, 0.0, 0.6, 1.2):
        rows = {k: [] for k in ("t", "phase", "y", "u", "v")}
        for i, ph in enumerate((180, 210, 330)):
            yy = np.linspace(-2, 2, 8001)
            for comp in ("u", "v"):
                yr, vr = ref[(comp, ph, x)]
                rows[comp].append(np.interp(yy, yr, vr))
            rows["t"].append(np.full(yy.size, float(i)))
            rows["phase"].append(np.full(yy.size, float(ph)))
            rows["y"].append(yy + 8.0)
        tables[x] = {k: np.concatenate(v) for k, v in rows.items()}
    errors = profile_errors(tables, ref, 8.0, 1.0, 1.0)
    assert len(errors) == 24 and max(e["rms"] for e in errors.values()) < 1e-3
    for t in tables.values():
        t["u"] = t["u"] + 0.2
    errors = profile_errors(tables, ref, 8.0, 1.0, 1.0)
    assert min(e["rms"] for k, e in errors.items() if k.startswith("u")) > 0.19


def test_reference_asymmetry_is_zero_for_a_symmetric_profile_and_measures_an_offset():
    from sphdfib.post.dutsch import reference_asymmetry

    y = np.linspace(-1.0, 1.0, 41)
    even, odd = np.exp(-4 * y**2), y * np.exp(-4 * y**2)
    ref = {("u", 180, 0.0): (y, even), ("v", 180, 0.0): (y, odd)}
    a = reference_asymmetry(ref)
    assert a["u_phi180_x+0.0"] < 1e-12 and a["v_phi180_x+0.0"] < 1e-12
    # an odd profile read as u (even) differs from its mirror by 2 |v(y)|; a constant added to v
    # (odd) does so by 2 c
    ref = {("u", 180, 0.0): (y, odd), ("v", 180, 0.0): (y, odd + 0.1)}
    a = reference_asymmetry(ref)
    assert a["u_phi180_x+0.0"] == pytest.approx(2 * np.sqrt(np.mean(odd**2)), rel=1e-12)
    assert a["v_phi180_x+0.0"] == pytest.approx(0.2, rel=1e-12)


def test_no_symmetric_profile_beats_the_symmetric_floor_of_asymmetric_data():
    from sphdfib.post.dutsch import profile_errors, symmetric_floor

    y = np.linspace(-1.0, 1.0, 41)  # a point set symmetric about y = 0, as the floor assumes
    data = np.exp(-4 * (y - 0.1) ** 2)  # a u profile whose peak sits off the axis by 0.1
    ref = {("u", 180, 0.0): (y, data)}
    floor = symmetric_floor(ref)["u_phi180_x+0.0"]
    assert floor > 0.05

    def station_rms(profile):
        table = {"t": np.zeros_like(y), "phase": np.full_like(y, 180.0), "y": y + 8.0, "u": profile,
                 "v": np.zeros_like(y)}
        return profile_errors({0.0: table}, ref, 8.0, 1.0, 1.0)["u_phi180_x+0.0"]["rms"]

    # the symmetrised data are exactly the floor away from the data
    assert station_rms(0.5 * (data + data[::-1])) == pytest.approx(floor, rel=1e-12)
    # every other symmetric profile is further away at the points or at their mirror images
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = rng.normal(size=y.size)
        s = 0.5 * (data + data[::-1]) + 0.1 * 0.5 * (s + s[::-1])
        mirror_rms = np.sqrt(np.mean((s - data[::-1]) ** 2))
        assert station_rms(s) + mirror_rms >= 2 * floor - 1e-12


def test_reference_asymmetry_skips_mirror_points_that_fall_in_a_gap_of_the_data():
    from sphdfib.post.dutsch import reference_asymmetry

    # a profile with the cylinder's gap, sampled at points that are not mirror pairs; |y| is
    # linear on each side, so interpolation is exact everywhere but across the gap
    y = np.concatenate([np.arange(-1.0, -0.499, 0.05), np.arange(0.6, 1.001, 0.05)])
    ref = {("u", 180, 0.0): (y, 2.0 - np.abs(y))}
    assert reference_asymmetry(ref)["u_phi180_x+0.0"] < 1e-12
    # without the gap test the mirrors of -0.55 and -0.5 fall in (-0.5, 0.6) and the
    # interpolation across it reports an asymmetry that the profile does not have
    inside = (-y >= y.min()) & (-y <= y.max())
    mirror = np.interp(-y[inside], y, 2.0 - np.abs(y))
    assert np.abs((2.0 - np.abs(y[inside])) - mirror).max() > 0.01


def test_run_profile_errors_finds_the_body_probes_and_centres_them_on_the_body(tmp_path, data_dir):
    from pathlib import Path

    from sphdfib.case import load_case
    from sphdfib.post.dutsch import run_profile_errors

    root = Path(__file__).resolve().parents[1]
    case = load_case(root / "cases" / "dutsch_kc5_re100.toml")
    ref = load_dutsch(data_dir)
    (tmp_path / "probes").mkdir()
    for name, spec in case.probes.items():
        x = round(spec.start[0], 3)
        rows = []
        for ph in spec.phases:
            # sampled at the data's own points (in the tank's frame, the cylinder's mean centre at
            # y = 8) with the data's values, so that every station scores zero exactly
            y = np.unique(np.concatenate([ref[(c, int(ph), x)][0] for c in "uv" if (c, int(ph), x) in ref]))
            u, v = (np.interp(y, *ref[(c, int(ph), x)]) if (c, int(ph), x) in ref else np.zeros_like(y) for c in "uv")
            rows += [f"17.5,{ph},{k},0.0,{8.0 + x},{float(8.0 + y[k])!r},{float(u[k])!r},{float(v[k])!r},0.0" for k in range(y.size)]
        (tmp_path / "probes" / f"{name}.csv").write_text("t,phase,point,s,x,y,u,v,p\n" + "\n".join(rows) + "\n")
    errors = run_profile_errors(case, tmp_path, ref)
    assert set(errors) == {f"{c}_phi{ph}_x{x:+.1f}" for c, ph, x in ref}
    assert max(e["rms"] for e in errors.values()) < 1e-12
    assert run_profile_errors(case, tmp_path / "nothing", ref) is None

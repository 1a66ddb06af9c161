"""Run directories: the file contract, refusal to overwrite, and bit-for-bit resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sphdfib import load_case, open_run, run
import signal

from sphdfib.rundir import RunDirectoryError
from sphdfib.runner import RunInterrupted
from sphdfib.simulation import Simulation

CASES = Path(__file__).resolve().parents[1] / "cases"
TINY_TG = ["time.end=0.06", "numerics.spacing=0.04", "numerics.h_over_dx=1.5", "output.particles_every=0.02",
           "output.checkpoint_every=0.02", "output.timeseries_every=5"]


def test_run_directory_contract(tmp_path):
    case = load_case(CASES / "taylor_green.toml", TINY_TG)
    res = run(case, tmp_path / "tg", progress=False)
    d = tmp_path / "tg"
    for name in ("case.toml", "provenance.json", "timeseries.csv", "particles.vtkhdf"):
        assert (d / name).is_file(), name
    assert list((d / "checkpoints").glob("checkpoint_*.h5"))
    prov = json.loads((d / "provenance.json").read_text())
    assert prov["status"] == "finished" and prov["steps"] == res.steps and prov["particles"] == 625
    assert prov["particle_steps_per_second"] > 0 and prov["threads"] >= 1
    data = open_run(d)
    assert data.case == case
    ts = data.timeseries()
    assert list(ts) == ["step", "t", "dt", "max_speed", "density_error", "kinetic_energy"]
    assert ts["t"][-1] == pytest.approx(0.06) and np.all(np.diff(ts["step"]) > 0)
    times = data.snapshot_times()
    # snapshots fall on the first step at or after each scheduled time (dt stays fixed)
    assert len(times) == 4 and times[0] == 0.0 and times[-1] == pytest.approx(0.06)
    np.testing.assert_allclose(times, [0.0, 0.02, 0.04, 0.06], atol=case.dt)
    t, pts, arrays = data.snapshot(-1)
    assert pts.shape == (625, 3) and set(arrays) >= {"velocity", "density", "pressure", "kind", "id"}
    np.testing.assert_array_equal(arrays["id"], np.arange(625))


def test_vtu_fallback(tmp_path):
    case = load_case(CASES / "taylor_green.toml", TINY_TG + ["output.particle_format='vtu'"])
    run(case, tmp_path / "tg", progress=False)
    assert (tmp_path / "tg" / "particles.pvd").is_file()
    assert len(list((tmp_path / "tg" / "particles").glob("*.vtu"))) == 4


def test_refuses_to_overwrite_and_resume_needs_a_run(tmp_path):
    case = load_case(CASES / "taylor_green.toml", TINY_TG)
    run(case, tmp_path / "tg", progress=False)
    with pytest.raises(RunDirectoryError, match="exists and is not empty"):
        run(case, tmp_path / "tg", progress=False)
    run(case, tmp_path / "tg", overwrite=True, progress=False)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "precious.txt").write_text("keep me")
    with pytest.raises(RunDirectoryError, match="not a sphdfib run"):
        run(case, tmp_path / "other", overwrite=True, progress=False)
    assert (tmp_path / "other" / "precious.txt").read_text() == "keep me"
    with pytest.raises(RunDirectoryError, match="nothing to resume"):
        run(case, tmp_path / "empty", resume=True, progress=False)
    changed = load_case(CASES / "taylor_green.toml", TINY_TG + ["fluid.reynolds=50"])
    with pytest.raises(RunDirectoryError, match="fluid.reynolds"):
        run(changed, tmp_path / "tg", resume=True, progress=False)


def test_body_options_do_not_stop_the_resume_of_a_case_without_bodies(tmp_path, monkeypatch):
    """A run without bodies, saved with another value of a body-only option (as every run saved
    before its default changed), resumes; a changed body option of a case with bodies is refused,
    and is refused before anything is compiled."""
    import sphdfib.compilation

    case = load_case(CASES / "taylor_green.toml", TINY_TG)
    run(load_case(CASES / "taylor_green.toml", TINY_TG + ['numerics.body_viscous_velocity="forced"']),
        tmp_path / "tg", progress=False)
    res = run(load_case(CASES / "taylor_green.toml", TINY_TG[1:] + ["time.end=0.08"]), tmp_path / "tg",
              resume=True, progress=False)
    assert res.t >= 0.08 and case.numerics.body_viscous_velocity == "extrapolated"
    body = ["time.end=0.02", 'bodies.cylinder.motion.type="fixed"', "output.particles_at_phases=[]"]
    run(load_case(CASES / "quickstart.toml", body), tmp_path / "qs", progress=False)
    monkeypatch.setattr(sphdfib.compilation, "precompile", lambda *a, **k: pytest.fail("compiled before refusing"))
    with pytest.raises(RunDirectoryError, match="numerics.body_viscous_velocity"):
        run(load_case(CASES / "quickstart.toml", body + ['numerics.body_viscous_velocity="forced"']),
            tmp_path / "qs", resume=True, progress=False)


@pytest.mark.parametrize("stop_step, sig", [(22, signal.SIGINT), (20, signal.SIGTERM)])  # between outputs, on one
def test_resume_after_sigint_or_sigterm_is_bit_for_bit(tmp_path, monkeypatch, stop_step, sig):
    case = load_case(CASES / "taylor_green.toml", TINY_TG)
    run(case, tmp_path / "full", progress=False)

    original = Simulation.advance

    def advance_then_interrupt(self):
        original(self)
        if self.step == stop_step:
            signal.raise_signal(sig)

    monkeypatch.setattr(Simulation, "advance", advance_then_interrupt)
    with pytest.raises(RunInterrupted):
        run(case, tmp_path / "split", progress=False)
    monkeypatch.setattr(Simulation, "advance", original)
    prov = json.loads((tmp_path / "split" / "provenance.json").read_text())
    assert prov["status"] == "interrupted" and prov["steps"] == stop_step
    run(case, tmp_path / "split", resume=True, progress=False)
    a, b = open_run(tmp_path / "full"), open_run(tmp_path / "split")
    ta, tb = a.timeseries(), b.timeseries()
    for k in ta:
        np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)
    np.testing.assert_array_equal(a.snapshot_times(), b.snapshot_times())
    _, pa, da = a.snapshot(-1)
    _, pb, db = b.snapshot(-1)
    np.testing.assert_array_equal(pa, pb)
    for k in da:
        np.testing.assert_array_equal(da[k], db[k], err_msg=k)
    assert json.loads((tmp_path / "split" / "provenance.json").read_text())["resumed_from_step"] is not None

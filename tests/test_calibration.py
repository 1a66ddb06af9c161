"""Run-time estimates calibrated by this machine's finished runs (calibration.py)."""

from __future__ import annotations

import json

import pytest

from sphdfib import calibration
from sphdfib.calibration import measured_rate, record_run, throughput_file


def _record(rate, threads=2, hdx=2.0, particles=100_000, wall=60.0):
    return record_run(h_over_dx=hdx, particles=particles, threads=threads, wall_seconds=wall,
                      particle_steps_per_second=rate)


def test_no_record_means_no_measured_rate():
    assert measured_rate(2.0, 2) is None


def test_short_or_small_runs_are_not_recorded():
    assert not _record(1e6, wall=calibration.MIN_RECORD_SECONDS / 2)
    assert not _record(1e6, particles=calibration.MIN_RECORD_PARTICLES - 1)
    assert not _record(0.0)
    assert measured_rate(2.0, 2) is None


def test_runs_with_the_same_threads_first_else_the_per_thread_median_scaled():
    assert _record(1.8e6, threads=2) and _record(1.0e6, threads=1) and _record(2.4e6, threads=2)
    assert measured_rate(2.0, 2) == (pytest.approx(2.1e6), 2, 2.0)  # median of the 2-thread runs
    assert measured_rate(2.0, 1) == (pytest.approx(1.0e6), 1, 2.0)
    # no 4-thread run: per thread 0.9e6, 1.0e6, 1.2e6 -> median 1.0e6, times 4
    assert measured_rate(2.0, 4) == (pytest.approx(4.0e6), 3, 2.0)


def test_only_the_nearest_recorded_h_over_dx_counts():
    _record(1.0e6, hdx=2.0)
    _record(3.0e6, hdx=1.5)
    assert measured_rate(1.5, 2)[0] == pytest.approx(3.0e6)
    assert measured_rate(1.98, 2)[:3:2] == (pytest.approx(1.0e6), 2.0)  # says which h/dx it used
    assert measured_rate(3.0, 2) is None  # nothing within HDX_MATCH


def test_records_are_per_machine_and_capped(monkeypatch):
    for k in range(calibration.MAX_RECORDS + 5):
        _record(1e6 + k)
    data = json.loads(throughput_file().read_text())
    assert len(data[calibration.machine_key()]) == calibration.MAX_RECORDS
    monkeypatch.setattr(calibration, "machine_key", lambda: "another CPU x64")
    assert measured_rate(2.0, 2) is None


@pytest.mark.parametrize("content", [
    "{not json", "[1, 2]", "{KEY: {\"a\": 1}}", "{KEY: 5}", "{KEY: [\"x\", 3, {\"rate\": \"fast\"}]}",
    "{KEY: [{\"h_over_dx\": 2.0, \"rate\": 1e6, \"threads\": 0}]}",
])
def test_a_corrupt_or_misshapen_cache_is_ignored_and_replaced(content):
    throughput_file().parent.mkdir(parents=True, exist_ok=True)
    throughput_file().write_text(content.replace("KEY", json.dumps(calibration.machine_key())))
    assert measured_rate(2.0, 2) is None
    assert _record(1e6)  # this machine's entry is rewritten with the valid records only
    assert measured_rate(2.0, 2) == (pytest.approx(1e6), 1, 2.0)


def test_an_unwritable_cache_never_fails(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("SPHDFIB_CACHE_DIR", str(blocker / "cache"))  # a directory under a file
    assert not _record(1e6)


def test_check_says_where_its_rate_comes_from(tmp_path):
    from typer.testing import CliRunner

    from sphdfib.case import load_case
    from sphdfib.cli import app

    case_file = calibration.Path(__file__).resolve().parents[1] / "cases" / "taylor_green.toml"
    hdx = load_case(case_file).numerics.h_over_dx
    runner = CliRunner()
    res = runner.invoke(app, ["check", str(case_file)], env={"COLUMNS": "250"})
    assert res.exit_code == 0 and "reference machine" in res.output
    import numba

    _record(1.234e6, hdx=hdx, threads=numba.config.NUMBA_NUM_THREADS)
    res = runner.invoke(app, ["check", str(case_file)], env={"COLUMNS": "250"})
    assert res.exit_code == 0 and "measured on this machine (1 run" in res.output and "1.2e+06" in res.output


def test_a_finished_run_records_its_rate(monkeypatch, tmp_path):
    from sphdfib.case import load_case
    from sphdfib.runner import run_case

    monkeypatch.setattr(calibration, "MIN_RECORD_SECONDS", 0.0)
    monkeypatch.setattr(calibration, "MIN_RECORD_PARTICLES", 0)
    case_file = calibration.Path(__file__).resolve().parents[1] / "cases" / "taylor_green.toml"
    case = load_case(case_file, ["numerics.spacing=0.05", "time.end=0.02", "output.particles_every=0.0",
                                 "output.checkpoint_every=0.0"])
    result = run_case(case, tmp_path / "run", progress=False)
    assert result.steps >= 3
    import numba

    rate, n, _ = measured_rate(case.numerics.h_over_dx, numba.get_num_threads())
    assert n == 1 and rate > 0
    rec = json.loads(throughput_file().read_text())[calibration.machine_key()][0]
    assert rec["particles"] == 400 and rec["h_over_dx"] == case.numerics.h_over_dx


def test_the_steady_throughput_leaves_out_the_first_step():
    from sphdfib.case import load_case
    from sphdfib.simulation import Simulation

    case_file = calibration.Path(__file__).resolve().parents[1] / "cases" / "taylor_green.toml"
    sim = Simulation(load_case(case_file, ["numerics.spacing=0.05", "time.end=0.02"]))
    assert sim.steady_throughput() == (0.0, 0.0)
    sim.run()
    rate, seconds = sim.steady_throughput()
    first_step_seconds = sim.wall_seconds - seconds
    assert 0.0 < seconds < sim.wall_seconds and first_step_seconds > 0.0
    assert rate == pytest.approx(sim.ps.n * (sim.step - 1) / seconds)

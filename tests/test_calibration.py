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


def test_median_per_thread_rate_scaled_to_the_threads_asked_for():
    # per thread: 0.9e6, 1.0e6, 1.2e6 -> median 1.0e6
    assert _record(1.8e6, threads=2) and _record(1.0e6, threads=1) and _record(2.4e6, threads=2)
    rate, n = measured_rate(2.0, 2)
    assert (rate, n) == (pytest.approx(2.0e6), 3)
    assert measured_rate(2.0, 1)[0] == pytest.approx(1.0e6)


def test_only_the_nearest_recorded_h_over_dx_counts():
    _record(1.0e6, hdx=2.0)
    _record(3.0e6, hdx=1.5)
    assert measured_rate(1.5, 2)[0] == pytest.approx(3.0e6)
    assert measured_rate(1.98, 2)[0] == pytest.approx(1.0e6)
    assert measured_rate(3.0, 2) is None  # nothing within HDX_MATCH


def test_records_are_per_machine_and_capped(monkeypatch):
    for k in range(calibration.MAX_RECORDS + 5):
        _record(1e6 + k)
    data = json.loads(throughput_file().read_text())
    assert len(data[calibration.machine_key()]) == calibration.MAX_RECORDS
    monkeypatch.setattr(calibration, "machine_key", lambda: "another CPU x64")
    assert measured_rate(2.0, 2) is None


def test_a_corrupt_or_unwritable_cache_never_fails(monkeypatch, tmp_path):
    throughput_file().parent.mkdir(parents=True, exist_ok=True)
    throughput_file().write_text("{not json")
    assert measured_rate(2.0, 2) is None
    assert _record(1e6)  # replaced by a valid file
    assert measured_rate(2.0, 2) is not None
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
    _record(1.234e6, hdx=hdx, threads=calibration.os.cpu_count())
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
    rate, n = measured_rate(case.numerics.h_over_dx, 1)
    assert n == 1 and rate > 0
    rec = json.loads(throughput_file().read_text())[calibration.machine_key()][0]
    assert rec["rate"] == pytest.approx(result.particle_steps_per_second, rel=1e-6)
    assert rec["particles"] == 400 and rec["h_over_dx"] == case.numerics.h_over_dx

"""Sweeps: expansion and validation of sweep files, and runs on a real dask LocalCluster.

The cluster tests run tiny cavity cases (a few hundred particles) on loopback workers: a point
that diverges is recorded with its error while the others finish, re-running the sweep runs only
what did not finish, and a worker killed with SIGKILL in the middle of a run has its task
rescheduled, which resumes the run from its checkpoint.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sphdfib.cli import app
from sphdfib.sweep import SweepError, connect, load_sweep, run_sweep

CASES = Path(__file__).resolve().parents[1] / "cases"
runner = CliRunner()

TINY_SET = """
[set]
"numerics.spacing" = 0.1
"numerics.h_over_dx" = 1.5
"time.end" = 0.3
"output.timeseries_every" = 5
"walls.top.ramp_time" = 0.1
"""


def sweep_file(tmp_path: Path, axes: str, extra: str = TINY_SET, name: str = "tiny") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(f'[sweep]\nname = "{name}"\nbase = "{CASES / "cavity_re100.toml"}"\n\n[axes]\n{axes}\n{extra}')
    return p


# ------------------------------------------------------------------ expansion and bad input
def test_axes_expand_to_the_cartesian_product_with_validated_cases(tmp_path):
    sw = load_sweep(sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0]\n"numerics.delta" = [0.05, 0.1, 0.2]'))
    assert len(sw.points) == 6 and len({p.name for p in sw.points}) == 6
    p = sw.points[-1]
    assert p.values == {"fluid.reynolds": 20.0, "numerics.delta": 0.2}
    assert p.case.fluid.reynolds == 20.0 and p.case.numerics.delta == 0.2 and p.case.numerics.spacing == 0.1


@pytest.mark.parametrize("axes, extra, message", [
    ('"fluid.reynold" = [10.0]', TINY_SET, "unknown case field 'fluid.reynold'"),
    ('"fluid.reynolds" = []', TINY_SET, "axes.fluid.reynolds: needs a non-empty list"),
    ('"fluid.reynolds" = 10.0', TINY_SET, "needs a non-empty list"),
    ('"fluid.reynolds" = [10.0, -1.0]', TINY_SET, "fluid.reynolds"),
    ('"bodies.cyl.diameter" = [0.2]', TINY_SET, "bodies has no entry 'cyl'"),
    ('"fluid" = [1.0]', TINY_SET, "not a dotted case field"),
    ('"numerics.spacing" = [0.1]', TINY_SET, "also an axis"),
    ('"fluid.reynolds" = [10.0]', TINY_SET + "\n[extra]\nx = 1\n", "unknown section"),
])
def test_bad_sweep_files_are_rejected_before_compute(tmp_path, axes, extra, message):
    path = sweep_file(tmp_path, axes, extra)
    with pytest.raises(SweepError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_sweep(path)
    out = tmp_path / "out"
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out)])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert not out.exists()  # nothing written


def test_unquoted_dotted_keys_mean_the_same_fields(tmp_path):
    sw = load_sweep(sweep_file(tmp_path, 'fluid.reynolds = [10.0, 20.0]', TINY_SET.replace('"time.end"', 'time.end')))
    assert [p.case.fluid.reynolds for p in sw.points] == [10.0, 20.0] and sw.points[0].case.time.end == 0.3


def test_non_finite_values_are_rejected(tmp_path):
    with pytest.raises(SweepError, match="fluid.reynolds"):
        load_sweep(sweep_file(tmp_path, '"fluid.reynolds" = [10.0, inf]'))


def test_points_checkpoint_by_default(tmp_path):
    """A case that only checkpoints at the end checkpoints every tenth of the run in a sweep, so a
    killed worker's point resumes instead of restarting."""
    sw = load_sweep(sweep_file(tmp_path, '"fluid.reynolds" = [10.0]', TINY_SET + '"output.checkpoint_every" = 0.0\n'))
    assert sw.points[0].case.output.checkpoint_every == pytest.approx(0.03)


def test_missing_base_empty_and_non_utf8_sweep_files(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[sweep]\nname = "s"\nbase = "nope.toml"\n[axes]\n"fluid.reynolds" = [1.0]\n')
    with pytest.raises(SweepError, match="sweep.base: 'nope.toml' does not exist"):
        load_sweep(p)
    p.write_text("")
    with pytest.raises(SweepError, match=r"\[sweep\] section"):
        load_sweep(p)
    p.write_bytes(b"\xff\xfe[sweep]")
    with pytest.raises(SweepError, match="not UTF-8"):
        load_sweep(p)


def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    path = sweep_file(tmp_path, '"fluid.reynolds" = [10.0]')
    res = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"])
    assert res.exit_code == 2 and "unreachable" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()  # refused before anything was written
    res = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o"), "--scheduler", "not an address"])
    assert res.exit_code == 2 and "expected an address" in res.output


def test_local_cluster_binds_to_loopback():
    client, cluster = connect(None, workers=1, threads_per_worker=1)
    try:
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert all(a.startswith("tcp://127.0.0.1:") for a in client.scheduler_info()["workers"])
    finally:
        client.close()
        cluster.close()


def _fresh_parallel_compile_in_worker():
    """Runs in a worker: pin the pool as a point does, then compile a parallel function that no
    cache holds (numba re-reads NUMBA_NUM_THREADS from the environment when it compiles)."""
    import numba

    from sphdfib.sweep import pin_numba_threads

    n = pin_numba_threads(1)

    @numba.njit(parallel=True)
    def total(a):
        s = 0.0
        for i in numba.prange(a.size):
            s += a[i]
        return s

    assert total(np.ones(7)) == 7.0
    return n, numba.config.NUMBA_NUM_THREADS, os.environ["NUMBA_NUM_THREADS"], numba.get_num_threads()


def test_worker_thread_pool_agrees_with_its_environment():
    """distributed may import numba in a worker before the cluster's environment reaches it; the
    first compilation in a task then failed with "Cannot set NUMBA_NUM_THREADS to a different value"."""
    import sys

    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    client, cluster = connect(None, workers=1, threads_per_worker=1)
    try:
        (result,) = client.run(_fresh_parallel_compile_in_worker).values()
    finally:
        client.close()
        cluster.close()
    assert result == (1, 1, "1", 1)


def test_point_selection_runs_only_the_named_points(tmp_path):
    path = sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0]')
    out = tmp_path / "sweep"
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--point", "reynolds30"])
    assert res.exit_code == 2 and "unknown point(s) reynolds30" in res.output and "reynolds10" in res.output
    assert not out.exists()
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--workers", "1", "--point", "reynolds20"])
    assert res.exit_code == 0, res.output
    assert "1/1 points finished" in res.output
    assert (out / "runs" / "reynolds20" / "summary.json").is_file() and not (out / "runs" / "reynolds10").exists()
    status = json.loads((out / "status.json").read_text())
    assert set(status) == {"reynolds20"}
    # the whole sweep: the selected point is skipped, the other runs, both are aggregated
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    status = json.loads((out / "status.json").read_text())
    assert status["reynolds20"]["action"] == "skipped" and status["reynolds10"]["action"] == "ran"


def test_points_are_submitted_longest_first(tmp_path, monkeypatch):
    import sphdfib.sweep as sweep_mod

    sw = load_sweep(sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0, 30.0]'))
    submitted = []

    class FakeClient:
        def submit(self, fn, case_toml, run_dir, *args, key=None, pure=None, priority=0):
            submitted.append((Path(run_dir).name, priority))
            return key

        def close(self):
            pass

    monkeypatch.setattr(sweep_mod, "connect", lambda *a, **k: (FakeClient(), None))
    monkeypatch.setattr(sweep_mod, "warm_numba_cache", lambda case: 0.0)
    import distributed

    monkeypatch.setattr(distributed, "as_completed", lambda futures: iter(()))
    run_sweep(sw, tmp_path / "o", workers=1, threads_per_worker=1,
              costs={"reynolds10": 5.0, "reynolds20": 50.0, "reynolds30": 20.0})
    assert [n for n, _ in submitted] == ["reynolds20", "reynolds30", "reynolds10"]
    assert [pr for _, pr in submitted] == sorted((pr for _, pr in submitted), reverse=True)


# ------------------------------------------------------------------ running on a LocalCluster
def test_sweep_records_failures_aggregates_and_reruns_only_what_is_missing(tmp_path):
    import xarray as xr

    # the second value of the density guard is far below the cavity's own density variation
    path = sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0]\n"numerics.max_density_error" = [0.5, 1e-9]')
    out = tmp_path / "sweep"
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--workers", "2", "--threads-per-worker", "1"])
    assert res.exit_code == 3, res.output  # some points did not finish
    status = json.loads((out / "status.json").read_text())
    assert len(status) == 4
    done = {k for k, v in status.items() if v["status"] == "finished"}
    bad = {k for k, v in status.items() if v["status"] == "diverged"}
    assert len(done) == 2 and len(bad) == 2
    assert all("density error" in status[k]["error"] for k in bad)
    for k in done:
        assert (out / "runs" / k / "summary.json").is_file()
    ds = xr.open_dataset(out / "sweep.nc", engine="h5netcdf")
    assert ds["final_kinetic_energy"].dims == ("fluid_reynolds", "numerics_max_density_error")
    assert np.isfinite(ds["final_kinetic_energy"].sel(numerics_max_density_error=0.5)).all()
    assert list(ds["status"].sel(numerics_max_density_error=1e-9).values) == ["diverged", "diverged"]
    ds.close()
    assert (out / "figures" / "trends.png").is_file() and (out / "figures" / "map.png").is_file()
    # again: nothing is missing, so nothing runs (a diverged point keeps its diagnosis)
    mtimes = {k: (out / "runs" / k / "timeseries.csv").stat().st_mtime_ns for k in done | bad}
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--workers", "2", "--threads-per-worker", "1"])
    assert res.exit_code == 3
    status = json.loads((out / "status.json").read_text())
    assert {k for k, v in status.items() if v.get("action") == "skipped"} == done | bad
    assert {k for k, v in status.items() if v["status"] == "diverged"} == bad
    assert all((out / "runs" / k / "timeseries.csv").stat().st_mtime_ns == mtimes[k] for k in done | bad)
    # a run directory that holds another case is never overwritten: the point is refused
    changed = sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0]\n"numerics.max_density_error" = [0.5, 1e-9]',
                         TINY_SET.replace('"walls.top.ramp_time" = 0.1', '"walls.top.ramp_time" = 0.2'))
    res = runner.invoke(app, ["sweep", str(changed), "--out", str(out), "--workers", "2"])
    assert res.exit_code == 3 and "holds a run of a different case" in res.output
    assert all((out / "runs" / k / "timeseries.csv").stat().st_mtime_ns == mtimes[k] for k in done | bad)
    # a later end time and nothing else: the finished points are extended from their final
    # checkpoints; a diverged point cannot be, and says so
    longer = sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0]\n"numerics.max_density_error" = [0.5, 1e-9]',
                        TINY_SET.replace('"time.end" = 0.3', '"time.end" = 0.4'))
    res = runner.invoke(app, ["sweep", str(longer), "--out", str(out), "--workers", "2", "--threads-per-worker", "1"])
    assert res.exit_code == 3 and "cannot be extended" in res.output
    status = json.loads((out / "status.json").read_text())
    assert {k for k, v in status.items() if v.get("action") == "extended"} == done
    for k in done:
        prov = json.loads((out / "runs" / k / "provenance.json").read_text())
        assert prov["status"] == "finished" and prov["t"] == pytest.approx(0.4, abs=0.01)
    assert all((out / "runs" / k / "timeseries.csv").stat().st_mtime_ns == mtimes[k] for k in bad)


def test_worker_killed_mid_run_is_resumed_from_its_checkpoint(tmp_path):
    extra = TINY_SET.replace('"time.end" = 0.3', '"time.end" = 20.0') + '"output.checkpoint_every" = 1.0\n'
    sw = load_sweep(sweep_file(tmp_path, '"fluid.reynolds" = [10.0]', extra, name="kill"))
    out = tmp_path / "sweep"
    run_dir = sw.points[0].run_dir(out)
    killed = {}

    def killer():
        deadline = time.time() + 120
        while time.time() < deadline:
            ckpts = list((run_dir / "checkpoints").glob("*.h5")) if (run_dir / "checkpoints").is_dir() else []
            if ckpts:
                prov = json.loads((run_dir / "provenance.json").read_text())
                killed["pid"] = prov["pid"]
                killed["step"] = max(int(c.stem.split("_")[-1]) for c in ckpts)
                os.kill(prov["pid"], signal.SIGKILL)
                return
            time.sleep(0.05)

    th = threading.Thread(target=killer, daemon=True)
    th.start()
    status = run_sweep(sw, out, workers=1, threads_per_worker=1)
    th.join(5)
    assert "pid" in killed and killed["pid"] != os.getpid(), "the run ended before the worker could be killed"
    point = status[sw.points[0].name]
    assert point["status"] == "finished" and point["action"] == "resumed", point
    prov = json.loads((run_dir / "provenance.json").read_text())
    assert prov["status"] == "finished" and prov["resumed_from_step"] >= killed["step"] > 0
    assert prov["pid"] != killed["pid"]
    steps = np.genfromtxt(run_dir / "timeseries.csv", delimiter=",", names=True)["step"]
    assert np.all(np.diff(steps) > 0)  # no duplicated or reordered rows after the resume


# ------------------------------------------------------------------ property test of sweep files
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True),
                 st.text(max_size=12), st.lists(st.integers(-3, 3), max_size=3), st.dictionaries(
                     st.text(min_size=1, max_size=5), st.integers(), max_size=2))
VALID = {"sweep": {"name": "p", "base": str(CASES / "cavity_re100.toml")},
         "axes": {"fluid.reynolds": [10.0, 20.0]}, "set": {"numerics.spacing": 0.1}}
SLOTS = [("sweep", "name"), ("sweep", "base"), ("axes", "fluid.reynolds"), ("set", "numerics.spacing"),
         ("sweep", "unknown_key"), ("axes", "numerics.nonsense"), ("set", "time.end")]


def _toml(data) -> str:
    from sphdfib.case import dict_to_toml

    return dict_to_toml(data)


@settings(max_examples=120, deadline=None, derandomize=bool(os.environ.get("CI")),
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(slot=st.sampled_from(SLOTS), value=JUNK, drop=st.sampled_from([None, "sweep", "axes", "set"]))
def test_mutated_sweep_files_give_a_sweep_error_or_a_valid_sweep(tmp_path, slot, value, drop):
    """Any mutation either still describes a valid sweep or raises SweepError (never another
    exception, so the CLI always exits 2 with one message before any compute)."""
    data = json.loads(json.dumps(VALID))
    if value is not None:
        data[slot[0]][slot[1]] = value
    if drop is not None:
        data.pop(drop)
    path = tmp_path / "s.toml"
    try:
        path.write_text(_toml(data))
    except TypeError:
        return  # not representable in TOML
    try:
        sw = load_sweep(path)
    except SweepError as exc:
        assert str(exc)
        return
    assert sw.points and all(p.case is not None for p in sw.points)


# ------------------------------------------------------------------ the free-surface study
def test_freesurface_study_expands_with_periods_and_set_overrides():
    study = Path(__file__).resolve().parents[1] / "studies" / "freesurface_map.toml"
    sw = load_sweep(study)
    assert len(sw.points) == 15 and sw.map_phase == 0.0 and sw.map_window == 3.0
    kc10 = [p for p in sw.points if p.values["bodies.cylinder.motion.kc"] == 10.0][0]
    assert kc10.case.time.end == pytest.approx(80.0)  # 8 periods of T = KC
    assert kc10.case.output.checkpoint_every == pytest.approx(8.0)  # a tenth of the run by default
    # a resolution on the command line applies to every point and is recorded with the sweep
    fine = load_sweep(study, ["numerics.spacing=0.1"])
    assert all(p.case.numerics.spacing == 0.1 for p in fine.points)
    assert "numerics.spacing=0.1" in fine.source
    with pytest.raises(SweepError, match="also an axis"):
        load_sweep(study, ["tank.gap_over_diameter=1.0"])


@pytest.mark.parametrize("head, message", [
    ("map_phase = 400.0", "sweep.map_phase"),
    ("map_phase = true", "sweep.map_phase"),
    ("map_window = -1.0", "sweep.map_window"),
])
def test_bad_map_settings_are_refused(tmp_path, head, message):
    p = tmp_path / "s.toml"
    p.write_text(f'[sweep]\nname = "s"\nbase = "{CASES / "cavity_re100.toml"}"\n{head}\n\n[axes]\n'
                 f'"fluid.reynolds" = [10.0]\n{TINY_SET}')
    with pytest.raises(SweepError, match=message):
        load_sweep(p)


def test_fundamentals_table_names_the_dominant_harmonic(tmp_path):
    import xarray as xr

    from sphdfib.post.sweep_plots import write_fundamentals
    from sphdfib.sweep import _spectrum_scalars

    spec = {"mean": 0.1, "rms": 1.0, "rms_about_mean": 0.99, "dominant_harmonic": 2, "harmonics": [0.2, 0.9, 0.0, 0.1]}
    scalars = _spectrum_scalars("cylinder_spectrum_cy", spec)
    assert scalars["cylinder_spectrum_cy_h2"] == 0.9 and scalars["cylinder_spectrum_cy_mean"] == 0.1
    kc = [3.0, 7.0]
    data = {f"cylinder_spectrum_cy_h{n}": (("kc",), [a, b]) for n, (a, b) in
            enumerate([(0.5, 0.1), (0.1, 0.8), (0.0, 0.0), (0.0, 0.05)], start=1)}
    ds = xr.Dataset({**data, "status": (("kc",), ["finished", "finished"])}, coords={"kc": kc})
    ds["kc"].attrs["case_field"] = "bodies.cylinder.motion.kc"
    csv, md = write_fundamentals(ds, tmp_path)
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("bodies.cylinder.motion.kc,cylinder_spectrum_cy_h1")
    assert rows[1].endswith(",1f") and rows[2].endswith(",2f")
    assert "2f (0.1, 0.8)" in md.read_text()


def test_aggregate_status_follows_the_run_directory_except_for_refused_points(tmp_path):
    from sphdfib.sweep import _point_status

    run = tmp_path / "run"
    assert _point_status({}, run) == "not run"
    assert _point_status({"status": "failed", "action": "ran"}, run) == "failed"  # died before it wrote anything
    run.mkdir()
    (run / "provenance.json").write_text(json.dumps({"status": "running"}))
    # an earlier attempt failed; the re-run now in progress is what the run directory says
    assert _point_status({"status": "failed", "action": "ran"}, run) == "running"
    # a directory that holds another case: its status is not this point's
    (run / "provenance.json").write_text(json.dumps({"status": "finished"}))
    assert _point_status({"status": "failed", "action": "refused"}, run) == "failed"


def test_sweep_runs_through_an_existing_scheduler_address(tmp_path):
    """The --scheduler path: a scheduler and a worker started apart from the sweep (as a user's
    cluster would be), the sweep given only the address."""
    from distributed import LocalCluster

    path = sweep_file(tmp_path, '"fluid.reynolds" = [10.0, 20.0]')
    out = tmp_path / "sweep"
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    try:
        res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--scheduler", cluster.scheduler_address,
                                  "--threads-per-worker", "1"])
        assert res.exit_code == 0, res.output
        assert "2/2 points finished" in res.output
        status = json.loads((out / "status.json").read_text())
        assert {v["status"] for v in status.values()} == {"finished"}
        for k in status:
            assert (out / "runs" / k / "summary.json").is_file()
        assert len(cluster.scheduler_info["workers"]) == 1  # the user's cluster is left running
    finally:
        cluster.close()


def test_sigterm_stops_a_sweep_with_the_interrupted_exit_code(tmp_path):
    import subprocess
    import sys

    extra = TINY_SET.replace('"time.end" = 0.3', '"time.end" = 20.0') + '"output.checkpoint_every" = 1.0\n'
    path = sweep_file(tmp_path, '"fluid.reynolds" = [10.0]', extra, name="term")
    out = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "sphdfib", "sweep", str(path), "--out", str(out), "--workers", "1",
                             "--threads-per-worker", "1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ckpts = out / "runs" / "reynolds10" / "checkpoints"
    deadline = time.time() + 120
    while time.time() < deadline and not (ckpts.is_dir() and any(ckpts.glob("*.h5"))):
        time.sleep(0.1)
    assert proc.poll() is None, "the point finished before it could be interrupted"
    proc.send_signal(signal.SIGTERM)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 4, output
    assert "sweep interrupted" in output and "Traceback" not in output


def test_dry_run_lists_the_points_and_says_what_its_estimate_rests_on(tmp_path):
    from sphdfib.calibration import record_run

    path = sweep_file(tmp_path, '"fluid.reynolds" = [20.0, 30.0]')
    out = tmp_path / "out"
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--dry-run"], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    assert "reynolds20" in res.output and "reynolds30" in res.output
    assert "the reference machine's benchmark" in res.output
    assert not out.exists() or not any(out.rglob("timeseries.csv"))  # nothing ran
    record_run(h_over_dx=1.5, particles=50_000, threads=1, wall_seconds=60.0, particle_steps_per_second=1e6)
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--dry-run"], env={"COLUMNS": "250"})
    assert res.exit_code == 0 and "measured on this machine (1 run" in res.output


def test_run_or_reuse_runs_once_then_reuses_and_refuses_another_case(tmp_path):
    from sphdfib.case import load_case
    from sphdfib.sweep import run_or_reuse

    overrides = ["numerics.spacing=0.1", "numerics.h_over_dx=1.5", "time.end=0.1", "walls.top.ramp_time=0.1"]
    case = load_case(CASES / "cavity_re100.toml", overrides)
    out = tmp_path / "run"
    assert run_or_reuse(case, out) == "new"
    assert run_or_reuse(case, out) == "reused"
    other = load_case(CASES / "cavity_re100.toml", overrides + ["fluid.reynolds=50.0"])
    with pytest.raises(ValueError, match="different case"):
        run_or_reuse(other, out)


def test_run_or_reuse_extends_a_finished_run_to_a_later_end_as_if_run_at_once(tmp_path):
    """A finished run asked for again with a later time.end continues from its final checkpoint,
    and its final state is bit for bit that of one run to the later end; an earlier end, or a
    later end with another change, is refused."""
    import numpy as np

    from sphdfib.case import load_case
    from sphdfib.io.checkpoint import latest_checkpoint, load_checkpoint
    from sphdfib.sweep import point_state, run_or_reuse

    overrides = ["numerics.spacing=0.1", "numerics.h_over_dx=1.5", "walls.top.ramp_time=0.1"]
    short = load_case(CASES / "cavity_re100.toml", overrides + ["time.end=0.1"])
    long = load_case(CASES / "cavity_re100.toml", overrides + ["time.end=0.2"])
    assert run_or_reuse(short, tmp_path / "extended") == "new"
    assert point_state(tmp_path / "extended", long)[0] == "extend"
    assert run_or_reuse(long, tmp_path / "extended") == "extended"
    assert run_or_reuse(long, tmp_path / "extended") == "reused"
    assert run_or_reuse(long, tmp_path / "at_once") == "new"
    a, meta_a = load_checkpoint(latest_checkpoint(tmp_path / "extended" / "checkpoints"))
    b, meta_b = load_checkpoint(latest_checkpoint(tmp_path / "at_once" / "checkpoints"))
    assert meta_a["step"] == meta_b["step"] == long.n_steps
    for key in b:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # the same rows, plus the one that closed the first run at its end time (kept, off schedule)
    rows = [(tmp_path / d / "timeseries.csv").read_text().splitlines() for d in ("extended", "at_once")]
    closing = [r for r in rows[0] if r.startswith(f"{short.n_steps},")]
    assert len(closing) == 1 and [r for r in rows[0] if r not in closing] == rows[1]
    with pytest.raises(ValueError, match="different case"):
        run_or_reuse(short, tmp_path / "extended")  # an earlier end: not a truncation of the run
    longer_other = load_case(CASES / "cavity_re100.toml", overrides + ["time.end=0.3", "fluid.reynolds=50.0"])
    with pytest.raises(ValueError, match="different case"):
        run_or_reuse(longer_other, tmp_path / "extended")

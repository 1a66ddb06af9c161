"""The run directory: writers on schedules, provenance, checkpoint and resume, and reading back.

Layout (design.md, run-directory contract): ``case.toml``, ``provenance.json``,
``timeseries.csv``, ``particles.vtkhdf`` (or ``particles.pvd`` + ``particles/``),
``checkpoints/``, and, after ``sphdfib post``, ``summary.json`` and ``figures/``.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import subprocess
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .case import Case, parse_case
from .io import (CSVSeriesWriter, ParticleWriter, PVDWriter, atomic_write_text, checkpoint_path,
                 latest_checkpoint, load_checkpoint, prune_checkpoints, read_step, read_times,
                 save_checkpoint)
from .particles import ParticleSet
from .gauges import WaveGauges
from .probes import LineProbe, phase_times
from .simulation import Simulation

log = logging.getLogger("sphdfib")


class RunDirectoryError(RuntimeError):
    """The output directory cannot be used (exists, unwritable, or does not match the case)."""


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class RunDirectory:
    """Writers of one run, attached to a Simulation as callbacks on schedules."""

    def __init__(self, path: str | Path, case: Case, *, resume: bool = False, overwrite: bool = False,
                 motions: dict | None = None):
        self.path = Path(path)
        self.case = case
        self.resume = resume
        self.motions = dict(motions or {})
        if resume and overwrite:
            raise RunDirectoryError("--resume and --overwrite exclude each other")
        if self.path.exists() and not self.path.is_dir():
            raise RunDirectoryError(f"{self.path}: exists and is not a directory")
        exists = self.path.is_dir() and any(self.path.iterdir())
        if exists and not (resume or overwrite):
            raise RunDirectoryError(
                f"{self.path}: the run directory exists and is not empty; pass --resume to continue it "
                f"or --overwrite to replace it")
        if resume and not (self.path / "case.toml").is_file():
            raise RunDirectoryError(f"{self.path}: nothing to resume (no case.toml)")
        if overwrite and exists:
            if not (self.path / "case.toml").is_file():
                raise RunDirectoryError(
                    f"{self.path}: refusing to overwrite a directory that is not a sphdfib run (no case.toml)")
            shutil.rmtree(self.path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            (self.path / "checkpoints").mkdir(exist_ok=True)
            probe = self.path / ".write_test"
            probe.write_text("ok")
            probe.unlink()
        except OSError as exc:
            raise RunDirectoryError(f"{self.path}: cannot write the run directory ({exc.strerror})") from None
        self.provenance: dict[str, Any] = {}
        self.timeseries: CSVSeriesWriter | None = None
        self.particles: ParticleWriter | PVDWriter | None = None

    # ---------------------------------------------------------------- set-up
    def check_resume(self) -> None:
        """Raise RunDirectoryError if the run being resumed was made with another case or other
        Python-API motions (nothing to check when not resuming). ``start`` calls it too."""
        if not self.resume:
            return
        saved = parse_case(_read_toml(self.path / "case.toml"), str(self.path / "case.toml"))
        differs = _case_differences(saved, self.case)
        if differs:
            raise RunDirectoryError(
                f"{self.path}: the case differs from the one being resumed in {', '.join(differs)}")
        try:
            saved_motions = json.loads((self.path / "provenance.json").read_text()).get("user_motions") or {}
        except (OSError, ValueError):
            saved_motions = {}
        if sorted(saved_motions) != sorted(self.motions):
            raise RunDirectoryError(
                f"{self.path}: the run was made with Python-API motions for bodies {sorted(saved_motions)} "
                f"and is being resumed with them for {sorted(self.motions)}; pass the same motions= to resume")

    def start(self, sim: Simulation | None = None) -> Simulation:
        """Create or resume the simulation and attach the writers; returns the Simulation."""
        case = self.case
        resume_time = None
        if self.resume:
            self.check_resume()
            ckpt = latest_checkpoint(self.path / "checkpoints")
            if ckpt is None:
                log.warning("no checkpoint in %s: restarting the run from t = 0", self.path)
                resume_time = -1.0
                sim = Simulation(case, motions=self.motions)
            else:
                arrays, meta = load_checkpoint(ckpt)
                sim = Simulation(case, ParticleSet.from_state(arrays), t=meta["t"], step=meta["step"],
                                 motions=self.motions)
                sim.dt = meta["dt"]
                sim.wall_seconds = meta.get("wall_seconds", 0.0)
                sim.last_extremes = tuple(meta.get("last_extremes", (0.0, 0.0, 0.0)))
                resume_time = sim.t
                log.info("resuming %s from %s (step %d, t = %.6g)", self.path, ckpt.name, sim.step, sim.t)
        sim = sim or Simulation(case, motions=self.motions)
        atomic_write_text(self.path / "case.toml", case.to_toml())
        self.provenance = {
            "sphdfib_version": __version__, "git_commit": _git_commit(),
            "python": platform.python_version(), "numpy": np.__version__, "numba": _numba_version(),
            "threads": _threads(), "machine": platform.machine(), "node": platform.node(), "pid": os.getpid(),
            "start_time": _now(), "end_time": None, "status": "running", "particles": sim.ps.n,
            "particle_counts": {"fluid": sim.ps.count(0), "wall": sim.ps.count(1), "body": sim.ps.count(2)},
            "resumed_from_step": sim.step if resume_time is not None and resume_time >= 0 else None,
        }
        if self.motions:  # not in case.toml: the run cannot be reproduced from the case file alone
            self.provenance["user_motions"] = {k: repr(v) for k, v in self.motions.items()}
        self._write_provenance(sim)
        resume_arg = resume_time if (resume_time is not None and resume_time >= 0) else None
        if resume_time is not None and resume_time < 0:
            for stale in ("timeseries.csv", "gauges.csv", "particles.vtkhdf", "particles.pvd"):
                (self.path / stale).unlink(missing_ok=True)
        ts_path = self.path / "timeseries.csv"
        self.timeseries = CSVSeriesWriter(ts_path, sim.columns,
                                          resume_time=resume_arg if ts_path.exists() else None)
        if case.output.particle_format == "vtkhdf":
            p = self.path / "particles.vtkhdf"
            self.particles = ParticleWriter(p, resume_time=resume_arg if p.exists() else None)
        else:
            p = self.path / "particles.pvd"
            self.particles = PVDWriter(self.path, "particles", resume_time=resume_arg if p.exists() else None)
        out = case.output
        # rows and snapshots at the checkpoint's step were written before the interruption
        self._last_row_step = sim.step if resume_arg is not None else -1
        self._last_snapshot_step = sim.step if resume_arg is not None else -1
        # a resumed run wrote the outputs at and before its checkpoint time: schedules start after it
        resumed = resume_arg is not None
        sim.add_callback(self.write_timeseries, steps=out.timeseries_every, name="timeseries")
        self.gauges = None
        self._last_gauge_step = sim.step if resume_arg is not None else -1
        if case.gauges:
            self.gauges = WaveGauges(self.path, case, resume_time=resume_arg)
            sim.add_callback(self.write_gauges, steps=out.gauges_every or out.timeseries_every, name="gauges")
        if out.particles_every > 0:
            cb = sim.add_callback(self.write_particles, interval=out.particles_every, name="particles")
            if resumed:
                cb.schedule.skip_through(sim.t, sim.dt)
        else:
            self.write_particles(sim)  # the initial snapshot (skipped on resume by the step guard)
        if out.particles_at_phases:
            body = {b.name: b for b in sim.scheme.bodies}[case.phase_body]
            times = phase_times(body.motion.period, out.particles_at_phases, out.phases_after, case.time.end)
            if times:
                cb = sim.add_callback(self.write_particles, times=times, name="particles at phases")
                if resumed:
                    cb.schedule.skip_through(sim.t, sim.dt)
        self.probes = []
        for name, spec in case.probes.items():
            probe = LineProbe(self.path / "probes", name, spec, case, sim.scheme.bodies, resume_time=resume_arg)
            if probe.times:
                cb = sim.add_callback(probe, times=probe.times, name=f"probe {name}")
                if resumed:
                    cb.schedule.skip_through(sim.t, sim.dt)
            self.probes.append(probe)
        if out.checkpoint_every > 0:
            cb = sim.add_callback(self.write_checkpoint, interval=out.checkpoint_every, name="checkpoint")
            cb.schedule.skip_through(sim.t, sim.dt)  # no checkpoint at the start or resume time
        return sim

    # ---------------------------------------------------------------- writers
    def write_timeseries(self, sim: Simulation) -> None:
        if sim.step == self._last_row_step:
            return
        self.timeseries.append(sim.diagnostics())
        self._last_row_step = sim.step

    def write_gauges(self, sim: Simulation) -> None:
        if sim.step == self._last_gauge_step:
            return
        self.gauges(sim)
        self._last_gauge_step = sim.step

    def write_particles(self, sim: Simulation) -> None:
        if sim.step == self._last_snapshot_step:
            return
        self._last_snapshot_step = sim.step
        ps = sim.ps
        sim.scheme.update_pressure(ps)
        k = ps.in_id_order()
        self.particles.write(sim.t, np.column_stack([ps.x[k], ps.y[k]]), {
            "velocity": np.column_stack([ps.u[k], ps.v[k]]), "density": ps.rho[k], "pressure": ps.p[k],
            "mass": ps.mass[k], "kind": ps.kind[k].astype(np.int32), "id": ps.id[k],
            "body": ps.body[k].astype(np.int32),
        })

    def write_checkpoint(self, sim: Simulation) -> Path:
        meta = {"step": sim.step, "t": sim.t, "dt": sim.dt, "wall_seconds": sim.wall_seconds,
                "last_extremes": list(sim.last_extremes), "sphdfib_version": __version__}
        path = save_checkpoint(checkpoint_path(self.path / "checkpoints", sim.step), sim.ps.state(), meta)
        prune_checkpoints(self.path / "checkpoints", keep=2)
        return path

    def _write_provenance(self, sim: Simulation) -> None:
        self.provenance.update({
            "steps": sim.step, "t": sim.t, "wall_seconds": round(sim.wall_seconds, 3),
            "particle_steps_per_second": round(sim.particle_steps_per_second(), 1),
        })
        atomic_write_text(self.path / "provenance.json", json.dumps(self.provenance, indent=2) + "\n")

    def finish(self, sim: Simulation, status: str = "finished", error: str | None = None) -> None:
        """Final row, snapshot and checkpoint; close the writers; record the end in provenance.json."""
        try:
            # An interrupted run only checkpoints, so that its resumption writes exactly the rows
            # and snapshots of an uninterrupted run; a finished or diverged run ends its record.
            if status != "interrupted":
                if self._last_row_step != sim.step:
                    self.write_timeseries(sim)
                if self.gauges is not None and self._last_gauge_step != sim.step:
                    self.write_gauges(sim)
                if self._last_snapshot_step != sim.step:
                    self.write_particles(sim)
            self.write_checkpoint(sim)
        finally:
            for w in (self.timeseries, self.particles, getattr(self, "gauges", None), *getattr(self, "probes", [])):
                if w is not None:
                    w.close()
            self.provenance.update({"end_time": _now(), "status": status})
            if error:
                self.provenance["error"] = error
            self._write_provenance(sim)


def _numba_version() -> str:
    import numba

    return numba.__version__


def _threads() -> int:
    import numba

    return int(numba.get_num_threads())


def _read_toml(path: Path) -> dict[str, Any]:
    import tomllib

    return tomllib.loads(path.read_text(encoding="utf-8"))


def _case_differences(a: Case, b: Case) -> list[str]:
    """Fields (dotted) in which two cases differ, ignoring the end time and output schedules."""
    da, db = a.comparable(), b.comparable()
    out = []
    for section in set(da) | set(db):
        if section in ("output",):
            continue
        sa, sb = da.get(section) or {}, db.get(section) or {}
        for key in set(sa) | set(sb):
            if section == "time" and key in ("end", "max_steps"):
                continue
            if sa.get(key) != sb.get(key):
                out.append(f"{section}.{key}")
    return sorted(out)


# -------------------------------------------------------------------- reading back
@dataclass
class RunData:
    """Read-only view of a run directory, for post-processing and scripting."""

    path: Path

    @property
    def case(self) -> Case:
        return parse_case(_read_toml(self.path / "case.toml"), str(self.path / "case.toml"))

    @property
    def provenance(self) -> dict[str, Any]:
        return json.loads((self.path / "provenance.json").read_text())

    def timeseries(self) -> dict[str, np.ndarray]:
        """Columns of timeseries.csv as float arrays (a last row torn by a kill is ignored)."""
        return _read_series(self.path / "timeseries.csv")

    def gauges(self) -> dict[str, np.ndarray] | None:
        """Columns of gauges.csv (t and the elevation of each gauge), None without gauges."""
        path = self.path / "gauges.csv"
        return _read_series(path) if path.is_file() else None

    @property
    def particle_file(self) -> Path:
        h5 = self.path / "particles.vtkhdf"
        return h5 if h5.exists() else self.path / "particles.pvd"

    def snapshot_times(self) -> np.ndarray:
        if self.particle_file.suffix == ".vtkhdf":
            return read_times(self.particle_file)
        import xml.etree.ElementTree as ET

        root = ET.parse(self.particle_file).getroot()
        return np.array([float(d.get("timestep")) for d in root.iter("DataSet")])

    def snapshot(self, index: int = -1) -> tuple[float, np.ndarray, dict[str, np.ndarray]]:
        """(t, points (N, 3), point data) of one particle snapshot (VTKHDF or PVD)."""
        if self.particle_file.suffix == ".vtkhdf":
            return read_step(self.particle_file, index)
        return _read_vtu_snapshot(self.particle_file, index)


def _read_series(path: Path) -> dict[str, np.ndarray]:
    import io

    text = path.read_text()
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    data = np.atleast_1d(np.genfromtxt(io.StringIO(text), delimiter=",", names=True, dtype=float))
    return {name: np.asarray(data[name]) for name in data.dtype.names}


def _read_vtu_snapshot(pvd: Path, index: int):
    import xml.etree.ElementTree as ET

    root = ET.parse(pvd).getroot()
    entries = list(root.iter("DataSet"))
    entry = entries[index]
    try:
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
    except ImportError:  # pragma: no cover - depends on the environment
        raise RunDirectoryError("reading .vtu snapshots needs the vtk package (pip install vtk)") from None
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(pvd.parent / entry.get("file")))
    reader.Update()
    grid = reader.GetOutput()
    pd = grid.GetPointData()
    data = {pd.GetArrayName(k): vtk_to_numpy(pd.GetArray(k)) for k in range(pd.GetNumberOfArrays())}
    return float(entry.get("timestep")), vtk_to_numpy(grid.GetPoints().GetData()), data


def open_run(path: str | Path) -> RunData:
    path = Path(path)
    if not (path / "case.toml").is_file():
        raise RunDirectoryError(f"{path}: not a sphdfib run directory (no case.toml)")
    return RunData(path)

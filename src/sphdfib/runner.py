"""Running a case into a run directory: progress, logging, graceful stops, exit status."""

from __future__ import annotations

import logging
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from .case import Case
from .rundir import RunDirectory
from .simulation import Simulation, SimulationDiverged

log = logging.getLogger("sphdfib")


class RunInterrupted(RuntimeError):
    """SIGINT or SIGTERM: the run stopped after writing a checkpoint; ``--resume`` continues it."""


@dataclass
class RunResult:
    path: Path
    status: str
    steps: int
    t: float
    wall_seconds: float
    particle_steps_per_second: float


class _Progress:
    """A rich progress bar on a terminal, periodic log lines otherwise."""

    def __init__(self, sim: Simulation, every: float, show_bar: bool):
        self.every = every
        self.last = time.perf_counter()
        self.stop_signal: int | None = None
        self.bar = None
        self.t_start = sim.t
        if show_bar:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                                TextColumn("t = {task.completed:.4g}/{task.total:.4g}"),
                                TextColumn("{task.fields[info]}"), TimeElapsedColumn(), TimeRemainingColumn())
            self.task = self.bar.add_task(sim.case.case.name, total=sim.t_end, completed=sim.t, info="")
            self.bar.start()

    def __call__(self, sim: Simulation) -> None:
        if self.stop_signal is not None:
            raise RunInterrupted(f"stopped by signal {signal.Signals(self.stop_signal).name} at step {sim.step}")
        now = time.perf_counter()
        if now - self.last < (0.5 if self.bar else self.every):
            return
        self.last = now
        umax, _, drho = sim.last_extremes
        if self.bar is not None:
            self.bar.update(self.task, completed=sim.t,
                            info=f"step {sim.step}  max|u| {umax:.3g}  drho {drho:.2e}")
            return
        frac = (sim.t - self.t_start) / max(sim.t_end - self.t_start, 1e-30)
        eta = sim.wall_seconds * (1 - frac) / frac if frac > 0 else float("nan")
        log.info("step %d  t %.5g  dt %.3g  max|u| %.4g  density error %.3e  wall %.1f s  ETA %.0f s",
                 sim.step, sim.t, sim.dt, umax, drho, sim.wall_seconds, eta)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _record_throughput(case: Case, sim) -> None:
    """This machine's measured rate after the first step, for later run-time estimates
    (calibration.py); a failure here never fails the finished run."""
    try:
        import numba

        from .calibration import record_run

        rate, seconds = sim.steady_throughput()
        record_run(h_over_dx=case.numerics.h_over_dx, particles=sim.ps.n, threads=int(numba.get_num_threads()),
                   wall_seconds=seconds, particle_steps_per_second=rate)
    except Exception as exc:  # the run's results are written; the estimate cache is a convenience
        log.debug("throughput not recorded: %s", exc)


def run_case(case: Case, out: str | Path, *, resume: bool = False, overwrite: bool = False,
             progress: bool | None = None, motions: dict | None = None) -> RunResult:
    """Run ``case`` into the run directory ``out``.

    ``motions`` maps body names to motion objects (``sphdfib.bodies.UserMotion``: any law of
    time) that replace those bodies' case motions; provenance.json names them, and a resume must
    pass the same ones.

    Raises RunDirectoryError before any compute if the directory cannot be used,
    SimulationDiverged (after writing a checkpoint and a snapshot) if the run goes unstable, and
    RunInterrupted on SIGINT/SIGTERM (after writing a checkpoint).
    """
    rd = RunDirectory(out, case, resume=resume, overwrite=overwrite, motions=motions)
    rd.check_resume()  # every refusal before any compute, the compilation included
    sim = rd.start()  # Simulation(...) compiles a cold numba cache's kernels ahead, on all threads
    show_bar = sys.stderr.isatty() if progress is None else progress
    prog = _Progress(sim, case.output.log_every, show_bar)
    previous = {}
    if threading.current_thread() is threading.main_thread():
        def _handler(signum, frame):
            prog.stop_signal = signum
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, _handler)
    status = "finished"
    try:
        log.info("%s: %d particles, dt %.4g, %d steps to t = %g", case.case.name, sim.ps.n, case.dt,
                 case.n_steps, case.time.end)
        sim.run(progress=prog)
    except SimulationDiverged as exc:
        status = "diverged"
        rd.finish(sim, status, error=exc.diagnosis)
        raise
    except RunInterrupted as exc:
        status = "interrupted"
        rd.finish(sim, status, error=str(exc))
        raise
    except BaseException as exc:
        status = "failed"
        rd.finish(sim, status, error=f"{type(exc).__name__}: {exc}")
        raise
    else:
        rd.finish(sim, status)
        _record_throughput(case, sim)
    finally:
        prog.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    log.info("%s: %d steps in %.1f s, %.3g particle-steps/s", case.case.name, sim.step, sim.wall_seconds,
             sim.particle_steps_per_second())
    return RunResult(rd.path, status, sim.step, sim.t, sim.wall_seconds, sim.particle_steps_per_second())

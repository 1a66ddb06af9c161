"""The ``sphdfib`` command line: check, run and post-process cases.

Exit codes: 0 success, 2 bad input (case or sweep file, options, run directory, unreachable
scheduler), 3 the run went unstable (diagnosis printed, checkpoint and snapshot written) or, for
a sweep, some points did not finish, 4 interrupted by a signal (checkpoint written; ``--resume``
continues), 5 writing the run failed mid-run (disk full, directory removed: what was written
stays readable), 1 anything unexpected.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from .calibration import measured_rate
from .case import Case, CaseError, load_case

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="sphdfib: delta-SPH with a direct-forcing immersed boundary.")
err = Console(stderr=True)
out = Console()

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 4
EXIT_WRITE_FAILED = 5

#: measured full-step throughput on the 2-core reference machine (benchmarks/README.md)
REFERENCE_THROUGHPUT = {1.5: 2.7e6, 2.0: 2.1e6}

SetOption = Annotated[Optional[list[str]], typer.Option(
    "--set", help="override a case field: section.key=value (TOML value syntax); repeatable")]


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    for line in str(message).splitlines():
        err.print(f"[bold red]error:[/] {line}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _load(case_file: Path, overrides: list[str] | None) -> Case:
    try:
        return load_case(case_file, overrides or [])
    except CaseError as exc:
        _fail(str(exc))


def _setup_logging(verbose: bool) -> None:
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(message)s", datefmt="%H:%M:%S", stream=sys.stderr)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _run_threads() -> int:
    """numba threads a run of this process would use (NUMBA_NUM_THREADS, else the cores)."""
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def estimate(case: Case, threads: int | None = None) -> dict[str, float]:
    """Particle counts, memory and run-time estimate of a case (builds the particles), at
    ``threads`` numba threads in all (default: what a run here would use)."""
    from .geometry import build_particles

    try:
        ps = build_particles(case)
    except (CaseError, ValueError) as exc:
        _fail(str(exc))
    hdx = case.numerics.h_over_dx
    measured = measured_rate(hdx, threads or _run_threads())
    if measured is not None:
        rate, n_runs, hdx_runs = measured
        source = f"measured on this machine ({n_runs} run{'s' if n_runs != 1 else ''} at h/dx = {hdx_runs:g})"
    else:
        rate = REFERENCE_THROUGHPUT[min(REFERENCE_THROUGHPUT, key=lambda k: abs(k - hdx))]
        rate *= (2.0 / hdx) ** 2 if hdx > 2.0 else 1.0
        source = "the reference machine's benchmark (no run of this h/dx recorded on this machine)"
    return {"fluid": ps.count(0), "wall": ps.count(1), "body": ps.count(2), "total": ps.n,
            "memory_mb": ps.nbytes() / 2**20, "particle_steps": ps.n * case.n_steps,
            "seconds": ps.n * case.n_steps / rate, "rate": rate, "rate_source": source}


@app.command()
def check(case_file: Annotated[Path, typer.Argument(help="case file (TOML)")], set_: SetOption = None):
    """Validate a case and print what it implies: particles, h, c0, dt, steps, memory, time."""
    case = _load(case_file, set_)
    est = estimate(case)
    out.print(case.to_toml(), highlight=False, markup=False)
    t = Table(title=f"{case.case.name}: derived quantities", show_header=False)
    rows = [
        ("particles (fluid / wall / body)", f"{est['fluid']} / {est['wall']} / {est['body']} = {est['total']}"),
        ("spacing dx, h (h/dx)", f"{case.dx:g}, {case.h:g} ({case.numerics.h_over_dx:g})"),
        ("wall layers", f"{case.wall_layers}"),
        ("viscosity nu", f"{case.nu:.6g}"),
        ("sound speed c0", f"{case.c0:.6g}"),
        ("time step dt", f"{case.dt:.6g}" + (" (adaptive start)" if case.numerics.adaptive_time_step else "")),
        ("steps to t_end", f"{case.n_steps} (t_end = {case.time.end:g})"),
        ("memory (particle arrays)", f"{est['memory_mb']:.1f} MiB"),
        ("estimated run time", f"{est['seconds'] / 60:.1f} min at ~{est['rate']:.2g} particle-steps/s, "
                               f"{est['rate_source']}"),
    ]
    for k, v in rows:
        t.add_row(k, v)
    out.print(t)


@app.command()
def run(
    case_file: Annotated[Path, typer.Argument(help="case file (TOML)")],
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="run directory to write")],
    set_: SetOption = None,
    resume: Annotated[bool, typer.Option("--resume", help="continue the run in --out from its latest checkpoint")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="replace an existing run directory")] = False,
    threads: Annotated[Optional[int], typer.Option("--threads", min=1, help="numba threads (default: all cores)")] = None,
    post: Annotated[bool, typer.Option("--post/--no-post", help="make the figures and summary.json at the end")] = True,
    verbose: Annotated[bool, typer.Option("--verbose", "-v")] = False,
):
    """Run a case into a run directory (case.toml, timeseries.csv, particles, checkpoints)."""
    _setup_logging(verbose)
    case = _load(case_file, set_)
    if resume and overwrite:
        _fail("--resume and --overwrite exclude each other")
    from .geometry import build_particles

    try:
        build_particles(case)
    except (CaseError, ValueError) as exc:
        _fail(str(exc))
    if threads is not None:
        import numba

        if threads > numba.config.NUMBA_NUM_THREADS:
            _fail(f"--threads {threads}: at most {numba.config.NUMBA_NUM_THREADS} on this machine")
        numba.set_num_threads(threads)
    from .rundir import RunDirectoryError
    from .runner import RunInterrupted, run_case
    from .simulation import SimulationDiverged

    try:
        result = run_case(case, out_dir, resume=resume, overwrite=overwrite)
    except RunDirectoryError as exc:
        _fail(str(exc))
    except SimulationDiverged as exc:
        _fail(f"the run went unstable: {exc.diagnosis}\n"
              f"a checkpoint and a particle snapshot were written to {out_dir}", EXIT_DIVERGED)
    except RunInterrupted as exc:
        _fail(f"{exc}; a checkpoint was written: continue with --resume", EXIT_INTERRUPTED)
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        _fail(f"{out_dir}: writing the run failed{where}: {exc.strerror or exc}\n"
              "the files written before stay readable; free space and continue with --resume", EXIT_WRITE_FAILED)
    out.print(f"[green]finished[/] {result.steps} steps to t = {result.t:.6g} in {result.wall_seconds:.1f} s "
              f"({result.particle_steps_per_second:.3g} particle-steps/s): {result.path}")
    if post:
        try:
            _post(result.path, None)
        except Exception as exc:  # the run is complete and safe; only its figures are missing
            _fail(f"the run finished but its post-processing failed ({type(exc).__name__}: {exc}); "
                  f"retry with: sphdfib post {result.path}", 1)


def _post(run_dir: Path, data_dir: Path | None) -> None:
    from .post.report import post_process

    if data_dir is None and os.environ.get("SPHDFIB_DATA_DIR"):
        data_dir = Path(os.environ["SPHDFIB_DATA_DIR"])

    summary = post_process(run_dir, data_dir=data_dir)
    for name, metric in summary.get("validation", {}).items():
        if isinstance(metric, dict) and "value" in metric:
            flag = "[green]pass[/]" if metric.get("pass") else "[red]FAIL[/]"
            out.print(f"  {name}: {metric['value']:.4g} (tolerance {metric.get('tolerance', float('nan')):.3g}) {flag}")
    out.print(f"figures and summary.json in {run_dir}")


@app.command()
def post(
    run_dir: Annotated[Path, typer.Argument(help="a finished run directory")],
    data_dir: Annotated[Optional[Path], typer.Option(
        "--data-dir", help="reference data folder (ghia_1982/, dutsch_1998/); default $SPHDFIB_DATA_DIR")] = None,
):
    """Make the figures and summary.json of a run."""
    from .rundir import RunDirectoryError, open_run

    try:
        open_run(run_dir)
    except RunDirectoryError as exc:
        _fail(str(exc))
    _post(run_dir, data_dir)


@app.command()
def sweep(
    sweep_file: Annotated[Path, typer.Argument(help="sweep file (TOML): [sweep] name, base; [axes]; [set]")],
    out_dir: Annotated[Optional[Path], typer.Option("--out", "-o", help="sweep directory (default: sweeps/<name>)")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="address of a running dask scheduler (default: a LocalCluster on 127.0.0.1)")] = None,
    workers: Annotated[Optional[int], typer.Option("--workers", min=1, help="LocalCluster workers")] = None,
    threads_per_worker: Annotated[Optional[int], typer.Option(
        "--threads-per-worker", min=1, help="numba threads per worker (default: cores / workers)")] = None,
    data_dir: Annotated[Optional[Path], typer.Option(
        "--data-dir", help="reference data folder for the post-processing; default $SPHDFIB_DATA_DIR")] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="list the points and the estimated time only")] = False,
    overrides: Annotated[Optional[list[str]], typer.Option(
        "--set", help="section.key=value added to the sweep's [set] for every point, e.g. numerics.spacing=0.05 "
        "(repeatable)")] = None,
    points: Annotated[Optional[list[str]], typer.Option(
        "--point", help="run only this point (its name as --dry-run lists it; repeatable); the others are left "
        "as they are and still aggregated")] = None,
    verbose: Annotated[bool, typer.Option("--verbose", "-v")] = False,
):
    """Run a parameter sweep: one run directory per point, on dask.distributed; resumable.

    The points still to run are submitted longest (by the estimate) first."""
    _setup_logging(verbose)
    from .sweep import SweepError, load_sweep, plan_workers, point_state, run_sweep, select_points

    try:
        sw = load_sweep(sweep_file, overrides or [])
        chosen = {p.name for p in select_points(sw, points)}
    except SweepError as exc:
        _fail(str(exc))
    root = out_dir or Path("sweeps") / sw.name
    if data_dir is None and os.environ.get("SPHDFIB_DATA_DIR"):
        data_dir = Path(os.environ["SPHDFIB_DATA_DIR"])
    workers, threads = plan_workers(len(chosen), workers, threads_per_worker)
    table = Table(title=f"sweep {sw.name}: {len(sw.points)} points into {root}"
                  + (f" ({len(chosen)} selected)" if points else ""))
    table.add_column("point")
    for key in sw.axes:
        table.add_column(key)
    table.add_column("particles", justify="right")
    table.add_column("steps", justify="right")
    table.add_column("estimate", justify="right")
    table.add_column("state")
    total = 0.0
    costs = {}
    estimate_source = {}
    for p in sw.points:
        state, _ = point_state(p.run_dir(root), p.case)
        e = estimate(p.case, workers * threads)  # exits 2 with the message if a point cannot be built
        costs[p.name] = e["seconds"]
        estimate_source[p.name] = e["rate_source"]
        if p.name not in chosen:
            state = f"not selected ({state})"
        elif state in ("new", "resume", "extend"):
            total += e["seconds"]
        table.add_row(p.name, *[str(v) for v in p.values.values()], f"{e['total']:,}", f"{p.case.n_steps:,}",
                      _duration(e["seconds"]), state)
    out.print(table)
    # the reference throughput is that of all the cores; the workers share them
    sources = {estimate_source[p.name] for p in sw.points if p.name in chosen}
    out.print(f"estimated time for the points still to run: {_duration(total)} on this machine's cores "
              f"({workers} workers x {threads} numba threads), from {'; '.join(sorted(sources))}")
    if dry_run:
        return

    def show(point, res):
        colour = {"finished": "green", "diverged": "red", "failed": "red"}.get(res.get("status"), "yellow")
        extra = f": {res['error']}" if res.get("error") else ""
        out.print(f"  [{colour}]{res.get('status')}[/] ({res.get('action', '')}) {point.name}{extra}", highlight=False)

    import signal

    def _terminate(signum, frame):  # SIGTERM stops a sweep as Ctrl-C does
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        status = run_sweep(sw, root, scheduler=scheduler, workers=workers, threads_per_worker=threads,
                           data_dir=data_dir, on_result=show, only=points, costs=costs)
    except KeyboardInterrupt:
        _fail(f"sweep interrupted; finished points are kept, and the points that were running resume from "
              f"their last checkpoint when the same command is run again (see {root / 'status.json'})",
              EXIT_INTERRUPTED)
    except SweepError as exc:
        _fail(str(exc))
    except OSError as exc:
        _fail(f"{root}: cannot write the sweep directory ({exc.strerror or exc})", EXIT_WRITE_FAILED)
    finally:
        signal.signal(signal.SIGTERM, previous)
    status = {k: v for k, v in status.items() if k in chosen}
    bad = {k: v for k, v in status.items() if v.get("status") != "finished"}
    out.print(f"{len(status) - len(bad)}/{len(status)} points finished; results in {root / 'sweep.nc'}")
    if bad:
        _fail(f"{len(bad)} point(s) did not finish: " + ", ".join(f"{k} ({v.get('status')})" for k, v in bad.items())
              + f"\nsee {root / 'status.json'}; re-running the sweep resumes interrupted and failed points "
              "(diverged ones keep their diagnosis: change the case and remove their runs/<point> to retry)",
              EXIT_DIVERGED)


def main() -> None:  # pragma: no cover
    app()

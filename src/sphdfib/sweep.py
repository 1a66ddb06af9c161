"""Parameter sweeps: a base case and axes, one run directory per point, run on dask.distributed.

A sweep file (TOML)::

    [sweep]
    name = "cavity_reynolds"
    base = "../cases/cavity_re100.toml"     # relative to the sweep file
    [axes]                                  # dotted case fields, each with a list of values
    "fluid.reynolds" = [100.0, 400.0]
    "numerics.spacing" = [0.05, 0.025]
    [set]                                   # overrides applied to every point (optional)
    "time.end" = 5.0

expands to the Cartesian product of the axes. Every point's case is validated before anything
runs, so a typo in any point stops the sweep with the field named. The sweep directory holds::

    sweep.toml          the sweep file as given
    points.json         point name -> axis values and run directory
    status.json         point name -> status (finished, diverged, failed, ...) and error, rewritten
                        atomically as each point ends
    runs/<point>/       one run directory per point (the run-directory contract)
    sweep.nc            the aggregate (xarray/netCDF4): one variable per scalar result, with the
                        axes as dimensions
    figures/            trends of the results against the first axis, a vorticity map

Execution: a :class:`distributed.LocalCluster` bound to 127.0.0.1 by default (workers x numba
threads = the cores, the numba cache warmed once before fanning out), or an existing scheduler
(``scheduler="tcp://host:8786"``). Each point runs in a worker as ``run_point``: a finished run
is skipped, an unfinished one (interrupted, or its worker killed) resumes from its latest
checkpoint, and a run that diverges or fails is recorded with its error while the others go on.
A worker that dies mid-run has its task rescheduled by dask, and the new attempt resumes the run.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import os
import re
import time
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from .case import Case, CaseError, apply_overrides, parse_case, read_toml
from .io import atomic_write_text

log = logging.getLogger(__name__)

#: statuses a re-run of the sweep leaves alone: the run is complete, or it diverged (resuming
#: would diverge again; change the case and remove runs/<point> to retry)
FINAL = ("finished", "diverged")
MAX_POINTS = 10000
CHECKPOINTS_PER_RUN = 10  # for points whose case sets no checkpoint interval


class SweepError(ValueError):
    """A sweep file or option that cannot be used (raised before any compute)."""


@dataclass(frozen=True)
class Point:
    name: str
    values: dict[str, Any]
    case: Case

    def run_dir(self, root: Path) -> Path:
        return root / "runs" / self.name


@dataclass
class Sweep:
    name: str
    base: Path
    axes: dict[str, list[Any]]
    fixed: dict[str, Any]
    points: list[Point] = field(default_factory=list)
    source: str = ""
    #: phase (degrees) of the flow-pattern map's snapshots, for a harmonic body; None: the last snapshot
    map_phase: float | None = None
    #: half-width of the map's window round a body, in body sizes (0: the whole domain)
    map_window: float = 0.0


def _toml_literal(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    return repr(value)


def _point_name(values: dict[str, Any]) -> str:
    parts = []
    for key, v in values.items():
        short = key.split(".")[-1]
        text = f"{v:.10g}" if isinstance(v, float) else str(v)
        parts.append(re.sub(r"[^A-Za-z0-9_.+-]", "_", f"{short}{text}"))
    name = "_".join(parts) or "base"
    if len(name) > 120:  # list-valued axes: keep directory names short and unique
        import hashlib

        name = name[:100] + "_" + hashlib.sha1(name.encode()).hexdigest()[:10]
    return name


def load_sweep(path: str | Path, overrides: list[str] | None = None) -> Sweep:
    """Read and validate a sweep file and every case it expands to (no compute).

    ``overrides`` (``section.key=value``, as ``--set``) are added to the sweep's [set], e.g. a
    resolution: ``numerics.spacing=0.05``; an override of an axis is an error."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SweepError(f"{path}: cannot read the sweep file ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SweepError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: malformed TOML: {exc}") from None
    unknown = set(data) - {"sweep", "axes", "set"}
    if unknown:
        raise SweepError(f"{path}: unknown section(s) {sorted(unknown)}; allowed: sweep, axes, set")
    head = data.get("sweep")
    if not isinstance(head, dict):
        raise SweepError(f"{path}: the [sweep] section (name, base) is missing")
    extra = set(head) - {"name", "base", "description", "map_phase", "map_window"}
    if extra:
        raise SweepError(f"{path}: unknown key(s) sweep.{', sweep.'.join(sorted(extra))}; allowed: name, base, "
                         "description, map_phase, map_window")
    map_phase = head.get("map_phase")
    if map_phase is not None and (not isinstance(map_phase, (int, float)) or isinstance(map_phase, bool)
                                  or not 0.0 <= map_phase < 360.0):
        raise SweepError(f"sweep.map_phase: {map_phase!r} must be a phase in degrees, 0 <= phase < 360")
    map_window = head.get("map_window", 0.0)
    if not isinstance(map_window, (int, float)) or isinstance(map_window, bool) or not 0.0 <= map_window <= 1000.0:
        raise SweepError(f"sweep.map_window: {map_window!r} must be a number of body sizes, 0 <= window <= 1000")
    name = head.get("name", path.stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]{1,80}", name):
        raise SweepError(f"sweep.name: {name!r} must be 1-80 letters, digits, '_', '.' or '-'")
    base_rel = head.get("base")
    if not isinstance(base_rel, str) or not base_rel:
        raise SweepError("sweep.base: the base case file (a path relative to the sweep file) is required")
    base = (path.parent / base_rel).resolve()
    if not base.is_file():
        raise SweepError(f"sweep.base: {base_rel!r} does not exist (looked for {base})")
    axes = _flatten(data.get("axes"))
    if not isinstance(axes, dict) or not axes:
        raise SweepError(f"{path}: the [axes] section is missing or empty; give at least one axis, "
                         "e.g. \"fluid.reynolds\" = [100.0, 400.0]")
    fixed = _flatten(data.get("set", {}))
    if not isinstance(fixed, dict):
        raise SweepError("set: must be a table of dotted case fields")
    from .case import parse_override

    for item in overrides or []:
        try:
            keys, value = parse_override(item)
        except CaseError as exc:
            raise SweepError(str(exc)) from None
        fixed[".".join(keys)] = value
    for key, value in list(axes.items()) + [(k, [v]) for k, v in fixed.items()]:
        for v in value if isinstance(value, list) else []:
            if not _plain(v):
                raise SweepError(f"{key}: {v!r} is not a number, string, boolean or list of them")
    try:
        base_data = read_toml(base)
        parse_case(base_data, str(base))
    except CaseError as exc:
        raise SweepError(f"sweep.base: {exc}") from None
    for key, values in axes.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"axes.{key}: needs a non-empty list of values, got {values!r}")
        if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
            raise SweepError(f"axes.{key}: repeated values in {values!r}")
        _check_field(base_data, key, f"axes.{key}")
    for key in fixed:
        _check_field(base_data, key, f"set.{key}")
        if key in axes:
            raise SweepError(f"set.{key}: also an axis; give it in one place only")
    n = math.prod(len(v) for v in axes.values())
    if n > MAX_POINTS:
        raise SweepError(f"axes: {n} points (> {MAX_POINTS}); split the sweep")
    source = raw.decode("utf-8")
    if overrides:
        source += "\n# added on the command line (sphdfib sweep --set):\n" + "".join(f"#   {o}\n" for o in overrides)
    sweep = Sweep(name, base, {k: list(v) for k, v in axes.items()}, dict(fixed), source=source,
                  map_phase=None if map_phase is None else float(map_phase), map_window=float(map_window))
    fixed_overrides = [f"{k}={_toml_literal(v)}" for k, v in fixed.items()]
    names = set()
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo))
        overrides = fixed_overrides + [f"{k}={_toml_literal(v)}" for k, v in values.items()]
        point = _point_name(values)
        try:
            case_data = apply_overrides(read_toml(base), overrides)
            case_data.setdefault("case", {})["name"] = f"{name}_{point}"[:80]
            out = case_data.setdefault("output", {})
            case = parse_case(case_data, f"{path} point {point}")
            if not out.get("checkpoint_every"):
                # a point whose worker is killed resumes from its last checkpoint, not from t = 0
                out["checkpoint_every"] = case.time.end / CHECKPOINTS_PER_RUN
                case = parse_case(case_data, f"{path} point {point}")
        except CaseError as exc:
            raise SweepError(f"point {point} ({', '.join(f'{k} = {v!r}' for k, v in values.items())}): {exc}") from None
        if point in names:
            raise SweepError(f"axes: two points share the directory name {point!r}; use distinct values")
        names.add(point)
        sweep.points.append(Point(point, values, case))
    return sweep


def _flatten(table: Any, prefix: str = "") -> Any:
    """{"fluid": {"reynolds": [..]}} -> {"fluid.reynolds": [..]}: TOML reads an unquoted dotted key
    as nested tables, and both spellings mean the same field."""
    if not isinstance(table, dict):
        return table
    flat: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            flat.update(_flatten(v, key))
        else:
            flat[key] = v
    return flat


def _plain(v: Any) -> bool:
    if isinstance(v, list):
        return all(_plain(x) for x in v)
    return isinstance(v, (bool, int, float, str))


def _check_field(base_data: dict, key: str, where: str) -> None:
    """A dotted key must name a field of the case model; bodies.<name>... and probes.<name>...
    must name an entry of the base case."""
    from .case import Case as model

    parts = key.split(".")
    if len(parts) < 2 or any(not p for p in parts):
        raise SweepError(f"{where}: {key!r} is not a dotted case field such as fluid.reynolds")
    i = 0
    while i < len(parts):
        fields = model.model_fields
        part = parts[i]
        if part not in fields:
            raise SweepError(f"{where}: unknown case field {key!r} ({part!r} is not one of {sorted(fields)})")
        annotation = fields[part].annotation
        sub = _model_of(annotation)
        if sub is dict:  # bodies, probes: the next part names an entry of the base case
            entries = base_data.get(part, {}) if i == 0 else {}
            if i + 1 >= len(parts) or parts[i + 1] not in entries:
                name = parts[i + 1] if i + 1 < len(parts) else ""
                raise SweepError(f"{where}: {part} has no entry {name!r} in the base case "
                                 f"(entries: {sorted(entries)})")
            model = _dict_value_model(annotation)
            i += 2
            if i >= len(parts):
                raise SweepError(f"{where}: {key!r} is an entry, not a field")
            continue
        if sub is None:
            if i != len(parts) - 1:
                raise SweepError(f"{where}: {'.'.join(parts[:i + 1])} is a field, not a section")
            return
        model = sub
        i += 1
    raise SweepError(f"{where}: {key!r} is a section, not a field")


def _model_of(annotation):
    import typing

    origin = typing.get_origin(annotation)
    if origin is dict:
        return dict
    if getattr(annotation, "model_fields", None) is not None:
        return annotation
    for arg in typing.get_args(annotation) or ():
        if getattr(arg, "model_fields", None) is not None:
            return arg
    return None


def _dict_value_model(annotation):
    import typing

    args = typing.get_args(annotation)
    return _model_of(args[1]) if len(args) == 2 else None


# ---------------------------------------------------------------------------- running
def run_status(run_dir: Path) -> str | None:
    """Status recorded in a run directory's provenance.json, None if it has not started."""
    try:
        return json.loads((run_dir / "provenance.json").read_text()).get("status")
    except (OSError, ValueError):
        return None


def saved_case_differs(run_dir: Path, case: Case) -> list[str]:
    """Fields in which the case saved in a run directory differs from ``case`` ([] if the same)."""
    try:
        saved = _saved_case(run_dir)
    except (CaseError, OSError) as exc:
        return [f"unreadable case.toml ({exc})"]
    a, b = saved.comparable(), case.comparable()
    diffs = []
    for section in sorted(set(a) | set(b)):
        if a.get(section) != b.get(section):
            diffs.append(section)
    return diffs


def run_or_reuse(case: Case, run_dir: Path, *, label: str = "") -> str:
    """Make ``run_dir`` hold a finished (or diverged) run of ``case``, as the validation scripts
    need: reuse one that is there, resume an interrupted one, else run it. Returns "reused",
    "resumed" or "new"; raises ValueError, before any compute, if ``run_dir`` holds a run of a
    different case (it is never overwritten)."""
    from .runner import run_case

    run_dir = Path(run_dir)
    state, why = point_state(run_dir, case)
    if state == "stale":
        raise ValueError(why)
    if state == "skip":
        return "reused"
    if state == "extend":
        action = "extended"
    else:
        action = "resumed" if state == "resume" and run_status(run_dir) is not None else "new"
    doing = {"new": "new", "resumed": "resuming", "extended": "extending to t = %g" % case.time.end}[action]
    print(f"{label or run_dir}: {case.n_steps} steps ({doing})", flush=True)
    run_case(case, run_dir, resume=action != "new", progress=False)
    return action


def point_state(run_dir: Path, case: Case) -> tuple[str, str | None]:
    """(what to do, why) for a point: "skip" (finished or diverged with this case), "resume",
    "extend" (a finished run of this case to an earlier end time: it continues from its final
    checkpoint, as ``sphdfib run --resume`` with a later ``time.end`` does), "new", or "stale"
    (the directory holds another case: never overwritten)."""
    if not (run_dir / "case.toml").is_file():
        return "new", None
    diffs = saved_case_differs(run_dir, case)
    if diffs == ["time"]:
        saved = _saved_case(run_dir)
        later = saved.time.model_copy(update={"end": case.time.end, "max_steps": case.time.max_steps})
        if later == case.time and case.time.end > saved.time.end:
            if run_status(run_dir) == "diverged":
                return "stale", (f"{run_dir} holds a run of this case that diverged before t = {saved.time.end:g}: "
                                 f"it cannot be extended to time.end = {case.time.end:g}; remove it to run again")
            return ("extend" if run_status(run_dir) == "finished" else "resume"), None
    if diffs:
        return "stale", (f"{run_dir} holds a run of a different case (sections {', '.join(diffs)}); "
                         "remove it or use another --out to run this point")
    return ("skip" if run_status(run_dir) in FINAL else "resume"), None


def _saved_case(run_dir: Path) -> Case:
    from .case import read_toml as _read

    return parse_case(_read(run_dir / "case.toml"), str(run_dir / "case.toml"))


def _clear_unstarted(path: Path) -> bool:
    """Remove a run directory that a killed start left without case.toml (only empty folders in it)."""
    import shutil

    if not path.is_dir() or (path / "case.toml").exists():
        return False
    if all(p.is_dir() and not any(p.iterdir()) for p in path.iterdir()):
        shutil.rmtree(path)
        return True
    return False


def pin_numba_threads(threads: int) -> int:
    """Size this process's numba thread pool to ``threads`` (at most the pool once launched) and
    return the count in use.

    numba re-reads NUMBA_NUM_THREADS from the environment whenever it compiles, and refuses a
    value different from the launched pool's; a dask worker may import numba before the
    cluster's environment reaches it (distributed 2026.11 does), so its config and its
    environment can disagree and the first compilation in a task then fails. The environment is
    made to agree with the pool here."""
    import numba
    from numba.np.ufunc import parallel

    if not getattr(parallel, "_is_initialized", False):  # no pool yet: size it now
        os.environ["NUMBA_NUM_THREADS"] = str(max(1, int(threads)))
        numba.config.reload_config()
    else:
        os.environ["NUMBA_NUM_THREADS"] = str(numba.config.NUMBA_NUM_THREADS)
    n = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


def run_point(case_toml: str, run_dir: str, threads: int, data_dir: str | None = None) -> dict[str, Any]:
    """Run (or resume, or skip) one sweep point; executed in a dask worker. A run that diverges
    or fails is not raised but returned as the outcome (and recorded in its run directory)."""
    t0 = time.perf_counter()
    path = Path(run_dir)
    outcome: dict[str, Any] = {"run_dir": str(path), "error": None}
    try:
        from .case import parse_case as _parse
        from .rundir import RunDirectoryError
        from .runner import RunInterrupted, run_case
        from .simulation import SimulationDiverged

        pin_numba_threads(threads)
        case = _parse(tomllib.loads(case_toml), str(path / "case.toml"))
        _clear_unstarted(path)
        state, why = point_state(path, case)
        outcome["previous"] = run_status(path)
        if state == "stale":
            outcome.update(status="failed", action="refused", error=why)
            return outcome
        if state == "skip":
            outcome.update(status=outcome["previous"], action="skipped")
        else:
            resume = state in ("resume", "extend")
            action = {"resume": "resumed", "extend": "extended"}.get(state, "ran")
            try:
                result = run_case(case, path, resume=resume, progress=False)
                outcome.update(status=result.status, action=action, steps=result.steps)
            except SimulationDiverged as exc:
                outcome.update(status="diverged", action=action, error=exc.diagnosis)
            except RunInterrupted as exc:
                outcome.update(status="interrupted", action=action, error=str(exc))
            except (RunDirectoryError, CaseError, OSError, ValueError, RuntimeError, ArithmeticError) as exc:
                outcome.update(status="failed", action=action, error=f"{type(exc).__name__}: {exc}")
        if outcome["status"] == "finished" and not (path / "summary.json").is_file():
            try:
                from .post.report import post_process

                post_process(path, data_dir=data_dir)
            except Exception as exc:  # the run is done; a failed post-processing is noted, not fatal
                outcome["post_error"] = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # anything else: recorded for this point, the sweep goes on
        outcome.update(status="failed", action="ran", error=f"{type(exc).__name__}: {exc}")
    outcome["seconds"] = time.perf_counter() - t0
    return outcome


def warm_numba_cache(case: Case) -> float:
    """Compile (or load) the step once in this process, so that the workers load it from the cache:
    building a coarse copy of the case (which keeps the features that choose the kernels) compiles
    the recorded kernels over every core (compilation.precompile), and its two steps anything not
    recorded."""
    from .compilation import coarse_copy
    from .simulation import Simulation

    t0 = time.perf_counter()
    try:
        sim = Simulation(coarse_copy(case))
        while not sim.finished:
            sim.advance()
    except Exception as exc:  # warming is an optimisation; the points will compile themselves
        log.warning("numba warm-up skipped: %s", exc)
    return time.perf_counter() - t0


def connect(scheduler: str | None, workers: int, threads_per_worker: int, timeout: float = 10.0):
    """A dask Client: on a new LocalCluster bound to 127.0.0.1, or on an existing scheduler."""
    from distributed import Client, LocalCluster

    if scheduler:
        if not re.match(r"^(tcp|tls|inproc|ws|wss)://[^\s/]+(:\d+)?/?$", scheduler):
            raise SweepError(f"--scheduler {scheduler!r}: expected an address such as tcp://127.0.0.1:8786")
        try:
            return Client(scheduler, timeout=timeout), None
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"--scheduler {scheduler}: unreachable ({type(exc).__name__}: {exc})") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, env={"NUMBA_NUM_THREADS": str(threads_per_worker)})
    return Client(cluster), cluster


def default_workers(n_points: int, cores: int | None = None) -> tuple[int, int]:
    """(workers, numba threads per worker) with workers x threads = cores."""
    cores = cores or os.cpu_count() or 1
    workers = max(1, min(n_points, cores))
    return workers, max(1, cores // workers)


def plan_workers(n_points: int, workers: int | None, threads: int | None) -> tuple[int, int]:
    """The (workers, threads per worker) actually used, from the options given (or not)."""
    cores = os.cpu_count() or 1
    w_default, t_default = default_workers(n_points, cores)
    workers = workers or w_default
    return workers, threads or max(1, cores // workers)


def select_points(sweep: Sweep, only: Iterable[str] | None) -> list[Point]:
    """The points named in ``only`` (all of them for None), in the sweep's order; an unknown name
    is a SweepError that lists the sweep's points."""
    if only is None:
        return list(sweep.points)
    wanted = list(only)
    names = [p.name for p in sweep.points]
    unknown = [n for n in wanted if n not in names]
    if unknown:
        raise SweepError(f"unknown point(s) {', '.join(unknown)}; the sweep {sweep.name!r} has: {', '.join(names)}")
    if not wanted:
        raise SweepError("no points selected (give at least one point name)")
    return [p for p in sweep.points if p.name in wanted]


def run_sweep(sweep: Sweep, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              threads_per_worker: int | None = None, data_dir: str | Path | None = None,
              on_result: Callable[[Point, dict], None] | None = None,
              only: Iterable[str] | None = None, costs: dict[str, float] | None = None) -> dict[str, dict]:
    """Run every point of ``sweep`` into ``out``; returns point name -> outcome.

    ``only``: names of the points to run (the others are neither run nor touched, and keep the
    status an earlier call recorded). ``costs``: estimated seconds per point name; the points are
    then submitted longest first with matching dask priorities, so that a long point tends not to
    start last and leave the other workers idle while it runs (the scheduler treats priorities as
    a preference, not a strict order).

    With ``scheduler``, the workers must see ``out`` at the same absolute path (a shared file
    system), and should run one task each (``dask worker --nthreads 1``): every point is a
    numba-parallel run of its own."""
    selected = select_points(sweep, only)
    # an unreachable scheduler is an error before anything is written, whether or not points remain
    client, cluster = connect(scheduler, 0, 0) if scheduler else (None, None)
    root = Path(out).resolve()
    root.mkdir(parents=True, exist_ok=True)
    (root / "runs").mkdir(exist_ok=True)
    previous = root / "sweep.toml"
    if previous.exists() and previous.read_text() != sweep.source:
        log.warning("%s held a different sweep file; points of the same name are reused", root)
    atomic_write_text(previous, sweep.source)
    atomic_write_text(root / "points.json", json.dumps(
        {p.name: {"values": p.values, "run_dir": str(p.run_dir(root).relative_to(root))} for p in sweep.points},
        indent=2) + "\n")
    status_path = root / "status.json"
    names = {p.name for p in sweep.points}
    try:
        old = json.loads(status_path.read_text()) if status_path.exists() else {}
    except ValueError:
        old = {}
    status = {k: v for k, v in old.items() if k in names}  # points of an earlier, different sweep: dropped
    workers, threads = plan_workers(len(selected), workers, threads_per_worker)
    todo = []
    for p in selected:
        state, why = point_state(p.run_dir(root), p.case)
        if state == "skip" and (p.run_dir(root) / "summary.json").is_file():
            status[p.name] = {"status": run_status(p.run_dir(root)), "action": "skipped", "values": p.values}
        elif state == "stale":
            status[p.name] = {"status": "failed", "action": "refused", "error": why, "values": p.values}
        else:
            todo.append(p)
            continue
        if on_result:
            on_result(p, status[p.name])
    if todo:
        if costs:
            todo.sort(key=lambda p: -costs.get(p.name, 0.0))
        if client is None:
            client, cluster = connect(None, workers, threads)
        try:
            warm_numba_cache(todo[0].case)  # the local workers then load the step from the cache
            token = uuid.uuid4().hex[:8]  # fresh task keys: never attach to tasks of an earlier call
            futures = {client.submit(run_point, p.case.to_toml(), str(p.run_dir(root)), threads,
                                     None if data_dir is None else str(Path(data_dir).resolve()),
                                     key=f"{sweep.name}-{p.name}-{token}", pure=False,
                                     priority=len(todo) - i): p for i, p in enumerate(todo)}
            from distributed import as_completed

            for fut in as_completed(futures):
                p = futures[fut]
                try:
                    res = fut.result()
                except Exception as exc:  # the task itself died (e.g. its worker, too many times)
                    res = {"status": "failed", "action": "ran", "error": f"{type(exc).__name__}: {exc}"}
                res["values"] = p.values
                status[p.name] = res
                atomic_write_text(status_path, json.dumps(status, indent=2, default=str) + "\n")
                if on_result:
                    on_result(p, res)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    elif client is not None:
        client.close()
    atomic_write_text(status_path, json.dumps(status, indent=2, default=str) + "\n")
    try:
        aggregate(sweep, root)
    except Exception as exc:  # the runs are safe on disk; say why there is no sweep.nc
        log.error("sweep.nc not written: %s: %s", type(exc).__name__, exc)
    return status


# ---------------------------------------------------------------------------- aggregation
def point_scalars(run_dir: Path) -> dict[str, float]:
    """The scalar results of one finished run: last time-series row, validation metrics, body loads."""
    from .rundir import open_run

    values: dict[str, float] = {}
    try:
        run = open_run(run_dir)
        prov = run.provenance
        values["wall_seconds"] = float(prov.get("wall_seconds") or np.nan)
        values["steps"] = float(prov.get("steps") or np.nan)
        ts = run.timeseries()
        for k, v in ts.items():
            if k not in ("step",) and np.size(v):
                values[f"final_{k}"] = float(np.atleast_1d(v)[-1])
    except Exception:
        return values
    summary = run_dir / "summary.json"
    if summary.exists():
        s = json.loads(summary.read_text())
        for k, m in s.get("validation", {}).items():
            if isinstance(m, dict) and isinstance(m.get("value"), (int, float)):
                values[k] = float(m["value"])
        for body, entry in s.get("details", {}).get("bodies", {}).items():
            for k, v in entry.items():
                if isinstance(v, (int, float)):
                    values[f"{body}_{k}"] = float(v)
            for k, v in (entry.get("morison") or {}).items():
                if isinstance(v, (int, float)):
                    values[f"{body}_morison_{k}"] = float(v)
            for comp, spec in (entry.get("spectra") or {}).items():
                values.update(_spectrum_scalars(f"{body}_spectrum_{comp}", spec))
        for gauge, entry in s.get("details", {}).get("gauges", {}).items():
            values.update(_spectrum_scalars(f"eta_{gauge}", entry.get("spectrum") or {}))
            for k, v in (entry.get("wave_amplitude") or {}).items():
                if isinstance(v, (int, float)) and k != "periods":
                    values[f"eta_{gauge}_amplitude_{k}"] = float(v)
    return values


def _spectrum_scalars(prefix: str, spec: dict) -> dict[str, float]:
    """mean, rms, rms about the mean, harmonics 1-4 and the dominant harmonic of a spectrum summary."""
    out = {}
    for k in ("mean", "rms", "rms_about_mean", "dominant_harmonic"):
        if isinstance(spec.get(k), (int, float)):
            out[f"{prefix}_{k}"] = float(spec[k])
    for n, a in enumerate(spec.get("harmonics") or [], start=1):
        out[f"{prefix}_h{n}"] = float(a) if isinstance(a, (int, float)) else float("nan")
    return out


def _point_status(recorded: dict, run_dir: Path) -> str:
    """A point's status for the aggregate: the run directory's own record (live while a re-run is
    going on), except where the sweep refused the point (its directory holds another case, whose
    status is not this point's); then what the sweep recorded; else "not run"."""
    if recorded.get("action") == "refused":
        return recorded.get("status") or "failed"
    return run_status(run_dir) or recorded.get("status") or "not run"


def aggregate(sweep: Sweep, root: Path) -> Path | None:
    """sweep.nc: every scalar result as a variable over the axes (NaN where a point has none)."""
    import xarray as xr

    status = json.loads((root / "status.json").read_text()) if (root / "status.json").exists() else {}
    dims = list(sweep.axes)
    shape = tuple(len(v) for v in sweep.axes.values())
    states = {p.name: _point_status(status.get(p.name, {}), p.run_dir(root)) for p in sweep.points}
    # results of finished points only: a diverged run's last row is not a result
    per_point = {p.name: point_scalars(p.run_dir(root)) if states[p.name] == "finished" else {}
                 for p in sweep.points}
    names = sorted({k for v in per_point.values() for k in v})
    data = {k: np.full(shape, np.nan) for k in names}
    state = np.full(shape, "", dtype=object)
    for p in sweep.points:
        idx = tuple(sweep.axes[a].index(p.values[a]) for a in dims)
        for k, v in per_point[p.name].items():
            data[k][idx] = v
        state[idx] = states[p.name]
    dim_names = [d.replace(".", "_") for d in dims]
    coords = {}
    for d, dn in zip(dims, dim_names):
        values = sweep.axes[d]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            coords[dn] = np.asarray(values, dtype=float)
        elif all(isinstance(v, str) for v in values):
            coords[dn] = np.asarray(values, dtype=str)
        else:  # lists, booleans or mixed values: an index, with the values as labels
            coords[dn] = np.arange(len(values))
            coords[f"{dn}_label"] = (dn, np.asarray([json.dumps(v) for v in values], dtype=str))
    ds = xr.Dataset({k: (dim_names, v) for k, v in data.items()}, coords=coords)
    ds["status"] = (dim_names, state.astype(str))
    for d, dn in zip(dims, dim_names):
        ds[dn].attrs["case_field"] = d
    ds.attrs.update({"sweep": sweep.name, "base_case": str(sweep.base), "created_by": "sphdfib sweep"})
    path = root / "sweep.nc"
    tmp = path.with_suffix(".nc.tmp")
    ds.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, path)
    try:
        from .post.sweep_plots import sweep_figures

        sweep_figures(ds, sweep, root)
    except Exception as exc:
        log.warning("sweep figures not made: %s", exc)
    return path

"""Throughput measured on this machine, for the run-time estimates of `sphdfib check` and `sweep`.

Every finished run of at least ``MIN_RECORD_SECONDS`` after its first step (the first step of a
process carries the compilation) adds its particle-steps per second over those seconds, its
numba thread count, h/dx and particle count to a small JSON file in the user's cache directory
(``$SPHDFIB_CACHE_DIR``, else ``$XDG_CACHE_HOME/sphdfib``, else ``~/.cache/sphdfib``), under a key
naming the CPU model and core count. An estimate then uses the median rate of this machine's
runs at the nearest h/dx with the thread count it will use (or, when none used that count, the
median per-thread rate times the threads: optimistic by the parallel efficiency), and falls back to the reference
machine's benchmark figures when this machine has no run to go by. A cache that cannot be read or
written never stops a run: it is skipped with a debug message.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import statistics
from contextlib import contextmanager
from pathlib import Path

from .io import atomic_write_text

log = logging.getLogger("sphdfib")

#: runs shorter than this (wall seconds) are dominated by start-up and are not recorded
MIN_RECORD_SECONDS = 60.0
#: runs below this particle count carry a per-step overhead the large ones do not
MIN_RECORD_PARTICLES = 20_000
#: records kept per machine (the newest)
MAX_RECORDS = 50
#: h/dx values within this of each other count as the same
HDX_MATCH = 0.05


def cache_dir() -> Path:
    if os.environ.get("SPHDFIB_CACHE_DIR"):
        return Path(os.environ["SPHDFIB_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "sphdfib"


def throughput_file() -> Path:
    return cache_dir() / "throughput.json"


def machine_key() -> str:
    """CPU model and logical core count: runs on one machine compare, across machines they do not."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model} x{os.cpu_count()}"


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _is_record(r) -> bool:
    try:
        return (isinstance(r, dict) and float(r["h_over_dx"]) > 0 and float(r["rate"]) > 0
                and int(r["threads"]) > 0)
    except (KeyError, TypeError, ValueError):
        return False


def _records(data: dict) -> list[dict]:
    """This machine's well-formed records (anything else in the file is ignored)."""
    runs = data.get(machine_key(), [])
    return [r for r in runs if _is_record(r)] if isinstance(runs, list) else []


@contextmanager
def _locked(lock_path: Path):
    """An exclusive lock on ``lock_path`` where the platform has flock (sweep workers finish
    concurrently); elsewhere none: the atomic replace still keeps the file whole."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def record_run(*, h_over_dx: float, particles: int, threads: int, wall_seconds: float,
               particle_steps_per_second: float) -> bool:
    """Add one finished run to this machine's records; returns whether it was recorded. Never
    raises: a cache that cannot be read or written is skipped."""
    if wall_seconds < MIN_RECORD_SECONDS or particles < MIN_RECORD_PARTICLES or particle_steps_per_second <= 0:
        return False
    path = throughput_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with _locked(path.with_suffix(".lock")):
            data = _read(path)
            runs = _records(data)
            runs.append({"h_over_dx": float(h_over_dx), "particles": int(particles), "threads": int(threads),
                         "rate": float(particle_steps_per_second)})
            data[machine_key()] = runs[-MAX_RECORDS:]
            atomic_write_text(path, json.dumps(data, indent=1) + "\n")
        return True
    except Exception as exc:
        log.debug("throughput not recorded in %s: %s", path, exc)
        return False


def measured_rate(h_over_dx: float, threads: int) -> tuple[float, int, float] | None:
    """(particle-steps/s with ``threads`` threads, number of runs it rests on, their h/dx) from this
    machine's records at the nearest recorded h/dx within HDX_MATCH, or None.

    Records with the same thread count give their median rate; without any, the median
    per-thread rate is scaled by ``threads``.
    """
    runs = _records(_read(throughput_file()))
    if not runs:
        return None
    nearest = float(min(runs, key=lambda r: abs(float(r["h_over_dx"]) - h_over_dx))["h_over_dx"])
    if abs(nearest - h_over_dx) > HDX_MATCH:
        return None
    same = [r for r in runs if abs(float(r["h_over_dx"]) - nearest) <= 1e-9]
    matching = [r for r in same if int(r["threads"]) == int(threads)]
    if matching:
        return statistics.median(float(r["rate"]) for r in matching), len(matching), nearest
    per_thread = statistics.median(float(r["rate"]) / int(r["threads"]) for r in same)
    return per_thread * threads, len(same), nearest

"""Compiling the step's numba kernels on every core at a cold start.

numba compiles a kernel the first time it is called, one after the other in the order the step
calls them, on one core: 9.1 s for the first step of the quick start after an install on
the 2-core machine of benchmarks/README.md (19.5 s while the step's loops were ``prange``
loops; shares.py says why they are not). The compilations are independent, so ``precompile``
hands them out over the run's threads instead:
helper processes each compile a share and write it to the numba cache, and the step then loads
every kernel from it. On Linux the helpers are forked from this process, so they start with
numpy, numba and sphdfib imported (0.8-1.6 s sooner done on the quick start than fresh
interpreters); elsewhere, or with other Python threads running, they are ``python -m
sphdfib.compilation compile``.

This process compiles none itself, so that a run always executes the cache's machine code. numba
emits the code it runs after compiling in-process through LLVM's JIT, and the code it writes to
the cache through LLVM's object emitter, and with fastmath the two schedule and reassociate the
pair sums differently (the momentum pass's vector loop, compared instruction by instruction). So
a run whose kernels were compiled in its own process differed in the last bit, from step 15 of
the quick start on, from every later run that loaded them, and its Morison C_d by 0.3 % after
10,560 steps. Compiled by helpers, the first run after an install is the same to the bit as the
later ones. A kernel the helpers could not compile still compiles at its first call, correctly,
in this process's JIT.

numba updates a function's cache index by reading, extending and rewriting it, with no lock, so
two processes saving two signatures of one function at once can lose one or give both the same
data file. While compiling ahead, every process therefore holds a file lock around numba's cache
reads and writes (``_locked_cache``), and all signatures of a kernel go to the same process.

A kernel can only be compiled ahead of its first call if its argument types are known. They are
recorded, per kind of case, in ``data/kernel_signatures.json`` by ``python -m sphdfib.compilation
record`` (a developer's command: rerun it when a kernel's arguments change;
tests/test_compilation.py fails until then). A kernel whose recorded types no longer match is
simply compiled at its first call, as before: the recording can cost speed, never correctness.
"""

from __future__ import annotations

import argparse
import collections
import importlib
import json
import logging
import os
import pkgutil
import select
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from .case import Case, load_case, parse_case

log = logging.getLogger(__name__)

SIGNATURES = Path(__file__).with_name("data") / "kernel_signatures.json"
#: the bundled cases whose kernels are recorded (cases/<name>.toml in a source checkout)
RECORDED_CASES = ("taylor_green", "couette", "cavity_re100", "quickstart", "cavity_cylinder_re100",
                  "dam_break", "hydrostatic_tank", "freesurface_cylinder", "standing_wave")
#: below this many seconds of compilation a helper process costs more than it saves
MIN_PARALLEL_SECONDS = 2.0
#: seconds after which precompile stops waiting for its helpers (their kernels then compile at
#: their first call); a share takes 5-20 s on the machine of benchmarks/README.md
HELPER_TIMEOUT = 600.0


def step_features(case: Case) -> str:
    """The options of a case that decide which kernels its step compiles, as a key: cases with
    the same key call the same kernels with the same argument types."""
    n = case.numerics
    walls = bool(case.walls.present())
    bodies = bool(case.bodies)
    parts = [
        f"walls={n.wall_model if walls else 'none'}",
        f"bodies={n.body_viscous_velocity if bodies else 'none'}",
        f"eta={n.body_eta if bodies else 'none'}",
        f"damping={case.damping is not None and (case.damping.left > 0 or case.damping.right > 0)}",
    ]
    return ",".join(parts)


def coarse_copy(case: Case, steps: int = 2) -> Case:
    """A few-step copy of ``case`` at a spacing of about 1/24 of the domain (8 spacings across
    its smallest body): the same options, so the same kernels with the same types compile, at a
    fraction of the build time."""
    data = tomllib.loads(case.to_toml())
    data.pop("probes", None)
    dom = data.get("domain", {})
    dx = max(float(data["numerics"]["spacing"]), min(dom.get("length", 1.0), dom.get("height", 1.0)) / 24)
    for b in data.get("bodies", {}).values():
        size = b.get("diameter") or min(b.get("width", 1e9), b.get("height", 1e9))
        dx = min(dx, size / 8.0)
    for periodic, key in (("periodic_x", "length"), ("periodic_y", "height")):
        if dom.get(periodic) and key in dom:  # a whole number of spacings across a periodic side
            dx = dom[key] / max(1, round(dom[key] / dx))
    if "tank" in data:  # the tank derives these from the spacing: let it derive them again
        for key in ("length", "height", "fill_height"):
            dom.pop(key, None)
        data.pop("damping", None)
        for b in data.get("bodies", {}).values():
            b.pop("centre", None)
    data["numerics"]["spacing"] = dx
    data["numerics"].pop("time_step", None)
    data["time"] = {"end": 1.0, "max_steps": steps}
    return parse_case(data, f"{case.case.name} (compilation copy)")


def _dispatchers():
    """Every numba dispatcher defined in the sphdfib package, by ``module:name``."""
    from numba.core.registry import CPUDispatcher

    import sphdfib

    found = {}
    for info in pkgutil.walk_packages(sphdfib.__path__, "sphdfib."):
        if info.name.endswith(("__main__", ".cli")):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == module.__name__:
                found[f"{module.__name__}:{name}"] = obj
    return found


def _dispatcher(key: str):
    module, name = key.split(":")
    return getattr(importlib.import_module(module), name)


def _types(signature: str) -> tuple:
    """The argument types of a signature ``record`` wrote as its repr (not user input)."""
    import numba.core.types as nt

    names = dict(vars(nt), bool=nt.boolean)  # ``bool`` is numba's repr of boolean, not a name in every numba
    return eval(signature, {"__builtins__": {}}, names)


# ---------------------------------------------------------------------------- recording
class CompileTimer:
    """A numba compile-event listener: ``seconds[module:name]``, exclusive of the functions each
    compilation compiles in turn (benchmarks/compile_profile.py uses it too)."""

    def __init__(self):
        self.seconds: dict[str, float] = collections.defaultdict(float)
        self._stack: list[float] = []

    def listener(self):
        from numba.core import event

        timer = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                timer._stack.append(time.perf_counter())

            def on_end(self, ev):
                took = time.perf_counter() - timer._stack.pop()
                py = ev.data["dispatcher"].py_func
                timer.seconds[f"{py.__module__}:{py.__name__}"] += took
                for i in range(len(timer._stack)):  # the enclosing compilations exclude it
                    timer._stack[i] += took

        return _Listener()


def used_kernels(case: Case) -> tuple[list[dict], dict[str, float]]:
    """Run the first steps of a coarse copy of ``case`` in this process and return the kernels
    this process then holds, [{kernel, signature}], and numba's exclusive compile seconds per
    kernel. Meant for a fresh process (``python -m sphdfib.compilation used``): the list is then
    what the case's step calls, and with an empty numba cache the seconds are its cold start.
    Signatures with literal arguments (helpers that the passes call with constants) are left out:
    they compile within their callers, and their types cannot be rebuilt from a repr."""
    from numba.core import event

    from .simulation import Simulation

    timer = CompileTimer()
    with event.install_listener("numba:compile", timer.listener()):
        sim = Simulation(coarse_copy(case), precompile=False)  # record what the step compiles itself
        while not sim.finished:
            sim.advance()
        sim.diagnostics()  # the time series' row, which a run writes from its first step on
    entries = [{"kernel": name, "signature": repr(sig)}
               for name, d in sorted(_dispatchers().items()) for sig in d.signatures
               if "Literal" not in repr(sig)]
    return entries, dict(timer.seconds)


def used_in_subprocess(case_file: Path, cache_dir: str | None) -> dict:
    """``used_kernels`` of ``case_file`` in a fresh process: {features, kernels, seconds}, with
    ``cache_dir`` as its NUMBA_CACHE_DIR (None: this process's cache)."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-m", "sphdfib.compilation", "used", str(case_file)],
                         env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def record(case_files: list[Path]) -> dict:
    """{features: [{kernel, signature, seconds}]} for the given case files, each run in a fresh
    process with an empty numba cache (about 15 s per case on 2 cores). A kernel's compile
    seconds are shared equally by its signatures."""
    import tempfile

    table: dict[str, list] = {}
    for path in case_files:
        with tempfile.TemporaryDirectory(prefix="sphdfib-numba-") as tmp:
            try:
                got = used_in_subprocess(path, tmp)
            except subprocess.CalledProcessError as exc:
                raise RuntimeError(f"{path.name}: its coarse copy did not run:\n{exc.stderr[-2000:]}") from None
        entries = table.setdefault(got["features"], [])
        known = {(e["kernel"], e["signature"]) for e in entries}
        count = collections.Counter(e["kernel"] for e in got["kernels"])
        for e in got["kernels"]:
            if (e["kernel"], e["signature"]) not in known:
                seconds = got["seconds"].get(e["kernel"], 0.0) / count[e["kernel"]]
                entries.append({**e, "seconds": round(seconds, 3)})
    for entries in table.values():
        entries.sort(key=lambda e: (-e["seconds"], e["kernel"], e["signature"]))
    return table


def recorded(features: str, path: Path = SIGNATURES) -> list[dict]:
    """The kernels recorded for cases with these features; for an unrecorded combination, those
    every recorded kind of case calls (the core of the step)."""
    if not path.is_file():
        return []
    table = json.loads(path.read_text())
    if features in table:
        return table[features]
    sets = [{(e["kernel"], e["signature"]) for e in entries} for entries in table.values()]
    common = set.intersection(*sets) if sets else set()
    first = next(iter(table.values()), [])
    return [e for e in first if (e["kernel"], e["signature"]) in common]


# ---------------------------------------------------------------------------- compiling
_LOCK_INSTALLED = False


def _locked_cache() -> bool:
    """Make numba's cache-index updates in this process hold an exclusive file lock on the cache
    directory, so that processes compiling at once cannot interleave their read-modify-write of
    an index. Returns False where that cannot be done (no fcntl, or a numba without
    ``IndexDataCacheFile.save/load``): then nothing is compiled in parallel."""
    global _LOCK_INSTALLED
    if _LOCK_INSTALLED:
        return True
    try:
        import fcntl

        from numba.core.caching import IndexDataCacheFile
        original_save, original_load = IndexDataCacheFile.save, IndexDataCacheFile.load
    except (ImportError, AttributeError):
        return False

    def locked(method):
        def wrapper(self, *args, **kwargs):
            os.makedirs(self._cache_path, exist_ok=True)
            with open(os.path.join(self._cache_path, ".sphdfib-cache.lock"), "a") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)
                try:
                    return method(self, *args, **kwargs)
                finally:
                    fcntl.flock(lock, fcntl.LOCK_UN)
        return wrapper

    IndexDataCacheFile.save = locked(original_save)
    IndexDataCacheFile.load = locked(original_load)
    _LOCK_INSTALLED = True
    return True


def is_cached(d, types: tuple) -> bool:
    """Whether numba's cache holds ``d`` compiled for ``types`` (for the current source)."""
    cache = d._cache  # numba's FunctionCache; the lookup below is the one Dispatcher.compile does
    index = cache._cache_file._load_index()
    return cache._index_key(types, d.targetctx.codegen()) in index


def cold(entries: list[dict]) -> list[dict]:
    """The entries not in the numba cache yet (none if the cache cannot be inspected)."""
    todo = []
    for e in entries:
        try:
            d = _dispatcher(e["kernel"])
            if not is_cached(d, _types(e["signature"])):
                todo.append(e)
        except Exception as exc:  # an unknown kernel or a numba without these internals
            log.warning("precompile: %s not checked (%s); it compiles at its first call", e["kernel"], exc)
    return todo


def compile_entries(entries: list[dict]) -> int:
    """Compile each entry (or load it from the cache); returns how many compiled without error."""
    done = 0
    for e in entries:
        try:
            _dispatcher(e["kernel"]).compile(_types(e["signature"]))
            done += 1
        except Exception as exc:  # its first call will compile it (or report the real error)
            log.warning("precompile: %s not compiled ahead (%s)", e["kernel"], exc)
    return done


def called_kernels(key: str) -> set[str]:
    """The sphdfib kernels that kernel ``key`` (``module:name``) calls, directly or through the
    functions it calls in turn: the dispatchers among the global names of their Python code. A
    helper that several kernels call is compiled by the first of them to need it. Empty for a
    name that is not a sphdfib kernel."""
    from numba.core.registry import CPUDispatcher

    module, _, name = key.partition(":")
    try:
        todo = [getattr(importlib.import_module(module), name)]
    except (ImportError, AttributeError, ValueError):
        return set()
    found: set[str] = set()
    while todo:
        f = todo.pop().py_func
        for global_name in f.__code__.co_names:
            callee = f.__globals__.get(global_name)
            if isinstance(callee, CPUDispatcher) and callee.py_func.__module__.startswith("sphdfib."):
                k = f"{callee.py_func.__module__}:{callee.py_func.__name__}"
                if k not in found and k != key:
                    found.add(k)
                    todo.append(callee)
    return found


def shares(entries: list[dict], n: int, calls=None) -> list[list[dict]]:
    """Split the entries into ``n`` shares that finish together (longest first onto the least
    loaded), with all the signatures of a kernel in one share, and every kernel in the share of
    the kernels that call it (``calls``: key -> the keys it calls; default called_kernels). A
    helper in another share than one of its callers would be compiled twice, once in each: the
    half-pair passes and the stencil helpers split that way made the quick start's cold start
    12 s instead of 8."""
    calls = called_kernels if calls is None else calls
    names = sorted({e["kernel"] for e in entries})
    parent = {k: k for k in names}

    def root(k):
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for k in names:
        for callee in calls(k):
            if callee in parent:
                parent[root(callee)] = root(k)
    groups: dict[str, list[dict]] = collections.defaultdict(list)
    for e in entries:
        groups[root(e["kernel"])].append(e)
    bins: list[list[dict]] = [[] for _ in range(n)]
    load = [0.0] * n
    for group in sorted(groups.values(), key=lambda g: (-sum(e["seconds"] for e in g), g[0]["kernel"])):
        k = load.index(min(load))
        bins[k].extend(group)
        load[k] += sum(e["seconds"] for e in group)
    return bins


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _can_fork() -> bool:
    """Whether a helper may be forked from this process: on Linux, with no other Python thread.
    After a first step on two or more threads the step's thread team (shares.py) exists, so a
    later precompile in the same process starts fresh interpreters instead (slower, and only
    needed when a case calls kernels not compiled yet). numba's own thread pool may be started
    (``get_num_threads`` starts it) but the step never runs a parallel region on it, and the
    helper runs only the compiler."""
    import threading

    return sys.platform.startswith("linux") and hasattr(os, "fork") and threading.active_count() == 1


def _load_numba_registries() -> None:
    """numba's typing and lowering registries, which it loads at the first compile or cache
    load of a process (0.3-0.5 s): loaded once here before forking, the helpers inherit them,
    and this process needs them anyway to load the kernels afterwards. The quick start's cold
    start fell from 9.26-9.54 s to 8.60-8.87 s (three runs each, alternating)."""
    try:
        from numba.core.registry import cpu_target

        cpu_target.typing_context.refresh()
        cpu_target.target_context.refresh()
    except Exception as exc:  # an optimisation only
        log.debug("numba registries not preloaded: %s", exc)


class _Helper:
    """A process compiling one share of the entries into the numba cache. Forked from this
    process where that is safe: it starts with numpy, numba and sphdfib already imported (about
    1 s a fresh interpreter spends first). Otherwise ``python -m sphdfib.compilation compile``."""

    def __init__(self, part: list[dict], fork: bool):
        self.proc: subprocess.Popen | None = None
        self.pid: int | None = None
        if not fork:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "sphdfib.compilation", "compile", json.dumps(part)],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            return
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:  # the helper: compile, report through the pipe, and leave without cleanup
            status = 1
            try:
                os.close(read_end)
                _locked_cache()
                os.write(write_end, json.dumps({"compiled": compile_entries(part)}).encode())
                status = 0
            except BaseException:
                import traceback

                traceback.print_exc()
            finally:
                os._exit(status)
        os.close(write_end)
        self.pid, self.fd = pid, read_end

    def result(self, deadline: float) -> int:
        """How many entries it compiled (0, with a warning, if it failed or is still at it at
        ``deadline``, a ``time.monotonic`` time: those entries compile at their first call)."""
        if self.proc is not None:
            try:
                out, err = self.proc.communicate(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                out, err = "", "timed out"
            code = self.proc.returncode
        else:
            chunks, code = [], "timed out"
            while select.select([self.fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
                chunk = os.read(self.fd, 65536)
                if not chunk:  # the helper has exited
                    _, status = os.waitpid(self.pid, 0)
                    self.pid, code = None, os.waitstatus_to_exitcode(status)
                    break
                chunks.append(chunk)
            os.close(self.fd)
            out = b"".join(chunks).decode() if code != "timed out" else ""
            err = "(its traceback, if any, is on stderr)"
        try:
            return int(json.loads(out.strip().splitlines()[-1])["compiled"])
        except (ValueError, IndexError, KeyError, TypeError):
            log.warning("precompile helper failed (exit %s): %s", code, err[-500:])
            return 0

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
        if self.pid is not None:
            try:
                os.kill(self.pid, 9)
                os.waitpid(self.pid, 0)
            except OSError:
                pass
            self.pid = None


def precompile(case: Case, workers: int | None = None) -> dict:
    """Compile the kernels ``case``'s step will call that the numba cache lacks, over ``workers``
    helper processes (default: the numba threads a run here uses, at most 4 and at most the
    usable cores), while this process waits. Returns {kernels (compiled ahead), processes,
    seconds, forked}. With a warm cache it only looks at the cache (about 0.01 s) and starts
    nothing."""
    try:
        return _precompile(case, workers)
    except Exception as exc:  # an optimisation: the step compiles what it needs at its first call
        log.warning("precompile skipped: %s", exc)
        return {"kernels": 0, "processes": 0, "seconds": 0.0}


def _precompile(case: Case, workers: int | None) -> dict:
    import numba

    t0 = time.perf_counter()
    report = {"kernels": 0, "processes": 0, "seconds": 0.0}
    todo = cold(recorded(step_features(case)))
    if not todo:
        return report
    threads = workers or numba.get_num_threads()
    total = sum(e["seconds"] for e in todo)
    n = max(1, min(threads, 4, _usable_cores(), len(todo), int(total // MIN_PARALLEL_SECONDS) or 1))
    if n > 1 and not _locked_cache():
        n = 1
    parts = shares(todo, n)
    fork = _can_fork()
    if fork:
        _load_numba_registries()
    helpers = []
    done = 0
    try:
        for part in parts:  # all to helpers: this process then runs the cache's code (module docstring)
            helpers.append(_Helper(part, fork))
        deadline = time.monotonic() + HELPER_TIMEOUT
        for h in helpers:
            done += h.result(deadline)
    finally:
        for h in helpers:
            h.kill()
    t_end = time.perf_counter()
    report.update(kernels=done, processes=n, seconds=t_end - t0, forked=fork)
    log.info("compiled %d of %d kernels ahead in %.1f s over %d helper processes (%s; numba cache was cold)", done,
             len(todo), report["seconds"], n, "forked" if fork else "new interpreters")
    return report


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m sphdfib.compilation", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compile", help="compile the given entries (precompile's helper)")
    c.add_argument("entries", help="JSON list of {kernel, signature}")
    u = sub.add_parser("used", help="print, as JSON, the kernels a coarse copy of CASE calls")
    u.add_argument("case", type=Path)
    r = sub.add_parser("record", help=f"record the kernels of the bundled cases into {SIGNATURES.name}")
    r.add_argument("--cases-dir", type=Path, default=Path(__file__).resolve().parents[2] / "cases")
    r.add_argument("--out", type=Path, default=SIGNATURES)
    args = ap.parse_args(argv)
    if args.command == "compile":
        _locked_cache()
        print(json.dumps({"compiled": compile_entries(json.loads(args.entries))}))
    elif args.command == "used":
        case = load_case(args.case)
        kernels, seconds = used_kernels(case)
        print(json.dumps({"features": step_features(case), "kernels": kernels, "seconds": seconds}))
    else:
        table = record([args.cases_dir / f"{name}.toml" for name in RECORDED_CASES])
        args.out.write_text(json.dumps(table, indent=1) + "\n")
        print(f"{sum(len(v) for v in table.values())} kernel signatures for {len(table)} kinds of case in {args.out}")


if __name__ == "__main__":
    main()

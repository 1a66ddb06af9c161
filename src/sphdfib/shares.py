"""The step's loops on the run's threads: one share of each loop's index range per thread.

Every loop of the step is a serial numba kernel over a range [lo, hi) of its outer index
(occupied cells, particles, or fields), compiled with ``nogil=True``. ``over_shares`` splits the
range into one contiguous share per numba thread (``numba.get_num_threads``), runs share 0 in the
calling thread and the others on a small team of Python threads, and returns when all are done.
A share's number also names the row of the per-thread candidate buffer (neighbours.py) that a
pair pass may use.

Why not ``prange``: numba compiles a parallel loop twice over, the function and then the loop
body as a generalised ufunc, and the four pair and wall passes were 12.6 of the 19.5 s that the
first step of the quick start spent compiling (benchmarks/README.md, 2026-12-18). As serial
kernels they compile in 5.3 s, with the same vector code. The team must run every loop of the
step, not only the heavy ones: after an OpenMP ``prange`` region libgomp's workers spin for a
while, and beside them the team's passes ran the step at 1.4e6 particle-steps/s instead of 2.4e6.

The split is static and even, as numba's default schedule for ``prange`` is, and each particle's
sums are made in an order that the grid fixes (by one thread in candidate order in pass 1; in
bands of cell rows, phase after phase, in the half-pair passes 2 and 3), so the results are the
same to the bit whatever the number of threads (tests/test_regression.py).

A hand-off to the team and back costs about 20-25 us (two lock releases; a ``prange`` launch
about 5 us, a ``ThreadPoolExecutor`` 80 us), so the step keeps its hand-offs few: one per pass
and per light loop, and one for the whole reorder of the particle arrays (neighbours.gather_fields).
"""

from __future__ import annotations

import inspect
import threading

import numba
from numba import njit
from numba.core.compiler import Compiler


class NoAliasCompiler(Compiler):
    """numba's compiler, telling LLVM that the array arguments of the kernel do not overlap
    (``noalias``), as numba does for the body of a ``prange`` loop when it finds no alias in the
    function. Without it LLVM must test at run time whether each store of a candidate copy may
    overwrite one of the loads, gives up past a few such tests and leaves the copy scalar: pass 2,
    which copies ten fields, took 217-284 ns per particle instead of 104 (Taylor-Green 316^2,
    h/dx = 1.5). For kernels whose array arguments are distinct, or where one array passed twice
    is read and written only at the same index (rates.continuity_pass)."""

    def define_pipelines(self):
        self.state.flags.noalias = True
        return super().define_pipelines()


def share_kernel(fastmath: bool = False):
    """The decorator of a kernel that ``over_shares`` runs: cached, ``nogil``, ``noalias`` and
    numba's numpy error model, as inside a ``prange`` loop. (With the Python error model every
    float division carries a zero test, and the momentum pass's pair loop did not vectorise.)"""
    return njit(cache=True, nogil=True, fastmath=fastmath, error_model="numpy", pipeline_class=NoAliasCompiler)


class _Member:
    """A thread of the team: it waits for a job, runs it with the GIL released (the kernel is
    ``nogil``), counts it done and wakes the caller.

    Whether a job is done is the count of jobs finished against those issued, which only this
    thread advances; the lock ``_done`` only wakes the caller. So a caller interrupted while it
    waits (KeyboardInterrupt) can neither miss the end of a job nor take a later one's: the next
    ``start`` first waits for a job still running, and a wake-up nobody took is harmless."""

    def __init__(self):
        self._go = threading.Lock()
        self._go.acquire()
        self._done = threading.Lock()
        self._done.acquire()
        self._job = None
        self._error: BaseException | None = None
        self._issued = 0
        self._finished = 0
        self._thread = threading.Thread(target=self._serve, name="sphdfib-share", daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while True:
            self._go.acquire()
            kernel, args = self._job
            try:
                kernel(*args)
            except BaseException as exc:  # handed to the caller by wait()
                self._error = exc
            self._finished += 1
            if self._done.locked():  # else a wake-up is still untaken: one is enough
                self._done.release()

    def start(self, kernel, args: tuple) -> None:
        self.wait()  # a job an interrupted caller left running finishes first
        self._job = (kernel, args)
        self._issued += 1
        self._go.release()

    def wait(self) -> BaseException | None:
        """Block until the last job is done, even through a KeyboardInterrupt (so that no share
        is still writing when the caller goes on); return its error, or the interrupt."""
        interrupted = None
        while self._finished != self._issued:
            try:
                if not self._done.acquire(timeout=1.0) and not self._thread.is_alive():
                    raise RuntimeError("a thread of sphdfib's team stopped")
            except KeyboardInterrupt as exc:
                interrupted = exc
        error, self._error = self._error, None
        return interrupted or error


_local = threading.local()  # a team per calling thread: two simulations in two threads never share one


def _team(size: int) -> list[_Member]:
    team = getattr(_local, "team", None)
    if team is None:
        team = _local.team = []
    while len(team) < size:
        team.append(_Member())
    return team


def share_bounds(n: int, shares: int) -> list[int]:
    """The first index of each of ``shares`` even, contiguous shares of range(n), and n."""
    return [n * s // shares for s in range(shares + 1)]


#: the fewest particles per share of a light loop (the equation of state, the predictor, ...):
#: below it a hand-off costs more than the share it hands off (at 1e4 particles a light loop
#: takes 10-30 us on one core, a hand-off 20-25 us)
LIGHT_SHARE = 16384


def over_shares(kernel, n: int, *args, min_share: int = 1) -> None:
    """``kernel(lo, hi, share, *args)`` for the shares [lo, hi) of range(n), one per numba thread
    of the calling thread, all at once; share 0 runs in the calling thread. No share is smaller
    than ``min_share`` (one share, in the calling thread, if n is below twice that).

    ``kernel`` must be a ``nogil`` numba kernel (``share_kernel``) whose shares write disjoint
    entries. An error in any share is raised here after every share has finished (a
    KeyboardInterrupt before any other error, else the calling thread's, else the first)."""
    shares = min(int(numba.get_num_threads()), max(1, n // max(1, min_share)))
    if shares <= 1:
        kernel(0, n, 0, *args)
        return
    bounds = share_bounds(n, shares)
    team = _team(shares - 1)
    started: list[_Member] = []
    error: BaseException | None = None
    try:
        for s in range(1, shares):
            team[s - 1].start(kernel, (bounds[s], bounds[s + 1], s) + args)
            started.append(team[s - 1])
        kernel(bounds[0], bounds[1], 0, *args)
    except BaseException as exc:
        error = exc
    finally:
        for member in started:  # every share is done before anything is raised
            err = member.wait()
            if err is not None and (error is None or (isinstance(err, KeyboardInterrupt)
                                                      and not isinstance(error, KeyboardInterrupt))):
                error = err
    if error is not None:
        raise error


def on_shares(kernel, name: str, size: str, min_share: int = 1):
    """The entry point ``name`` that the step calls for a share kernel: a function taking the
    kernel's arguments after (lo, hi, share), positionally, that runs ``over_shares`` over
    range(n), where n is the argument named ``size`` (an integer, or an array: its length).

    One definition instead of a wrapper per kernel that repeats its parameter list twice (the
    lists could then drift apart). The entry point carries the kernel's signature without its
    first three parameters, for help() and the docs."""
    params = list(inspect.signature(kernel.py_func).parameters.values())[3:]
    where = [p.name for p in params].index(size)

    def run(*args):
        n = args[where]
        over_shares(kernel, n.shape[0] if getattr(n, "ndim", 0) else int(n), *args, min_share=min_share)

    run.__name__ = run.__qualname__ = name
    run.__module__ = kernel.py_func.__module__
    run.__signature__ = inspect.Signature(params)
    run.__doc__ = f":func:`{kernel.py_func.__name__}` on the run's threads, one share of its range each (shares.py)."
    return run

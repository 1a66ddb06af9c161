"""The thread team that runs the step's loops (src/sphdfib/shares.py) and the one-hand-off reorder
of the particle arrays (neighbours.gather_fields)."""

from __future__ import annotations

import threading
import time

import numba
import numpy as np
import pytest
from numba import njit

import sphdfib.shares as shares_module
from sphdfib.neighbours import LIGHT_SHARE, MAX_REORDER_SHARES, gather_fields
from sphdfib.shares import _Member, on_shares, over_shares, share_bounds


@njit(nogil=True)
def _mark(lo, hi, share, hits, owner):
    for i in range(lo, hi):
        hits[i] += 1
        owner[i] = share


@njit(nogil=True)
def _fail_in_share(lo, hi, share, bad_share):
    if share == bad_share:
        raise ValueError("share failed")


def test_share_bounds_are_even_and_cover_the_range():
    assert share_bounds(10, 3) == [0, 3, 6, 10]
    assert share_bounds(2, 2) == [0, 1, 2]
    assert share_bounds(0, 2) == [0, 0, 0]


@pytest.mark.parametrize("threads", [1, 2])
def test_every_index_is_visited_once_by_one_share(threads):
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip("needs two numba threads")
    n = 1001
    hits = np.zeros(n, dtype=np.int64)
    owner = np.full(n, -1, dtype=np.int64)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        over_shares(_mark, n, hits, owner)
    finally:
        numba.set_num_threads(before)
    assert np.all(hits == 1)
    bounds = share_bounds(n, threads)
    for s in range(threads):  # contiguous shares, numbered in order
        assert np.all(owner[bounds[s]:bounds[s + 1]] == s)


def test_an_error_in_a_team_share_is_raised_in_the_caller_after_all_shares_finish():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two numba threads")
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        with pytest.raises(ValueError, match="share failed"):
            over_shares(_fail_in_share, 10, 1)  # share 1 runs on the team
        with pytest.raises(ValueError, match="share failed"):
            over_shares(_fail_in_share, 10, 0)  # share 0 runs in the caller
        hits = np.zeros(10, dtype=np.int64)
        over_shares(_mark, 10, hits, np.zeros(10, dtype=np.int64))  # the team still works
        assert np.all(hits == 1)
    finally:
        numba.set_num_threads(before)


def test_two_calling_threads_get_teams_of_their_own():
    """Two simulations run from two Python threads must not hand their shares to one team member
    (one caller's wait would then take the other's job)."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two numba threads")
    results, members = {}, {}

    def run(key):
        numba.set_num_threads(2)  # per calling thread
        hits = np.zeros(5000, dtype=np.int64)
        for _ in range(50):
            over_shares(_mark, hits.size, hits, np.zeros(hits.size, dtype=np.int64))
        results[key] = hits
        members[key] = shares_module._local.team[0]

    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.all(h == 50) for h in results.values())
    assert members[0] is not members[1]


def test_a_job_left_running_by_an_interrupted_caller_finishes_before_the_next_one():
    """What a KeyboardInterrupt in the caller's wait leaves behind: a job still running, or a
    wake-up nobody took. Neither may let a later wait return early or lose a job."""
    log = []

    def job(seconds, mark):
        time.sleep(seconds)
        log.append(mark)

    member = _Member()
    member.start(job, (0.2, 1))  # the caller is "interrupted": it never waits for it
    member.start(job, (0.0, 2))  # so this start first waits for job 1
    assert member.wait() is None
    assert log == [1, 2]
    member.start(job, (0.0, 3))
    time.sleep(0.1)  # job 3 is done and has released its wake-up before anyone waits ...
    assert member.wait() is None  # ... which this wait does not need to take
    t0 = time.perf_counter()
    member.start(job, (0.2, 4))
    assert member.wait() is None  # the stray wake-up must not end this wait early
    assert time.perf_counter() - t0 >= 0.19
    assert log == [1, 2, 3, 4]


@pytest.mark.parametrize("threads", [1, 2])
def test_gather_fields_reorders_every_field_and_hands_back_the_spares(threads):
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip("needs two numba threads")
    rng = np.random.default_rng(3)
    n = 2 * LIGHT_SHARE + 1001  # large enough for two shares
    order = rng.permutation(n).astype(np.int32)
    fields = tuple(rng.standard_normal(n) for _ in range(5))
    expected = [f[order] for f in fields]
    # the kernel always gets MAX_REORDER_SHARES spares; only the leading full-size ones are used
    spares = tuple(np.empty(n if k < threads else 0) for k in range(MAX_REORDER_SHARES))
    ids = {id(a) for a in fields + spares}
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        out, left = gather_fields(fields, spares, order)
    finally:
        numba.set_num_threads(before)
    for got, want in zip(out, expected):
        np.testing.assert_array_equal(got, want)
    # the same arrays, reassigned: nothing allocated, nothing lost, none used twice
    assert len(left) == MAX_REORDER_SHARES
    assert {id(a) for a in list(out) + list(left)} == ids
    assert all(a.shape[0] == 0 for a in left[threads:])


def test_on_shares_runs_the_kernel_over_the_named_argument_and_keeps_its_signature():
    import inspect

    entry = on_shares(_mark_from_arrays, "mark", "hits")
    hits = np.zeros(777, dtype=np.int64)
    entry(hits, np.zeros(777, dtype=np.int64))
    assert np.all(hits == 1)
    assert entry.__name__ == "mark"
    assert list(inspect.signature(entry).parameters) == ["hits", "owner"]
    counted = on_shares(_mark_count, "mark_count", "n")
    hits = np.zeros(10, dtype=np.int64)
    counted(np.int64(6), hits)  # an integer size, numpy's too
    assert hits.tolist() == [1] * 6 + [0] * 4


@njit(nogil=True)
def _mark_from_arrays(lo, hi, share, hits, owner):
    for i in range(lo, hi):
        hits[i] += 1


@njit(nogil=True)
def _mark_count(lo, hi, share, n, hits):
    for i in range(lo, hi):
        hits[i] += 1

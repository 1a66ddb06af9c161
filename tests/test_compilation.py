"""Compiling the step ahead on every core (sphdfib.compilation)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sphdfib.case import load_case
from sphdfib.compilation import SIGNATURES, _types, coarse_copy, recorded, shares, step_features, used_in_subprocess
from sphdfib.simulation import Simulation

CASES = Path(__file__).resolve().parents[1] / "cases"


@pytest.mark.parametrize("name", ["taylor_green", "quickstart"])
def test_recorded_kernels_are_those_the_step_calls(name):
    """Every kernel a coarse copy of the case calls, with its argument types, is in
    data/kernel_signatures.json under the case's features. Fails when a kernel's arguments change
    until ``python -m sphdfib.compilation record`` is rerun."""
    case = load_case(CASES / f"{name}.toml")
    used = {(e["kernel"], e["signature"]) for e in used_in_subprocess(CASES / f"{name}.toml", None)["kernels"]}
    have = {(e["kernel"], e["signature"]) for e in recorded(step_features(case))}
    missing = sorted(k for k, _ in used - have)
    assert not missing, f"not recorded (rerun python -m sphdfib.compilation record): {missing}"


CHILD = textwrap.dedent("""
    import hashlib, json, sys
    from numba.core import event
    from sphdfib import load_case
    from sphdfib.compilation import precompile
    from sphdfib.simulation import Simulation
    case = load_case(sys.argv[1], sys.argv[4:])
    report = precompile(case) if sys.argv[3] == "explicit" else None  # else Simulation's own
    compiled = []
    class Listener(event.Listener):
        def on_start(self, ev):
            compiled.append(ev.data["dispatcher"].py_func.__name__)
        def on_end(self, ev):
            pass
    with event.install_listener("numba:compile", Listener()):  # this process only, not its helpers
        sim = Simulation(case)
        for _ in range(int(sys.argv[2])):
            sim.advance()
    state = hashlib.sha256(b"".join(getattr(sim.ps, k).tobytes() for k in ("x", "y", "u", "v", "rho")))
    print(json.dumps({"report": report, "compiled_in_run": compiled, "state": state.hexdigest()}))
""")


def _run_child(case: str, steps: int, cache: Path, *overrides: str, explicit: bool = True) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    how = "explicit" if explicit else "simulation"
    out = subprocess.run([sys.executable, "-c", CHILD, str(CASES / case), str(steps), how, *overrides], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")
def test_precompile_from_an_empty_cache_leaves_nothing_to_the_first_step(tmp_path):
    """From an empty numba cache, precompile compiles the Taylor-Green step over two processes,
    and the first step then compiles no kernel of its own."""
    got = _run_child("taylor_green.toml", 1, tmp_path, "numerics.spacing=0.05")
    assert got["report"]["processes"] == 2
    assert got["report"]["kernels"] >= 15
    assert got["compiled_in_run"] == []


def test_a_script_s_simulation_also_runs_the_cache_s_code(tmp_path):
    """``Simulation(case)`` from an empty cache compiles the step ahead in helpers: nothing is
    compiled in the script's own process."""
    got = _run_child("taylor_green.toml", 1, tmp_path, "numerics.spacing=0.05", explicit=False)
    assert got["compiled_in_run"] == []


def test_the_first_run_after_an_install_equals_later_runs_to_the_bit(tmp_path):
    """The quick start (walls, an oscillating body), 20 steps from an empty numba cache and again
    from the cache that run filled: the same state to the bit. With the kernels compiled in the
    first run's own process (numba's JIT, not the cache's object code) the two differed from
    step 1 on in the density diffusion rate, and from step 15 on in the loads (compilation.py)."""
    cold = _run_child("quickstart.toml", 20, tmp_path)
    warm = _run_child("quickstart.toml", 20, tmp_path)
    assert cold["report"]["kernels"] >= 15 and warm["report"]["kernels"] == 0
    assert cold["compiled_in_run"] == [] and warm["compiled_in_run"] == []
    assert cold["state"] == warm["state"]


def test_every_recorded_signature_rebuilds_its_types():
    table = json.loads(SIGNATURES.read_text())
    for entries in table.values():
        for e in entries:
            types = _types(e["signature"])
            assert isinstance(types, tuple) and repr(types) == e["signature"]


def test_shares_balance_the_recorded_seconds_and_keep_a_kernels_signatures_together():
    entries = [{"kernel": f"k{i}", "seconds": s} for i, s in enumerate([3.0, 2.5, 2.0, 1.0, 0.5, 0.5])]
    entries += [{"kernel": "k5", "seconds": 0.25}, {"kernel": "k5", "seconds": 0.25}]  # two signatures
    a, b = shares(entries, 2)
    load = [sum(e["seconds"] for e in a), sum(e["seconds"] for e in b)]
    assert sorted(e["kernel"] for e in a + b) == sorted(e["kernel"] for e in entries)
    assert abs(load[0] - load[1]) <= 0.5
    assert {e["kernel"] for e in a}.isdisjoint({e["kernel"] for e in b})


@pytest.mark.parametrize("name", ["standing_wave", "freesurface_cylinder", "taylor_green", "quickstart"])
def test_coarse_copy_keeps_the_options_and_builds(name):
    """The copy is valid for periodic sides (a whole number of spacings) and for tank cases (whose
    domain the tank derives from the spacing), and keeps the features that choose the kernels."""
    case = load_case(CASES / f"{name}.toml")
    copy = coarse_copy(case)
    assert step_features(copy) == step_features(case)
    assert copy.numerics.spacing >= case.numerics.spacing
    assert copy.time.max_steps == 2
    assert Simulation(copy).ps.n < 40000  # the free-surface tank is 72 D long


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forked helpers are Linux-only")
def test_a_failing_or_stuck_helper_costs_its_kernels_not_the_run(monkeypatch):
    """A forked helper whose entry cannot be compiled, or that raises, reports 0 compiled (those
    kernels then compile at their first call); one still busy at the deadline is given up on
    at the deadline and killed."""
    import time

    from sphdfib import compilation

    h = compilation._Helper([{"kernel": "sphdfib.no_such_module:kernel", "signature": "()"}], fork=True)
    assert h.result(time.monotonic() + 60) == 0
    h.kill()
    monkeypatch.setattr(compilation, "compile_entries", lambda part: 1 / 0)
    h = compilation._Helper([], fork=True)
    assert h.result(time.monotonic() + 60) == 0
    h.kill()
    monkeypatch.setattr(compilation, "compile_entries", lambda part: (time.sleep(30), 1)[1])
    h = compilation._Helper([], fork=True)
    t0 = time.monotonic()
    assert h.result(t0 + 0.5) == 0
    assert time.monotonic() - t0 < 5
    h.kill()
    assert h.pid is None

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
    import json, sys, time
    from numba.core import event
    from sphdfib import load_case
    from sphdfib.compilation import precompile
    from sphdfib.simulation import Simulation
    case = load_case(sys.argv[1], ["numerics.spacing=0.05"])
    report = precompile(case)
    compiled = []
    class Listener(event.Listener):
        def on_start(self, ev):
            compiled.append(ev.data["dispatcher"].py_func.__name__)
        def on_end(self, ev):
            pass
    with event.install_listener("numba:compile", Listener()):
        sim = Simulation(case)
        sim.advance()
    print(json.dumps({"report": report, "compiled_in_first_step": compiled}))
""")


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")
def test_precompile_from_an_empty_cache_leaves_nothing_to_the_first_step(tmp_path):
    """From an empty numba cache, precompile compiles the Taylor-Green step over two processes,
    and the first step then compiles no kernel of its own."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", CHILD, str(CASES / "taylor_green.toml")], env=env, check=True,
                         capture_output=True, text=True).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert got["report"]["processes"] == 2
    assert got["report"]["kernels"] >= 15
    assert got["compiled_in_first_step"] == []


def test_every_recorded_signature_rebuilds_its_types():
    table = json.loads(SIGNATURES.read_text())
    for entries in table.values():
        for e in entries:
            types = _types(e["signature"])
            assert isinstance(types, tuple) and repr(types) == e["signature"]


def test_shares_balance_the_recorded_seconds_and_keep_a_kernels_signatures_together():
    entries = [{"kernel": f"k{i}", "seconds": s} for i, s in enumerate([3.0, 2.5, 2.0, 1.0, 0.5, 0.5])]
    entries += [{"kernel": "k5", "seconds": 0.25}, {"kernel": "k5", "seconds": 0.25}]  # two signatures
    a, b = shares(entries, 2, start_up=1.0)
    load = [sum(e["seconds"] for e in a), 1.0 + sum(e["seconds"] for e in b)]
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

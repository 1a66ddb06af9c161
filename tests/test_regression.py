"""Regression: a short run with walls, an oscillating body and shifting, bit for bit.

Two properties of the step (performance issue, "keep it correct"):

- the result does not depend on the numba thread count (pass 1 a gather, passes 2 and 3 in
  bands whose order the grid fixes, serial body sums):
  the same run at 1 and 2 threads is identical to the last bit;
- an optimisation that changes the arithmetic shows up: the run at one thread is compared with a
  stored reference (tests/data/regression_reference.npz). The pair loops are compiled with
  fastmath, so the summation order is the one LLVM chose for this CPU's vector width: on the CPU
  model that wrote the reference the comparison is exact; on another one it falls back to 1e-12
  relative and says so. After a deliberate change of the arithmetic, rewrite the reference with
  ``python tests/test_regression.py --write`` and say why in the commit.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REFERENCE = Path(__file__).parent / "data" / "regression_reference.npz"
FIELDS = ("x", "y", "u", "v", "rho")
STEPS = 60

CASE = """
[case]
name = "regression"
[domain]
length = 2.0
height = 2.0
[walls.bottom]
[walls.top]
velocity = [1.0, 0.0]
[walls.left]
[walls.right]
[bodies.cylinder]
shape = "circle"
diameter = 0.5
centre = [1.0, 0.9]
[bodies.cylinder.motion]
type = "harmonic"
kc = 2.0
direction = [1.0, 0.0]
[fluid]
reynolds = 100.0
[numerics]
spacing = 0.05
h_over_dx = 1.5
[time]
end = 1.0
"""

RUN = """
import json, sys
import numpy as np
from sphdfib.case import load_case
from sphdfib.simulation import Simulation
sim = Simulation(load_case(sys.argv[1]))
for _ in range(int(sys.argv[2])):
    sim.advance()
k = sim.ps.in_id_order()
np.savez(sys.argv[3], **{f: getattr(sim.ps, f)[k] for f in sys.argv[4].split(",")},
         loads=np.array([[l.fx, l.fy, l.moment] for l in sim.scheme.loads]))
"""


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def run(tmp: Path, threads: int) -> dict[str, np.ndarray]:
    out = tmp / f"run_{threads}.npz"
    case = tmp / "regression.toml"
    case.write_text(CASE)
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    subprocess.run([sys.executable, "-c", RUN, str(case), str(STEPS), str(out), ",".join(FIELDS)],
                   env=env, check=True, capture_output=True, text=True)
    with np.load(out) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def one_thread(tmp_path_factory):
    # a first run fills numba's cache, so that every compared run loads the same compiled code
    # (a fresh JIT compile and a cache load can differ in the last bits; README, "Determinism")
    tmp = tmp_path_factory.mktemp("regression")
    run(tmp, 2)
    return run(tmp, 1)


def test_result_is_independent_of_the_thread_count(one_thread, tmp_path):
    two = run(tmp_path, 2)
    for name in FIELDS + ("loads",):
        np.testing.assert_array_equal(two[name], one_thread[name], err_msg=name)


def test_short_run_matches_the_stored_reference(one_thread):
    with np.load(REFERENCE) as f:
        ref = {k: f[k] for k in f.files}
    meta = json.loads(str(ref.pop("meta")))
    assert np.abs(one_thread["u"]).max() > 0.1  # the lid and the body have set the fluid moving
    same_cpu = meta["cpu"] == cpu_model()
    for name in FIELDS + ("loads",):
        if same_cpu:
            np.testing.assert_array_equal(one_thread[name], ref[name], err_msg=name)
        else:
            np.testing.assert_allclose(one_thread[name], ref[name], rtol=1e-12, atol=1e-12, err_msg=name)
    if not same_cpu:
        pytest.xfail(f"reference written on {meta['cpu']!r}, this is {cpu_model()!r}: "
                     "compared to 1e-12 instead of bit for bit")


if __name__ == "__main__" and "--write" in sys.argv:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        r = run(Path(d), 1)
    meta = json.dumps({"cpu": cpu_model(), "steps": STEPS, "threads": 1})
    REFERENCE.parent.mkdir(exist_ok=True)
    np.savez_compressed(REFERENCE, meta=np.array(meta), **r)
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size} bytes) on {cpu_model()}")

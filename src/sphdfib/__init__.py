"""sphdfib: weakly compressible delta-SPH with a direct-forcing immersed boundary.

Public API::

    from sphdfib import load_case, Simulation, run, open_run
    case = load_case("cases/quickstart.toml", ["time.end=10"])
    result = run(case, "runs/quickstart")
    data = open_run("runs/quickstart")
"""

__version__ = "0.1.0"

from .startup import preload_cython_blas  # noqa: E402

preload_cython_blas()  # before numba's first compile or cache load (startup.py)

from .case import Case, CaseError, load_case  # noqa: E402
from .rundir import open_run  # noqa: E402
from .runner import run_case as run  # noqa: E402
from .simulation import Simulation, SimulationDiverged  # noqa: E402

__all__ = ["Case", "CaseError", "Simulation", "SimulationDiverged", "load_case", "open_run", "run"]

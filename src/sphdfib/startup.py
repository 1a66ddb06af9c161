"""Start-up time: numba's BLAS probe without importing all of scipy.linalg.

The first time numba compiles or loads any function from its cache, it imports its array
registries, and ``numba.np.arraymath`` probes for BLAS at import with
``import scipy.linalg.cython_blas``. That imports the whole ``scipy.linalg`` package first:
0.25-0.45 s on the machine of benchmarks/README.md, a third of a warm start. The probe only needs
the ``cython_blas`` extension module, which does not depend on its package's Python code. So
``preload_cython_blas`` loads that one extension under its own name before numba asks for it;
numba's probe then finds it in ``sys.modules`` and BLAS stays available to numba as before. A
later ``import scipy.linalg`` (post-processing, user code) initialises the package as usual and
finds the same module object.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys

NAME = "scipy.linalg.cython_blas"


def preload_cython_blas() -> bool:
    """Load scipy's ``cython_blas`` extension alone, unless scipy.linalg is already imported or
    anything about it is unexpected (then numba imports it the usual way). Returns whether it was
    loaded here."""
    if NAME in sys.modules or "scipy.linalg" in sys.modules:
        return False
    try:
        spec = importlib.util.find_spec("scipy")
        if spec is None or not spec.submodule_search_locations:
            return False
        for root in spec.submodule_search_locations:
            for suffix in importlib.machinery.EXTENSION_SUFFIXES:
                path = os.path.join(root, "linalg", "cython_blas" + suffix)
                if os.path.isfile(path):
                    loader = importlib.machinery.ExtensionFileLoader(NAME, path)
                    ext_spec = importlib.util.spec_from_file_location(NAME, path, loader=loader)
                    module = importlib.util.module_from_spec(ext_spec)
                    loader.exec_module(module)
                    sys.modules[NAME] = module
                    return True
    except Exception:  # an optimisation only: numba's own import of scipy.linalg still works
        sys.modules.pop(NAME, None)
    return False

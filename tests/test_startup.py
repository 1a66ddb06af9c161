"""The start-up shortcut for numba's BLAS probe (sphdfib/startup.py): numba, scipy.linalg and
BLAS must all work as without it. Each check runs in a fresh interpreter, since the shortcut acts
on the first import."""

from __future__ import annotations

import subprocess
import sys
import textwrap

CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    import sphdfib
    assert "scipy.linalg.cython_blas" in sys.modules, "the extension was not preloaded"
    assert "scipy.linalg" not in sys.modules, "the preload imported the whole package"
    from numba import njit

    @njit
    def dot(a, b):
        return np.dot(a, b)  # float vectors: numba calls BLAS ddot through cython_blas

    assert dot(np.arange(3.0), np.arange(3.0)) == 5.0
    import numba.np.arraymath
    assert numba.np.arraymath._HAVE_BLAS
    import scipy.linalg
    from scipy.linalg import cython_blas
    assert cython_blas is sys.modules["scipy.linalg.cython_blas"]
    assert scipy.linalg.blas.ddot(np.ones(3), np.ones(3)) == 3.0
    assert abs(scipy.linalg.det(2.0 * np.eye(3)) - 8.0) < 1e-12
    from sphdfib.startup import preload_cython_blas
    assert preload_cython_blas() is False  # already there: nothing to do
    print("ok")
""")


def test_numba_blas_and_scipy_linalg_work_after_the_preload():
    out = subprocess.run([sys.executable, "-c", CHILD], check=True, capture_output=True, text=True).stdout
    assert out.strip().splitlines()[-1] == "ok"


def test_the_preload_stands_aside_when_scipy_linalg_is_already_imported():
    code = ("import sys, scipy.linalg; from sphdfib.startup import preload_cython_blas; "
            "print(preload_cython_blas(), sys.modules['scipy.linalg.cython_blas'] is scipy.linalg.cython_blas)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert out.split() == ["False", "True"]

"""Grid convergence of a scalar over three resolutions: observed order, Richardson extrapolation
and the grid convergence index (Celik, Ghia, Roache, Freitas, Coleman & Raad 2008, "Procedure for
estimation and reporting of uncertainty due to discretization in CFD applications", J. Fluids
Eng. 130, 078001).

The three spacings need not have a constant ratio: the observed order p then solves

    p = | ln|e32/e21| + q(p) | / ln r21,   q(p) = ln((r21^p - s)/(r32^p - s)),   s = sign(e32/e21)

by fixed-point iteration (Celik et al. 2008, eqs. 3-4), with e21 = f1 - f2, e32 = f2 - f3 and
r21 = h2/h1, r32 = h3/h2 (1 the finest). The extrapolated value is (r21^p f1 - f2)/(r21^p - 1)
and the fine-grid GCI 1.25 |(f1 - f2)/f1| / (r21^p - 1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["grid_convergence"]


def grid_convergence(values: Sequence[float], spacings: Sequence[float], *, max_iterations: int = 200,
                     tolerance: float = 1e-12) -> dict:
    """Observed order, extrapolated value and fine-grid GCI of ``values`` on ``spacings``, both
    ordered coarse to fine (three of each).

    ``convergence`` is "monotonic" (p, extrapolated, gci_fine given), "oscillatory" (the
    differences change sign: no order), or "converged to round-off" (a difference is zero).
    """
    if len(values) != 3 or len(spacings) != 3:
        raise ValueError("grid_convergence needs three values and three spacings, coarse to fine")
    h3, h2, h1 = map(float, spacings)
    if not h3 > h2 > h1 > 0.0:
        raise ValueError(f"spacings must decrease from coarse to fine and be positive, got {list(spacings)}")
    f3, f2, f1 = map(float, values)
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = f1 - f2, f2 - f3
    out = {"values": [f3, f2, f1], "spacings": [h3, h2, h1], "ratio": r21, "ratios": [r32, r21],
           "e21": e21, "e32": e32}
    if e21 == 0.0 or e32 == 0.0:
        out.update(p=None, extrapolated=None, gci_fine=None, convergence="converged to round-off")
        return out
    if e32 / e21 < 0.0:
        out.update(p=None, extrapolated=None, gci_fine=None, convergence="oscillatory")
        return out
    ln_ratio = math.log(abs(e32 / e21))
    p = abs(ln_ratio) / math.log(r21)
    for _ in range(max_iterations):  # q = 0 when the ratios are equal: one pass suffices
        q = math.log((r21**p - 1.0) / (r32**p - 1.0))
        p_new = abs(ln_ratio + q) / math.log(r21)
        if abs(p_new - p) <= tolerance * max(1.0, p):
            p = p_new
            break
        p = p_new
    rp = r21**p
    out.update(p=p, extrapolated=(rp * f1 - f2) / (rp - 1.0), gci_fine=1.25 * abs(e21 / f1) / (rp - 1.0),
               convergence="monotonic")
    return out

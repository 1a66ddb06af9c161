"""The physical terms of weakly compressible delta-SPH, one module per term.

Each pair term is a small ``@njit(inline="always")`` function whose docstring gives its equation
and source; the two fused pair passes (``renormalise.renormalisation_pass`` and
``rates.rates_pass``) call them so that every neighbour pair is visited once per pass.
"""

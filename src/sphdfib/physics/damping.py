"""Damping zones at the ends of a tank, which absorb the radiated waves.

In a zone of length L_d the velocity of every fluid particle is multiplied, once per step, by

    max(0, 1 - dt R_max (d / L_d)^2)

with d the distance into the zone from its inner edge (DualSPHysics, JDsDamping.cpp; method.md
section 7). The quadratic ramp makes the zone's edge transparent to a wave, so it is absorbed
over the zone rather than reflected at its edge; R_max of about 10 absorbs a wave one zone long.
"""

from __future__ import annotations

from ..particles import FLUID
from ..shares import LIGHT_SHARE, on_shares, share_kernel


@share_kernel(fastmath=False)
def damp_velocity_particles(lo, hi, share, x, u, v, kind, left, right_start, right, strength, dt):
    """Apply the zones [0, left] and [right_start, right_start + right] (lengths 0: no zone)."""
    for i in range(lo, hi):
        if kind[i] != FLUID:
            continue
        d = 0.0
        if left > 0.0 and x[i] < left:
            d = (left - x[i]) / left
        elif right > 0.0 and x[i] > right_start:
            d = (x[i] - right_start) / right
        if d > 0.0:
            d = min(d, 1.0)
            factor = max(0.0, 1.0 - dt * strength * d * d)
            u[i] *= factor
            v[i] *= factor


damp_velocity = on_shares(damp_velocity_particles, "damp_velocity", "x", min_share=LIGHT_SHARE)

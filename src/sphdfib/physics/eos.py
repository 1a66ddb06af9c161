"""Linear equation of state p = c0^2 (rho - rho0) + p_background, with rho0 = 1."""

from __future__ import annotations

from ..shares import LIGHT_SHARE, on_shares, share_kernel


@share_kernel(fastmath=True)
def equation_of_state_particles(lo, hi, share, rho, mass, c0, p_background, pterm, vol):
    """The per-particle factors p/rho^2 and V = m/rho used by the pair passes.

    Linear (Tait with gamma = 1) EOS of weakly compressible SPH, method.md section 1.
    """
    c2 = c0 * c0
    for i in range(lo, hi):
        r = rho[i]
        pi = c2 * (r - 1.0) + p_background
        pterm[i] = pi / (r * r)
        vol[i] = mass[i] / r


equation_of_state = on_shares(equation_of_state_particles, "equation_of_state", "rho", min_share=LIGHT_SHARE)

"""Time integration kernels: predictor, direct-forcing corrector and drift (method.md section 8)."""

from __future__ import annotations

import math

from numba import njit, prange

from .particles import FLUID


@njit(cache=True, parallel=True, fastmath=True)
def predict_force_drift(
    x, y, u, v, rho, density_rate, ax, ay, eta, us, vs, kind, fvx, fvy, dt,
    period_x, period_y,
):
    """One step of the predictor-corrector for every particle.

    predictor   u* = u^n + dt a,   rho^{n+1} = rho^n + dt Drho/Dt
    forcing     f = eta (u_s - u*)/dt   (the DFIB virtual force; zero where eta = 0)
    corrector   u^{n+1} = u* + dt f
    drift       x^{n+1} = x^n + dt u^{n+1} for fluid particles; forced particles are placed by
                their prescribed motion elsewhere (walls do not move)

    Periodic coordinates are wrapped back into [0, period).
    """
    inv_dt = 1.0 / dt
    for i in prange(x.shape[0]):
        ustar = u[i] + dt * ax[i]
        vstar = v[i] + dt * ay[i]
        rho[i] += dt * density_rate[i]
        e = eta[i]
        fx = e * (us[i] - ustar) * inv_dt
        fy = e * (vs[i] - vstar) * inv_dt
        fvx[i] = fx
        fvy[i] = fy
        un = ustar + dt * fx
        vn = vstar + dt * fy
        u[i] = un
        v[i] = vn
        if kind[i] == FLUID:
            xn = x[i] + dt * un
            yn = y[i] + dt * vn
            if period_x > 0.0:
                xn -= period_x * math.floor(xn / period_x)
            if period_y > 0.0:
                yn -= period_y * math.floor(yn / period_y)
            x[i] = xn
            y[i] = yn


@njit(cache=True, parallel=True, fastmath=True)
def fluid_extremes(u, v, ax, ay, rho, kind):
    """max |u|, max |a| and max |rho - 1| over fluid particles (for dt and diagnostics)."""
    umax = 0.0
    amax = 0.0
    drho = 0.0
    for i in prange(u.shape[0]):
        if kind[i] == FLUID:
            umax = max(umax, math.sqrt(u[i] * u[i] + v[i] * v[i]))
            amax = max(amax, math.sqrt(ax[i] * ax[i] + ay[i] * ay[i]))
            drho = max(drho, abs(rho[i] - 1.0))
    return umax, amax, drho

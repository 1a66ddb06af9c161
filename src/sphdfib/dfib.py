"""Direct-forcing immersed boundary: rigid placement of body particles and body loads.

Forced particles of a body have volume-of-solid eta = 1 and take the rigid-body velocity
u_s = U_b + omega x r at t^{n+1} in the corrector (integrate.predict_and_force, method.md
section 6). Their virtual force f_i = eta (u_s - u*)/dt is the force per unit mass that the
body exerts on the continuum; its volume integral gives the load on the body:

    F_virtual = - sum_i m_i f_i                                  (over the particles of the body)
    F_dyn     = F_virtual + M_int a_b,   a_b = (U_b^{n+1} - U_b^n)/dt

the second term being the inertia of the fictitious fluid inside a moving body (Uhlmann 2005;
leaving it out raises the Morison inertia coefficient by exactly 1). The moment about the body
centre is M = - sum_i m_i (r_i x f_i) + I_int alpha_b likewise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .bodies import Body, MotionState
from .neighbours import minimum_image, wrap_periodic
from .particles import BODY, FLUID
from .shares import LIGHT_SHARE, on_shares, share_kernel


@share_kernel(fastmath=False)
def rigid_body_kinematics_particles(lo, hi, share, kind, body, x_ref, y_ref, states, x, y, us, vs, write_positions,
                                    period_x, period_y):
    """Solid velocity (and, with ``write_positions``, position) of every body particle.

    ``states[b]`` = (X, Y, theta, U, V, omega) of body b at the target time; positions are placed
    from the reference coordinates, x = X + R(theta) x_ref, never integrated, and wrapped into
    [0, period) in periodic directions.
    """
    for i in range(lo, hi):
        if kind[i] != BODY:
            continue
        b = body[i]
        c = math.cos(states[b, 2])
        s = math.sin(states[b, 2])
        rx = c * x_ref[i] - s * y_ref[i]
        ry = s * x_ref[i] + c * y_ref[i]
        us[i] = states[b, 3] - states[b, 5] * ry
        vs[i] = states[b, 4] + states[b, 5] * rx
        if write_positions:
            x[i] = wrap_periodic(states[b, 0] + rx, period_x)
            y[i] = wrap_periodic(states[b, 1] + ry, period_y)


rigid_body_kinematics = on_shares(rigid_body_kinematics_particles, "rigid_body_kinematics", "kind",
                                  min_share=LIGHT_SHARE)


@njit(cache=True)
def virtual_force_sums(kind, body, mass, fvx, fvy, x, y, centres, period_x, period_y, out):
    """out[b] = (-sum m f_x, -sum m f_y, -sum m (r x f)) over the particles of body b.

    A serial loop in particle order: the sums do not depend on the thread count. The lever arm
    r is the minimum image of x - X_b in periodic directions."""
    out[:, :] = 0.0
    for i in range(kind.shape[0]):
        # fluid particles carry a body index only when a smoothed eta forces them (else -1)
        if kind[i] == BODY or (kind[i] == FLUID and body[i] >= 0):
            b = body[i]
            fx = mass[i] * fvx[i]
            fy = mass[i] * fvy[i]
            out[b, 0] -= fx
            out[b, 1] -= fy
            rx = minimum_image(x[i] - centres[b, 0], period_x, 1.0 / period_x if period_x > 0.0 else 0.0)
            ry = minimum_image(y[i] - centres[b, 1], period_y, 1.0 / period_y if period_y > 0.0 else 0.0)
            out[b, 2] -= rx * fy - ry * fx


def smoothed_fluid_eta(kind, x, y, eta, body, us, vs, bodies: list[Body], states: np.ndarray, dx: float,
                       period_x: float = 0.0, period_y: float = 0.0) -> int:
    """Smoothed volume of solid on the fluid particles near the bodies (method.md section 6).

        eta_i = clip(0.5 - phi_b(x_i)/dx, 0, 1),   u_s,i = U_b + omega_b x (x_i - X_b)

    phi_b is the signed distance to body b at ``states`` (negative inside). A fluid particle within
    dx/2 outside the surface (or inside it) is partly forced towards the rigid velocity, and its
    virtual force counts in the load of the body it belongs to (``body`` set to b; -1 where
    eta = 0), so the load balance of section 6 keeps holding. The body's own particles, all at
    least dx/2 inside the surface, keep eta = 1. Recomputed every step, so a fluid particle that
    leaves the band returns to eta = 0. Returns the number of forced fluid particles.
    """
    fluid = np.flatnonzero(kind == FLUID)
    eta_f = np.zeros(fluid.size)
    body_f = np.full(fluid.size, -1, dtype=body.dtype)
    us_f = np.zeros(fluid.size)
    vs_f = np.zeros(fluid.size)
    xf, yf = x[fluid], y[fluid]
    for b, bd in enumerate(bodies):
        X, Y, theta, U, V, omega = states[b]
        rx, ry = xf - X, yf - Y
        if period_x > 0.0:
            rx -= period_x * np.floor(rx / period_x + 0.5)
        if period_y > 0.0:
            ry -= period_y * np.floor(ry / period_y + 0.5)
        c, s = math.cos(theta), math.sin(theta)
        phi = bd.shape.signed_distance(c * rx + s * ry, -s * rx + c * ry)
        e = np.clip(0.5 - phi / dx, 0.0, 1.0)
        take = e > eta_f
        eta_f[take] = e[take]
        body_f[take] = b
        us_f[take] = U - omega * ry[take]
        vs_f[take] = V + omega * rx[take]
    eta[fluid] = eta_f
    body[fluid] = body_f
    us[fluid] = us_f
    vs[fluid] = vs_f
    return int(np.count_nonzero(body_f >= 0))


def state_array(bodies: list[Body], t: float) -> tuple[np.ndarray, list[MotionState]]:
    """(n_bodies, 6) array of X, Y, theta (with the initial angle), U, V, omega at t."""
    states = [b.motion.state(t) for b in bodies]
    arr = np.array([[s.x, s.y, s.theta + b.initial_angle, s.u, s.v, s.omega] for s, b in zip(states, bodies)],
                   dtype=float).reshape(len(bodies), 6)
    return arr, states


@dataclass
class BodyLoad:
    """Load on one body over the last step (per unit span)."""

    fx: float = 0.0
    fy: float = 0.0
    fx_virtual: float = 0.0
    fy_virtual: float = 0.0
    moment: float = 0.0
    cx: float = 0.0
    cy: float = 0.0
    x: float = 0.0
    y: float = 0.0
    u: float = 0.0
    v: float = 0.0


def body_load(body: Body, virtual: np.ndarray, before: MotionState, after: MotionState, dt: float) -> BodyLoad:
    """F_dyn = F_virtual + M_int (U^{n+1} - U^n)/dt and the coefficients C = F / (0.5 rho0 U^2 L)."""
    ax = (after.u - before.u) / dt
    ay = (after.v - before.v) / dt
    alpha = (after.omega - before.omega) / dt
    fx = virtual[0] + body.enclosed_mass * ax
    fy = virtual[1] + body.enclosed_mass * ay
    q = 0.5 * body.reference_velocity**2 * body.reference_length
    return BodyLoad(fx, fy, float(virtual[0]), float(virtual[1]), float(virtual[2] + body.enclosed_inertia * alpha),
                    fx / q, fy / q, after.x, after.y, after.u, after.v)


def load_columns(bodies: list[Body]) -> list[str]:
    """Time-series columns of the body loads (run-directory contract)."""
    cols = []
    for b in bodies:
        n = b.name
        cols += [f"{n}_Fx", f"{n}_Fy", f"{n}_Cx", f"{n}_Cy", f"{n}_Fx_virtual", f"{n}_Fy_virtual", f"{n}_Mz",
                 f"{n}_x", f"{n}_y", f"{n}_u", f"{n}_v"]
    return cols


def load_row(bodies: list[Body], loads: list[BodyLoad]) -> dict[str, float]:
    row = {}
    for b, ld in zip(bodies, loads):
        n = b.name
        row.update({f"{n}_Fx": ld.fx, f"{n}_Fy": ld.fy, f"{n}_Cx": ld.cx, f"{n}_Cy": ld.cy,
                    f"{n}_Fx_virtual": ld.fx_virtual, f"{n}_Fy_virtual": ld.fy_virtual, f"{n}_Mz": ld.moment,
                    f"{n}_x": ld.x, f"{n}_y": ld.y, f"{n}_u": ld.u, f"{n}_v": ld.v})
    return row

"""Force coefficients of oscillating bodies: the Morison fit (method.md section 9).

With the Dütsch convention u_b = -U_m cos(phi), a_b = U_m w sin(phi), phi = 2 pi f t, the in-line
force coefficient of a body oscillating in fluid at rest is modelled as

    C_x(phi) = -C_d |u*| u* - C_i (pi^2/KC) a*,   u* = -cos(phi), a* = sin(phi)

(Morison et al. 1950, in the form used by Dütsch et al. 1998). Two estimates over whole cycles:

- least squares of C_x(phi) on the two regressors;
- the Fourier (Keulegan & Carpenter 1958) averages, per cycle,
      C_d = (3/8) int_0^{2 pi} C_x cos(phi) dphi,   C_i = -(KC/pi^3) int_0^{2 pi} C_x sin(phi) dphi.
"""

from __future__ import annotations

import math

import numpy as np


def whole_cycles(t: np.ndarray, period: float, skip_periods: float = 3.0) -> np.ndarray:
    """Mask of the samples in the last whole number of periods after ``skip_periods``."""
    t = np.asarray(t, dtype=float)
    start = skip_periods * period
    n = int(math.floor((t[-1] - start) / period + 1e-9))
    if n < 1:
        raise ValueError(f"need at least one whole period after {skip_periods:g} start-up periods "
                         f"(the record ends at t = {t[-1]:.4g}, period {period:.4g})")
    end = start + n * period
    return (t >= start - 1e-12) & (t <= end + 1e-12)


def morison_model(phase: np.ndarray, cd: float, ci: float, kc: float) -> np.ndarray:
    """C_x = -C_d |u*| u* - C_i (pi^2/KC) a* of the Dütsch motion, u* = -cos(phase), a* = sin(phase)."""
    u = -np.cos(phase)
    return -cd * np.abs(u) * u - ci * (math.pi**2 / kc) * np.sin(phase)


def morison_least_squares(phase: np.ndarray, cx: np.ndarray, kc: float) -> tuple[float, float]:
    """(C_d, C_i) by least squares of C_x = -C_d |u*| u* - C_i (pi^2/KC) a*."""
    u = -np.cos(phase)
    a = np.sin(phase)
    design = np.column_stack([-np.abs(u) * u, -(math.pi**2 / kc) * a])
    (cd, ci), *_ = np.linalg.lstsq(design, cx, rcond=None)
    return float(cd), float(ci)


def morison_fourier(phase: np.ndarray, cx: np.ndarray, kc: float) -> tuple[float, float]:
    """(C_d, C_i) from the Fourier averages over whole cycles (trapezoidal in phase).

    With int_0^{2pi} |cos| cos cos dphi = 8/3 and int sin^2 dphi = pi per cycle:
    C_d = (3/8) <C_x cos(phi)>_cycle-integral, C_i = -(KC/pi^3) <C_x sin(phi)>_cycle-integral.
    """
    cycles = (phase[-1] - phase[0]) / (2.0 * math.pi)
    icos = np.trapezoid(cx * np.cos(phase), phase) / cycles
    isin = np.trapezoid(cx * np.sin(phase), phase) / cycles
    return float(0.375 * icos), float(-kc / math.pi**3 * isin)


def morison(t: np.ndarray, cx: np.ndarray, period: float, kc: float, skip_periods: float = 3.0) -> dict:
    """Both Morison estimates over the whole cycles after the start-up, with the fit residual."""
    mask = whole_cycles(t, period, skip_periods)
    phase = 2.0 * math.pi * np.asarray(t)[mask] / period
    c = np.asarray(cx)[mask]
    cd_ls, ci_ls = morison_least_squares(phase, c, kc)
    cd_f, ci_f = morison_fourier(phase, c, kc)
    model = morison_model(phase, cd_ls, ci_ls, kc)
    return {"cd_least_squares": cd_ls, "ci_least_squares": ci_ls, "cd_fourier": cd_f, "ci_fourier": ci_f,
            "periods": int(round((phase[-1] - phase[0]) / (2 * math.pi))),
            "fit_rms_residual": float(np.sqrt(np.mean((c - model) ** 2))),
            "cx_rms": float(np.sqrt(np.mean(c**2)))}

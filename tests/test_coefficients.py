"""The Morison fit recovers known coefficients (method.md section 9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sphdfib.post.coefficients import morison, whole_cycles


def _signal(cd, ci, kc, period, t):
    phase = 2 * math.pi * t / period
    u = -np.cos(phase)
    return -cd * np.abs(u) * u - ci * (math.pi**2 / kc) * np.sin(phase)


@pytest.mark.parametrize("cd, ci, kc", [(2.09, 1.45, 5.0), (0.8, 2.1, 10.0)])
def test_morison_recovers_coefficients_both_ways(cd, ci, kc):
    period = kc  # T = KC D/U_m with D = U_m = 1
    t = np.linspace(0.0, 13 * period, 13 * 2000 + 1)
    rng = np.random.default_rng(0)
    cx = _signal(cd, ci, kc, period, t)
    res = morison(t, cx, period, kc)
    for key, exact in (("cd_least_squares", cd), ("ci_least_squares", ci), ("cd_fourier", cd), ("ci_fourier", ci)):
        assert res[key] == pytest.approx(exact, rel=1e-6), key
    assert res["periods"] == 10 and res["fit_rms_residual"] < 1e-10
    # acoustic noise and a higher harmonic do not bias the estimates
    noisy = cx + 0.3 * rng.standard_normal(t.size) + 0.2 * np.sin(6 * math.pi * t / period)
    res = morison(t, noisy, period, kc)
    assert res["cd_least_squares"] == pytest.approx(cd, abs=0.02)
    assert res["ci_fourier"] == pytest.approx(ci, abs=0.02)


def test_transient_is_skipped_and_short_records_are_refused():
    t = np.linspace(0, 20, 2001)
    mask = whole_cycles(t, 5.0, skip_periods=3.0)
    assert t[mask][0] == pytest.approx(15.0) and t[mask][-1] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="at least one whole period"):
        whole_cycles(t, 5.0, skip_periods=4.0)

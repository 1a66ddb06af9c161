"""Amplitude spectra of periodic signals (force coefficients, free-surface elevation).

method.md section 9: drop at least 3 start-up periods, keep a whole number N of periods (at least
10 for a converged spectrum), remove the mean (reported), boxcar window on whole periods, one-sided
amplitude spectrum against f/f_osc, the fundamental and harmonics 1-4.

On whole periods the harmonics k f_osc fall exactly on the bins k N of the FFT, so a boxcar window
has no leakage for them and a pure tone of amplitude a gives exactly a. The record is resampled
(linear interpolation) onto an integer number of samples per period; the time series of a run
is uniformly sampled already when dt is fixed (method.md section 5), and the resampling then
only moves the samples onto whole-period boundaries.
"""

from __future__ import annotations

import math

import numpy as np

HARMONICS = 4
MIN_SAMPLES_PER_PERIOD = 32


def whole_periods(t, signal, period: float, skip_periods: float = 3.0):
    """(t_uniform, signal_uniform, n_periods): the whole periods after ``skip_periods``.

    Raises ValueError when less than one whole period remains or the signal is not finite."""
    t = np.asarray(t, dtype=float)
    s = np.asarray(signal, dtype=float)
    if t.size < 4 or t.size != s.size:
        raise ValueError("need at least 4 samples of t and signal, of the same length")
    if not np.all(np.isfinite(s)):
        raise ValueError("the signal has non-finite values")
    t0 = skip_periods * period
    n_periods = int(math.floor((t[-1] - t0) / period + 1e-9))
    if n_periods < 1 or t0 < t[0] - 1e-9 * period:
        raise ValueError(f"the record (t = {t[0]:.4g}..{t[-1]:.4g}) holds no whole period after the first "
                         f"{skip_periods:g} (period {period:.4g})")
    dt = float(np.median(np.diff(t)))
    per = max(MIN_SAMPLES_PER_PERIOD, int(round(period / dt)))
    tu = t0 + np.arange(n_periods * per) * (period / per)
    return tu, np.interp(tu, t, s), n_periods


def amplitude_spectrum(t, signal, period: float, skip_periods: float = 3.0) -> dict:
    """One-sided amplitude spectrum over whole periods, with the mean, rms and harmonics 1-4.

    Returns f_over_fosc and amplitude arrays, mean, rms (plain), rms_about_mean, periods, and
    harmonics (amplitudes at 1..4 f_osc) with the dominant one."""
    tu, su, n = whole_periods(t, signal, period, skip_periods)
    mean = float(su.mean())
    spec = np.fft.rfft(su - mean)
    amp = 2.0 * np.abs(spec) / su.size
    if su.size % 2 == 0:
        amp[-1] *= 0.5  # the Nyquist bin is not doubled
    freq = np.fft.rfftfreq(su.size, d=period / (su.size / n)) * period
    harmonics = [float(amp[k * n]) if k * n < amp.size else float("nan") for k in range(1, HARMONICS + 1)]
    return {
        "f_over_fosc": freq, "amplitude": amp, "mean": mean, "rms": float(np.sqrt(np.mean(su * su))),
        "rms_about_mean": float(np.std(su)), "periods": n, "skip_periods": skip_periods,
        "harmonics": harmonics, "dominant_harmonic": int(np.nanargmax(harmonics)) + 1,
    }


def wave_amplitude(t, elevation, period: float, skip_periods: float = 3.0) -> dict:
    """Wave amplitude of an elevation record: half the mean peak-to-trough height per period, and the
    first-harmonic amplitude of the spectrum (method.md section 9)."""
    tu, su, n = whole_periods(t, elevation, period, skip_periods)
    per = su.size // n
    heights = [float(np.ptp(su[k * per:(k + 1) * per])) for k in range(n)]
    spec = amplitude_spectrum(t, elevation, period, skip_periods)
    return {"half_peak_to_trough": 0.5 * float(np.mean(heights)), "first_harmonic": spec["harmonics"][0],
            "periods": n}


def summary_of(spec: dict) -> dict:
    """The scalars of an amplitude_spectrum (for summary.json)."""
    return {k: spec[k] for k in ("mean", "rms", "rms_about_mean", "periods", "skip_periods", "harmonics",
                                 "dominant_harmonic")}

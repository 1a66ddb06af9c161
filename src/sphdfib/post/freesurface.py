"""Free-surface measurements: the period and damping of an oscillating elevation, and the surge
front of a dam break.

The dam-break references are the experiments of Koshizuka & Oka (1996), Nucl. Sci. Eng. 123,
421-434, and Martin & Moyce (1952), Phil. Trans. R. Soc. A 244, 312-324, as front position
Z = x/a against T = t sqrt(2 g / a), a the initial column width. Their points exist only as
digitisations of the papers' figures by third parties, which sphdfib does not ship: they are
read from ``<data_dir>/dam_break/{koshizuka_oka_1996,martin_moyce_1952,koshizuka_oka_1996_mps}.csv``
(the experiments, and Koshizuka & Oka's MPS computation; columns T, Z;
``#`` comments), see validation/dam_break/README.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

FRONT_REFERENCES = ("koshizuka_oka_1996", "martin_moyce_1952", "koshizuka_oka_1996_mps")


def oscillation_period(t, eta) -> dict:
    """Period from the zero crossings of eta - mean(eta) (a least-squares line through the crossing
    times), and the damping rate gamma of the crest heights |eta| ~ exp(-gamma t)."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(eta, dtype=float)
    ok = np.isfinite(e)
    t, e = t[ok], e[ok] - np.mean(e[ok])
    sign = np.signbit(e)
    idx = np.flatnonzero(sign[1:] != sign[:-1])
    if idx.size < 4:
        raise ValueError(f"{idx.size} zero crossings; at least 4 (two periods) are needed")
    tc = t[idx] - e[idx] * (t[idx + 1] - t[idx]) / (e[idx + 1] - e[idx])
    slope = np.polyfit(np.arange(tc.size), tc, 1)[0]
    # crest heights: the largest |eta| between successive crossings
    amps, when = [], []
    for a, b in zip(idx[:-1], idx[1:]):
        k = a + 1 + int(np.argmax(np.abs(e[a + 1:b + 1])))
        amps.append(abs(e[k]))
        when.append(t[k])
    rate = float(-np.polyfit(when, np.log(amps), 1)[0]) if len(amps) >= 2 else float("nan")
    return {"period": float(2.0 * slope), "crossings": int(tc.size), "damping_rate": rate,
            "first_amplitude": float(np.abs(e[: idx[0] + 1]).max())}


def front_positions(points, kind, dx: float, neighbours: int = 2) -> float:
    """x of the surge front: the largest x of a fluid particle with at least ``neighbours`` fluid
    particles within 1.5 dx (an isolated droplet ahead of the front does not count), plus dx/2 so
    that the initial column gives its face, x = a."""
    pts = np.asarray(points, dtype=float)[:, :2]
    fluid = np.asarray(kind).ravel() == 0
    p = pts[fluid]
    if p.shape[0] == 0:
        return float("nan")
    counts = cKDTree(p).query_ball_point(p, 1.5 * dx, return_length=True) - 1
    attached = p[counts >= neighbours]
    return float(attached[:, 0].max() + 0.5 * dx) if attached.size else float("nan")


def load_front_reference(data_dir) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{name: (T, Z)} of the dam-break front data found under ``data_dir``/dam_break."""
    root = Path(data_dir)
    if (root / "dam_break").is_dir():
        root = root / "dam_break"
    out = {}
    for name in FRONT_REFERENCES:
        f = root / f"{name}.csv"
        if f.is_file():
            data = np.atleast_2d(np.loadtxt(f, delimiter=",", comments="#"))
            order = np.argsort(data[:, 0])
            out[name] = (data[order, 0], data[order, 1])
    return out

"""Lid-driven cavity: the centreline data of Ghia, Ghia & Shin (1982) and the errors against them.

Ghia, U., Ghia, K. N. & Shin, C. T. (1982), High-Re solutions for incompressible flow using the
Navier-Stokes equations and a multigrid method, J. Comput. Phys. 48, 387-411, Tables I
(u along the vertical centreline x = 0.5) and II (v along the horizontal centreline y = 0.5),
for Re = 100, 400 and 1000. Square cavity of side 1, lid at y = 1 moving at u = 1 in +x;
lengths in units of the side, velocities in units of the lid speed.

The table is shipped with the package (``sphdfib/data/ghia_1982/``); pass ``data_dir`` to
read another copy (a folder holding ``ghia_1982/`` or the ``ghia_1982`` folder itself).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from .fields import DEFAULT_MIN_WEIGHT, interpolate

__all__ = ["GHIA_PRIMARY_VORTEX", "GHIA_REYNOLDS", "GHIA_TOLERANCE", "ghia_errors", "ghia_dir", "load_ghia",
           "match_ghia_reynolds", "primary_vortex"]

#: Reynolds numbers tabulated by Ghia et al. (1982) in this data set.
GHIA_REYNOLDS = (100, 400, 1000)

#: RMS tolerance on u and v (lid-speed units) used by ``sphdfib post``.
GHIA_TOLERANCE = {100: 0.02, 400: 0.03, 1000: 0.04}

#: The primary vortex of Ghia et al. (1982), Table III: (x, y) of its centre and the stream
#: function there (u = d psi / dy, psi = 0 on the walls), in side and lid-speed units.
GHIA_PRIMARY_VORTEX = {100: (0.6172, 0.7344, -0.103423), 400: (0.5547, 0.6055, -0.113909),
                       1000: (0.5313, 0.5625, -0.117929)}

U_FILE = "u_vertical_centerline.csv"
V_FILE = "v_horizontal_centerline.csv"


def ghia_dir(data_dir: str | Path | None = None) -> Path:
    """Folder with the two Ghia CSV files: ``data_dir[/ghia_1982]`` or the packaged copy."""
    if data_dir is None:
        return Path(str(resources.files("sphdfib.data").joinpath("ghia_1982")))
    d = Path(data_dir)
    if (d / "ghia_1982" / U_FILE).is_file():
        return d / "ghia_1982"
    return d


def _read_table(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise FileNotFoundError(f"Ghia et al. (1982) table not found: {path}")
    lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    header = [c.strip() for c in lines[0].split(",")]
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]], dtype=float)
    return {name: rows[:, k] for k, name in enumerate(header)}


def match_ghia_reynolds(re: float, rtol: float = 0.01) -> int | None:
    """The tabulated Reynolds number within ``rtol`` of ``re``, or None."""
    for r in GHIA_REYNOLDS:
        if abs(float(re) - r) <= rtol * r:
            return r
    return None


def load_ghia(re: float, data_dir: str | Path | None = None) -> dict[str, np.ndarray | int]:
    """Ghia et al. (1982) centreline velocities for Re = 100, 400 or 1000.

    Returns ``{"re", "y", "u", "x", "v"}``: u(y) on x = 0.5 and v(x) on y = 0.5, sorted by
    increasing coordinate, including the boundary points (0 and 1).
    """
    r = match_ghia_reynolds(re, rtol=1e-9)
    if r is None:
        raise ValueError(f"Ghia et al. (1982) tabulate Re = 100, 400, 1000, not {re:g}")
    d = ghia_dir(data_dir)
    tu, tv = _read_table(d / U_FILE), _read_table(d / V_FILE)
    iu, iv = np.argsort(tu["y"], kind="stable"), np.argsort(tv["x"], kind="stable")
    return {"re": r, "y": tu["y"][iu], "u": tu[f"u_Re{r}"][iu], "x": tv["x"][iv], "v": tv[f"v_Re{r}"][iv]}


def _interior(coord: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    return (coord > eps) & (coord < 1.0 - eps)


def ghia_errors(points, velocity, mass, density, kind, h: float, re: float, data_dir=None, *,
                lid_speed: float = 1.0, side: float = 1.0, min_weight: float = DEFAULT_MIN_WEIGHT) -> dict:
    """Errors of a cavity solution against Ghia et al. (1982) on the two centrelines.

    u is sampled on x = 0.5 at Ghia's y values and v on y = 0.5 at Ghia's x values by
    Shepard interpolation over the fluid particles only (kind 0),
    A(x) = sum_j V_j A_j W / sum_j V_j W with V_j = m_j / rho_j. Table points on the boundary
    (coordinate 0 or 1: the boundary conditions, not results) are excluded, and so are points
    where the interpolation is undefined (kernel sum < ``min_weight``). Velocities are
    divided by ``lid_speed`` and coordinates by ``side`` (the cavity is [0, side]^2).

    Returns a dict with ``u_rms``, ``u_max``, ``v_rms``, ``v_max`` (lid-speed units),
    ``n_u``, ``n_v`` (points used), and the sampled arrays ``y``, ``u``, ``u_ref``, ``x``,
    ``v``, ``v_ref`` (at the interior table points; NaN where undefined), and ``re``.
    """
    ref = load_ghia(re, data_dir)
    pts = np.asarray(points, dtype=float)[:, :2] / side
    vel = np.asarray(velocity, dtype=float)[:, :2] / lid_speed
    # volumes in the scaled frame: V / side^2 (the Shepard ratio is scale free)
    mass_s = np.asarray(mass, dtype=float) / side**2
    hs = h / side
    iu, iv = _interior(ref["y"]), _interior(ref["x"])
    y, x = ref["y"][iu], ref["x"][iv]
    tu = np.column_stack([np.full(y.size, 0.5), y])
    tv = np.column_stack([x, np.full(x.size, 0.5)])
    targets = np.vstack([tu, tv])
    sampled = interpolate(targets, pts, vel, mass_s, density, hs, kind=kind, kinds=(0,), min_weight=min_weight)
    u, v = sampled[: y.size, 0], sampled[y.size:, 1]
    du, dv = u - ref["u"][iu], v - ref["v"][iv]
    ok_u, ok_v = np.isfinite(du), np.isfinite(dv)

    def rms(e):
        return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")

    def amax(e):
        return float(np.max(np.abs(e))) if e.size else float("nan")

    return {
        "re": int(ref["re"]),
        "u_rms": rms(du[ok_u]), "u_max": amax(du[ok_u]), "n_u": int(ok_u.sum()),
        "v_rms": rms(dv[ok_v]), "v_max": amax(dv[ok_v]), "n_v": int(ok_v.sum()),
        "y": y, "u": u, "u_ref": ref["u"][iu],
        "x": x, "v": v, "v_ref": ref["v"][iv],
    }


def centreline_profiles(points, velocity, mass, density, kind, h: float, *, lid_speed: float = 1.0,
                        side: float = 1.0, n: int = 201, min_weight: float = DEFAULT_MIN_WEIGHT) -> dict:
    """u(y) on x = side/2 and v(x) on y = side/2 (fluid-only Shepard), normalised, on n points."""
    s = (np.arange(n) + 0.5) / n
    pts = np.asarray(points, dtype=float)[:, :2] / side
    vel = np.asarray(velocity, dtype=float)[:, :2] / lid_speed
    targets = np.vstack([np.column_stack([np.full(n, 0.5), s]), np.column_stack([s, np.full(n, 0.5)])])
    out = interpolate(targets, pts, vel, np.asarray(mass, dtype=float) / side**2, density, h / side,
                      kind=kind, kinds=(0,), min_weight=min_weight)
    return {"y": s, "u": out[:n, 0], "x": s, "v": out[n:, 1]}


def primary_vortex(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray, side: float = 1.0,
                   lid_speed: float = 1.0) -> tuple[float, float, float]:
    """Centre (x, y) and stream function of the primary vortex of a cavity [0, side]^2 from its
    gridded velocity (u, v of shape (ny, nx) on the uniform cell-centred axes x, y, as
    fields.interpolate_to_grid gives), in side and lid-speed units, as Ghia et al. (1982)
    tabulate it (GHIA_PRIMARY_VORTEX).

    The stream function solves lap psi = -omega with psi = 0 on the walls (5-point Laplacian, the
    walls half a cell beyond the outer rows; omega from fields.vorticity, NaN cells as zero), so
    that u = d psi/dy, v = -d psi/dx; its minimum is the centre of the primary vortex for a lid
    moving in +x. Why not psi = int u dy: the interpolated SPH velocity is not exactly
    solenoidal (at Re = 1000, dx = 1/100, its divergence is 7 % of its vorticity, RMS), and that
    integral moved the centre 0.05 off the velocity's own stagnation point, while the Poisson
    solution keeps only the rotational part. The centre is refined by the vertex of the parabola
    through the smallest grid value and its neighbours in x and in y."""
    from scipy.sparse import diags, identity, kron
    from scipy.sparse.linalg import spsolve

    from .fields import vorticity

    xs = np.asarray(x, dtype=float) / side
    ys = np.asarray(y, dtype=float) / side
    omega = np.nan_to_num(vorticity(xs, ys, np.asarray(u, dtype=float) / lid_speed,
                                    np.asarray(v, dtype=float) / lid_speed))

    def second_difference(n, step):
        main = np.full(n, -2.0)
        main[[0, -1]] = -3.0  # psi = 0 half a cell beyond: the ghost value is minus the first
        return diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1]) / step**2

    nx, ny = xs.size, ys.size
    lap = kron(identity(ny), second_difference(nx, xs[1] - xs[0])) + kron(second_difference(ny, ys[1] - ys[0]),
                                                                           identity(nx))
    psi = spsolve(lap.tocsc(), -omega.ravel()).reshape(ny, nx)
    j, i = np.unravel_index(int(np.argmin(psi)), psi.shape)

    def vertex(axis, k, values):
        if 0 < k < axis.size - 1:
            lo, mid, hi = values
            curv = lo - 2.0 * mid + hi
            if curv > 0.0:
                offset = 0.5 * (lo - hi) / curv
                return axis[k] + offset * (axis[k + 1] - axis[k]), mid - 0.125 * (hi - lo) ** 2 / curv
        return axis[k], psi[j, i]

    xc, psi_x = vertex(xs, i, psi[j, i - 1:i + 2])
    yc, psi_y = vertex(ys, j, psi[j - 1:j + 2, i])
    return float(xc), float(yc), float(min(psi_x, psi_y))

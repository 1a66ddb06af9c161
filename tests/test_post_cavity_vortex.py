"""The primary vortex of a cavity from gridded velocity (post/cavity.primary_vortex)."""

import numpy as np
import pytest

from sphdfib.post.cavity import GHIA_PRIMARY_VORTEX, primary_vortex


def gaussian_vortex(n, xc, yc, width=0.12, strength=0.1):
    """(u, v) = (d psi/dy, -d psi/dx) of psi = -strength exp(-r^2 / width^2) on a cell-centred
    n x n grid of the unit square (psi is below 1e-9 of its depth on the walls for these
    centres, so psi = 0 there holds)."""
    s = (np.arange(n) + 0.5) / n
    gx, gy = np.meshgrid(s, s, indexing="xy")
    psi = -strength * np.exp(-((gx - xc) ** 2 + (gy - yc) ** 2) / width**2)
    u = psi * (-2.0 * (gy - yc) / width**2)
    v = psi * (2.0 * (gx - xc) / width**2)
    return s, s, u, v, gx, gy


@pytest.mark.parametrize("xc, yc", [(0.6172, 0.7344), (0.5313, 0.5625), (0.43, 0.61)])
def test_primary_vortex_finds_the_centre_and_depth_of_a_known_stream_function(xc, yc):
    x, y, u, v, _, _ = gaussian_vortex(100, xc, yc)
    fx, fy, fpsi = primary_vortex(x, y, u, v)
    # the sub-cell vertex: far better than the grid spacing 0.01
    assert abs(fx - xc) < 1e-3 and abs(fy - yc) < 1e-3
    assert fpsi == pytest.approx(-0.1, rel=5e-3)


def test_a_divergent_part_of_the_velocity_does_not_move_the_centre():
    """The interpolated SPH velocity is not exactly solenoidal: an irrotational part
    grad phi must leave the centre where it is (integrating u alone moved it by 0.05 at
    Re = 1000)."""
    xc, yc = 0.5313, 0.5625
    x, y, u, v, gx, gy = gaussian_vortex(100, xc, yc)
    # phi = a sin(pi x) sin(2 pi y): grad phi has no curl, and is 40 % of the vortex's peak speed
    a = 0.02
    u_div = u + a * np.pi * np.cos(np.pi * gx) * np.sin(2 * np.pi * gy)
    v_div = v + a * 2 * np.pi * np.sin(np.pi * gx) * np.cos(2 * np.pi * gy)
    fx, fy, fpsi = primary_vortex(x, y, u_div, v_div)
    assert abs(fx - xc) < 2e-3 and abs(fy - yc) < 2e-3
    assert fpsi == pytest.approx(-0.1, rel=1e-2)


def test_primary_vortex_scales_with_the_side_and_the_lid_speed():
    x, y, u, v, _, _ = gaussian_vortex(80, 0.6, 0.7)
    a = primary_vortex(x, y, u, v)
    b = primary_vortex(2.0 * x, 2.0 * y, 3.0 * u, 3.0 * v, side=2.0, lid_speed=3.0)
    np.testing.assert_allclose(b, a, rtol=1e-9)


def test_ghia_primary_vortex_moves_as_the_reynolds_number_rises():
    """Ghia et al. (1982), Table III: the centre moves down and left as Re rises, and psi deepens
    (a transposed entry of the table breaks this)."""
    assert set(GHIA_PRIMARY_VORTEX) == {100, 400, 1000}
    xs, ys, psis = zip(*(GHIA_PRIMARY_VORTEX[r] for r in (100, 400, 1000)))
    assert list(xs) == sorted(xs, reverse=True) and list(ys) == sorted(ys, reverse=True)
    assert list(psis) == sorted(psis, reverse=True)

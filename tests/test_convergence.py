"""Grid convergence (post/convergence.py) on values with a known error law."""

from __future__ import annotations

import pytest

from sphdfib.post.convergence import grid_convergence


@pytest.mark.parametrize("spacings", [(0.4, 0.2, 0.1), (0.1, 0.08, 1 / 15), (1 / 10, 1 / 12.5, 1 / 15)])
@pytest.mark.parametrize("order", [1.0, 1.83, 2.0])
def test_order_and_limit_of_an_exact_power_law(spacings, order):
    """f(h) = 1.54 + 3 h^p: the observed order is p and the extrapolation is 1.54, for equal and
    unequal refinement ratios."""
    values = [1.54 + 3.0 * h**order for h in spacings]
    res = grid_convergence(values, spacings)
    assert res["convergence"] == "monotonic"
    assert res["p"] == pytest.approx(order, rel=1e-8)
    assert res["extrapolated"] == pytest.approx(1.54, rel=1e-10)
    # GCI_fine = 1.25 |e21/f1| / (r21^p - 1) = 1.25 |f1 - f_exact| / f1 for an exact power law
    assert res["gci_fine"] == pytest.approx(1.25 * 3.0 * spacings[2] ** order / values[2], rel=1e-8)


def test_oscillatory_and_round_off_cases_give_no_order():
    assert grid_convergence([1.0, 1.2, 1.1], [0.4, 0.2, 0.1])["convergence"] == "oscillatory"
    res = grid_convergence([1.0, 1.1, 1.1], [0.4, 0.2, 0.1])
    assert res["convergence"] == "converged to round-off" and res["p"] is None


def test_bad_spacings_are_refused():
    with pytest.raises(ValueError, match="coarse to fine"):
        grid_convergence([1.0, 1.1, 1.2], [0.1, 0.2, 0.4])
    with pytest.raises(ValueError, match="three"):
        grid_convergence([1.0, 1.1], [0.2, 0.1])

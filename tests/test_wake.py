"""Wake of a towed body: recirculation length and drag coefficient on synthetic fields."""

from __future__ import annotations

import numpy as np
import pytest

from sphdfib.post.wake import drag_coefficient, recirculation_length


def test_recirculation_length_of_a_linear_body_frame_field():
    """Body at (5, 5), R = 0.5, moving at U = (1, 0); behind it the body-frame velocity is
    0.3 (s0 - s) with s the distance from the centre along -x, so it changes sign at
    s0 = R + 2.2 D: L/D = 2.2."""
    dx = 0.05
    xs = np.arange(0.0, 10.0, dx) + 0.5 * dx
    gx, gy = np.meshgrid(xs, xs)
    x, y = gx.ravel(), gy.ravel()
    s0 = 0.5 + 2.2
    s = 5.0 - x
    u = 1.0 + 0.3 * (s0 - s)
    vel = np.column_stack([u, np.zeros_like(u)])
    inside = np.hypot(x - 5.0, y - 5.0) < 0.5
    kind = np.where(inside, 2, 0)
    n = x.size
    L = recirculation_length(np.column_stack([x, y]), vel, np.full(n, dx * dx), np.ones(n), kind, 1.5 * dx,
                             centre=(5.0, 5.0), body_velocity=(1.0, 0.0), radius=0.5)
    assert L == pytest.approx(2.2, abs=1e-3)


def test_no_bubble_gives_nan_and_a_body_at_rest_is_an_error():
    dx = 0.1
    xs = np.arange(0.0, 10.0, dx) + 0.5 * dx
    gx, gy = np.meshgrid(xs, xs)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    n = pts.shape[0]
    vel = np.zeros((n, 2))  # fluid at rest: body-frame flow -U everywhere, no reverse flow
    args = (pts, vel, np.full(n, dx * dx), np.ones(n), np.zeros(n, dtype=int), 0.15)
    assert np.isnan(recirculation_length(*args, centre=(5.0, 5.0), body_velocity=(1.0, 0.0), radius=0.5))
    with pytest.raises(ValueError, match="does not move"):
        recirculation_length(*args, centre=(5.0, 5.0), body_velocity=(0.0, 0.0), radius=0.5)


def test_drag_coefficient_is_against_the_motion_over_the_end_of_the_record():
    t = np.linspace(0.0, 10.0, 1001)
    cx = np.where(t > 5.0, -1.55, -3.0)  # a start-up transient, then steady drag
    res = drag_coefficient(t, cx, np.zeros_like(t), (1.0, 0.0))
    assert res["cd"] == pytest.approx(1.55) and res["cl"] == pytest.approx(0.0)
    res = drag_coefficient(t, np.zeros_like(t), -cx, (0.0, -1.0))  # towed downwards: drag along +y
    assert res["cd"] == pytest.approx(1.55)


def test_towed_case_is_post_processed_with_its_drag_and_blockage(tmp_path):
    from pathlib import Path

    from sphdfib.case import load_case
    from sphdfib.post.report import post_process
    from sphdfib.runner import run_case

    cases = Path(__file__).resolve().parents[1] / "cases"
    case = load_case(cases / "towed_cylinder_re40.toml", [
        "domain.length=12.0", "domain.height=8.0", "bodies.cylinder.centre=[4.0, 4.0]", "numerics.spacing=0.1",
        "time.end=1.0", "output.particles_every=0.5", "output.checkpoint_every=0.0"])
    run_case(case, tmp_path / "run", progress=False)
    summary = post_process(tmp_path / "run")
    wake = summary["details"]["bodies"]["cylinder"]["wake"]
    assert wake["blockage"] == pytest.approx(1.0 / 8.0)
    assert np.isfinite(wake["cd"]) and wake["cd"] > 0  # the drag opposes the motion
    assert "wake_length" in wake  # NaN this early: no bubble has formed yet
    # every snapshot of the moving body is measured (t = 0.5 and 1.0; at t = 0 it is at rest)
    assert wake["wake_length_history"]["t"] == pytest.approx([0.5, 1.0])
    assert "figures/wake_cylinder.png" in summary["figures"]
    assert "drag_coefficient_error" in summary["validation"]

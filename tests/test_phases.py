"""Particle snapshots at oscillation phases, and the vorticity figure drawn from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sphdfib.case import CaseError, load_case
from sphdfib.post.report import post_process
from sphdfib.probes import phase_times
from sphdfib.rundir import open_run
from sphdfib.runner import run_case

CASES = Path(__file__).resolve().parents[1] / "cases"


def test_phase_times_follow_the_period():
    t = phase_times(2.0, [0.0, 90.0, 270.0], after=1.0, end=5.0)
    np.testing.assert_allclose(t, [1.5, 2.0, 2.5, 3.5, 4.0, 4.5])


def test_snapshots_at_phases_and_their_figure(tmp_path):
    # the quick-start cylinder, coarser and short: T = 5, phases 90 and 270 deg after t = 2
    case = load_case(CASES / "quickstart.toml", ["numerics.spacing=0.125", "time.end=6.5",
                                                "output.particles_every=0.0", "output.phases_after=2.0",
                                                "output.particles_at_phases=[90.0, 270.0]"])
    out = tmp_path / "run"
    run_case(case, out, progress=False)
    times = np.asarray(open_run(out).snapshot_times())
    # initial, t = 3.75 (270 deg) and 6.25 (90 deg), final
    for t in (3.75, 6.25):
        assert np.min(np.abs(times - t)) <= case.dt * 1.0001
    summary = post_process(out)
    panels = summary["details"]["bodies"]["cylinder"]["phase_snapshots"]
    assert [p["phase"] for p in panels] == [90.0, 270.0]
    assert (out / "figures" / "phases_cylinder.png").is_file()
    assert abs(panels[0]["t"] - 6.25) <= case.dt * 1.0001
    # the sweep map's panel of this run at 270 deg, in a window of 2 D round the body's path
    from types import SimpleNamespace

    from sphdfib.post.sweep_plots import _map_view

    index, bounds, label = _map_view(open_run(out), case, SimpleNamespace(map_phase=270.0, map_window=2.0))
    assert abs(times[index] - 3.75) <= case.dt * 1.0001 and label == "t/T = 0.75"
    amplitude = 5.0 / (2 * np.pi)  # KC D / (2 pi)
    np.testing.assert_allclose(bounds, [4.0 - amplitude - 2.0, 4.0 + amplitude + 2.0, 2.0, 6.0])
    index, bounds, _ = _map_view(open_run(out), case, SimpleNamespace(map_phase=None, map_window=0.0))
    assert index == -1 and bounds == (0.0, 8.0, 0.0, 8.0)  # the last snapshot, the whole tank


def test_phases_need_a_harmonic_body():
    with pytest.raises(CaseError, match="needs a body with a harmonic motion"):
        load_case(CASES / "cavity_re100.toml", ["output.particles_at_phases=[90.0]"])
    with pytest.raises(CaseError, match="output.phases_body"):
        load_case(CASES / "quickstart.toml", ['output.phases_body="other"'])


def test_morison_fit_uses_the_force_along_the_motion(tmp_path):
    """A transverse oscillation (direction [0, 1]): the Morison fit must take C_y. The run's
    record is replaced by a synthetic one, C_y = -C_d |u*| u* - C_i (pi^2/KC) a* with C_d = 2,
    C_i = 1.5 and C_x = 0, over four periods."""
    import math

    case = load_case(CASES / "quickstart.toml", ["numerics.spacing=0.125", "time.end=0.05",
                                                "bodies.cylinder.motion.direction=[0.0, 1.0]"])
    out = tmp_path / "run"
    run_case(case, out, progress=False)
    path = out / "timeseries.csv"
    header = path.read_text().splitlines()[0].split(",")
    t = np.arange(0.0, 20.0 + 1e-9, 0.01)
    phase = 2 * math.pi * t / 5.0
    u = -np.cos(phase)
    cols = {k: np.zeros_like(t) for k in header}
    cols["step"], cols["t"] = np.arange(t.size), t
    cols["cylinder_Cy"] = -2.0 * np.abs(u) * u - 1.5 * (math.pi**2 / 5.0) * np.sin(phase)
    np.savetxt(path, np.column_stack([cols[k] for k in header]), delimiter=",", header=",".join(header), comments="")
    fit = post_process(out, figures=False)["details"]["bodies"]["cylinder"]["morison"]
    assert fit["direction"] == [0.0, 1.0]
    assert fit["cd_least_squares"] == pytest.approx(2.0, rel=1e-6)
    assert fit["ci_least_squares"] == pytest.approx(1.5, rel=1e-6)

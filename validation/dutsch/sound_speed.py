"""The sound speed's effect on the Dütsch case: the in-line force of runs that differ only in c0.

    python validation/dutsch/compare.py --resolution 20 --tag _t20 --set numerics.sound_speed_factor=10 \
        --set time.end=20 --set output.phases_after=15
    python validation/dutsch/compare.py --resolution 20 --tag _c10 --set numerics.sound_speed_factor=5 \
        --set time.end=20 --set output.phases_after=15
    python validation/dutsch/sound_speed.py validation/dutsch/runs/d20_t20 validation/dutsch/runs/d20_c10

Draws the raw C_x of each run over its last whole period against the Morison history of Dütsch et
al.'s coefficients, labelled with its c0 and the RMS difference, and prints that difference. The
numbers themselves are recorded by compare.py (results.json, results.md); this only draws them
side by side, into figures/d<D/dx>_sound_speed.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sphdfib import open_run

from compare import KC, PERIOD, REFERENCE, force_history

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, help="finished run directories of the same D/dx")
    ap.add_argument("--out", type=Path, default=None, help="figure path (default figures/d<D/dx>_sound_speed.png)")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    res = None
    for k, run_dir in enumerate(args.runs):
        run = open_run(run_dir)
        case = run.case
        res = round(1.0 / case.numerics.spacing)
        ts = run.timeseries()
        h = force_history(ts["t"], ts["cylinder_Cx"], PERIOD)
        order = np.argsort(h["phase"])
        label = (f"c0 = {case.c0:g} U_m, dt = {case.dt:.3g}: raw, {100 * h['rms_difference_raw']:.0f} % RMS "
                 f"difference ({100 * h['rms_difference_lowpass']:.0f} % low-passed)")
        print(f"{run_dir}: c0 {case.c0:g}, {h['periods']} period(s), RMS difference raw "
              f"{h['rms_difference_raw']:.4f}, low-passed {h['rms_difference_lowpass']:.4f}")
        ax.plot(h["phase"][order], h["raw"][order], lw=0.8, color=f"C{k}", alpha=0.8, label=label)
        if k == 0:
            ax.plot(h["phase"][order], h["reference"][order], "k--", lw=1.4,
                    label=f"Morison, Dütsch et al. (1998): C_d = {REFERENCE['cd']}, C_i = {REFERENCE['ci']}")
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 45))
    ax.set_xlabel("phase (deg), x_b = x_0 - A sin(phase)")
    ax.set_ylabel("C_x = F_x / (0.5 rho0 U_m^2 D)")
    ax.set_title(f"In-line force, KC = {KC:g}, Re = 100, D/dx = {res}, last period: the sound speed", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left")
    out = args.out or HERE / "figures" / f"d{res}_sound_speed.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)
    print(out)


if __name__ == "__main__":
    main()

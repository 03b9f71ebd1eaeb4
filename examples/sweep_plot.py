"""Sweep the spiral pitch and plot the simulated energy beside the closed form.

``python examples/sweep_plot.py --out runs/example-sweep --trials 30``. Runs one point a
pitch (common random numbers: the same seed at every point), analyses the sweep and
writes ``sweep.png`` into the sweep directory; prints one line a point.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import acqsim
from acqsim.analysis.compare import analyze_sweep
from acqsim.analysis.sweeps import sweep

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "geo_ground_medium.toml"))
    parser.add_argument("--out", default="runs/example-sweep")
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--pitches", default="24,32,45", help="spiral pitches (urad)")
    args = parser.parse_args()
    base = acqsim.load_scenario(args.scenario)
    pitches = [float(p) for p in args.pitches.split(",")]
    sweep(base, [("scan.spiral_pitch_urad", pitches)], trials=args.trials, out=args.out, seed=3)
    table = analyze_sweep(args.out).table
    fig, ax = plt.subplots(figsize=(6, 4))
    mean, lo, hi = (
        table["energy_cv_mean_J"],
        table["energy_cv_ci_low_J"],
        table["energy_cv_ci_high_J"],
    )
    ax.errorbar(
        pitches, mean, yerr=[mean - lo, hi - mean], fmt="o", label="simulated, controlled (95 %)"
    )
    ax.plot(pitches, table["energy_pred_J"], "s-", label="closed form (eq. 19)")
    ax.set_xlabel("spiral pitch (urad)")
    ax.set_ylabel("acquisition energy (J)")
    ax.legend()
    fig.savefig(Path(args.out) / "sweep.png", dpi=100)
    for pitch, (_, row) in zip(pitches, table.iterrows(), strict=True):
        print(
            f"pitch_urad={pitch:g} energy_cv_mean_J: {row['energy_cv_mean_J']:.10g} "
            f"energy_pred_J: {row['energy_pred_J']:.10g}"
        )


if __name__ == "__main__":
    main()

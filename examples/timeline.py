"""One dual-scan trial's acquisition sequence as a figure: ``python examples/timeline.py``.

Runs a few dual-scan trials, draws trial 0 (fields and resets of both terminals, the
passes, the window SNR against the threshold, the cumulative energy) into
``timeline.png`` in the run directory, and prints the trial's events by kind.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import acqsim
from acqsim.analysis.timeline import load_trial, timeline_figure

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "geo_ground_medium.toml"))
    parser.add_argument("--out", default="runs/example-timeline")
    args = parser.parse_args()
    sc = acqsim.load_scenario(args.scenario, {"mission.mode": "dual-scan"})
    acqsim.run(sc, trials=3, seed=11, out=args.out, overwrite=True)
    events, parameters = load_trial(args.out, 0)
    fig = timeline_figure(events, parameters)
    fig.savefig(Path(args.out) / "timeline.png", dpi=100)
    print(f"trial_energy_J: {events['energy_J'].max():.10g}")
    for kind, n in events["event"].value_counts().sort_index().items():
        print(f"events_{kind}: {n}")


if __name__ == "__main__":
    main()

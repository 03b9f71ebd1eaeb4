"""The design optimum by simulation beside the closed form's: ``python examples/optimize.py``.

Searches the spiral pitch and the FOU on the simulated mission with common random
numbers and successive halving (``docs/OPTIMIZE.md``), with a small budget, and prints
the simulated optimum, the analytic one and the saving with its 95 % interval.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import acqsim
from acqsim.analysis.design.optimize import DesignSettings, optimize_simulated

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "geo_ground_medium.toml"))
    parser.add_argument("--out", default="runs/example-optimize")
    parser.add_argument("--budget", type=int, default=1200, help="trials in all")
    args = parser.parse_args()
    sc = acqsim.load_scenario(args.scenario)
    settings = DesignSettings(
        budget=args.budget, params=("scan.spiral_pitch_urad", "scan.fou_mrad"), seed=5
    )
    result = optimize_simulated(sc, settings, out=args.out)
    keys = ("simulated", "analytic_resimulated", "saving_J", "trials")
    print(json.dumps({k: result[k] for k in keys}, indent=1, default=str))


if __name__ == "__main__":
    main()

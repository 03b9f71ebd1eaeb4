"""A controlled estimate of the mean energy to a target precision: ``python examples/precision.py``.

Adds shards until the control-variate 95 % interval is within ``--target`` of the mean
(the sharp-threshold companion of each trial as the control, ``docs/estimators.md``),
and prints the estimate, its half-width, the trials it took and the closed form.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import acqsim
from acqsim.analysis.compare import run_summary
from acqsim.analysis.precision import run_to_precision

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "geo_ground_medium.toml"))
    parser.add_argument("--out", default="runs/example-precision")
    parser.add_argument("--target", type=float, default=0.05, help="relative half-width")
    parser.add_argument("--cap", type=int, default=2000)
    args = parser.parse_args()
    sc = acqsim.load_scenario(args.scenario)
    pr = run_to_precision(sc, args.target, args.cap, seed=2, out=args.out)
    energy = run_summary(pr.result)["energy_J"]
    print(f"trials: {len(pr.result.trials)}")
    print(f"reached: {pr.reached}")
    print(f"energy_cv_mean_J: {energy['cv_mean']:.10g}")
    print(f"energy_cv_ci95_J: {energy['cv_ci95'][0]:.10g} {energy['cv_ci95'][1]:.10g}")
    print(f"half_width_rel: {pr.achieved:.6g}")
    print(f"closed_form_J: {acqsim.predict(sc)['scan_stare']['energy_J']:.10g}")


if __name__ == "__main__":
    main()

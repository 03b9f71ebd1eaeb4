"""Trials to +-1 % on the Table-1 scenario, seeds 1-10: the calibrated interval with and
without the continuation correction, on the same trials.

For each master seed S this runs the trials of ``acqsim run
scenarios/geo_ground_medium.toml --precision 1% --seed S`` (the same trials: they
are keyed by seed and index, so a prefix of a longer run is the precision run's
prefix) and evaluates at every check of the precision schedule (pilot 200, growth
1.5, whole shards) the larger half of the calibrated 95 % interval of the mean
energy over its controlled mean:

* ``continued``: the interval ``--precision`` uses (the mismatches' continuations
  replaced by their exact means, docs/estimators.md "Continuations");
* ``uncorrected``: the calibrated interval without that correction (the one before).

The first check at or below the target is the trial count a precision run stops at.
Counts only: no wall times (those are benchmarks/throughput.py's, measured alone).

    python analysis/precision_trials.py [--seeds 1-10] [--target 0.01] [--growth 1.5]
        [--workers N] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

from acqsim.analysis.cv.companion import Companions, companion_controls
from acqsim.analysis.cv.estimator import calibrated_cv_estimate, continued_law, mismatch_law
from acqsim.analysis.cv.runs import run_model
from acqsim.analysis.precision import DEFAULT_CAP, DEFAULT_GROWTH, DEFAULT_PILOT, check_schedule
from acqsim.runner.run import DEFAULT_SHARD, run
from acqsim.scenario.model import load_scenario

TABLE1 = Path(__file__).resolve().parent.parent / "scenarios" / "geo_ground_medium.toml"
KINDS = ("continued", "uncorrected")


def half_width(model: Any, tr: Any, comp: Companions, n: int, kind: str) -> float:
    """The larger half of the calibrated interval of the first ``n`` trials / its mean."""
    y = tr["energy_J"].to_numpy(dtype=float)[:n]
    f = tr["fields"].to_numpy(dtype=float)[:n]
    sub = Companions(comp.trials[:n], comp.failed[:n], comp.scan_time_s[:n])
    if kind == "continued":
        law, fix = continued_law(model, "energy_J", f, sub)
    else:
        law, fix = mismatch_law(model, "energy_J", f, sub), None
    est = calibrated_cv_estimate(y, sub.matrix, model.means, [law], fix)
    lo, hi = est.cv_ci95
    return float(max(hi - est.cv_mean, est.cv_mean - lo) / est.cv_mean)


def seed_counts(
    seed: int, target: float, workers: int | None, growth: float = DEFAULT_GROWTH
) -> dict[str, Any]:
    sc = load_scenario(TABLE1)
    schedule = check_schedule(DEFAULT_CAP, DEFAULT_PILOT, DEFAULT_SHARD, growth)
    out: dict[str, Any] = {"seed": seed}
    simulated = 0
    tr = comp = model = None
    with tempfile.TemporaryDirectory() as tmp:
        for kind in KINDS:
            out[kind] = None
            for n in schedule:
                if n > simulated:  # the run continued to the next check (resumable)
                    res = run(
                        sc,
                        trials=DEFAULT_CAP,
                        seed=seed,
                        limit=n,
                        workers=workers,
                        out=Path(tmp) / "run",
                        overwrite=simulated == 0,
                        quiet=True,
                    )
                    tr = res.trials.sort_values("trial").reset_index(drop=True)
                    model = run_model(sc, seed, res.config.transmit_power_W)
                    comp = companion_controls(model, tr["trial"].to_numpy())
                    simulated = n
                h = half_width(model, tr, comp, n, kind)
                if h <= target:
                    out[kind] = n
                    out[kind + "_half_width"] = h
                    break
    mism = tr["fields"].to_numpy(float)[:simulated] - 1 - comp.failed[:simulated]
    out["mismatches_in_simulated"] = int((mism != 0).sum())
    out["simulated"] = simulated
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1-10", help="a range A-B or a comma list")
    ap.add_argument("--target", type=float, default=0.01)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--growth", type=float, default=DEFAULT_GROWTH, help="the schedule's")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if "-" in args.seeds:
        a, b = (int(v) for v in args.seeds.split("-"))
        seeds = list(range(a, b + 1))
    else:
        seeds = [int(v) for v in args.seeds.split(",")]
    rows = []
    for s in seeds:
        row = seed_counts(s, args.target, args.workers, args.growth)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    summary: dict[str, Any] = {
        "target": args.target,
        "growth": args.growth,
        "seeds": seeds,
        "rows": rows,
    }
    for kind in KINDS:
        counts = [r[kind] for r in rows if r[kind] is not None]
        summary[kind] = {
            "median_trials": statistics.median(counts) if counts else None,
            "largest_trials": max(counts) if counts else None,
            "reached": len(counts),
        }
    print(f"{'seed':>4} " + " ".join(f"{k:>12}" for k in KINDS) + "  mismatches")
    for r in rows:
        cells = " ".join(f"{r[k] if r[k] is not None else '-':>12}" for k in KINDS)
        print(f"{r['seed']:>4} {cells}  {r['mismatches_in_simulated']} in {r['simulated']}")
    for kind in KINDS:
        print(kind, summary[kind])
    if args.out is not None:
        args.out.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()

"""Run to precision: add shards until the controlled 95 % interval of the mean energy is narrow.

``acqsim run SCENARIO --precision 1%`` runs the trials of a ``--trials``-trial
run (the cap) in a fixed schedule of prefixes [0, n_k): a pilot n_0, then
n_{k+1} = n_k x growth (rounded up to whole shards), the cap last. After each
prefix it computes the control-variate estimate of the mean energy with its
calibrated 95 % interval (:func:`acqsim.analysis.cv.estimator.calibrated_cv_estimate`)
and stops at the first n_k where both ends of that interval lie within ``target`` x
the controlled mean of it (the interval is asymmetric: the larger half counts).

Why the rule is sound:

* the schedule is fixed in advance (it depends on the pilot, the growth and
  the shard size, never on the data), so the looks are fixed in number
  (about log(cap / pilot) / log(growth)) and the stopping decision uses only
  the estimated standard error, not the estimated mean: this is the
  fixed-width sequential interval of Chow & Robbins (Ann. Math. Statist. 36,
  1965), whose coverage tends to the nominal one as the target narrows;
* the pilot (default 200 trials) guards against the one known failure of
  such rules: stopping early on a standard error underestimated from a few
  trials (the residual of the regression has rare large values, fields where
  the simulation and the sharp companion disagree); the calibrated interval
  treats those apart, with a rate interval that does not collapse when a
  prefix holds none of them;
* the prefixes are trials 0 .. n_k - 1 of one run, so a stopped run is an
  ordinary run directory, and running the same command again resumes: the
  checks are recomputed from the shards on disk in the same order and stop at
  the same n_k.

The schedule and the outcome are written to ``_precision.json`` in the run
directory, so that ``acqsim analyze`` knows the run is complete at n_k trials.
"""

from __future__ import annotations

import contextlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acqsim.analysis.cv.companion import CompanionModel, Companions, companion_controls
from acqsim.analysis.cv.estimator import calibrated_cv_estimate, continued_law, cv_estimate
from acqsim.analysis.cv.runs import run_model
from acqsim.atomic import write_text
from acqsim.errors import InputError, ParameterError
from acqsim.runner.executors import kept_pool
from acqsim.runner.run import DEFAULT_SHARD, RunOptions, RunResult, run
from acqsim.scenario.model import Scenario

__all__ = [
    "PRECISION_FILE",
    "PrecisionRun",
    "check_schedule",
    "parse_precision",
    "run_to_precision",
]

PRECISION_FILE = "_precision.json"
DEFAULT_PILOT = 200
DEFAULT_GROWTH = 1.2  # analysis/precision_trials.py: 1.5 -> 1.2 took median 1025 -> 825 trials
DEFAULT_CAP = 20_000


def parse_precision(text: str) -> float:
    """``1%`` or ``0.01`` -> 0.01 (a relative half-width in (0, 1)); one-line error otherwise."""
    raw = text.strip()
    try:
        value = float(raw[:-1]) / 100.0 if raw.endswith("%") else float(raw)
    except ValueError:
        raise InputError(f"--precision {text}: expected a percentage such as 1% or 0.01") from None
    if not (math.isfinite(value) and 0.0 < value < 1.0):
        raise InputError(f"--precision {text}: must be between 0 and 100 % (exclusive)")
    return value


def check_schedule(
    cap: int,
    pilot: int = DEFAULT_PILOT,
    shard_size: int = DEFAULT_SHARD,
    growth: float = DEFAULT_GROWTH,
) -> list[int]:
    """Trial counts at which the interval is checked: whole shards, increasing, ending at cap."""
    if growth <= 1.0:
        raise ValueError("growth must be > 1")

    def whole(n: float) -> int:
        return min(cap, shard_size * math.ceil(n / shard_size))

    out = [whole(max(pilot, 1))]
    while out[-1] < cap:
        out.append(max(whole(out[-1] * growth), min(cap, out[-1] + shard_size)))
    return out


@dataclass
class PrecisionRun:
    """A run stopped at the first scheduled check that met the target."""

    result: RunResult
    target: float
    achieved: float
    reached: bool
    schedule: list[int]
    checks: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "target": self.target,
            "achieved": self.achieved,
            "reached": self.reached,
            "trials": int(len(self.result.trials)),
            "schedule": self.schedule,
            "checks": self.checks,
            "rule": "stop at the first scheduled n where the larger half of the calibrated "
            "95 % interval / controlled mean <= target (energy); schedule fixed in advance",
        }


class _Controls:
    """Per-trial controls of the checks of one precision run, each trial computed once
    (the prefixes grow; a pattern's companion costs a pass search per field)."""

    def __init__(self) -> None:
        self.model: CompanionModel | None = None
        self.rows: dict[int, tuple[float, float]] = {}

    def matrix(self, model: CompanionModel, trials: Any) -> NDArray[np.float64]:
        if model != self.model:
            self.model, self.rows = model, {}
        idx = [int(t) for t in trials]
        todo = [t for t in idx if t not in self.rows]
        if todo:
            comp = companion_controls(model, todo)
            for t, j, x in zip(todo, comp.failed, comp.scan_time_s, strict=True):
                self.rows[t] = (float(j), float(x))
        return np.array([self.rows[t] for t in idx], dtype=float).reshape(len(idx), 2)


def _relative_half_width(
    scenario: Scenario, result: RunResult, controls: _Controls | None = None
) -> tuple[float, str]:
    cfg = result.config
    tr = result.trials
    model = run_model(scenario, cfg.seed, cfg.transmit_power_W)
    y = tr["energy_J"].to_numpy(dtype=float)
    if model.available:
        cache = controls if controls is not None else _Controls()
        matrix = cache.matrix(model, tr["trial"])
        comp = Companions(
            np.asarray(tr["trial"], dtype=np.int64), matrix[:, 0].copy(), matrix[:, 1].copy()
        )
        fields = tr["fields"].to_numpy(dtype=float)
        law, fix = continued_law(model, "energy_J", fields, comp)
        est = calibrated_cv_estimate(y, matrix, model.means, [law], fix)
        lo, hi = est.cv_ci95
        m = est.cv_mean
        kind = "calibrated"
    else:  # no companion: the plain CLT interval
        est = cv_estimate(y, y[:, None] * 0.0, [0.0])
        m, lo, hi = est.mean, est.mean - 1.96 * est.sem, est.mean + 1.96 * est.sem
        kind = "plain"
    if not (math.isfinite(m) and m > 0 and math.isfinite(hi - lo)):
        return math.inf, kind
    # the interval is asymmetric: both ends within target x mean of the estimate
    return float(max(hi - m, m - lo) / m), kind


def run_to_precision(
    scenario: Scenario,
    target: float,
    cap: int,
    *,
    pilot: int = DEFAULT_PILOT,
    growth: float = DEFAULT_GROWTH,
    seed: int | None = None,
    out: str | Path | None = None,
    options: RunOptions | None = None,
) -> PrecisionRun:
    """Run prefixes of a ``cap``-trial run until the energy's calibrated 95 % interval
    lies within ``target`` of its controlled mean on both sides (see the module docstring).

    ``options`` are those of every :func:`acqsim.runner.run.run` call (default
    :class:`~acqsim.runner.run.RunOptions`; ``overwrite`` applies to the first
    call only: the later ones continue its directory).
    """
    options = RunOptions() if options is None else options
    if not 0.0 < target < 1.0:
        raise ParameterError("target", f"must be between 0 and 1 (got {target})")
    if pilot < 1:
        raise ParameterError("pilot", f"must be >= 1 (got {pilot})")
    schedule = check_schedule(cap, pilot, options.shard_size, growth)
    checks: list[dict[str, Any]] = []
    result: RunResult | None = None
    achieved = math.inf
    controls = _Controls()
    # one worker pool for all the checks (Dask runs keep their cluster)
    keep = kept_pool(options.workers) if options.dask is None else contextlib.nullcontext()
    with keep:
        for k, n in enumerate(schedule):
            step = options if k == 0 else replace(options, overwrite=False)
            result = run(scenario, trials=cap, seed=seed, out=out, limit=n, **step.keywords())
            achieved, kind = _relative_half_width(scenario, result, controls)
            checks.append({"trials": n, "relative_half_width": achieved, "interval": kind})
            if achieved <= target:
                break
    assert result is not None
    done = PrecisionRun(result, target, achieved, bool(achieved <= target), schedule, checks)
    if result.out is not None:
        text = json.dumps(_finite(done.to_dict()), indent=2, sort_keys=True)
        write_text(Path(result.out) / PRECISION_FILE, text)
    return done


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def precision_trials(run_dir: str | Path) -> int | None:
    """The trial count a precision run stopped at (``precision.json``), or None."""
    path = Path(run_dir) / PRECISION_FILE
    try:
        data = json.loads(path.read_text())
        return int(data["trials"])
    except (OSError, ValueError, KeyError, TypeError):
        return None

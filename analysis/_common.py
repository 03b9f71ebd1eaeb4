"""Shared helpers of the paper-reproduction scripts (analysis/fig*.py, table2.py).

Each script builds a list of :class:`Point` (scenario overrides of one of the
Table-1 scenarios), simulates them with :func:`acqsim.runner.run.run` into
``OUTDIR/runs/<point>/`` (resumable: run again to continue), reads the event
logs back with :mod:`acqsim.analysis` and writes one CSV row a point beside
the closed forms of :mod:`acqsim.theory`.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import pandas as pd

from acqsim.analysis.compare import analyze_log, summary_row
from acqsim.analysis.reading import load_run
from acqsim.analysis.report import write_csv as analysis_write_csv
from acqsim.atomic import atomic_path
from acqsim.runner.run import run
from acqsim.scenario.model import Scenario, load_scenario, scenario_from_dict
from acqsim.theory import model_point

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
SEED = 20240601


def base(turbulence: str = "medium") -> Scenario:
    """The Table-1 scenario, ``medium`` (gamma = 0.5) or ``weak`` (gamma = 0.9)."""
    return load_scenario(SCENARIOS / f"geo_ground_{turbulence}.toml")


def parser(doc: str | None, full_trials: int, quick_trials: int = 3) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=(doc or "").strip().splitlines()[0])
    p.add_argument("--out", required=True, help="output directory (PNG, CSV, runs/)")
    p.add_argument(
        "--trials",
        type=int,
        help=f"trials a point (default {full_trials}; {quick_trials} with --quick)",
    )
    p.add_argument("--quick", action="store_true", help="reduced form: few points, few trials")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="parallel points (default: all cores; 1 with --quick)",
    )
    p.add_argument("--seed", type=int, default=SEED)
    p.set_defaults(full_trials=full_trials, quick_trials=quick_trials)
    return p


def trials_of(args: argparse.Namespace) -> int:
    if args.trials is not None:
        return max(1, int(args.trials))
    return int(args.quick_trials if args.quick else args.full_trials)


def workers_of(args: argparse.Namespace) -> int:
    if args.workers is not None:
        return max(1, int(args.workers))
    return 1 if args.quick else (os.cpu_count() or 1)


@dataclass
class Point:
    """One simulated point: a name (its run directory), overrides, labels for the CSV."""

    name: str
    overrides: dict[str, Any]
    turbulence: str = "medium"
    labels: dict[str, Any] = field(default_factory=dict)

    def scenario(self) -> Scenario:
        return base(self.turbulence).with_overrides(self.overrides)


def _run_point(values: dict[str, Any], trials: int, seed: int, out: str) -> float:
    t0 = time.perf_counter()
    run(scenario_from_dict(values), trials=trials, seed=seed, out=out, workers=1, quiet=True)
    return time.perf_counter() - t0


def simulate(
    points: Sequence[Point], out: Path, trials: int, seed: int, workers: int
) -> pd.DataFrame:
    """Run every point (in parallel over points), then analyse its logs: one row a point."""
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    names = [p.name for p in points]
    if len(set(names)) != len(names):
        raise ValueError("point names must be unique")
    jobs = [(p.scenario().values, trials, seed, str(runs / p.name)) for p in points]
    t0 = time.perf_counter()
    done = 0
    if workers <= 1:
        for p, job in zip(points, jobs, strict=True):
            dt = _run_point(*job)
            done += 1
            _note(f"[{done}/{len(points)}] {p.name}: {dt:.1f} s")
    else:
        import multiprocessing as mp

        ctx = mp.get_context("forkserver")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futs = {pool.submit(_run_point, *job): p for p, job in zip(points, jobs, strict=True)}
            for fut in as_completed(futs):
                dt = fut.result()
                done += 1
                _note(f"[{done}/{len(points)}] {futs[fut].name}: {dt:.1f} s")
    _note(f"simulated {len(points)} points x {trials} trials in {time.perf_counter() - t0:.0f} s")
    rows = []
    for p in points:
        a = analyze_log(load_run(runs / p.name))
        row: dict[str, Any] = {"point": p.name, "turbulence": p.turbulence, **p.labels}
        row.update(summary_row(a))
        rows.append(row)
    return pd.DataFrame(rows)


def _note(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def theory(scenario: Scenario, mode: str | None = None) -> dict[str, float]:
    """Closed-form energy, time, P_SNR of ``scenario`` (its own mode unless given)."""
    mp = model_point(scenario)
    stare = (mode or scenario.mode) == "scan-stare"
    return {
        "energy_J": mp.stare_energy_J if stare else mp.dual_energy_J,
        "time_s": mp.stare_time_s if stare else mp.dual_time_s,
        "p_snr": mp.p_snr,
        "transmit_power_W": mp.transmit_power_W,
    }


def write_csv(df: pd.DataFrame, path: Path) -> Path:
    """Write a table as CSV, atomically (:func:`acqsim.analysis.report.write_csv`)."""
    return analysis_write_csv(df, path)


def save(fig: Any, path: Path) -> Path:
    """Save a pyplot figure as PNG, atomically, and close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return path


def errorbar(
    ax: Any, x: Any, df: pd.DataFrame, col: str = "energy", scale: float = 1.0, **kw: Any
) -> None:
    """Simulated means with their 95 % intervals (CLT) from an analysis table."""
    names = {
        "energy": ("energy_mean_J", "energy_ci_low_J", "energy_ci_high_J"),
        "time": ("time_mean_s", "time_ci_low_s", "time_ci_high_s"),
        "p_snr": ("p_snr_sim", "p_snr_ci_low", "p_snr_ci_high"),
    }[col]
    m = df[names[0]].to_numpy(dtype=float) / scale
    lo = df[names[1]].to_numpy(dtype=float) / scale
    hi = df[names[2]].to_numpy(dtype=float) / scale
    err = [
        [max(0.0, a - b) if math.isfinite(b) else 0.0 for a, b in zip(m, lo, strict=True)],
        [max(0.0, b - a) if math.isfinite(b) else 0.0 for a, b in zip(m, hi, strict=True)],
    ]
    kw.setdefault("fmt", "o")
    kw.setdefault("capsize", 3)
    kw.setdefault("ms", 4)
    ax.errorbar(x, m, yerr=err, **kw)


def header(figure: str, trials: int, points: int, quick: bool) -> None:
    form = "quick (reduced) form" if quick else "full form"
    print(f"== {figure} of Yang & Li (seed paper) — {form}: {points} points x {trials} trials ==")


def claim(text: str, paper: str, ours: str) -> None:
    """One line: what the paper quotes beside our number."""
    print(f"  {text}: paper {paper} | ours {ours}")


def fmt_pct(x: float, digits: int = 2) -> str:
    return "nan" if not math.isfinite(x) else f"{100 * x:.{digits}f} %"

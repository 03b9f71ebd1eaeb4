"""Mission-simulation throughput: trials per second, samples per trial, where the time goes.

Run ``python benchmarks/throughput.py`` (``--quick`` for a reduced form,
``--smoke`` for a tiny one that only exercises every measurement); prints one
JSON object on stdout. All timings of one output come from one run on one
machine, so compare ratios within it; ``machine`` records the load average,
as the machine may be shared.

Sections
--------
``table1``
    Table 1, medium turbulence (``scenarios/geo_ground_medium.toml``), scan-stare
    and dual-scan, ``windowed`` sampling. :func:`acqsim.runner.run.run` with
    ``out=None``, the same trials and seed with 1 worker (in this process) and
    with 2 worker processes, repeated alternately; the best repeat of each
    counts (the least disturbed by other load) and all are listed. Beside it,
    from an instrumented in-process pass over the same trials:

    * detector samples evaluated per trial, against the *minimum*: per
      link-field, the window ends whose window meets a stretch within the
      skip radius, i.e. for every pass ``[t_enter, t_exit] * f_s`` plus the
      trailing window of N samples, merged, up to the end of the field (its
      detection, in the acquiring field); ``minimum_whole_field`` drops that
      last cut (every stretch of every field run to its end);
    * the share of time in sample generation (``LinkField.evaluate``), in
      field set-up (pointing draw, pass finding, pieces: ``LinkField.__init__``)
      and in the rest (SimPy events, logging, bookkeeping);
    * samples ``full`` sampling would evaluate: ``cfg.field_samples`` per
      link-field (computed, not run), and the reduction factor.

``full_vs_windowed``
    A scenario small enough for ``full`` sampling: both modes over the same
    trials and seed, wall time and samples (the per-trial results must agree).

``cost_growth``
    Trials per second (in-process) over U/kappa in {0.5, 1.3, 2.5} at kappa = 1 mrad
    and kappa in {0.5, 1, 2} mrad at U/kappa = 1.3, with samples, passes (within
    the skip radius) and field samples per trial: the cost must follow the
    passes that matter, not the field length.

``baseline``
    Table 1 medium scan-stare, 1 worker, the same trials and seed, run by this
    code and by commit 450e9d5 (checked out in a temporary ``git worktree``)
    in subprocesses, alternately; best of the repeats; per-trial results are
    compared bit for bit. Gives the speed-up over 450e9d5; the same again against
    e813c0b (``baseline_e813c0b``), the reference point of the fast-answers targets.

``precision_seeds``
    ``acqsim run SCENARIO --precision 1% --workers 2 --seed S`` for S = 1..10, whole
    process: wall time and trials to the target, their median and largest.

``whole_process``
    ``acqsim run SCENARIO --trials 4000 --workers 2 --quiet --out TMP`` (fewer
    trials in the reduced forms), both modes, timed as a whole process:
    start-up, numba load, fork server, shards, Parquet writing.

``overhead``
    Per-trial overhead, from the instrumented in-process pass and a few
    probes: field set-up split into pointing draws, stream construction, pass
    finding and pieces; event recording (``Recorder.emit``); the SimPy events
    and bookkeeping that remain; shard writing (the events run against the
    one without); process start-up (``import acqsim.runner.run`` in a fresh
    interpreter: the compiled kernels are not loaded by it but by the pool's fork
    server, :mod:`acqsim.runner.preload`). The phases of ``acqsim run`` outside the
    trials are ``benchmarks/startup_phases.py``.

``profile``
    cProfile of in-process scan-stare trials: functions by own time.

``targets``
    Each target as measured versus target with a pass flag (never asserted here).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import json
import math
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy

from acqsim import streams
from acqsim.engine import config, link, mission
from acqsim.engine.config import EngineConfig
from acqsim.engine.link import LinkField
from acqsim.engine.mission import simulate_trial
from acqsim.io.events import EventRecorder
from acqsim.runner.run import run
from acqsim.runner.shards import TRIAL_COLUMNS, tune_allocator
from acqsim.scan import passes
from acqsim.scenario.model import Scenario, load_scenario
from acqsim.version import __version__

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "scenarios" / "geo_ground_medium.toml"
SEED = 20240601
MODES = ("scan-stare", "dual-scan")
# small enough for full sampling: a 0.13 mrad field at 100 urad/s lasts 18 s
REDUCED = {
    "pointing.initial_error_std_mrad": 0.1,
    "scan.fou_mrad": 0.13,
    "scan.speed_urad_per_s": 100.0,
    "detector.snr_window_s": 0.1,
}
U_OVER_KAPPA = (0.5, 1.3, 2.5)
KAPPA_MRAD = (0.5, 1.0, 2.0)
BASELINE_COMMIT = "450e9d5"
# the fast-answers issue's reference point (its table of start-up and trials/s)
BASELINE_COMMIT_2 = "e813c0b"
PRECISION_SEEDS = tuple(range(1, 11))
TARGETS = {
    "table1_samples_per_trial_scan_stare": (2.5e5, "<="),
    "table1_samples_per_trial_dual_scan": (3.5e5, "<="),
    "ns_per_evaluated_sample_1_worker": (10.0, "<="),
    "speedup_scan_stare_over_450e9d5": (6.0, ">="),
    "whole_process_trials_per_s_scan_stare": (300.0, ">="),
    "whole_process_trials_per_s_dual_scan": (200.0, ">="),
    "table1_scan_stare_trials_per_s_2_workers": (200.0, ">="),
    "samples_evaluated_over_minimum": (2.0, "<="),
    "full_over_windowed_samples_table1": (1000.0, ">="),
    "parallel_efficiency_2_workers": (0.8, ">="),
    "speedup_scan_stare_over_e813c0b": (1.7, ">="),
    "ns_per_evaluated_sample_1_worker_fast_answers": (30.0, "<="),
    "trials_per_s_a_core_in_process_scan_stare": (100.0, ">="),
    "startup_acqsim_help_s": (0.3, "<="),
    "startup_acqsim_predict_s": (0.5, "<="),
    "startup_acqsim_run_200_workers_2_s": (1.5, "<="),
    "precision_1pct_median_wall_s": (3.0, "<="),
    "precision_1pct_slowest_wall_s": (6.0, "<="),
    "precision_1pct_median_trials": (500.0, "<="),
    "precision_1pct_largest_trials": (1000.0, "<="),
}
SIZES = {
    # trials (Table 1, per mode), repeats, instrumented trials, growth trials,
    # reduced-scenario trials, profiled trials
    "full": {
        "baseline": 100,
        "baseline_repeats": 5,  # alternately, best of: 2 were unstable on a slowed machine
        "whole_process": 4000,
        "table1": 200,
        "repeats": 2,
        "instrumented": 100,
        "growth": 30,
        "reduced": 20,
        "profile": 30,
        "precision_seeds": 10,
    },
    "quick": {
        "baseline": 20,
        "baseline_repeats": 1,
        "whole_process": 400,
        "table1": 40,
        "repeats": 1,
        "instrumented": 20,
        "growth": 8,
        "reduced": 6,
        "profile": 8,
        "precision_seeds": 3,
    },
    "smoke": {
        "baseline": 2,
        "baseline_repeats": 1,
        "whole_process": 4,
        "table1": 4,
        "repeats": 1,
        "instrumented": 2,
        "growth": 1,
        "reduced": 2,
        "profile": 2,
        "precision_seeds": 1,
    },
}


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def cpu_probe() -> float:
    """Seconds for 10^7 pure-Python additions, best of 3: the machine's speed today, so that
    absolute figures from different days can be compared (the ratios within one output need
    no such scaling)."""
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        acc = 0
        for i in range(10_000_000):
            acc += i
        best = min(best, time.perf_counter() - t)
    return best


def _subprocess_env(src: Path) -> dict[str, str]:
    """The environment of a timed subprocess: ``src`` on the path, and Python's default of
    writing bytecode caches (a ``PYTHONDONTWRITEBYTECODE`` in the caller's environment would
    make every import compile its source again, which a user's installation does not do)."""
    env = dict(os.environ, PYTHONPATH=str(src))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _loadavg() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


# -- instrumented in-process trials ------------------------------------------------


@contextmanager
def instrumented() -> Iterator[dict[str, Any]]:
    """Time the parts of a trial; keep every link-field.

    ``LinkField.__init__`` (field set-up) and, inside it, pass finding
    (``geometry.find_passes``) and stream construction (``BlockStream``);
    ``LinkField.evaluate`` (sample generation); ``Recorder.emit`` (event rows).
    """
    stats: dict[str, Any] = {
        "evaluate_s": 0.0,
        "setup_s": 0.0,
        "passes_s": 0.0,
        "streams_s": 0.0,
        "emit_s": 0.0,
        "fields": [],
    }
    init, evaluate = LinkField.__init__, LinkField.evaluate
    find_passes, stream_init = passes.find_passes, streams.BlockStream.__init__
    emit = mission.Recorder.emit

    def timed_init(
        self: LinkField, cfg: EngineConfig, trial: int, fld: int, link: int, **kw: Any
    ) -> None:
        t = time.perf_counter()
        init(self, cfg, trial, fld, link, **kw)
        stats["setup_s"] += time.perf_counter() - t
        stats["fields"].append((trial, fld, self))

    def timed_evaluate(self: LinkField, e0: int, e1: int) -> link.StretchResult:
        t = time.perf_counter()
        res = evaluate(self, e0, e1)
        stats["evaluate_s"] += time.perf_counter() - t
        return res

    def timed_passes(*args: Any, **kw: Any) -> Any:
        t = time.perf_counter()
        res = find_passes(*args, **kw)
        stats["passes_s"] += time.perf_counter() - t
        return res

    def timed_stream(self: Any, *args: Any, **kw: Any) -> None:
        t = time.perf_counter()
        stream_init(self, *args, **kw)
        stats["streams_s"] += time.perf_counter() - t

    def timed_emit(self: Any, *args: Any, **kw: Any) -> None:
        t = time.perf_counter()
        emit(self, *args, **kw)
        stats["emit_s"] += time.perf_counter() - t

    LinkField.__init__ = timed_init  # type: ignore[method-assign]
    LinkField.evaluate = timed_evaluate  # type: ignore[method-assign]
    passes.find_passes = timed_passes
    streams.BlockStream.__init__ = timed_stream  # type: ignore[method-assign]
    mission.Recorder.emit = timed_emit  # type: ignore[method-assign]
    try:
        yield stats
    finally:
        LinkField.__init__ = init  # type: ignore[method-assign]
        LinkField.evaluate = evaluate  # type: ignore[method-assign]
        passes.find_passes = find_passes
        streams.BlockStream.__init__ = stream_init  # type: ignore[method-assign]
        mission.Recorder.emit = emit  # type: ignore[method-assign]


def minimum_window_ends(lf: LinkField, upto: int) -> int:
    """Window ends a link-field needs: passes ``[t_enter, t_exit] f_s`` + N, merged, <= upto."""
    cfg = lf.cfg
    fs, n = cfg.scenario.sample_rate_Hz, cfg.scenario.window_samples
    last = min(cfg.field_samples - 1, upto)
    spans = []
    for p in lf.passes:
        a = max(math.ceil(p.t_enter * fs), 0)
        b = min(math.floor(p.t_exit * fs) + n - 1, last)  # trailing window
        if a <= b:
            spans.append((a, b))
    total, hi = 0, -1
    for a, b in sorted(spans):
        a = max(a, hi + 1)
        if b >= a:
            total += b - a + 1
            hi = b
    return total


def trial_accounting(cfg: EngineConfig, trials: range) -> dict[str, Any]:
    """Instrumented in-process trials: time split, minimum samples, passes.

    Trials write their events to an in-memory recorder (as a run with
    ``--out`` does) so that recording is part of the split.
    """
    results = {}
    with instrumented() as stats:
        t0 = time.perf_counter()
        for t in trials:
            results[t] = simulate_trial(cfg, t, EventRecorder())
        wall = time.perf_counter() - t0
    fs = cfg.scenario.sample_rate_Hz
    span = cfg.field_duration_s + cfg.scenario.reset_duration_s
    minimum = whole = passes = link_fields = 0
    for trial, fld, lf in stats["fields"]:
        res = results[trial]
        upto = cfg.field_samples - 1
        if fld == res.fields - 1:  # the field that ended the trial (by detection)
            elapsed = res.time_s - fld * span
            upto = math.floor(elapsed * fs + 1e-9)
        else:
            elapsed = cfg.field_duration_s
        minimum += minimum_window_ends(lf, upto)
        whole += minimum_window_ends(lf, cfg.field_samples - 1)
        passes += sum(1 for p in lf.passes if p.t_enter <= elapsed)
        link_fields += 1
    n = len(trials)
    samples = sum(r.samples for r in results.values())
    evaluate_s, setup_s = stats["evaluate_s"], stats["setup_s"]
    return {
        "trials": n,
        "wall_s": wall,
        "trials_per_s": n / wall,
        "samples_per_trial": samples / n,
        "minimum_samples_per_trial": minimum / n,
        "minimum_whole_field_per_trial": whole / n,
        "samples_over_minimum": samples / minimum if minimum else math.inf,
        "samples_over_minimum_whole_field": samples / whole if whole else math.inf,
        "fields_per_trial": sum(r.fields for r in results.values()) / n,
        "link_fields_per_trial": link_fields / n,
        "passes_per_trial": passes / n,
        "ns_per_sample": 1e9 * evaluate_s / samples if samples else math.nan,
        "time_share": {
            "sample_generation": evaluate_s / wall,
            "field_setup": setup_s / wall,
            "event_recording": stats["emit_s"] / wall,
            "simpy_and_bookkeeping": (wall - evaluate_s - setup_s - stats["emit_s"]) / wall,
        },
        "ms_per_trial": {
            "total": 1e3 * wall / n,
            "sample_generation": 1e3 * evaluate_s / n,
            "field_setup": 1e3 * setup_s / n,
            "field_setup_pass_finding": 1e3 * stats["passes_s"] / n,
            "field_setup_streams": 1e3 * stats["streams_s"] / n,
            "field_setup_other": 1e3 * (setup_s - stats["passes_s"] - stats["streams_s"]) / n,
            "event_recording": 1e3 * stats["emit_s"] / n,
            "simpy_and_bookkeeping": 1e3 * (wall - evaluate_s - setup_s - stats["emit_s"]) / n,
        },
        "results": results,
    }


# -- runs through the runner ---------------------------------------------------------


def timed_run(scenario: Scenario, trials: int, workers: int, shard: int, **kw: Any) -> Any:
    # derive the configuration once outside the clock (its skip-radius bound is
    # cached per process after the first call), as a long run amortises it
    EngineConfig.from_scenario(scenario, sampling=kw.get("sampling", "windowed"), seed=SEED)
    t = time.perf_counter()
    res = run(scenario, trials=trials, seed=SEED, workers=workers, shard_size=shard, **kw)
    res.wall_s = time.perf_counter() - t
    return res


def per_trial(res: Any) -> pd.DataFrame:
    out: pd.DataFrame = res.trials.sort_values("trial").reset_index(drop=True)
    return out


def table1(
    scenario: Scenario, trials: int, repeats: int, instrumented_trials: int
) -> dict[str, Any]:
    shard = max(1, math.ceil(trials / 16))  # 16 shards: both workers stay busy to the end
    walls: dict[int, list[float]] = {1: [], 2: []}
    cpus: dict[int, list[float]] = {1: [], 2: []}
    tables: dict[int, pd.DataFrame] = {}
    for _ in range(repeats):
        for w in (1, 2):
            res = timed_run(scenario, trials, w, shard, out=None)
            walls[w].append(res.wall_s)
            cpus[w].append(res.cpu_s)
            tables[w] = per_trial(res)
    identical = tables[1].equals(tables[2])
    best = {w: min(v) for w, v in walls.items()}
    # CPU seconds of the shards in the best repeat: all workers together
    cpu = {w: cpus[w][walls[w].index(best[w])] for w in walls}
    cfg = EngineConfig.from_scenario(scenario, sampling="windowed", seed=SEED)
    acc = trial_accounting(cfg, range(min(instrumented_trials, trials)))
    acc.pop("results")
    samples = float(tables[1]["samples"].mean())
    link_fields = float(tables[1]["fields"].mean()) * len(cfg.links)
    full_samples = cfg.field_samples * link_fields
    out = {
        "trials": trials,
        "seed": SEED,
        "shard_size": shard,
        "repeats": repeats,
        "wall_s": {"1_worker": walls[1], "2_workers": walls[2]},
        "trials_per_s": {"1_worker": trials / best[1], "2_workers": trials / best[2]},
        "parallel_efficiency_2_workers": best[1] / (2 * best[2]),
        "cpu_s": {"1_worker": cpu[1], "2_workers": cpu[2]},
        # cores the run actually got (2 workers on a busy machine may get less than 2)
        "cpu_cores_received": {"1_worker": cpu[1] / best[1], "2_workers": cpu[2] / best[2]},
        # work done by 2 workers over work done by 1: parallel overhead in CPU
        "cpu_time_ratio_2_over_1_workers": cpu[2] / cpu[1],
        "identical_1_vs_2_workers": identical,
        "samples_per_trial": samples,
        "fields_per_trial": float(tables[1]["fields"].mean()),
        "skip_radius_urad": cfg.skip.radius * 1e6,
        "field_samples": cfg.field_samples,
        "full_samples_per_trial": full_samples,
        "full_over_windowed_samples": full_samples / samples,
        "instrumented": acc,
    }
    return out


def table1_with_events(scenario: Scenario, trials: int) -> dict[str, Any]:
    """A 2-worker run writing the event log (as ``acqsim run`` does)."""
    shard = max(1, math.ceil(trials / 16))
    with tempfile.TemporaryDirectory(prefix="acqsim-bench-") as tmp:
        res = timed_run(scenario, trials, 2, shard, out=Path(tmp) / "run")
        size = sum(f.stat().st_size for f in (Path(tmp) / "run").glob("shard-*.parquet"))
    return {
        "trials": trials,
        "wall_s": res.wall_s,
        "trials_per_s": trials / res.wall_s,
        "parquet_bytes": size,
    }


def full_vs_windowed(base: Scenario, trials: int) -> dict[str, Any]:
    scenario = base.with_overrides(REDUCED)
    out: dict[str, Any] = {"overrides": REDUCED, "trials": trials, "seed": SEED}
    tables = {}
    for sampling in ("windowed", "full"):
        res = timed_run(scenario, trials, 1, trials, out=None, sampling=sampling)
        tables[sampling] = per_trial(res)
        out[sampling] = {
            "wall_s": res.wall_s,
            "trials_per_s": trials / res.wall_s,
            "samples_per_trial": float(res.trials["samples"].mean()),
            "field_samples": res.config.field_samples,
        }
    w, f = out["windowed"], out["full"]
    out["wall_ratio_full_over_windowed"] = f["wall_s"] / w["wall_s"]
    out["samples_ratio_full_over_windowed"] = f["samples_per_trial"] / w["samples_per_trial"]
    cols = [c for c in TRIAL_COLUMNS if c != "samples"]
    out["identical_results"] = tables["windowed"][cols].equals(tables["full"][cols])
    return out


def cost_growth(base: Scenario, trials: int) -> dict[str, Any]:
    cache: dict[tuple[float, float], dict[str, Any]] = {}

    def point(ratio: float, kappa: float) -> dict[str, Any]:
        key = (ratio, kappa)
        if key not in cache:
            s = base.with_overrides(
                {"pointing.initial_error_std_mrad": kappa, "scan.fou_mrad": round(ratio * kappa, 9)}
            )
            cfg = EngineConfig.from_scenario(s, sampling="windowed", seed=SEED)
            acc = trial_accounting(cfg, range(trials))
            acc.pop("results")
            fsamples = cfg.field_samples * acc["link_fields_per_trial"]
            cache[key] = {
                "U_over_kappa": ratio,
                "kappa_mrad": kappa,
                "trials": trials,
                "trials_per_s": acc["trials_per_s"],
                "ms_per_trial": 1e3 / acc["trials_per_s"],
                "samples_per_trial": acc["samples_per_trial"],
                "passes_per_trial": acc["passes_per_trial"],
                "fields_per_trial": acc["fields_per_trial"],
                "field_samples": cfg.field_samples,
                "field_samples_per_trial": fsamples,
                "ms_per_pass": 1e3 / acc["trials_per_s"] / acc["passes_per_trial"]
                if acc["passes_per_trial"]
                else math.nan,
                "samples_per_pass": acc["samples_per_trial"] / acc["passes_per_trial"]
                if acc["passes_per_trial"]
                else math.nan,
            }
        return cache[key]

    by_ratio = [point(r, 1.0) for r in U_OVER_KAPPA]
    by_kappa = [point(1.3, k) for k in KAPPA_MRAD]
    pts = list(cache.values())

    def spread(key: str) -> float:
        v = [p[key] for p in pts if math.isfinite(p[key]) and p[key] > 0]
        return max(v) / min(v) if v else math.nan

    cost_spread = spread("ms_per_trial")
    per_pass = spread("ms_per_pass")
    samples_per_pass = spread("samples_per_pass")
    per_field_sample = max(p["ms_per_trial"] / p["field_samples_per_trial"] for p in pts) / min(
        p["ms_per_trial"] / p["field_samples_per_trial"] for p in pts
    )
    return {
        "U_over_kappa_at_kappa_1mrad": by_ratio,
        "kappa_at_U_over_kappa_1.3": by_kappa,
        "spread_max_over_min": {
            "ms_per_trial": cost_spread,
            "field_samples_per_trial": spread("field_samples_per_trial"),
            "passes_per_trial": spread("passes_per_trial"),
            "ms_per_pass": per_pass,
            "samples_per_pass": samples_per_pass,
            "ms_per_field_sample": per_field_sample,
        },
        # the cost per pass stays within a factor 2 over the grid while the
        # cost per field sample varies at least twice as much
        "follows_passes_not_field_length": bool(
            per_pass < 2.0 and samples_per_pass < 2.0 and 2.0 * per_pass < per_field_sample
        ),
    }


# -- side by side with commit 450e9d5, whole processes, start-up ------------------

_RUN_TRIALS = """
import json, sys, time
import acqsim  # only the top-level names: this runs against older commits too
sc = acqsim.load_scenario(sys.argv[1], {"mission.mode": sys.argv[2]})
n, seed = int(sys.argv[3]), int(sys.argv[4])
acqsim.run(sc, trials=2, seed=seed, out=None, quiet=True, workers=1)  # warm caches
t = time.perf_counter()
res = acqsim.run(sc, trials=n, seed=seed, out=None, quiet=True, workers=1)
wall = time.perf_counter() - t
df = res.trials.sort_values("trial")
print(json.dumps({
    "wall_s": wall,
    "samples_per_trial": float(df["samples"].mean()),
    "energy_hex": [float(x).hex() for x in df["energy_J"]],
    "time_hex": [float(x).hex() for x in df["time_s"]],
}))
"""


@contextmanager
def baseline_checkout(commit: str) -> Iterator[Path]:
    """A temporary ``git worktree`` of ``commit`` (removed afterwards)."""
    tmp = Path(tempfile.mkdtemp(prefix="acqsim-baseline-"))
    tree = tmp / "tree"
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(tree), commit],
        check=True,
        capture_output=True,
    )
    try:
        yield tree
    finally:
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
            check=False,
            capture_output=True,
        )
        subprocess.run(["rm", "-rf", str(tmp)], check=False)


def _trials_in_subprocess(src: Path, mode: str, trials: int) -> dict[str, Any]:
    env = _subprocess_env(src)
    out = subprocess.run(
        [sys.executable, "-c", _RUN_TRIALS, str(TABLE1), mode, str(trials), str(SEED)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=str(src.parent),
    )
    res: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return res


def baseline_available(commit: str) -> bool:
    """Whether ``commit`` is in this repository (not in a shallow clone or a source tarball)."""
    probe = subprocess.run(
        ["git", "-C", str(ROOT), "cat-file", "-e", f"{commit}^{{commit}}"],
        check=False,
        capture_output=True,
    )
    return probe.returncode == 0


def baseline(
    trials: int, repeats: int, mode: str = "scan-stare", commit: str = BASELINE_COMMIT
) -> dict[str, Any]:
    """This code and ``commit``, 1 worker each, alternately, in subprocesses.

    Without that commit in the repository the section says so
    (``{"unavailable": ...}``) and the speed-up target is not judged.
    """
    if not baseline_available(commit):
        return {"unavailable": f"commit {commit} is not in this repository"}
    walls: dict[str, list[float]] = {"current": [], commit: []}
    last: dict[str, dict[str, Any]] = {}
    with baseline_checkout(commit) as tree:
        srcs = {"current": ROOT / "src", commit: tree / "src"}
        for _ in range(repeats):
            for name, src in srcs.items():
                last[name] = _trials_in_subprocess(src, mode, trials)
                walls[name].append(last[name]["wall_s"])
    best = {k: min(v) for k, v in walls.items()}
    cur, old = last["current"], last[commit]
    return {
        "commit": commit,
        "mode": mode,
        "trials": trials,
        "seed": SEED,
        "repeats": repeats,
        "wall_s": walls,
        "trials_per_s": {k: trials / v for k, v in best.items()},
        "samples_per_trial": {k: last[k]["samples_per_trial"] for k in last},
        "speedup": best[commit] / best["current"],
        "identical_results": cur["energy_hex"] == old["energy_hex"]
        and cur["time_hex"] == old["time_hex"],
    }


def whole_process(trials: int, mode: str) -> dict[str, Any]:
    """``acqsim run ... --workers 2 --quiet`` timed as a whole process."""
    with tempfile.TemporaryDirectory(prefix="acqsim-bench-") as tmp:
        cmd = [
            sys.executable,
            "-m",
            "acqsim",  # the console script's entry (acqsim.launcher)
            "run",
            str(TABLE1),
            "--set",
            f"mission.mode={mode}",
            "--trials",
            str(trials),
            "--seed",
            str(SEED),
            "--workers",
            "2",
            "--quiet",
            "--out",
            str(Path(tmp) / "run"),
        ]
        env = _subprocess_env(ROOT / "src")
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        wall = time.perf_counter() - t
    return {
        "command": "acqsim run geo_ground_medium.toml --set mission.mode="
        f"{mode} --trials {trials} --workers 2 --quiet --out TMP",
        "trials": trials,
        "wall_s": wall,
        "trials_per_s": trials / wall,
    }


def precision_seeds(seeds: tuple[int, ...]) -> dict[str, Any]:
    """``acqsim run geo_ground_medium --precision 1% --workers 2 --seed S``, whole process, per
    seed: wall time and the trials it took to reach the target."""
    rows = []
    env = _subprocess_env(ROOT / "src")
    with tempfile.TemporaryDirectory(prefix="acqsim-bench-") as tmp:
        for s in seeds:
            out = Path(tmp) / f"run{s}"
            cmd = [sys.executable, "-m", "acqsim", "run", str(TABLE1), "--precision", "1%"]
            cmd += ["--workers", "2", "--seed", str(s), "--quiet", "--out", str(out)]
            t = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            wall = time.perf_counter() - t
            # shard files are named by their trial range, shard-FIRST-END.parquet
            shards = json.loads((out / "_manifest.json").read_text())["shards"]
            trials = sum(int(k[:-8].split("-")[2]) - int(k.split("-")[1]) for k in shards)
            rows.append({"seed": s, "wall_s": wall, "trials": trials})
    walls = sorted(r["wall_s"] for r in rows)
    counts = sorted(r["trials"] for r in rows)
    return {
        "command": "acqsim run geo_ground_medium.toml --precision 1% --workers 2 --seed S",
        "runs": rows,
        "median_wall_s": float(np.median(walls)),
        "slowest_wall_s": walls[-1],
        "median_trials": float(np.median(counts)),
        "largest_trials": counts[-1],
    }


def startup() -> dict[str, Any]:
    """Fresh-process wall times (best of 3): Python, importing the runner, and the commands a
    user meets first (``acqsim --help``, ``acqsim predict``, ``acqsim run`` of 200 trials on
    2 workers), each a whole process."""
    env = _subprocess_env(ROOT / "src")
    py = [sys.executable]
    cli = [sys.executable, "-m", "acqsim"]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, cmd in (
            ("python", [*py, "-c", "pass"]),
            ("import_acqsim_runner", [*py, "-c", "import acqsim.runner.run"]),
            ("acqsim_help", [*cli, "--help"]),
            ("acqsim_predict", [*cli, "predict", str(TABLE1)]),
            (
                "acqsim_run_200_workers_2",
                [
                    *cli,
                    "run",
                    str(TABLE1),
                    "--workers",
                    "2",
                    "--quiet",
                    "--out",
                    f"{tmp}/run{{k}}",  # {k}: the repeat, below (the same directory resumes)
                ],
            ),
        ):
            best = math.inf
            for k in range(3):  # a fresh run directory each time (no resume)
                argv = [a.replace("{k}", str(k)) for a in cmd]
                t = time.perf_counter()
                subprocess.run(argv, check=True, env=env, capture_output=True)
                best = min(best, time.perf_counter() - t)
            out[label + "_s"] = best
    return out


def profile(scenario: Scenario, trials: int, top: int = 12) -> dict[str, Any]:
    cfg = EngineConfig.from_scenario(scenario, sampling="windowed", seed=SEED)
    simulate_trial(cfg, 0)  # warm caches
    prof = cProfile.Profile()
    prof.enable()
    for t in range(trials):
        simulate_trial(cfg, t)
    prof.disable()
    st = pstats.Stats(prof)
    rows = st.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in rows.values())
    items = sorted(rows.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    out = []
    for (file, line, func), (_cc, nc, tt, ct, _callers) in items:
        short = file.split("/site-packages/")[-1].split("/src/")[-1]
        out.append(
            {
                "function": f"{short}:{line}({func})",
                "calls": nc,
                "own_share": tt / total,
                "cumulative_share": ct / total,
            }
        )
    return {"trials": trials, "profiled_s": total, "by_own_time": out}


def _target(name: str, measured: float) -> dict[str, Any]:
    target, op = TARGETS[name]
    ok = measured >= target if op == ">=" else measured <= target
    return {"measured": _finite(measured), "target": target, "op": op, "pass": bool(ok)}


def _clean(obj: Any) -> Any:
    """Plain JSON: floats rounded to 6 significant digits, NaN/inf as null."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return float(f"{x:.6g}") if math.isfinite(x) else None
    return obj


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced form (about a minute)")
    ap.add_argument("--smoke", action="store_true", help="tiny form: every field, no meaning")
    args = ap.parse_args(argv)
    size = "smoke" if args.smoke else "quick" if args.quick else "full"
    n = SIZES[size]
    t_all = time.perf_counter()
    load0 = _loadavg()
    probe = cpu_probe()
    base = load_scenario(TABLE1)
    tuned = tune_allocator()

    def step(label: str, fn: Callable[[], Any]) -> Any:
        t = time.perf_counter()
        out = fn()
        print(f"[throughput] {label}: {time.perf_counter() - t:.1f} s", file=sys.stderr)
        return out

    # start the worker pool's fork server once, outside the timed runs
    cold = step("pool start", lambda: timed_run(base, 2, 2, 1, out=None).wall_s)

    def table1_mode(mode: str) -> dict[str, Any]:
        scenario = base.with_overrides({"mission.mode": mode})
        return table1(scenario, n["table1"], n["repeats"], n["instrumented"])

    t1 = {mode: step(f"table1 {mode}", functools.partial(table1_mode, mode)) for mode in MODES}
    events = step("table1 with events", lambda: table1_with_events(base, n["table1"]))
    fvw = step("full vs windowed", lambda: full_vs_windowed(base, n["reduced"]))
    growth = step("cost growth", lambda: cost_growth(base, n["growth"]))
    prof = step("profile", lambda: profile(base, n["profile"]))
    side = step("baseline 450e9d5", lambda: baseline(n["baseline"], n["baseline_repeats"]))
    side2 = step(
        "baseline e813c0b",
        lambda: baseline(n["baseline"], n["baseline_repeats"], commit=BASELINE_COMMIT_2),
    )
    prec = step(
        "precision seeds",
        lambda: precision_seeds(PRECISION_SEEDS[: n["precision_seeds"]]),
    )
    whole = {
        mode: step(
            f"whole process {mode}", functools.partial(whole_process, n["whole_process"], mode)
        )
        for mode in MODES
    }
    start = step("start-up", startup)
    overhead = {mode: t1[mode]["instrumented"]["ms_per_trial"] for mode in MODES}

    stare = t1["scan-stare"]
    shard_ms = 1e3 * (1.0 / events["trials_per_s"] - 1.0 / stare["trials_per_s"]["2_workers"])
    targets = {
        "table1_samples_per_trial_scan_stare": _target(
            "table1_samples_per_trial_scan_stare", stare["samples_per_trial"]
        ),
        "table1_samples_per_trial_dual_scan": _target(
            "table1_samples_per_trial_dual_scan", t1["dual-scan"]["samples_per_trial"]
        ),
        "ns_per_evaluated_sample_1_worker": {
            mode: _target(
                "ns_per_evaluated_sample_1_worker", t1[mode]["instrumented"]["ns_per_sample"]
            )
            for mode in MODES
        },
        "speedup_scan_stare_over_450e9d5": _target(
            "speedup_scan_stare_over_450e9d5", side.get("speedup", 0.0)
        ),
        "speedup_scan_stare_over_e813c0b": _target(
            "speedup_scan_stare_over_e813c0b", side2.get("speedup", 0.0)
        ),
        "ns_per_evaluated_sample_1_worker_fast_answers": _target(
            "ns_per_evaluated_sample_1_worker_fast_answers",
            stare["instrumented"]["ns_per_sample"],
        ),
        "trials_per_s_a_core_in_process_scan_stare": _target(
            "trials_per_s_a_core_in_process_scan_stare", stare["trials_per_s"]["1_worker"]
        ),
        "startup_acqsim_help_s": _target("startup_acqsim_help_s", start["acqsim_help_s"]),
        "startup_acqsim_predict_s": _target("startup_acqsim_predict_s", start["acqsim_predict_s"]),
        "startup_acqsim_run_200_workers_2_s": _target(
            "startup_acqsim_run_200_workers_2_s", start["acqsim_run_200_workers_2_s"]
        ),
        "precision_1pct_median_wall_s": _target(
            "precision_1pct_median_wall_s", prec["median_wall_s"]
        ),
        "precision_1pct_slowest_wall_s": _target(
            "precision_1pct_slowest_wall_s", prec["slowest_wall_s"]
        ),
        "precision_1pct_median_trials": _target(
            "precision_1pct_median_trials", prec["median_trials"]
        ),
        "precision_1pct_largest_trials": _target(
            "precision_1pct_largest_trials", prec["largest_trials"]
        ),
        "whole_process_trials_per_s_scan_stare": _target(
            "whole_process_trials_per_s_scan_stare", whole["scan-stare"]["trials_per_s"]
        ),
        "whole_process_trials_per_s_dual_scan": _target(
            "whole_process_trials_per_s_dual_scan", whole["dual-scan"]["trials_per_s"]
        ),
        "table1_scan_stare_trials_per_s_2_workers": _target(
            "table1_scan_stare_trials_per_s_2_workers", stare["trials_per_s"]["2_workers"]
        ),
        "samples_evaluated_over_minimum": {
            mode: _target(
                "samples_evaluated_over_minimum", t1[mode]["instrumented"]["samples_over_minimum"]
            )
            for mode in MODES
        },
        "full_over_windowed_samples_table1": {
            mode: _target(
                "full_over_windowed_samples_table1", t1[mode]["full_over_windowed_samples"]
            )
            for mode in MODES
        },
        "parallel_efficiency_2_workers": {
            mode: _target(
                "parallel_efficiency_2_workers", t1[mode]["parallel_efficiency_2_workers"]
            )
            for mode in MODES
        },
    }
    result = {
        "benchmark": "throughput",
        "size": size,
        "acqsim": __version__,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "loadavg_start": load0,
            "cpu_probe_s": probe,
            "caller_PYTHONDONTWRITEBYTECODE": os.environ.get("PYTHONDONTWRITEBYTECODE"),
            "loadavg_end": _loadavg(),
            "allocator_tuned": tuned,
        },
        "pool_cold_start_s": cold,
        "table1": t1,
        "table1_scan_stare_2_workers_with_events": events,
        "full_vs_windowed": fvw,
        "cost_growth": growth,
        "profile": prof,
        "baseline": side,
        "baseline_e813c0b": side2,
        "precision_seeds": prec,
        "whole_process": whole,
        "overhead": {
            "ms_per_trial_in_process": overhead,
            "shard_writing_ms_per_trial_2_workers": shard_ms,
            "startup": start,
            "pool_cold_start_s": cold,
        },
        "kernel": config.EngineConfig.from_scenario(base).kernel,
        "targets": targets,
        "total_s": time.perf_counter() - t_all,
    }
    print(json.dumps(_clean(result), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

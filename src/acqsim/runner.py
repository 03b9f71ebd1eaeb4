"""Runs: trials in shards, seeds, executors, manifests and resumption.

A run directory holds ``manifest.json`` and one Parquet shard per contiguous
range of trials (``shard-<first>-<stop>.parquet``). Shard boundaries depend
only on the trial count and the shard size, and every trial's randomness is
keyed by (seed, trial, ...), so a trial's result does not depend on which
worker ran it, in which shard, or with which other trials. Shards are written
atomically (temporary name, then rename); running again into the same
directory with the same manifest resumes, running only the missing shards.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from acqsim import __version__
from acqsim.engine import EngineConfig, TrialResult, simulate_trial
from acqsim.errors import InputError
from acqsim.eventlog import EventRecorder, LogError, read_events, read_metadata, write_shard
from acqsim.scenario import Scenario, scenario_from_dict

__all__ = ["RunResult", "run", "run_shard", "shard_ranges", "trial_table"]

MANIFEST = "manifest.json"
DEFAULT_SHARD = 25
TRIAL_COLUMNS = (
    "trial",
    "energy_J",
    "time_s",
    "fields",
    "resets",
    "winner",
    "samples",
    "fov_fields",
    "fov_snr_ok",
)


def shard_ranges(trials: int, shard_size: int) -> list[tuple[int, int]]:
    """Contiguous [start, stop) trial ranges of at most ``shard_size``."""
    if trials < 1 or shard_size < 1:
        raise ValueError("trials and shard_size must be >= 1")
    return [(a, min(a + shard_size, trials)) for a in range(0, trials, shard_size)]


def shard_name(start: int, stop: int) -> str:
    return f"shard-{start:09d}-{stop:09d}.parquet"


def _summary(r: TrialResult) -> dict[str, Any]:
    return {
        "trial": r.trial,
        "energy_J": r.energy_J,
        "time_s": r.time_s,
        "fields": r.fields,
        "resets": r.resets,
        "winner": r.winner,
        "samples": r.samples,
        "fov_fields": r.fov_fields,
        "fov_snr_ok": r.fov_snr_ok,
    }


def run_shard(
    scenario_values: dict[str, Any],
    sampling: str,
    seed: int,
    start: int,
    stop: int,
    out_dir: str | None,
) -> list[dict[str, Any]]:
    """Simulate trials [start, stop) and write their shard (if ``out_dir``).

    Takes plain data (picklable) so it runs the same in-process, in a worker
    process or on a Dask worker.
    """
    scenario = scenario_from_dict(scenario_values)
    cfg = EngineConfig.from_scenario(scenario, sampling=sampling, seed=seed)
    recorder = EventRecorder() if out_dir is not None else None
    rows = [_summary(simulate_trial(cfg, t, recorder)) for t in range(start, stop)]
    if out_dir is not None and recorder is not None:
        write_shard(
            Path(out_dir) / shard_name(start, stop),
            recorder.table(),
            seed=seed,
            trial_start=start,
            trial_stop=stop,
            scenario_toml=scenario.to_toml(),
            parameters=cfg.parameters(),
        )
    return rows


def trial_table(events: pd.DataFrame) -> pd.DataFrame:
    """Per-trial energy, time, fields, resets and samples from an event log."""
    if events.empty:
        return pd.DataFrame(columns=list(TRIAL_COLUMNS))
    g = events.groupby("trial", sort=True)
    last = g.tail(1).set_index("trial")
    ends = events[events["event"] == "field_end"]
    fe = ends.groupby("trial")
    acquired = events[events["event"] == "acquired"].set_index("trial")["terminal"]
    out = pd.DataFrame(
        {
            "energy_J": last["energy_J"],
            "time_s": last["t_s"],
            "fields": fe["field"].max() + 1,
            "resets": events[events["event"] == "reset_start"]
            .groupby("trial")["field"]
            .nunique()
            .reindex(last.index, fill_value=0),
            "winner": acquired.reindex(last.index, fill_value=0).astype(int),
            "samples": fe["samples"].sum(),
        }
    )
    return out.reset_index()


@dataclass
class RunResult:
    """A finished run: per-trial table, configuration, timing."""

    trials: pd.DataFrame
    config: EngineConfig
    out: Path | None
    wall_s: float
    shards_run: int
    shards_reused: int

    @property
    def p_snr(self) -> float:
        n = int(self.trials["fov_fields"].sum())
        return float(self.trials["fov_snr_ok"].sum() / n) if n else math.nan


def _manifest(
    scenario: Scenario, seed: int, trials: int, shard: int, sampling: str
) -> dict[str, Any]:
    return {
        "scenario_hash": scenario.content_hash,
        "scenario": scenario.values,
        "seed": seed,
        "trials": trials,
        "shard_size": shard,
        "sampling": sampling,
        "package_version": __version__,
    }


_COMPARED = ("scenario_hash", "seed", "trials", "shard_size", "sampling")


def _prepare_dir(out: Path, manifest: dict[str, Any], overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    path = out / MANIFEST
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = None
        same = isinstance(old, dict) and all(old.get(k) == manifest[k] for k in _COMPARED)
        if not same:
            if not overwrite:
                raise InputError(
                    f"--out {out}: holds a different run (scenario, seed, trials, shard size or "
                    "sampling differ); use --overwrite to replace it"
                )
            for f in out.glob("shard-*.parquet*"):
                f.unlink()
        elif overwrite:
            for f in out.glob("shard-*.parquet*"):
                f.unlink()
    elif any(out.glob("shard-*.parquet")):
        if not overwrite:
            raise InputError(f"--out {out}: holds shards but no manifest; use --overwrite")
        for f in out.glob("shard-*.parquet*"):
            f.unlink()
    for tmp in out.glob("*.tmp"):
        tmp.unlink()
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True))
    os.replace(tmp, path)


def _existing_shard(
    path: Path, seed: int, start: int, stop: int, fou: float
) -> pd.DataFrame | None:
    """The per-trial rows of a complete shard, or None if it must be (re)run."""
    if not path.exists():
        return None
    try:
        info = read_metadata(path)
        if (info.seed, info.trial_start, info.trial_stop) != (seed, start, stop):
            return None
        events = read_events(path)
    except LogError:
        return None
    return summaries_from_events(events, fou)


def summaries_from_events(events: pd.DataFrame, fou: float) -> pd.DataFrame:
    """The runner's per-trial summary re-derived from events.

    ``fov_fields`` counts the link-fields with the receiver inside the FOU
    (``rho_rad <= fou``), ``fov_snr_ok`` those of them whose SNR test passed.
    """
    table = trial_table(events)
    ends = events[(events["event"] == "field_end") & (events["rho_rad"] <= fou)]
    counts = ends.assign(ok=ends["snr_ok"].astype(bool)).groupby("trial")
    idx = table["trial"]
    table["fov_fields"] = counts.size().reindex(idx, fill_value=0).to_numpy()
    table["fov_snr_ok"] = counts["ok"].sum().reindex(idx, fill_value=0).to_numpy()
    return table[list(TRIAL_COLUMNS)]


def _progress(total: int, quiet: bool) -> Any:
    if quiet or not sys.stderr.isatty():
        return None
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    prog = Progress(
        TextColumn("[bold]trials"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        transient=True,
    )
    prog.start()
    prog.add_task("trials", total=total, rate="")
    return prog


def run(
    scenario: Scenario,
    trials: int | None = None,
    seed: int | None = None,
    out: str | Path | None = None,
    *,
    workers: int | None = 1,
    sampling: str = "windowed",
    shard_size: int = DEFAULT_SHARD,
    dask: str | Any | None = None,
    overwrite: bool = False,
    quiet: bool = True,
    on_shard: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Simulate ``trials`` trials of ``scenario``.

    Parameters
    ----------
    scenario : the mission.
    trials : number of trials (default: the scenario's ``run.trials``).
    seed : master seed (default: the scenario's ``run.seed``, else 0).
    out : run directory for the Parquet shards and manifest (None: no files).
    workers : local worker processes (None: all cores; 1: in this process).
    sampling : ``windowed`` (default) or ``full``.
    shard_size : trials per shard (fixes shard boundaries; results never depend on it).
    dask : a Dask scheduler address or ``distributed.Client`` to run the shards on.
    overwrite : replace a different run in ``out``.
    quiet : no progress bar (it shows only on a terminal anyway).
    """
    t_start = time.perf_counter()
    n = scenario.trials if trials is None else int(trials)
    if n < 1:
        raise InputError(f"--trials: must be >= 1 (got {n})")
    if seed is None:
        seed = scenario.seed if scenario.seed is not None else 0
    if seed < 0:
        raise InputError(f"--seed: must be >= 0 (got {seed})")
    if shard_size < 1:
        raise InputError(f"--shard-size: must be >= 1 (got {shard_size})")
    cfg = EngineConfig.from_scenario(scenario, sampling=sampling, seed=seed)
    out_path = Path(out) if out is not None else None
    ranges = shard_ranges(n, shard_size)
    done: dict[tuple[int, int], pd.DataFrame] = {}
    if out_path is not None:
        manifest = _manifest(scenario, seed, n, shard_size, sampling)
        _prepare_dir(out_path, manifest, overwrite)
        for a, b in ranges:
            rows = _existing_shard(out_path / shard_name(a, b), seed, a, b, cfg.fou)
            if rows is not None:
                done[(a, b)] = rows
    todo = [r for r in ranges if r not in done]
    values = scenario.values
    out_str = None if out_path is None else str(out_path)
    prog = _progress(n, quiet)
    finished = sum(b - a for a, b in done)
    if prog is not None:
        prog.update(0, completed=finished)

    def tick(a: int, b: int) -> None:
        nonlocal finished
        finished += b - a
        if prog is not None:
            rate = finished / max(time.perf_counter() - t_start, 1e-9)
            prog.update(0, completed=finished, rate=f"{rate:.1f}/s")
        if on_shard is not None:
            on_shard(a, b)

    try:
        for (a, b), rows in _execute(todo, values, sampling, seed, out_str, workers, dask):
            done[(a, b)] = pd.DataFrame(rows, columns=list(TRIAL_COLUMNS))
            tick(a, b)
    finally:
        if prog is not None:
            prog.stop()
    table = pd.concat([done[r] for r in ranges], ignore_index=True)
    table = table.sort_values("trial").reset_index(drop=True)
    return RunResult(
        trials=table,
        config=cfg,
        out=out_path,
        wall_s=time.perf_counter() - t_start,
        shards_run=len(todo),
        shards_reused=len(ranges) - len(todo),
    )


def _execute(
    todo: list[tuple[int, int]],
    values: dict[str, Any],
    sampling: str,
    seed: int,
    out: str | None,
    workers: int | None,
    dask: str | Any | None,
) -> Iterator[tuple[tuple[int, int], list[dict[str, Any]]]]:
    if not todo:
        return
    if dask is not None:
        yield from _execute_dask(todo, values, sampling, seed, out, dask)
        return
    nworkers = (os.cpu_count() or 1) if workers is None else max(1, int(workers))
    if nworkers == 1 or len(todo) == 1:
        for a, b in todo:
            yield (a, b), run_shard(values, sampling, seed, a, b, out)
        return
    import multiprocessing as mp

    ctx = mp.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=min(nworkers, len(todo)), mp_context=ctx) as pool:
        futures: dict[Future[list[dict[str, Any]]], tuple[int, int]] = {
            pool.submit(run_shard, values, sampling, seed, a, b, out): (a, b) for a, b in todo
        }
        for fut in as_completed(futures):
            yield futures[fut], fut.result()


def _execute_dask(
    todo: list[tuple[int, int]],
    values: dict[str, Any],
    sampling: str,
    seed: int,
    out: str | None,
    dask: str | Any,
) -> Iterator[tuple[tuple[int, int], list[dict[str, Any]]]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise InputError(
            "--dask: the dask extra is not installed (pip install 'acqsim[dask]')"
        ) from None
    own = isinstance(dask, str)
    try:
        client = Client(dask, timeout="10s") if own else dask
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--dask {dask}: cannot reach the scheduler ({exc})") from None
    try:
        futures = {
            client.submit(run_shard, values, sampling, seed, a, b, out, pure=False): (a, b)
            for a, b in todo
        }
        for fut in dask_completed(list(futures)):
            yield futures[fut], fut.result()
    finally:
        if own:
            client.close()


def per_trial_arrays(result: RunResult) -> dict[str, np.ndarray[Any, Any]]:
    return {c: result.trials[c].to_numpy() for c in TRIAL_COLUMNS}

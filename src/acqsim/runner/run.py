"""Runs: trials in shards, seeds, executors, manifests and resumption.

A run directory is a Parquet dataset: one shard per contiguous range of
trials (``shard-<first>-<stop>.parquet``) beside ``_manifest.json`` (the run's
description and each finished shard's SHA-256 and size), a lock file
``.acqsim.lock`` and, during a write, hidden ``.<name>.tmp`` files; Arrow,
pandas, DuckDB and Polars skip the names that start with ``_`` or ``.``, so
``pandas.read_parquet(run_dir)`` reads every event. Directories of earlier
versions (``manifest.json``) are still read and resumed.

Shard boundaries depend only on the trial count and the shard size, and every
trial's randomness is keyed by (seed, trial, ...), so a trial's result does
not depend on which worker ran it, in which shard, or with which other
trials. Shards are written atomically (:mod:`acqsim.atomic`); running again
into the same directory with the same manifest resumes, running only the
missing shards (a shard whose digest differs from the manifest runs again).

The package: this module (:func:`run`, the run directory, the manifest,
resuming), :mod:`acqsim.runner.shards` (trial ranges, one shard, per-trial
tables) and :mod:`acqsim.runner.executors` (in this process, worker
processes, Dask: identical results whichever runs the shards).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from acqsim.atomic import temp_path, write_text
from acqsim.engine.config import EngineConfig
from acqsim.errors import ParameterError
from acqsim.io.eventlog import LogError, file_digest, read_events, read_metadata
from acqsim.runner.executors import execute, in_process
from acqsim.runner.shards import (
    TRIAL_COLUMNS,
    shard_name,
    shard_ranges,
    summaries_from_events,
    typed_trials,
)
from acqsim.scenario import Scenario
from acqsim.version import __version__

__all__ = [
    "DEFAULT_SHARD",
    "LEGACY_MANIFEST",
    "LOCK",
    "MANIFEST",
    "RunResult",
    "manifest_path",
    "run",
]

MANIFEST = "_manifest.json"
LEGACY_MANIFEST = "manifest.json"  # run directories written before the dataset layout
LOCK = ".acqsim.lock"
DEFAULT_SHARD = 25


def manifest_path(run_dir: str | Path) -> Path | None:
    """The manifest of a run directory (``_manifest.json``, else ``manifest.json``), or None.

    Parameters
    ----------
    run_dir : str or Path
        A run directory.

    Returns
    -------
    Path or None
        The manifest file that exists, preferring the current name.
    """
    root = Path(run_dir)
    for name in (MANIFEST, LEGACY_MANIFEST):
        if (root / name).is_file():
            return root / name
    return None


@dataclass
class RunResult:
    """A finished run: per-trial table, configuration, timing.

    Attributes
    ----------
    trials : pandas.DataFrame
        One row a trial (:data:`TRIAL_COLUMNS`), in trial order.
    config : EngineConfig
        The engine configuration the trials ran with.
    out : Path or None
        The run directory.
    wall_s : float
        Wall-clock time of the call (s).
    shards_run, shards_reused : int
        Shards simulated now, and complete shards of an earlier call reused.
    cpu_s : float
        CPU seconds the shards run now took, all workers together.
    """

    trials: pd.DataFrame
    config: EngineConfig
    out: Path | None
    wall_s: float
    shards_run: int
    shards_reused: int
    cpu_s: float = math.nan  # CPU seconds the shards run here took (all workers)

    @property
    def p_snr(self) -> float:
        """Simulated P_SNR: link-fields in the FOU whose SNR test passed, over all of them."""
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


def _remove_shards(out: Path) -> None:
    for f in out.glob("shard-*.parquet*"):
        f.unlink()


def _prepare_dir(out: Path, manifest: dict[str, Any], overwrite: bool) -> dict[str, Any]:
    """Make ``out`` hold this run's manifest; returns the shard digests it already lists."""
    if out.exists() and not out.is_dir():
        raise ParameterError("out", "exists and is not a directory", out)
    out.mkdir(parents=True, exist_ok=True)
    path = manifest_path(out)
    digests: dict[str, Any] = {}
    if path is not None:
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = None
        same = isinstance(old, dict) and all(old.get(k) == manifest[k] for k in _COMPARED)
        if not same:
            if not overwrite:
                raise ParameterError(
                    "out",
                    "holds a different run (scenario, seed, trials, shard size or "
                    "sampling differ); use --overwrite to replace it",
                    out,
                )
            _remove_shards(out)
        elif overwrite:
            _remove_shards(out)
        elif isinstance(old, dict) and isinstance(old.get("shards"), dict):
            digests = dict(old["shards"])
    elif any(out.glob("shard-*.parquet")):
        if not overwrite:
            raise ParameterError("out", "holds shards but no manifest; use --overwrite", out)
        _remove_shards(out)
    # our own leftovers of an interrupted run (other *.tmp files are not ours)
    for name in (MANIFEST, LEGACY_MANIFEST):
        temp_path(out / name).unlink(missing_ok=True)
        (out / (name + ".tmp")).unlink(
            missing_ok=True
        )  # the temporary name before the dataset layout
    for tmp in [*out.glob(".shard-*.parquet.tmp"), *out.glob("shard-*.parquet.tmp")]:
        tmp.unlink()
    _write_manifest(out, manifest, digests)
    (out / LEGACY_MANIFEST).unlink(missing_ok=True)
    return digests


#: Shortest interval between two rewrites of the manifest during a run (s).
MANIFEST_INTERVAL_S = 1.0


def _write_manifest(out: Path, manifest: dict[str, Any], digests: dict[str, Any]) -> None:
    body = dict(manifest)
    body["shards"] = {k: digests[k] for k in sorted(digests)}
    write_text(out / MANIFEST, json.dumps(body, indent=2, sort_keys=True))


def _digest_entry(path: Path) -> dict[str, Any]:
    sha, size = file_digest(path)
    return {"sha256": sha, "bytes": size}


def _existing_shard(
    path: Path,
    seed: int,
    start: int,
    stop: int,
    fou: float,
    scenario_toml: str | None = None,
    sampling: str | None = None,
    digest: Any = None,
) -> pd.DataFrame | None:
    """The per-trial rows of a complete shard of this run, or None if it must be (re)run.

    A shard counts only if its metadata names the same seed, trial range,
    scenario and sampling mode as the run, and its SHA-256 and size are those
    the manifest lists for it (``digest``), where it lists them.
    """
    if not path.exists():
        return None
    if isinstance(digest, dict) and digest != _digest_entry(path):
        return None
    try:
        info = read_metadata(path)
        if (info.seed, info.trial_start, info.trial_stop) != (seed, start, stop):
            return None
        if scenario_toml is not None and info.scenario_toml != scenario_toml:
            return None
        if sampling is not None and info.parameters.get("sampling") != sampling:
            return None
        events = read_events(path)
    except LogError:
        return None
    return summaries_from_events(events, fou)


class _Progress:
    """A rich progress bar on standard error: trials done, trials/s, elapsed, ETA.

    Shown only on a terminal and unless ``quiet``. The rate counts the trials
    run by this call (shards reused from an earlier run are not work done now).
    """

    def __init__(self, total: int, done: int) -> None:
        self.t0 = time.perf_counter()
        self.done = done
        self.ran = 0
        self.bar = Progress(
            TextColumn("[bold]trials"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self.task = self.bar.add_task("trials", total=total, completed=done, rate="")
        self.bar.start()

    def advance(self, trials: int) -> None:
        self.done += trials
        self.ran += trials
        rate = self.ran / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.update(self.task, completed=self.done, rate=f"{rate:.1f}/s")

    def stop(self) -> None:
        self.bar.stop()


def _progress(total: int, done: int, quiet: bool) -> _Progress | None:
    if quiet or not sys.stderr.isatty():
        return None
    return _Progress(total, done)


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
    limit: int | None = None,
) -> RunResult:
    """Simulate ``trials`` trials of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    trials : int, optional
        Number of trials (default: the scenario's ``run.trials``).
    seed : int, optional
        Master seed (default: :meth:`Scenario.resolve_seed`: ``run.seed``, else 0).
    out : str or Path, optional
        Run directory for the Parquet shards and manifest (None: no files).
    workers : int or None
        Local worker processes (None: all cores; 1: in this process).
    sampling : str
        ``windowed`` (default) or ``full``.
    shard_size : int
        Trials per shard (fixes shard boundaries; results never depend on it).
    dask : str or distributed.Client, optional
        A Dask scheduler address or client to run the shards on.
    overwrite : bool
        Replace a different run in ``out``.
    quiet : bool
        No progress bar (it shows only on a terminal anyway).
    on_shard : callable, optional
        Called with (start, stop) after each shard finishes.
    limit : int, optional
        Run and return only the shards of trials [0, limit) of the ``trials``-trial
        run; the run directory still describes ``trials`` and a later call resumes.

    Returns
    -------
    RunResult
        The per-trial table, the engine configuration and timings.

    Raises
    ------
    ParameterError
        Naming ``trials``, ``seed``, ``shard_size``, ``out`` or ``dask``.
    """
    t_start = time.perf_counter()
    n = scenario.trials if trials is None else int(trials)
    if n < 1:
        raise ParameterError("trials", f"must be >= 1 (got {n})")
    seed = scenario.resolve_seed(seed)
    if seed < 0:
        raise ParameterError("seed", f"must be >= 0 (got {seed})")
    if shard_size < 1:
        raise ParameterError("shard_size", f"must be >= 1 (got {shard_size})")
    cfg = EngineConfig.from_scenario(scenario, sampling=sampling, seed=seed)
    out_path = Path(out) if out is not None else None
    ranges = shard_ranges(n, shard_size)
    with _dir_lock(out_path):
        done: dict[tuple[int, int], pd.DataFrame] = {}
        manifest = _manifest(scenario, seed, n, shard_size, sampling)
        digests: dict[str, Any] = {}
        if out_path is not None:
            listed = _prepare_dir(out_path, manifest, overwrite)
            for a, b in ranges:
                name = shard_name(a, b)
                rows = _existing_shard(
                    out_path / name,
                    seed,
                    a,
                    b,
                    cfg.scenario.fou,
                    scenario_toml=scenario.to_toml(),
                    sampling=sampling,
                    digest=listed.get(name),
                )
                if rows is not None:
                    done[(a, b)] = typed_trials(rows)
                    digests[name] = _digest_entry(out_path / name)
            if digests != listed:
                _write_manifest(out_path, manifest, digests)
        if limit is not None:  # a prefix of the run (acqsim.analysis.precision)
            ranges = [(a, b) for a, b in ranges if a < limit]
        todo = [r for r in ranges if r not in done]
        values = scenario.values
        out_str = None if out_path is None else str(out_path)
        prog = _progress(n, sum(b - a for a, b in done), quiet)
        # in this process the bar moves trial by trial, otherwise shard by shard
        local = in_process(todo, workers, dask)
        cpu_s = 0.0
        per_trial = prog.advance if prog is not None and local else None
        fresh: dict[tuple[int, int], list[dict[str, Any]]] = {}
        listed_now = dict(digests)  # what the manifest on disk lists
        last_write = time.monotonic()
        try:
            shards = execute(todo, values, cfg, out_str, workers, dask, per_trial)
            for (a, b), shard_rows, cpu in shards:
                fresh[(a, b)] = shard_rows
                cpu_s += cpu
                if out_path is not None:
                    digests[shard_name(a, b)] = _digest_entry(out_path / shard_name(a, b))
                    # at most once a second (and at the end): each write is an fsync'd
                    # rename of a growing file; a shard not yet listed is still
                    # recognised on resume by its metadata
                    if time.monotonic() - last_write >= MANIFEST_INTERVAL_S:
                        _write_manifest(out_path, manifest, digests)
                        listed_now, last_write = dict(digests), time.monotonic()
                if prog is not None and not local:
                    prog.advance(b - a)
                if on_shard is not None:
                    on_shard(a, b)
        finally:
            if out_path is not None and digests != listed_now:
                _write_manifest(out_path, manifest, digests)
            if prog is not None:
                prog.stop()
        parts = [done[r] for r in ranges if r in done]
        if fresh:  # one conversion for all new shards, not one a shard
            new_rows = [row for r in ranges if r in fresh for row in fresh[r]]
            parts.append(typed_trials(pd.DataFrame(new_rows, columns=list(TRIAL_COLUMNS))))
        table = pd.concat(parts, ignore_index=True)
        table = table.sort_values("trial").reset_index(drop=True)
        return RunResult(
            trials=table,
            config=cfg,
            out=out_path,
            wall_s=time.perf_counter() - t_start,
            shards_run=len(todo),
            shards_reused=len(ranges) - len(todo),
            cpu_s=cpu_s,
        )


@contextlib.contextmanager
def _dir_lock(out: Path | None) -> Iterator[None]:
    """Hold an exclusive lock on a run directory for the whole run.

    Two runs writing into one directory would race on its shards; the second
    one ends with a clear error instead.
    """
    if out is None:
        yield
        return
    if out.exists() and not out.is_dir():
        raise ParameterError("out", "exists and is not a directory", out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / LOCK, "a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError("out", "another acqsim run is writing into it", out) from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

"""The run: :func:`run` simulates a scenario's trials in shards, into a run directory or not.

The run directory, its manifest and resumption are :mod:`acqsim.runner.manifest`;
one shard is :mod:`acqsim.runner.shards`; who runs the shards (this process,
worker processes, Dask) is :mod:`acqsim.runner.executors`. The result does not
depend on any of them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import pandas as pd

from acqsim.engine.config import EngineConfig
from acqsim.errors import ParameterError
from acqsim.progress import ProgressBar
from acqsim.runner.executors import Shard, execute, in_process
from acqsim.runner.manifest import (
    ManifestWriter,
    dir_lock,
    remember_shard,
    reused_shards,
    run_manifest,
)
from acqsim.runner.shards import TRIAL_COLUMNS, shard_name, shard_ranges, typed_trials
from acqsim.scenario.model import Scenario

__all__ = ["DEFAULT_SHARD", "RunOptions", "RunResult", "run"]

DEFAULT_SHARD = 25


@dataclass(frozen=True)
class RunOptions:
    """The keyword options of :func:`run` after the scenario, trials, seed and directory.

    For callers that run one configuration several times
    (:func:`acqsim.analysis.precision.run_to_precision`, the CLI): ``run(...,
    **options.keywords())``. The fields are :func:`run`'s keywords, with its defaults.
    """

    workers: int | None = 1
    sampling: str = "windowed"
    shard_size: int = DEFAULT_SHARD
    dask: str | Any | None = None
    overwrite: bool = False
    quiet: bool = True
    on_wait: Callable[[], None] | None = None

    def keywords(self) -> dict[str, Any]:
        """The options as keyword arguments of :func:`run`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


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
    on_wait: Callable[[], None] | None = None,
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
    on_wait : callable, optional
        Called once in this process while local worker processes start and run the
        shards (not for a run in this process or on Dask): work the caller needs
        afterwards (``acqsim run`` imports its summary's quadrature there, which
        otherwise came after the last shard).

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
    n, seed = _checked(scenario, trials, seed, shard_size)
    cfg = EngineConfig.from_scenario(scenario, sampling=sampling, seed=seed)
    out_path = Path(out) if out is not None else None
    ranges = shard_ranges(n, shard_size)
    with dir_lock(out_path):
        done: dict[tuple[int, int], pd.DataFrame] = {}
        writer = None
        remember = None
        if out_path is not None:
            manifest = run_manifest(scenario, seed, n, shard_size, sampling)
            toml = scenario.to_toml()
            done, writer = reused_shards(
                out_path,
                manifest,
                ranges,
                scenario_toml=toml,
                fou=cfg.scenario.fou,
                overwrite=overwrite,
            )

            def remember(a: int, b: int, rows: list[dict[str, Any]], entry: Any) -> None:
                table = typed_trials(pd.DataFrame(rows, columns=list(TRIAL_COLUMNS)))
                path = out_path / shard_name(a, b)
                fou = cfg.scenario.fou
                remember_shard(path, seed, a, b, fou, toml, str(manifest["sampling"]), entry, table)

        if limit is not None:  # a prefix of the run (acqsim.analysis.precision)
            ranges = [(a, b) for a, b in ranges if a < limit]
        todo = [r for r in ranges if r not in done]
        bar = ProgressBar("trials", n, quiet=quiet, completed=sum(b - a for a, b in done))
        # in this process the bar moves trial by trial, otherwise shard by shard
        local = in_process(todo, workers, dask)
        per_trial = bar.advance if bar.active and local else None
        out_str = None if out_path is None else str(out_path)
        shards = execute(todo, scenario.values, cfg, out_str, workers, dask, per_trial, on_wait)
        fresh, cpu_s = _collect(shards, writer, bar, not local, on_shard, remember)
        return RunResult(
            trials=_trial_table(ranges, done, fresh),
            config=cfg,
            out=out_path,
            wall_s=time.perf_counter() - t_start,
            shards_run=len(todo),
            shards_reused=len(ranges) - len(todo),
            cpu_s=cpu_s,
        )


def _checked(
    scenario: Scenario, trials: int | None, seed: int | None, shard_size: int
) -> tuple[int, int]:
    """The run's trial count and master seed (defaults from ``scenario``), checked.

    Raises
    ------
    ParameterError
        Naming ``trials``, ``seed`` or ``shard_size``.
    """
    n = scenario.trials if trials is None else int(trials)
    if n < 1:
        raise ParameterError("trials", f"must be >= 1 (got {n})")
    master = scenario.resolve_seed(seed)
    if master < 0:
        raise ParameterError("seed", f"must be >= 0 (got {master})")
    if shard_size < 1:
        raise ParameterError("shard_size", f"must be >= 1 (got {shard_size})")
    return n, master


def _collect(
    shards: Iterator[Shard],
    writer: ManifestWriter | None,
    bar: ProgressBar,
    per_shard: bool,
    on_shard: Callable[[int, int], None] | None,
    remember: Callable[[int, int, list[dict[str, Any]], Any], None] | None = None,
) -> tuple[dict[tuple[int, int], list[dict[str, Any]]], float]:
    """Run ``shards`` (:func:`~acqsim.runner.executors.execute`): their per-trial rows by
    range, and the CPU seconds they took.

    Each finished shard goes into the manifest (``writer``), moves the bar
    (``per_shard``: else it moves trial by trial) and is reported to
    ``on_shard``; the manifest is brought up to date and the bar removed
    however the run ends. ``remember`` is given each shard's rows and manifest entry
    once the manifest lists it (:func:`~acqsim.runner.manifest.remember_shard`).
    """
    fresh: dict[tuple[int, int], list[dict[str, Any]]] = {}
    cpu_s = 0.0
    try:
        for (a, b), rows, cpu in shards:
            fresh[(a, b)] = rows
            cpu_s += cpu
            if writer is not None:
                writer.add(shard_name(a, b))
            if per_shard:
                bar.advance(b - a)
            if on_shard is not None:
                on_shard(a, b)
    finally:
        if writer is not None:
            writer.flush()
        bar.stop()
    if writer is not None and remember is not None:  # listed on disk now
        for (a, b), rows in fresh.items():
            remember(a, b, rows, writer.digests[shard_name(a, b)])
    return fresh, cpu_s


def _trial_table(
    ranges: list[tuple[int, int]],
    done: dict[tuple[int, int], pd.DataFrame],
    fresh: dict[tuple[int, int], list[dict[str, Any]]],
) -> pd.DataFrame:
    """The per-trial table of ``ranges``, from reused shards and shards run now, by trial."""
    parts = [done[r] for r in ranges if r in done]
    if fresh:  # one conversion for all new shards, not one a shard
        new_rows = [row for r in ranges if r in fresh for row in fresh[r]]
        parts.append(typed_trials(pd.DataFrame(new_rows, columns=list(TRIAL_COLUMNS))))
    table = pd.concat(parts, ignore_index=True)
    return table.sort_values("trial").reset_index(drop=True)

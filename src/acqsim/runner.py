"""Runs: trials in shards, seeds, executors, manifests and resumption.

A run directory holds ``manifest.json`` and one Parquet shard per contiguous
range of trials (``shard-<first>-<stop>.parquet``). Shard boundaries depend
only on the trial count and the shard size, and every trial's randomness is
keyed by (seed, trial, ...), so a trial's result does not depend on which
worker ran it, in which shard, or with which other trials. Shards are written
atomically (temporary name, then rename); running again into the same
directory with the same manifest resumes, running only the missing shards.

Executors: in this process (one worker), local worker processes
(:class:`concurrent.futures.ProcessPoolExecutor` on a ``forkserver`` context
that preloads this module, so a worker starts without re-importing NumPy and
SciPy), or a Dask cluster (a scheduler address or a ``distributed.Client``).
They run the same :func:`run_shard` on the same shard boundaries, so the
per-trial table and the shard files are identical whichever runs them.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import json
import math
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, cast

import numpy as np
import pandas as pd

from acqsim import __version__
from acqsim.engine import EngineConfig, TrialResult, simulate_trial
from acqsim.errors import InputError
from acqsim.eventlog import EventRecorder, LogError, read_events, read_metadata, write_shard
from acqsim.scenario import Scenario, scenario_from_dict

__all__ = ["RunResult", "run", "run_shard", "shard_ranges", "trial_table", "tune_allocator"]

MANIFEST = "manifest.json"
LOCK = ".acqsim.lock"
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

# one dtype per column, whether a shard was run now or re-read from its events
_TRIAL_DTYPES = {c: ("float64" if c in ("energy_J", "time_s") else "int64") for c in TRIAL_COLUMNS}


def _typed(table: pd.DataFrame) -> pd.DataFrame:
    return table.astype(_TRIAL_DTYPES)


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


# glibc mallopt parameters
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
_ALLOCATOR_TUNED = False


def tune_allocator() -> bool:
    """Keep the detector's piece-sized arrays in the heap between pieces (glibc only).

    A piece of a stretch allocates a dozen arrays of about 2 MB. Above
    glibc's mmap threshold each is a fresh mapping, returned on free, so
    every piece pays page faults for all its samples again (about a quarter
    of a trial's time, more with several processes faulting at once). Raising
    the mmap and trim thresholds keeps that memory for reuse; results are
    unchanged. Done once per process (in-process runs, pool and Dask
    workers); ``ACQSIM_MALLOC_TUNING=0`` turns it off. Returns whether the
    allocator is tuned.
    """
    global _ALLOCATOR_TUNED
    if _ALLOCATOR_TUNED:
        return True
    if os.environ.get("ACQSIM_MALLOC_TUNING", "1") == "0" or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = bool(
        mallopt(_M_MMAP_THRESHOLD, 32 << 20) == 1  # glibc's maximum on 64-bit
        and mallopt(_M_TRIM_THRESHOLD, 512 << 20) == 1
        and mallopt(_M_TOP_PAD, 16 << 20) == 1
    )
    _ALLOCATOR_TUNED = ok
    return ok


def run_shard(
    scenario_values: dict[str, Any],
    sampling: str,
    seed: int,
    start: int,
    stop: int,
    out_dir: str | None,
    progress: Callable[[int], None] | None = None,
    config: EngineConfig | None = None,
) -> list[dict[str, Any]]:
    """Simulate trials [start, stop) and write their shard (if ``out_dir``).

    Takes plain data (picklable) so it runs the same in-process, in a worker
    process or on a Dask worker. ``progress`` (in-process only) is called
    with 1 after every trial. ``config``, the engine configuration derived
    from these values (as :func:`run` has it), spares a fresh worker the
    derivation (the skip radius's bound costs about a second the first time
    in a process); it must match ``sampling`` and ``seed``.
    """
    tune_allocator()
    scenario = scenario_from_dict(scenario_values)
    if config is None:
        cfg = EngineConfig.from_scenario(scenario, sampling=sampling, seed=seed)
    elif (
        config.sampling != sampling
        or config.seed != seed
        or config.scenario.values != scenario.values
    ):
        raise ValueError("run_shard: config does not match the scenario, sampling and seed")
    else:
        cfg = config
    recorder = EventRecorder() if out_dir is not None else None
    rows = []
    for t in range(start, stop):
        rows.append(_summary(simulate_trial(cfg, t, recorder)))
        if progress is not None:
            progress(1)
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
    cpu_s: float = math.nan  # CPU seconds the shards run here took (all workers)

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
    # our own leftovers of an interrupted run (other *.tmp files are not ours)
    for tmp in [*out.glob("shard-*.parquet.tmp"), out / (MANIFEST + ".tmp")]:
        tmp.unlink(missing_ok=True)
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True))
    os.replace(tmp, path)


def _existing_shard(
    path: Path,
    seed: int,
    start: int,
    stop: int,
    fou: float,
    scenario_toml: str | None = None,
    sampling: str | None = None,
) -> pd.DataFrame | None:
    """The per-trial rows of a complete shard of this run, or None if it must be (re)run.

    A shard counts only if its metadata names the same seed, trial range,
    scenario and sampling mode as the run.
    """
    if not path.exists():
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


class _Progress:
    """A rich progress bar on standard error: trials done, trials/s, elapsed, ETA.

    Shown only on a terminal and unless ``quiet``. The rate counts the trials
    run by this call (shards reused from an earlier run are not work done now).
    """

    def __init__(self, total: int, done: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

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
    with _dir_lock(out_path):
        done: dict[tuple[int, int], pd.DataFrame] = {}
        if out_path is not None:
            manifest = _manifest(scenario, seed, n, shard_size, sampling)
            _prepare_dir(out_path, manifest, overwrite)
            for a, b in ranges:
                rows = _existing_shard(
                    out_path / shard_name(a, b),
                    seed,
                    a,
                    b,
                    cfg.fou,
                    scenario_toml=scenario.to_toml(),
                    sampling=sampling,
                )
                if rows is not None:
                    done[(a, b)] = _typed(rows)
        todo = [r for r in ranges if r not in done]
        values = scenario.values
        out_str = None if out_path is None else str(out_path)
        prog = _progress(n, sum(b - a for a, b in done), quiet)
        # in this process the bar moves trial by trial, otherwise shard by shard
        local = _in_process(todo, workers, dask)
        cpu_s = 0.0
        per_trial = prog.advance if prog is not None and local else None
        try:
            shards = _execute(todo, values, cfg, out_str, workers, dask, per_trial)
            for (a, b), shard_rows, cpu in shards:
                done[(a, b)] = _typed(pd.DataFrame(shard_rows, columns=list(TRIAL_COLUMNS)))
                cpu_s += cpu
                if prog is not None and not local:
                    prog.advance(b - a)
                if on_shard is not None:
                    on_shard(a, b)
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
        raise InputError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    import fcntl

    with open(out / LOCK, "a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"--out {out}: another acqsim run is writing into it") from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _worker_count(workers: int | None) -> int:
    return (os.cpu_count() or 1) if workers is None else max(1, int(workers))


def _in_process(todo: list[tuple[int, int]], workers: int | None, dask: object) -> bool:
    return dask is None and (_worker_count(workers) == 1 or len(todo) == 1)


Shard = tuple[tuple[int, int], list[dict[str, Any]], float]


def _timed_shard(
    values: dict[str, Any],
    start: int,
    stop: int,
    out: str | None,
    cfg: EngineConfig,
    progress: Callable[[int], None] | None = None,
) -> tuple[list[dict[str, Any]], float]:
    """:func:`run_shard` and the CPU time it took (of its thread: Dask workers have several)."""
    c0 = time.thread_time()
    rows = run_shard(values, cfg.sampling, cfg.seed, start, stop, out, progress, cfg)
    return rows, time.thread_time() - c0


def _execute(
    todo: list[tuple[int, int]],
    values: dict[str, Any],
    cfg: EngineConfig,
    out: str | None,
    workers: int | None,
    dask: str | Any | None,
    progress: Callable[[int], None] | None = None,
) -> Iterator[Shard]:
    """Run the shards; yields (range, rows, CPU s) as shards finish (in any order)."""
    if not todo:
        return
    if dask is not None:
        yield from _execute_dask(todo, values, cfg, out, dask)
        return
    if _in_process(todo, workers, dask):
        for a, b in todo:
            yield ((a, b), *_timed_shard(values, a, b, out, cfg, progress))
        return
    import multiprocessing as mp

    ctx = mp.get_context("forkserver")
    # workers fork from a server that has imported the runner (and NumPy, SciPy,
    # pandas, pyarrow) once; a no-op if this process's server already runs
    ctx.set_forkserver_preload([__name__])
    pool = ProcessPoolExecutor(
        max_workers=min(_worker_count(workers), len(todo)),
        mp_context=ctx,
        initializer=_watch_parent,
        initargs=(os.getpid(),),
    )
    try:
        futures: dict[Future[tuple[list[dict[str, Any]], float]], tuple[int, int]] = {
            pool.submit(_timed_shard, values, a, b, out, cfg): (a, b) for a, b in todo
        }
        for fut in as_completed(futures):
            yield (futures[fut], *fut.result())
    finally:
        # on an error or an interrupt, drop the shards not yet started
        pool.shutdown(wait=True, cancel_futures=True)


def _watch_parent(parent: int, period_s: float = 0.5) -> None:
    """In a pool worker: exit when the process that started the run is gone.

    A killed ``acqsim run`` (SIGKILL, the OOM killer) cannot shut its pool
    down; without this its workers would go on writing shards and then hang.
    """
    import threading

    spawner = os.getppid()  # the fork server, which ends with the run

    def watch() -> None:
        while True:
            time.sleep(period_s)
            if os.getppid() != spawner:
                os._exit(1)
            try:
                os.kill(parent, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # pragma: no cover - pid reused by another user
                os._exit(1)

    threading.Thread(target=watch, name="acqsim-parent-watch", daemon=True).start()


class _DaskFuture(Protocol):
    def result(self) -> Any: ...


class _DaskClient(Protocol):
    def submit(self, func: Callable[..., Any], *args: Any, **kwargs: Any) -> _DaskFuture: ...

    def close(self) -> Any: ...


def _execute_dask(
    todo: list[tuple[int, int]],
    values: dict[str, Any],
    cfg: EngineConfig,
    out: str | None,
    dask: str | Any,
) -> Iterator[Shard]:
    """Run the shards on a Dask cluster (``dask``: scheduler address or Client).

    With ``out`` set, every worker writes its shards into that directory, so
    it must be on a file system the workers share with this process.
    """
    try:
        import distributed
    except ImportError:
        raise InputError(
            "--dask: the dask extra is not installed (pip install 'acqsim[dask]')"
        ) from None
    # distributed is not fully typed: go through the protocols above
    client_cls: Callable[..., _DaskClient] = distributed.Client
    completed: Callable[[Iterable[_DaskFuture]], Iterator[_DaskFuture]] = distributed.as_completed
    own = isinstance(dask, str)
    if own:
        try:
            client = client_cls(dask, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--dask {dask}: cannot reach the scheduler ({exc})") from None
        except ValueError as exc:  # a malformed address
            raise InputError(f"--dask {dask}: not a scheduler address ({exc})") from None
    else:
        client = cast(_DaskClient, dask)
    tag = uuid.uuid4().hex[:12]  # task names unique to this run, shown on the dashboard
    futures: dict[_DaskFuture, tuple[int, int]] = {}
    try:
        for a, b in todo:
            key = f"acqsim-shard-{a}-{b}-{tag}"
            fut = client.submit(_timed_shard, values, a, b, out, cfg, key=key, pure=False)
            futures[fut] = (a, b)
        for fut in completed(list(futures)):
            rows, cpu = fut.result()
            yield futures[fut], rows, cpu
    finally:
        if own:
            client.close()


def per_trial_arrays(result: RunResult) -> dict[str, np.ndarray[Any, Any]]:
    return {c: result.trials[c].to_numpy() for c in TRIAL_COLUMNS}

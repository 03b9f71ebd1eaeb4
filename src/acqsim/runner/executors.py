"""Executors: the shards of a run in this process, in worker processes, or on Dask.

Local worker processes use :class:`concurrent.futures.ProcessPoolExecutor` on a
``forkserver`` context that preloads this module and the compiled kernels
(:data:`FORKSERVER_PRELOAD`), so a worker starts without re-importing NumPy and
SciPy or loading numba (:func:`worker_pool`); a Dask cluster is reached
through a scheduler address or a ``distributed.Client`` (:func:`dask_client`).
The design search (:mod:`acqsim.analysis.design.batches`) uses the same two. All run the same :func:`run_shard` on the
same shard boundaries, so the per-trial table and the shard files are
identical whichever runs them.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing as mp
import os
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any, Protocol, cast

from threadpoolctl import threadpool_limits

from acqsim.engine.config import EngineConfig
from acqsim.errors import ParameterError
from acqsim.runner.shards import run_shard

__all__ = [
    "FORKSERVER_PRELOAD",
    "DaskClient",
    "DaskFuture",
    "Shard",
    "dask_client",
    "dask_completed",
    "execute",
    "in_process",
    "kept_pool",
    "start_worker",
    "watch_parent",
    "worker_count",
    "worker_pool",
]


#: The module the pool's fork server imports (this one and the kernels, :mod:`acqsim.runner.preload`).
FORKSERVER_PRELOAD = "acqsim.runner.preload"


def worker_count(workers: int | None) -> int:
    return (os.cpu_count() or 1) if workers is None else max(1, int(workers))


def in_process(todo: list[tuple[int, int]], workers: int | None, dask: object) -> bool:
    return dask is None and (worker_count(workers) == 1 or len(todo) == 1)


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


def execute(
    todo: list[tuple[int, int]],
    values: dict[str, Any],
    cfg: EngineConfig,
    out: str | None,
    workers: int | None,
    dask: str | Any | None,
    progress: Callable[[int], None] | None = None,
    on_wait: Callable[[], None] | None = None,
) -> Iterator[Shard]:
    """Run the shards; yields (range, rows, CPU s) as shards finish (in any order).

    ``on_wait`` is called once in this process after the shards are submitted to a
    local worker pool, while its workers start and run (not in process, not on Dask).
    """
    if not todo:
        return
    # one shard of this run, by its trial range: the same function whoever runs it
    shard = functools.partial(_timed_shard, values, out=out, cfg=cfg)
    if dask is not None:
        yield from _execute_dask(todo, shard, dask)
        return
    if in_process(todo, workers, dask):
        for a, b in todo:
            yield ((a, b), *shard(a, b, progress=progress))
        return
    size = min(worker_count(workers), len(todo))
    kept = _KEPT.get("pool")
    with contextlib.nullcontext(kept) if kept is not None else worker_pool(size) as pool:
        futures: dict[Future[tuple[list[dict[str, Any]], float]], tuple[int, int]] = {
            pool.submit(shard, a, b): (a, b) for a, b in todo
        }
        if on_wait is not None:
            on_wait()
        for fut in as_completed(futures):
            yield (futures[fut], *fut.result())


# the pool of an active kept_pool block (one a process: the CLI runs one command)
_KEPT: dict[str, ProcessPoolExecutor] = {}


@contextlib.contextmanager
def kept_pool(workers: int | None) -> Iterator[None]:
    """One local worker pool for every :func:`execute` inside the block (the checks of a
    run to precision, each a run of a few shards: a pool each would start and stop
    its workers every check). Nothing is started for in-process or Dask runs, and a
    block inside another keeps the outer pool."""
    if _KEPT or worker_count(workers) == 1:
        yield
        return
    with worker_pool(worker_count(workers)) as pool:
        _KEPT["pool"] = pool
        try:
            yield
        finally:
            _KEPT.clear()


@contextlib.contextmanager
def worker_pool(size: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``size`` local worker processes, shut down when the block ends.

    The workers fork from a server that has imported this module (and NumPy,
    SciPy, pandas, pyarrow) and loaded the compiled kernels once
    (:data:`FORKSERVER_PRELOAD`; :mod:`acqsim.launcher` may have started it
    already) and start with :func:`start_worker`. On an error or an interrupt
    the tasks not yet started are dropped.
    """
    ctx = mp.get_context("forkserver")
    # a no-op if this process's server already runs
    ctx.set_forkserver_preload([FORKSERVER_PRELOAD])
    pool = ProcessPoolExecutor(
        max_workers=size,
        mp_context=ctx,
        initializer=start_worker,
        initargs=(os.getpid(),),
    )
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def start_worker(parent: int) -> None:
    """Initializer of a pool worker: BLAS on one thread, and :func:`watch_parent`.

    The run's parallelism is its worker processes; a BLAS library that also
    starts a thread per core (OpenBLAS does, for the jitter FIR's matrix
    products) would put twice as many threads as cores on the machine.
    """
    threadpool_limits(limits=1)
    watch_parent(parent)


def watch_parent(parent: int, period_s: float = 0.5) -> None:
    """In a pool worker: exit when the process that started the run is gone.

    A killed ``acqsim run`` (SIGKILL, the OOM killer) cannot shut its pool
    down; without this its workers would go on writing shards and then hang.
    """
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


class DaskFuture(Protocol):
    """What this package uses of a ``distributed`` future."""

    def result(self) -> Any:
        """The task's return value (raises its error)."""


class DaskClient(Protocol):
    """What this package uses of a ``distributed.Client``."""

    def submit(self, func: Callable[..., Any], *args: Any, **kwargs: Any) -> DaskFuture:
        """Run ``func(*args)`` on the cluster."""

    def close(self) -> Any:
        """Disconnect."""


@contextlib.contextmanager
def dask_client(dask: str | Any) -> Iterator[DaskClient]:
    """The Dask client of ``dask``: a scheduler address (connected here, closed at the
    end of the block) or a ``distributed.Client`` (used as it is, left open).

    Raises
    ------
    ParameterError
        Naming ``dask``: the dask extra is not installed, the scheduler cannot
        be reached, or the address is malformed.
    """
    try:
        import distributed  # an optional dependency: the dask extra
    except ImportError:
        raise ParameterError(
            "dask", "needs the dask extra, not installed (pip install 'acqsim[dask]')"
        ) from None
    if not isinstance(dask, str):
        yield cast(DaskClient, dask)
        return
    # distributed is not fully typed: go through the protocols above
    client_cls: Callable[..., DaskClient] = distributed.Client
    try:
        client = client_cls(dask, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ParameterError("dask", f"cannot reach the scheduler ({exc})", dask) from None
    except ValueError as exc:  # a malformed address
        raise ParameterError("dask", f"not a scheduler address ({exc})", dask) from None
    try:
        yield client
    finally:
        client.close()


def dask_completed(futures: Iterable[DaskFuture]) -> Iterator[DaskFuture]:
    """The Dask ``futures`` as they finish (in any order)."""
    import distributed

    completed: Callable[[Iterable[DaskFuture]], Iterator[DaskFuture]] = distributed.as_completed
    return completed(list(futures))


def _execute_dask(
    todo: list[tuple[int, int]],
    shard: Callable[[int, int], tuple[list[dict[str, Any]], float]],
    dask: str | Any,
) -> Iterator[Shard]:
    """Run ``shard(start, stop)`` of each range on a Dask cluster (``dask``: scheduler
    address or Client).

    With an output directory, every worker writes its shards into it, so it
    must be on a file system the workers share with this process.
    """
    with dask_client(dask) as client:
        tag = uuid.uuid4().hex[:12]  # task names unique to this run, shown on the dashboard
        futures: dict[DaskFuture, tuple[int, int]] = {}
        for a, b in todo:
            key = f"acqsim-shard-{a}-{b}-{tag}"
            fut = client.submit(shard, a, b, key=key, pure=False)
            futures[fut] = (a, b)
        for fut in dask_completed(futures):
            rows, cpu = fut.result()
            yield futures[fut], rows, cpu

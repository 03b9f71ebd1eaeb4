"""Executors and shards never change a result; the progress bar shows on a terminal only.

The runs use a small fast scenario (the Table-1 physics in a 0.3 mrad field
scanned at 100 urad/s with a 0.1 s window, so the dwell per window is as in
Table 1): 100 trials take about a second in one process.
"""

from __future__ import annotations

import io
import json
import os
import pty
import re
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow.parquet as pq
import pytest

from acqsim.cli import main
from acqsim.io.eventlog import read_events
from acqsim.runner.run import RunResult, run
from acqsim.scenario.model import Scenario, load_scenario
from paths import ROOT

TABLE1 = ROOT / "scenarios" / "geo_ground_medium.toml"
FAST = {
    "pointing.initial_error_std_mrad": 0.25,
    "scan.fou_mrad": 0.3,
    "scan.speed_urad_per_s": 100.0,
    "detector.snr_window_s": 0.1,
}
SEED = 314


def fast(mode: str = "scan-stare") -> Scenario:
    return load_scenario(TABLE1).with_overrides({**FAST, "mission.mode": mode})


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        processes=True,
        threads_per_worker=1,
        dashboard_address=None,
        silence_logs=40,
    ) as lc:
        yield lc


def shard_tables(out: Path) -> dict[str, Any]:
    """Every shard's Arrow table (with its metadata) by file name."""
    return {p.name: pq.read_table(p) for p in sorted(out.glob("shard-*.parquet"))}


def events(out: Path) -> pd.DataFrame:
    return read_events(sorted(out.glob("shard-*.parquet")))


def by_trial(res: RunResult) -> pd.DataFrame:
    return res.trials.sort_values("trial").reset_index(drop=True)


@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
def test_one_worker_two_workers_and_dask_agree_row_for_row(
    mode: str, cluster: Any, tmp_path: Path
) -> None:
    scenario = fast(mode)
    kw: dict[str, Any] = {"trials": 16, "seed": SEED, "shard_size": 4}
    one = run(scenario, out=tmp_path / "one", workers=1, **kw)
    two = run(scenario, out=tmp_path / "two", workers=2, **kw)
    on_dask = run(scenario, out=tmp_path / "dask", dask=cluster.scheduler_address, **kw)
    for res in (one, two, on_dask):
        assert res.shards_run == 4 and len(res.trials) == 16
        assert res.cpu_s > 0
    assert list(by_trial(one)["trial"]) == list(range(16))
    pd.testing.assert_frame_equal(by_trial(one), by_trial(two))
    pd.testing.assert_frame_equal(by_trial(one), by_trial(on_dask))
    # the event logs: the same shards, the same rows, the same metadata
    ref = shard_tables(tmp_path / "one")
    assert len(ref) == 4
    for other in ("two", "dask"):
        tables = shard_tables(tmp_path / other)
        assert tables.keys() == ref.keys()
        for name, table in ref.items():
            assert table.equals(tables[name], check_metadata=True), f"{other}/{name} differs"
    pd.testing.assert_frame_equal(events(tmp_path / "one"), events(tmp_path / "dask"))


def test_dask_client_object_gives_the_same_trials(cluster: Any) -> None:
    from distributed import Client

    scenario = fast()
    ref = run(scenario, trials=8, seed=SEED, shard_size=2)
    with Client(cluster) as client:  # type: ignore[no-untyped-call]
        res = run(scenario, trials=8, seed=SEED, shard_size=2, dask=client)
        assert client.status == "running"  # a client handed in is not closed
    pd.testing.assert_frame_equal(by_trial(ref), by_trial(res))


@pytest.mark.parametrize("shard_size", [10, 12])
def test_shard_boundaries_do_not_change_any_trial(shard_size: int, tmp_path: Path) -> None:
    """40 trials in one shard, and in four (equal, or three and a short last one)."""
    scenario = fast()
    whole = run(scenario, trials=40, seed=SEED, out=tmp_path / "whole", shard_size=40)
    split = run(scenario, trials=40, seed=SEED, out=tmp_path / "split", shard_size=shard_size)
    assert (whole.shards_run, split.shards_run) == (1, 4)
    assert len(list((tmp_path / "split").glob("shard-*.parquet"))) == 4
    pd.testing.assert_frame_equal(by_trial(whole), by_trial(split))
    pd.testing.assert_frame_equal(events(tmp_path / "whole"), events(tmp_path / "split"))


def test_resumed_run_reruns_only_the_missing_shard_with_the_same_result(tmp_path: Path) -> None:
    scenario = fast()
    first = run(scenario, trials=12, seed=SEED, out=tmp_path, shard_size=4)
    victim = sorted(tmp_path.glob("shard-*.parquet"))[1]
    before = pq.read_table(victim)
    victim.unlink()
    again = run(scenario, trials=12, seed=SEED, out=tmp_path, shard_size=4, workers=2)
    assert (again.shards_run, again.shards_reused) == (1, 2)
    pd.testing.assert_frame_equal(by_trial(first), by_trial(again))
    assert pq.read_table(victim).equals(before, check_metadata=True)


def test_on_wait_runs_once_here_while_the_workers_run(tmp_path: Path) -> None:
    """With worker processes the caller's ``on_wait`` runs once in this process, before
    the first shard is collected; a run in this process has no wait and never calls it."""
    scenario = fast()
    calls: list[tuple[int, int]] = []  # (pid, shards collected so far)
    done: list[tuple[int, int]] = []

    def wait() -> None:
        calls.append((os.getpid(), len(done)))

    kw: dict[str, Any] = {"trials": 8, "seed": SEED, "shard_size": 2, "on_wait": wait}
    run(scenario, out=tmp_path / "two", workers=2, on_shard=lambda a, b: done.append((a, b)), **kw)
    assert calls == [(os.getpid(), 0)] and len(done) == 4
    run(scenario, out=tmp_path / "one", workers=1, **kw)
    assert len(calls) == 1


def _cli_args(out: Path, trials: int, *extra: str) -> list[str]:
    sets = [a for k, v in FAST.items() for a in ("--set", f"{k}={v}")]
    return [
        "run",
        str(TABLE1),
        *sets,
        "--trials",
        str(trials),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        *extra,
    ]


def test_cli_workers_and_dask_print_the_same_summary(
    cluster: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    summaries = []
    for name, extra in (
        ("w1", ["--workers", "1"]),
        ("w2", ["--workers", "2"]),
        ("dask", ["--dask", cluster.scheduler_address]),
    ):
        code = main(_cli_args(tmp_path / name, 8, "--shard-size", "2", "--json", *extra))
        assert code == 0
        summary = json.loads(capsys.readouterr().out)
        for volatile in ("wall_s", "trials_per_s", "out"):
            summary.pop(volatile)
        summaries.append(summary)
    assert summaries[0]["trials"] == 8
    assert summaries[0] == summaries[1] == summaries[2]


def test_cli_unreachable_scheduler_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(_cli_args(tmp_path / "x", 2, "--dask", "not-an-address", "--quiet"))
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: --dask not-an-address:") and err.count("\n") == 1


# -- progress bar --------------------------------------------------------------------


def _run_on_pty(args: list[str], stdout_elsewhere: bool = False) -> tuple[int, str]:
    """Run the CLI with standard error (and output) on a pseudo-terminal."""
    master, slave = pty.openpty()
    env = {**os.environ, "TERM": "xterm", "COLUMNS": "120", "LINES": "40"}
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "acqsim.cli", *args],
        stdin=slave,
        stdout=subprocess.DEVNULL if stdout_elsewhere else slave,
        stderr=slave,
        env=env,
        cwd=ROOT,
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 1 << 16)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=120), b"".join(chunks).decode("utf-8", "replace")


def _run_here_on_pty(
    args: list[str], monkeypatch: pytest.MonkeyPatch, stdout_elsewhere: bool = False
) -> tuple[int, str]:
    """:func:`acqsim.cli.main` in this process with standard error (and output) on a
    pseudo-terminal: what :func:`_run_on_pty` shows, without an interpreter's start-up."""
    master, slave = pty.openpty()
    for key, value in (("TERM", "xterm"), ("COLUMNS", "120"), ("LINES", "40")):
        monkeypatch.setenv(key, value)
    monkeypatch.delenv("NO_COLOR", raising=False)
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 1 << 16)
            except OSError:  # the terminal closed
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    with open(slave, "w", encoding="utf-8", closefd=True) as term:
        monkeypatch.setattr(sys, "stderr", term)
        monkeypatch.setattr(sys, "stdout", io.StringIO() if stdout_elsewhere else term)
        code = main(args)
        term.flush()
        monkeypatch.undo()
    reader.join(timeout=30)
    os.close(master)
    return code, b"".join(chunks).decode("utf-8", "replace")


def _counts(text: str, total: int) -> set[int]:
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)
    return {int(m) for m in re.findall(rf"\b(\d+)/{total}\b", plain)}


def test_progress_bar_on_a_terminal_moves_trial_by_trial(tmp_path: Path) -> None:
    trials = 60
    code, text = _run_on_pty(_cli_args(tmp_path / "p", trials, "--shard-size", str(trials)))
    assert code == 0
    assert "trials" in text and "eta" in text and re.search(r"\d+\.\d/s", text)
    seen = _counts(text, trials)
    # one shard: a bar moving shard by shard would show only 0 and 60
    assert any(0 < k < trials for k in seen), seen


def test_progress_bar_with_output_redirected_still_goes_to_the_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """In this process (the terminal test above runs a fresh interpreter)."""
    args = _cli_args(tmp_path / "p", 8, "--json")
    code, text = _run_here_on_pty(args, monkeypatch, stdout_elsewhere=True)
    assert code == 0
    assert "eta" not in text  # --json implies quiet
    code, text = _run_here_on_pty(_cli_args(tmp_path / "q", 20), monkeypatch, True)
    assert code == 0
    assert "eta" in text  # the bar is on standard error, the table went to the pipe


def test_no_progress_bar_with_quiet_or_off_a_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """In this process (the terminal test above runs a fresh interpreter); off a terminal:
    standard error captured, as in a pipe."""
    code, text = _run_here_on_pty(_cli_args(tmp_path / "a", 8, "--quiet"), monkeypatch)
    assert code == 0 and "eta" not in text and "\x1b[?25l" not in text
    capsys.readouterr()
    assert main(_cli_args(tmp_path / "b", 8)) == 0
    err = capsys.readouterr().err
    assert "eta" not in err and "\x1b[" not in err


_BLAS_THREADS = """
import os
from threadpoolctl import threadpool_info
from acqsim.runner.executors import start_worker
start_worker(os.getppid())
print(max(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"))
"""


def test_a_worker_runs_blas_on_one_thread() -> None:
    """The pool initializer caps BLAS at one thread: the run's parallelism is its workers.

    Without it OpenBLAS starts a thread per core in every worker (the jitter
    FIR is a matrix product), twice as many threads as cores with 2 workers.
    """
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    proc = subprocess.run(
        [sys.executable, "-c", _BLAS_THREADS], capture_output=True, text=True, env=env, check=True
    )
    assert proc.stdout.split()[-1] == "1"

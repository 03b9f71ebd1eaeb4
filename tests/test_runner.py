"""The runner's pieces: shard ranges, one shard, the progress bar, overwriting, executors."""

from __future__ import annotations

import inspect
import os
import shutil
import sys
from pathlib import Path

import pytest

from acqsim.atomic import temp_path
from acqsim.engine.config import EngineConfig
from acqsim.errors import InputError
from acqsim.io.eventlog import read_events
from acqsim.progress import ProgressBar
from acqsim.runner import shards as runner_shards
from acqsim.runner.manifest import MANIFEST
from acqsim.runner.run import RunOptions, run
from acqsim.runner.shards import (
    TRIAL_COLUMNS,
    run_shard,
    shard_name,
    shard_ranges,
    trial_table,
    tune_allocator,
)
from reliability_helpers import fast_scenario


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runner") / "run"
    run(fast_scenario(), trials=3, seed=2, out=out, shard_size=2)
    return out


def test_runner_small_pieces(small_run: Path) -> None:
    with pytest.raises(ValueError, match=">= 1"):
        shard_ranges(0, 5)
    assert shard_ranges(5, 2) == [(0, 2), (2, 4), (4, 5)]
    assert list(trial_table(read_events([])).columns) == list(TRIAL_COLUMNS)
    result = run(fast_scenario(), trials=3, seed=2, out=small_run, shard_size=2)
    assert list(result.trials.columns) == list(TRIAL_COLUMNS) and len(result.trials) == 3
    assert result.p_snr == pytest.approx(
        result.trials["fov_snr_ok"].sum() / result.trials["fov_fields"].sum()
    )


def test_run_shard_configuration(tmp_path: Path) -> None:
    sc = fast_scenario()
    rows = run_shard(sc.values, "windowed", 3, 0, 1, None)
    assert [r["trial"] for r in rows] == [0]
    cfg = EngineConfig.from_scenario(sc, sampling="windowed", seed=4)
    with pytest.raises(ValueError, match="does not match"):
        run_shard(sc.values, "windowed", 3, 0, 1, None, config=cfg)
    ticks: list[int] = []
    again = run_shard(sc.values, "windowed", 4, 0, 2, str(tmp_path), ticks.append, cfg)
    assert ticks == [1, 1] and len(again) == 2
    assert (tmp_path / shard_name(0, 2)).is_file()


def test_progress_bar_on_a_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    seen: list[tuple[int, int]] = []
    result = run(
        fast_scenario(), trials=3, seed=1, out=tmp_path / "o", shard_size=2, quiet=False,
        on_shard=lambda a, b: seen.append((a, b)),
    )  # fmt: skip
    assert seen == [(0, 2), (2, 3)] and len(result.trials) == 3
    capsys.readouterr()


def test_overwrite_of_shards_without_manifest(small_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    shutil.copytree(small_run, out)
    (out / MANIFEST).unlink()
    temp_path(out / shard_name(0, 2)).write_bytes(b"x")
    result = run(fast_scenario(), trials=3, seed=2, out=out, shard_size=2, overwrite=True)
    assert result.shards_run == 2
    assert not list(out.glob("*.tmp"))


def test_allocator_tuning_can_be_turned_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runner_shards, "_ALLOCATOR_TUNED", False)
    monkeypatch.setenv("ACQSIM_MALLOC_TUNING", "0")
    assert tune_allocator() is False


def test_dask_missing_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    with pytest.raises(InputError, match=r"^dask needs the dask extra, not installed"):
        run(fast_scenario(), trials=1, seed=1, out=None, dask="tcp://127.0.0.1:1")


def test_library_errors_name_the_parameter(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"^trials must be >= 1 \(got 0\)$"):
        run(fast_scenario(), trials=0)
    with pytest.raises(InputError, match=r"^shard_size must be >= 1"):
        run(fast_scenario(), trials=1, shard_size=0)
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match=r"^out .*/f: exists and is not a directory$"):
        run(fast_scenario(), trials=1, out=tmp_path / "f")


def test_progress_bar_only_on_a_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    quiet = ProgressBar("trials", 10, quiet=True, completed=2)
    quiet.advance(3)  # does nothing visible, counts all the same
    quiet.stop()
    assert not quiet.active and quiet.done == 5
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    bar = ProgressBar("trials", 10, quiet=False, completed=2)
    assert bar.active
    bar.advance(3)
    assert bar.done == 5 and bar.ran == 3
    bar.update(7, "round 1/3")
    assert bar.done == 7
    bar.stop()
    capsys.readouterr()


def test_run_options_are_runs_keywords() -> None:
    """RunOptions mirrors run's keyword options, with the same defaults."""
    params = inspect.signature(run).parameters
    for name, value in RunOptions().keywords().items():
        assert params[name].kind is inspect.Parameter.KEYWORD_ONLY
        assert params[name].default == value, name


def test_kept_pool_serves_every_run_inside_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Inside ``kept_pool`` the runs of a growing prefix (a run to precision's checks)
    share one worker pool, started once, and give the trials a pool each gives."""
    from acqsim.runner import executors

    started: list[int] = []
    real = executors.worker_pool

    def counting(size: int):  # type: ignore[no-untyped-def]
        started.append(size)
        return real(size)

    monkeypatch.setattr(executors, "worker_pool", counting)
    sc = fast_scenario()
    kw = {"trials": 100, "seed": 3, "workers": 2, "shard_size": 10}
    with executors.kept_pool(2):
        for n in (40, 70):
            kept = run(sc, out=tmp_path / "k", limit=n, overwrite=n == 40, **kw)
    assert started == [2]
    fresh = run(sc, limit=70, **kw)
    assert len(started) == 2  # outside the block: a pool of its own
    cols = ["trial", "energy_J", "time_s", "fields"]
    assert (
        kept.trials[cols]
        .sort_values("trial")
        .reset_index(drop=True)
        .equals(fresh.trials[cols].sort_values("trial").reset_index(drop=True))
    )


def test_a_shard_written_in_this_process_is_reused_unread(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run resumed in the process that wrote its shards (a run to precision's next
    check) takes them as the workers returned them, without reading them back, and
    gets the table a resume that reads them gets; a shard changed on disk since is
    read anew."""
    from acqsim.runner import manifest

    sc = fast_scenario()
    kw = {"trials": 60, "seed": 5, "shard_size": 10, "workers": 1}
    out = tmp_path / "r"
    run(sc, out=out, limit=30, overwrite=True, **kw)
    read: list[Path] = []
    real = manifest.existing_shard

    def counting(path: Path, *args, **kwargs):  # type: ignore[no-untyped-def]
        if path.exists():
            read.append(path)
        return real(path, *args, **kwargs)

    monkeypatch.setattr(manifest, "existing_shard", counting)
    again = run(sc, out=out, limit=60, **kw)
    assert read == []  # the three shards of the first call: not read back
    first = sorted(out.glob("*.parquet"))[0]
    st = first.stat()
    os.utime(first, ns=(st.st_atime_ns, st.st_mtime_ns + 1000))  # touched: verified anew
    run(sc, out=out, limit=60, **kw)
    assert read == [first]
    read.clear()
    manifest._REUSED.clear()  # as a new process would: every shard read from disk
    cold = run(sc, out=out, limit=60, **kw)
    assert len(read) == 6
    assert again.trials.equals(cold.trials)

"""Run and sweep directories are standard Parquet datasets.

pandas, pyarrow, DuckDB and Polars read every event of a run directory as
is (the manifest, lock and temporary files start with ``_`` or ``.``); a
sweep directory reads as one dataset with the grid point as a column
(hive-style ``point=K/`` folders).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pyarrow.dataset as ds
import pytest

from acqsim.analysis import reading, sweeps
from acqsim.atomic import temp_path
from acqsim.cli import main
from acqsim.runner.manifest import LOCK, MANIFEST
from acqsim.runner.run import run
from acqsim.runner.shards import shard_name
from reliability_helpers import event_table, fast_scenario

TRIALS, SHARD, SEED = 5, 2, 3


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dataset") / "run"
    run(fast_scenario(), trials=TRIALS, seed=SEED, out=out, shard_size=SHARD)
    # what a run in progress also holds: the lock and a half-written shard
    assert (out / LOCK).exists()
    temp_path(out / shard_name(90, 92)).write_bytes(b"PAR1 half a shard")
    return out


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dataset") / "sweep"
    grid = [("scan.fou_mrad", [0.3, 0.35])]
    sweeps.sweep(fast_scenario(), grid, trials=2, out=out, seed=SEED)
    return out


def _sorted(df: pd.DataFrame) -> pd.DataFrame:
    cols = ["trial", "t_s", "terminal", "event"]
    return df.sort_values(cols, kind="stable").reset_index(drop=True)


def test_run_directory_layout(run_dir: Path) -> None:
    names = sorted(p.name for p in run_dir.iterdir())
    assert MANIFEST == "_manifest.json" and MANIFEST in names
    data = [n for n in names if not n.startswith(("_", "."))]
    assert data == [shard_name(0, 2), shard_name(2, 4), shard_name(4, 5)]


def test_pandas_reads_every_event_of_a_run(run_dir: Path) -> None:
    want = event_table(run_dir).drop(columns="seq")
    got = pd.read_parquet(run_dir)
    assert len(got) == len(want) and sorted(got["trial"].unique()) == list(range(TRIALS))
    pd.testing.assert_frame_equal(_sorted(got), _sorted(want), check_dtype=False)


def test_pyarrow_dataset_reads_every_event_of_a_run(run_dir: Path) -> None:
    table = ds.dataset(run_dir).to_table()
    assert table.num_rows == len(event_table(run_dir))
    assert len(ds.dataset(run_dir).files) == 3


def test_pandas_reads_a_sweep_with_the_point_as_a_column(sweep_dir: Path) -> None:
    desc = json.loads((sweep_dir / reading.SWEEP_FILE).read_text())
    df = pd.read_parquet(sweep_dir)
    points = sorted(int(p) for p in df["point"].unique())
    assert points == [p["index"] for p in desc["points"]] == [0, 1]
    for p in desc["points"]:
        want = event_table(sweep_dir / p["dir"])
        part = df[df["point"].astype(int) == p["index"]]
        assert len(part) == len(want)
        assert part["energy_J"].sum() == pytest.approx(want["energy_J"].sum(), rel=1e-12)
    table = ds.dataset(sweep_dir, partitioning="hive").to_table()
    assert table.num_rows == len(df) and "point" in table.column_names


def test_duckdb_reads_a_run_and_a_sweep(run_dir: Path, sweep_dir: Path) -> None:
    duckdb = pytest.importorskip("duckdb")
    n = duckdb.sql(f"select count(*) from read_parquet('{run_dir}/*.parquet')").fetchall()
    assert n == [(len(event_table(run_dir)),)]
    rows = duckdb.sql(
        f"select point, count(distinct trial) from read_parquet('{sweep_dir}/*/*.parquet', "
        "hive_partitioning = true) group by point order by point"
    ).fetchall()
    assert [(int(p), k) for p, k in rows] == [(0, 2), (1, 2)]


def test_polars_reads_a_run(run_dir: Path) -> None:
    pl = pytest.importorskip("polars")
    df = pl.scan_parquet(f"{run_dir}/*.parquet").collect()
    assert df.height == len(event_table(run_dir))


def test_sweep_stays_a_dataset_after_analyze(
    sweep_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    n = len(pd.read_parquet(sweep_dir))
    assert main(["analyze", str(sweep_dir)]) == 0
    assert f"wrote {sweep_dir / '_analysis' / 'analysis.csv'}" in capsys.readouterr().out
    assert len(pd.read_parquet(sweep_dir)) == n

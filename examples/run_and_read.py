"""Simulate a scenario, then read the run directory back with pandas and with DuckDB.

``python examples/run_and_read.py --out runs/example --trials 40``. Prints the
simulated mean energy from the run's own table, from the events read with pandas and
from the same events queried with DuckDB (the three must agree), and the count of each
event kind.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import duckdb
import pandas as pd

import acqsim

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "geo_ground_medium.toml"))
    parser.add_argument("--out", default="runs/example")
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    sc = acqsim.load_scenario(args.scenario)
    res = acqsim.run(sc, trials=args.trials, seed=args.seed, out=args.out, overwrite=True)
    print(f"trials: {len(res.trials)}")
    print(f"mean_energy_J_run: {res.trials['energy_J'].mean():.10g}")
    events = pd.read_parquet(args.out)  # every shard of the run directory
    acquired = events[events["event"] == "acquired"]
    last = events.groupby("trial")["energy_J"].max()  # cumulative energy at the last event
    print(f"mean_energy_J_pandas: {last.mean():.10g}")
    print(f"acquired_trials_pandas: {acquired['trial'].nunique()}")
    con = duckdb.connect()
    (mean_db,) = con.execute(
        "SELECT avg(e) FROM (SELECT trial, max(energy_J) AS e "
        f"FROM read_parquet('{Path(args.out) / '*.parquet'}') GROUP BY trial)"
    ).fetchone()
    print(f"mean_energy_J_duckdb: {mean_db:.10g}")
    for kind, n in events["event"].value_counts().sort_index().items():
        print(f"events_{kind}: {n}")


if __name__ == "__main__":
    main()

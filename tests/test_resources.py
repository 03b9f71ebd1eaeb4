"""Bounded resources: a run's memory does not grow with the number of trials.

The runner writes a shard as soon as its trials are done and keeps only the
per-trial summary rows (nine numbers a trial), so the peak is set by one
shard's events and one detector piece. Measured on the Table-1 scenario
(``geo_ground_medium.toml``, one worker, shards of 25, tracemalloc):

=======  ==============  ==========
trials   traced peak     peak RSS
=======  ==============  ==========
25       18.02 MB        329 MB
100      18.12 MB        329 MB
400      18.39 MB        329 MB
1600     19.13 MB        329 MB
=======  ==============  ==========

about 0.7 kB a trial (the summary rows), so 10^5 trials would add about
70 MB to a peak RSS of about 330 MB (the interpreter, NumPy, SciPy, pandas,
pyarrow). A shard's buffered events cost about 4 kB a trial of the shard
(400-trial shards: 19.8 MB).
"""

from __future__ import annotations

import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from acqsim.runner.run import run
from acqsim.scenario.model import load_scenario
from reliability_helpers import MEDIUM


def _traced_peak(trials: int, out: Path, shard: int = 10) -> int:
    sc = load_scenario(MEDIUM)
    run(sc, trials=1, seed=1, out=None)  # configuration caches and imports warm
    tracemalloc.start()
    try:
        result = run(sc, trials=trials, seed=1, out=out, shard_size=shard)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(result.trials) == trials
    return peak


def test_peak_memory_stays_flat_as_trials_grow(tmp_path: Path) -> None:
    small = _traced_peak(10, tmp_path / "small")
    large = _traced_peak(70, tmp_path / "large")
    per_trial = (large - small) / 60
    print(f"traced peak: 10 trials {small / 1e6:.2f} MB, 70 trials {large / 1e6:.2f} MB, "
          f"{per_trial:.0f} B a trial")  # fmt: skip
    assert per_trial < 5_000  # measured: about 700 B (the per-trial rows)
    assert large < 64e6  # one shard's events and one detector piece


_RSS = """
import resource, sys, time
from acqsim.runner.run import run
from acqsim.scenario.model import load_scenario
sc = load_scenario(sys.argv[1])
t = time.perf_counter()
r = run(sc, trials=int(sys.argv[2]), seed=1, out=sys.argv[3], shard_size=25)
print(len(r.trials), time.perf_counter() - t,
      resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


@pytest.mark.slow
def test_table1_run_rss(tmp_path: Path) -> None:
    """Peak RSS of a real Table-1 run of a few hundred trials (a fresh interpreter each)."""
    rows = []
    for trials in (50, 400):
        proc = subprocess.run(
            [sys.executable, "-c", _RSS, str(MEDIUM), str(trials), str(tmp_path / f"r{trials}")],
            capture_output=True,
            text=True,
            check=True,
        )
        n, wall, rss = proc.stdout.split()
        rows.append((int(n), float(wall), int(rss)))
    print("trials, wall s, peak RSS MB:", [(n, round(w, 1), r // 2**20) for n, w, r in rows])
    (_, _, rss50), (_, _, rss400) = rows
    assert rss400 < 1 << 30
    assert rss400 - rss50 < 64 << 20


_CLI_RSS = """
import resource, runpy, sys
sys.argv = ["acqsim", *sys.argv[1:]]
try:
    runpy.run_module("acqsim.cli", run_name="__main__")
except SystemExit as exc:
    code = exc.code
else:
    code = 0
ru = resource.getrusage
peak = max(ru(resource.RUSAGE_SELF).ru_maxrss, ru(resource.RUSAGE_CHILDREN).ru_maxrss)
print("PEAK_RSS", peak * 1024, code, file=sys.stderr)
"""


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_low_frequency_jitter_run_within_500_MB(tmp_path: Path, workers: str) -> None:
    """``acqsim run`` Table 1 with a 0.01 Hz jitter band, 20 trials: peak RSS <= 500 MB.

    Before the multi-rate generator this grew past 24 GB (the polyphase design of
    8 million taps and its response). The peak is that of the largest process
    (the CLI or one worker). Measured on the 2-core machine: 345 MiB with 1 worker
    and with 2 (the CLI process: imports about 280 MiB; the skip-radius MGF table,
    once 190 MB at once, is now built in 4 MB blocks); about 7 s wall each.
    """
    proc = subprocess.run(
        [sys.executable, "-c", _CLI_RSS, "run", str(MEDIUM), "--set", "vibration.bandwidth_Hz=0.01",
         "--trials", "20", "--workers", workers, "--out", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        timeout=1200,
    )  # fmt: skip
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith("PEAK_RSS")][-1]
    _, rss, code = line.split()
    print(f"workers {workers}: peak RSS {int(rss) / 2**20:.0f} MiB")
    assert code == "0", proc.stderr[-2000:]
    assert int(rss) <= 500 * 2**20

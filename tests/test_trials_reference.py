"""Per-trial results stay bit-identical to commit 450e9d5 for the same scenario and seed.

``tests/data/trials_450e9d5.csv`` was written by ``tests/data/make_trials_reference.py``
run at commit 450e9d5 (before the layout change): 40 trials each of Table 1 medium
scan-stare (seed 11), medium dual-scan (seed 12) and weak scan-stare (seed 13).
Energies and times are compared through their exact hexadecimal representation;
refactoring and faster kernels must not move a single bit of a trial's outcome.
(The count of evaluated samples is not compared: a tighter skip rule evaluates fewer.)
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

import acqsim
from paths import ROOT

DATA = Path(__file__).parent / "data" / "trials_450e9d5.csv"
REFERENCE = pd.read_csv(DATA)
CASES = sorted({(r.scenario, r.mode, int(r.seed)) for r in REFERENCE.itertuples()})
EXACT = ["trial", "fields", "resets", "winner", "fov_fields", "fov_snr_ok"]


@pytest.mark.parametrize(("name", "mode", "seed"), CASES)
def test_trials_bit_identical_to_reference(name: str, mode: str, seed: int) -> None:
    ref = REFERENCE[(REFERENCE.scenario == name) & (REFERENCE["mode"] == mode)].reset_index(
        drop=True
    )
    sc = acqsim.load_scenario(ROOT / "scenarios" / f"{name}.toml", {"mission.mode": mode})
    got = acqsim.run(sc, trials=len(ref), seed=seed, out=None, quiet=True, workers=1).trials
    got = got.reset_index(drop=True)
    assert [float(x).hex() for x in got.energy_J] == list(ref.energy_hex)
    assert [float(x).hex() for x in got.time_s] == list(ref.time_hex)
    for col in EXACT:
        assert got[col].astype("int64").tolist() == ref[col].astype("int64").tolist(), col

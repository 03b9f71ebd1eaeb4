"""The simulated optimum (acqsim.analysis.design.optimize, ``acqsim optimize --simulate``).

* Common random numbers: trial k of every candidate sees the same pointing
  and field-of-view draws (read back from the event logs).
* Sharp-threshold limit (no jitter, no scintillation, a 5-sample window,
  kappa = 40 d), on the controlled estimates (the plain ones are kept and
  wider): the closed form is exact there (tests/test_sim_vs_theory.py
  checks it within 3 SEM + 0.5 %), so the simulated optimum's validated
  energy must lie within its own 95 % interval plus 1 % of the analytic
  optimum's E_M, and its parameters in the flat region that interval allows:
  E_M at the simulated optimum at most E_M(analytic) + half-width + 1 %.
  Fixed seed; the interval comparison would fail a correct search with
  probability about 5 % for a fresh seed (less: the 1 % adds margin).
  ``-m slow`` runs it with about six times the budget.
* Resumption, a refused directory, the CRN-adjusted means on synthetic
  data, the figure, CLI errors; (slow) the same answer in this process, in
  worker processes and on Dask.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from acqsim.analysis.design.batches import Executor
from acqsim.analysis.design.figure import optimize_figure
from acqsim.analysis.design.optimize import DesignSettings, optimize_simulated
from acqsim.analysis.design.space import Candidate, batch_seed, design_space
from acqsim.analysis.design.stats import adjusted_means
from acqsim.cli import main
from acqsim.errors import InputError, ParameterError
from acqsim.io.eventlog import read_events
from acqsim.runner.run import run
from acqsim.scenario.model import load_scenario
from acqsim.theory import model_point
from paths import MEDIUM

SHARP = {
    "vibration.std_urad": 0.0,
    "turbulence.rytov_variance": 0.0,
    "detector.snr_window_s": 0.0005,
}


def closed_form(sc_overrides: dict[str, float], **params: float) -> float:
    sc = load_scenario(MEDIUM, {**SHARP, **sc_overrides, **params})
    pt = model_point(sc)
    return pt.stare_energy_J if sc.mode == "scan-stare" else pt.dual_energy_J


def test_common_random_numbers_across_candidates(tmp_path: Path) -> None:
    """Two designs, one seed: every trial's fields start from the same pointing error."""
    seed = batch_seed(3, "sel", 0)
    logs = []
    for i, ov in enumerate(
        ({"scan.spiral_pitch_urad": 25.0, "scan.fou_mrad": 1.1}, {"scan.spiral_pitch_urad": 31.0})
    ):
        sc = load_scenario(MEDIUM, {**SHARP, **ov})
        run(sc, trials=6, seed=seed, out=tmp_path / f"c{i}", shard_size=6)
        ev = read_events(next((tmp_path / f"c{i}").glob("shard-*.parquet")))
        logs.append(ev[ev["event"] == "field_start"].set_index(["trial", "field", "terminal"]))
    common = logs[0].index.intersection(logs[1].index)
    assert len(common) >= 6
    for col in ("rho_rad", "theta_rad", "in_fov"):
        assert (logs[0].loc[common, col] == logs[1].loc[common, col]).all(), col
    # and another batch seed gives other draws
    assert batch_seed(3, "sel", 1) != seed and batch_seed(3, "val", 0) != seed


@pytest.mark.parametrize(
    "budget",
    [pytest.param(1200, id="b1200"), pytest.param(7500, id="b7500", marks=pytest.mark.slow)],
)
def test_sharp_limit_optimum_matches_analytic(budget: int) -> None:
    sc = load_scenario(MEDIUM, SHARP)
    res = optimize_simulated(sc, budget=budget, seed=11, workers=1)
    e_analytic = res["analytic"]["analytic"]["scan_stare"]["energy_J"]
    sim = res["simulated"]["energy_J"]
    half = (sim["ci95"][1] - sim["ci95"][0]) / 2
    msg = json.dumps({"simulated": res["simulated"], "analytic_J": e_analytic})
    # the controlled interval (the companion is the sharp rule itself here), the plain beside
    assert sim["estimate"] == "controlled", msg
    assert sim["plain"]["ci95"][1] - sim["plain"]["ci95"][0] > 2 * half, msg
    assert abs(sim["mean"] - e_analytic) <= half + 0.01 * e_analytic, msg
    # parameters in the flat region the interval allows
    e_at_sim = closed_form({}, **res["simulated"]["parameters"])
    assert e_at_sim <= e_analytic + half + 0.01 * e_analytic, (e_at_sim, msg)
    # the search started at the paper's optimum: d_opt = omega / (2 tau) without jitter
    start = res["analytic_parameters"]
    assert start["scan.spiral_pitch_urad"] == pytest.approx(25.0)
    assert start["scan.coverage_factor"] == 0.5
    assert res["trials"] <= budget
    # the analytic optimum re-simulated agrees with its closed form too
    ana = res["analytic_resimulated"]["energy_J"]
    assert abs(ana["mean"] - e_analytic) <= (ana["ci95"][1] - ana["ci95"][0]) / 2 * 1.5


def test_resume_and_refused_directory(tmp_path: Path) -> None:
    sc = load_scenario(MEDIUM, {**SHARP, "scan.fou_mrad": 0.9})
    kw: dict[str, Any] = {"budget": 150, "seed": 2, "batch": 5, "rounds": 1, "workers": 1}
    first = optimize_simulated(sc, out=tmp_path / "o", **kw)
    shards = sorted((tmp_path / "o").rglob("shard-*.parquet"))
    stamps = [p.stat().st_mtime_ns for p in shards]
    again = optimize_simulated(sc, out=tmp_path / "o", **kw)
    assert [p.stat().st_mtime_ns for p in shards] == stamps  # nothing re-run
    for key in ("simulated", "analytic_resimulated", "saving_J", "trials"):
        assert again[key] == first[key]
    assert json.loads((tmp_path / "o" / "_result.json").read_text())["trials"] == first["trials"]
    # the directory reads as one Parquet dataset: design=K/kind=.../batch=B/ partitions
    import pandas as pd

    events = pd.read_parquet(tmp_path / "o")
    assert {"design", "kind", "batch"} <= set(events.columns)
    ran = {e["index"] for e in first["search"]["explored"] if e["trials"] > 0}
    assert set(events["design"].astype(int)) == ran
    assert set(events["kind"].astype(str)) == {"sel", "val"}
    with pytest.raises(ParameterError, match="another optimisation"):
        optimize_simulated(sc, out=tmp_path / "o", **{**kw, "budget": 200})


def test_adjusted_means_cancel_common_noise() -> None:
    rng = np.random.default_rng(0)
    common = [rng.exponential(80.0, 10) for _ in range(4)]
    ref = Candidate(0, {}, "r", {b: (common[b], common[b]) for b in range(4)})
    # c = ref + 5 J on the two batches it has: adjusted mean = mean(ref, all) + 5, SE from ref only
    c = Candidate(1, {}, "c", {b: (common[b] + 5.0, common[b]) for b in range(2)})
    means = adjusted_means([ref, c], ref)
    all_ref = np.concatenate(common)
    assert means[0][0] == pytest.approx(all_ref.mean())
    assert means[1][0] == pytest.approx(all_ref.mean() + 5.0)
    assert means[1][1] == pytest.approx(all_ref.std(ddof=1) / math.sqrt(all_ref.size))


def test_design_space_and_figure(tmp_path: Path) -> None:
    sc = load_scenario(MEDIUM, {**SHARP, "scan.fou_mrad": 0.9})
    space = design_space(sc, ["scan.spiral_pitch_urad", "scan.speed_urad_per_s"])
    assert space[1].start == 10.0 and space[1].lo == 2.5 and space[1].hi == 40.0
    with pytest.raises(ParameterError, match=r"mission\.mode"):
        design_space(sc, ["mission.mode"])
    res = optimize_simulated(sc, budget=240, seed=4, batch=6, rounds=1, workers=1)
    fig = optimize_figure(res, sc)
    assert len(fig.axes) == 3
    fig.savefig(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "args, text",
    [
        (["--params", "scan.nope"], "--params scan.nope"),
        (["--dask", "nonsense::"], "--dask"),
        (["--budget", "10"], "too small"),
        (["--objective", "time", "--time-cap-h", "3"], "--time-cap-h"),
        (["--params", "run.trials"], "run.trials"),
    ],
)
def test_cli_errors(args: list[str], text: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["optimize", str(MEDIUM), "--simulate", *args]) == 2
    err = capsys.readouterr().err
    assert text in err and len(err.strip().splitlines()) == 1


def test_cli_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sets = [x for k, v in SHARP.items() for x in ("--set", f"{k}={v}")]
    argv = ["optimize", str(MEDIUM), *sets, "--set", "scan.fou_mrad=0.9", "--simulate"]
    argv += ["--budget", "200", "--batch", "5", "--rounds", "1", "--workers", "1", "--json"]
    argv += ["--figure", str(tmp_path / "fig.png"), "--quiet"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"analytic", "simulated", "analytic_resimulated", "saving_J", "trials"}
    assert set(out["simulated"]["parameters"]) == {
        "scan.spiral_pitch_urad",
        "scan.coverage_factor",
        "scan.fou_mrad",
    }
    assert len(out["simulated"]["energy_J"]["ci95"]) == 2
    assert (tmp_path / "fig.png").exists()


@pytest.mark.slow
def test_executors_agree(tmp_path: Path) -> None:
    """In this process, in two worker processes and on Dask: the same search, the same answer."""
    distributed = pytest.importorskip("distributed")
    sc = load_scenario(MEDIUM, {**SHARP, "scan.fou_mrad": 0.9})
    kw: dict[str, Any] = {"budget": 120, "seed": 8, "batch": 5, "rounds": 1}
    one = optimize_simulated(sc, workers=1, **kw)
    two = optimize_simulated(sc, workers=2, out=tmp_path / "two", **kw)
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None, silence_logs=40
    ) as lc:
        on_dask = optimize_simulated(sc, dask=lc.scheduler_address, out=tmp_path / "dask", **kw)
    for other in (two, on_dask):
        for key in ("simulated", "analytic_resimulated", "saving_J", "trials"):
            assert other[key] == one[key], key


def test_design_settings_are_checked_on_construction() -> None:
    settings = DesignSettings(budget=400, batch=10)
    assert settings.batch_size == 10 and settings.params == tuple(settings.params)
    assert DesignSettings(budget=6000).batch_size == 10  # default_batch: budget / 600
    with pytest.raises(ParameterError, match=r"^budget 50: too small for batches of 10 trials"):
        DesignSettings(budget=50, batch=10)
    with pytest.raises(ParameterError, match=r"^time_cap_s applies to the energy objective"):
        DesignSettings(budget=400, objective="time", time_cap_s=60.0)
    with pytest.raises(ParameterError, match=r"^rounds must be >= 1"):
        DesignSettings(budget=400, rounds=0)


def test_design_dask_missing_is_the_runners_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """The design batches connect through the runner's connector: the same one-line error."""
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    with pytest.raises(InputError, match=r"^dask needs the dask extra, not installed"):
        with Executor(1, "tcp://127.0.0.1:1"):
            pass

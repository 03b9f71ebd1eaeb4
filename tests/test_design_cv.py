"""Controlled estimates of the design search (acqsim.analysis.design.cv).

* Each candidate's own companion is defined, and its exact means hold, at
  every corner of the design space (tau down to 0.05, U/d down to about 2)
  for scan-stare, dual-scan and an epsilon > 1 set-up: a Monte Carlo of the
  companion alone (the engine's pointing law, 1e5 fields a point) agrees with
  p_field and E[X] within 4 SE (fixed seed; 4 SE: a correct model fails one
  of the 54 checks with probability < 0.4 %).
* On a Table-1 design (medium turbulence, realistic noise), 60 paired trials
  a candidate, the controlled paired difference's 95 % interval is much
  narrower than the plain one (measured 0.40 for tau 0.5 -> 0.45 and 0.24 for
  U x e^-0.2, seed 7, 3 batches of 20: the test asks < 0.6), and the plain
  one it carries is the CLT interval of the raw differences.
* A candidate whose companion is undefined (pointing not redrawn every
  field) gets plain estimates everywhere, saying why.
* A controlled interval wider than the plain one is kept beside it, the
  plain one on top; ``controlled=False`` and a time cap.
* (slow) Unbiased: the controlled mean of 200 trials agrees with a plain
  mean of 3000 independent trials within 3 combined SE.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from acqsim.analysis.design.cv import (
    DesignControls,
    controlled_difference,
    controlled_of,
    independent_columns,
    plain_of,
)
from acqsim.analysis.design.optimize import optimize_simulated
from acqsim.analysis.design.space import Candidate, analytic_start, batch_seed, design_space
from acqsim.analysis.statistics import mean_interval
from acqsim.runner.run import run
from acqsim.scenario.model import Scenario, load_scenario
from paths import MEDIUM

SHARP = {
    "vibration.std_urad": 0.0,
    "turbulence.rytov_variance": 0.0,
    "detector.snr_window_s": 0.0005,
}
SETUPS = {
    "scan-stare": {},
    "dual-scan": {"mission.mode": "dual-scan"},
    # the Table 2 set-up at epsilon = 2 of docs/OPTIMIZE.md (epsilon moves with d, tau)
    "eps2-dual": {"mission.mode": "dual-scan", "scan.speed_urad_per_s": 30.0},
}


def _corners(sc: Scenario) -> list[dict[str, float]]:
    space = design_space(sc, ["scan.spiral_pitch_urad", "scan.coverage_factor", "scan.fou_mrad"])
    pts = [{p.key: p.start for p in space}]
    for combo in itertools.product(*[(p.lo, p.hi) for p in space]):
        pts.append({p.key: v for p, v in zip(space, combo, strict=True)})
    return pts


@pytest.mark.parametrize("setup", list(SETUPS))
def test_companion_defined_and_exact_over_the_design_space(setup: str) -> None:
    sc = load_scenario(MEDIUM, SETUPS[setup])
    cv = DesignControls(sc, batch=5, seed=0)
    rng = np.random.default_rng(20261215)
    n = 100_000
    eps = []
    for i, pt in enumerate(_corners(sc)):
        c = Candidate(i, pt, f"design={i}")
        assert cv.reason(c) is None, (pt, cv.reason(c))
        m = cv.model(c)
        # the candidate's own companion: its d, tau, U, not the scenario's
        assert m.pitch == pytest.approx(pt["scan.spiral_pitch_urad"] * 1e-6)
        assert m.coverage == pytest.approx(pt["scan.coverage_factor"])
        assert m.fou == pytest.approx(pt["scan.fou_mrad"] * 1e-3)
        eps.append(sc.with_overrides(pt).epsilon)
        oks, ts = [], []
        for _ in m.links:
            rho = rng.rayleigh(m.kappa, n)
            th = rng.uniform(0.0, 2.0 * np.pi, n)
            ok, t = m.link_success(rho, th, rng.random(n) < m.p_v)
            oks.append(ok)
            ts.append(np.where(ok, t, np.inf))
        anyok = np.logical_or.reduce(oks)
        x = np.minimum.reduce(ts)[anyok]
        pf = float(anyok.mean())
        assert abs(pf - m.p_field) < 4 * math.sqrt(pf * (1 - pf) / n), (pt, pf, m.p_field)
        se_x = float(x.std()) / math.sqrt(x.size)
        assert abs(x.mean() - m.mean_scan_time_s) < 4 * se_x, (pt, x.mean(), m.mean_scan_time_s)
    if setup == "eps2-dual":
        assert max(eps) > 1.0 and eps[0] > 1.0  # the analytic start itself has epsilon > 1


def _candidates(
    sc: Scenario, designs: list[dict[str, float]], batches: int, b: int, seed: int
) -> list[Candidate]:
    """Candidates with ``batches`` search batches of ``b`` trials (common random numbers)."""
    out = []
    for i, d in enumerate(designs):
        c = Candidate(i, d, f"design={i}")
        s2 = sc.with_overrides(d)
        for k in range(batches):
            r = run(s2, trials=b, seed=batch_seed(seed, "sel", k), workers=1, quiet=True)
            tr = r.trials
            c.selection[k] = (tr["energy_J"].to_numpy(float), tr["time_s"].to_numpy(float))
        out.append(c)
    return out


def test_controlled_paired_difference_narrower_on_table1() -> None:
    sc = load_scenario(MEDIUM)
    start = analytic_start(sc)
    designs = [
        start,
        {**start, "scan.coverage_factor": 0.45},
        {**start, "scan.fou_mrad": start["scan.fou_mrad"] * math.exp(-0.2)},
    ]
    cands = _candidates(sc, designs, batches=3, b=20, seed=7)
    cv = DesignControls(sc, batch=20, seed=7)
    for c in cands[1:]:
        d = cv.difference(c, cands[0], "sel", range(3), "energy_J")
        assert d["estimate"] == "controlled", d
        raw = c.batch_trials("sel", range(3))[0] - cands[0].batch_trials("sel", range(3))[0]
        m, _, lo, hi = mean_interval(raw)
        assert d["plain"]["mean"] == pytest.approx(m) and d["plain"]["ci95"] == [lo, hi]
        ratio = (d["ci95"][1] - d["ci95"][0]) / (hi - lo)
        assert ratio < 0.6, (c.params, ratio, d)
        # the controlled difference lies inside the plain interval (both estimate the same)
        assert lo <= d["mean"] <= hi


def test_dependent_controls_are_dropped_not_their_means() -> None:
    """Two candidates with identical J in every trial: one J column is dropped."""
    rng = np.random.default_rng(1)
    j = rng.geometric(0.5, 60) - 1.0
    x1, x2 = rng.uniform(0, 1, 60), rng.uniform(0, 1, 60)
    assert independent_columns(np.column_stack([j, x1, j, x2])) == [0, 1, 3]
    assert independent_columns(np.column_stack([j, x1, 2 * x1 + 1.0])) == [0, 1]


def test_undefined_companion_falls_back_to_plain_and_says_so() -> None:
    sc = load_scenario(MEDIUM, {**SHARP, "scan.fou_mrad": 0.9, "pointing.redraw_each_field": False})
    res = optimize_simulated(sc, budget=150, seed=2, batch=5, rounds=1, workers=1)
    for q in (res["simulated"]["energy_J"], res["saving_J"], res["analytic_resimulated"]["time_s"]):
        assert q["estimate"] == "plain" and "redrawn" in q["note"], q
        assert q["plain"]["mean"] == q["mean"]
    est = res["search"]["estimates"]
    assert est["halving_rungs_ranked_on"]["controlled"] == 0
    assert any("redrawn" in f for f in est["fallbacks"])
    y = np.arange(5.0)
    assert controlled_difference(y, None, None, y * 0, None, None, "energy_J", "x")["note"] == "x"


@pytest.mark.slow
def test_controlled_mean_unbiased_against_a_long_plain_run() -> None:
    """Table 1 medium at tau = 0.4 (where the simulated P_SNR exceeds 2 tau, the
    companion's rule is furthest from the detector's): the controlled mean of 200
    trials (seed 5) against the plain mean of 3000 other trials (seed 6), 3 SE."""
    sc = load_scenario(MEDIUM)
    pt = {**analytic_start(sc), "scan.coverage_factor": 0.4}
    c = _candidates(sc, [pt], batches=10, b=20, seed=5)[0]
    cv = DesignControls(sc, batch=20, seed=5)
    est = cv.mean(c, "sel", range(10), "energy_J")
    assert est["estimate"] == "controlled"
    long = run(sc.with_overrides(pt), trials=3000, seed=6, workers=1, quiet=True)
    m, se, _, _ = mean_interval(long.trials["energy_J"].to_numpy(float))
    assert abs(est["mean"] - m) <= 3.0 * math.hypot(est["sem"], se), (est, m, se)


def test_wider_controlled_interval_is_kept_beside_the_plain_one() -> None:
    """Values with tiny noise, unrelated to the controls: the pseudo-mismatch of a
    field cycle makes the controlled interval the wider one, so the plain is on top."""
    sc = load_scenario(MEDIUM)
    cv = DesignControls(sc, batch=10, seed=3)
    c = Candidate(0, analytic_start(sc), "design=0")
    y = 100.0 + np.random.default_rng(0).normal(0.0, 0.01, 10)
    c.selection[0] = (y, y)
    q = cv.mean(c, "sel", [0], "energy_J")
    assert q["estimate"] == "plain" and "wider" in q["note"], q
    ctl = controlled_of(q)
    assert ctl is not None and ctl["ci95"][1] - ctl["ci95"][0] > q["ci95"][1] - q["ci95"][0]
    assert plain_of(q)["mean"] == pytest.approx(float(y.mean()))


def test_switched_off_and_time_cap() -> None:
    """``controlled=False``: every estimate plain, saying so; a time cap below every
    candidate's mean time ranks on time and is reported as not met."""
    sc = load_scenario(MEDIUM, {**SHARP, "scan.fou_mrad": 0.9})
    kw = {"budget": 150, "seed": 2, "batch": 5, "rounds": 1, "workers": 1}
    res = optimize_simulated(sc, controlled=False, time_cap_s=60.0, **kw)
    assert res["simulated"]["energy_J"]["note"] == "control variates switched off"
    assert res["saving_J"]["estimate"] == "plain"
    assert res["simulated"]["meets_time_cap"] is False
    on = optimize_simulated(sc, time_cap_s=60.0, **kw)
    assert on["search"]["estimates"]["halving_rungs_ranked_on"]["plain"] == 0
    assert on["simulated"]["energy_J"]["estimate"] == "controlled"

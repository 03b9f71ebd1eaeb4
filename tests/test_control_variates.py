"""Control variates: companions, their exact means, the estimator, its coverage.

Layers:

1. the regenerated draws are the engine's (every ``field_start`` row of a log);
2. the companion means (p, E[J], E[X]) against an independent brute-force
   integration over the pointing law through the same per-draw function the
   trials use (tolerance 2e-5 relative: the grid's own error at the
   cross-track rule's discontinuity is ~2e-6), and against a Monte Carlo of
   the companion alone (4 standard errors);
3. the estimator on synthetic data (exact linear case; coverage of 2000
   replications in [93 %, 97 %]: the binomial standard error is 0.49 %, so
   the band is +-4 standard errors around 95 %);
4. simulations: a short sharp-limit run (the controlled interval must hold E_M
   within 3 cv_sem + 0.5 %, as in ``test_sim_vs_theory``) and, behind
   ``-m slow``, coverage of the reported (calibrated) interval over many
   independent replications, at the issue's four points among others (the
   interval's logic on a synthetic mixture: ``test_cv_calibration.py``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from acqsim.analysis.cv.companion import CompanionModel, Companions, companion_controls
from acqsim.analysis.cv.estimator import (
    calibrated_cv_estimate,
    continuations,
    continued_law,
    cv_estimate,
    mismatch_law,
    paired_difference,
)
from acqsim.engine.config import EngineConfig
from acqsim.engine.mission import simulate_trial
from acqsim.io.events import EventRecorder
from acqsim.scenario.model import Scenario, design_transmit_power, load_scenario, scenario_from_dict
from acqsim.streams import fov_draw
from acqsim.theory import model_point
from paths import MEDIUM

SHARP = {
    "vibration.std_urad": 0.0,
    "turbulence.rytov_variance": 0.0,
    "detector.snr_window_s": 0.0005,
}
# a small field (U = 10 d) so that the centre and the edge of the spiral matter
SMALL = {"scan.fou_mrad": 0.3, "pointing.initial_error_std_mrad": 0.25}
# realistic noise at Table 1's epsilon (0.67) in a small, fast field
REALISTIC = {
    "scan.fou_mrad": 0.39,
    "pointing.initial_error_std_mrad": 0.3,
    "scan.speed_urad_per_s": 20.0,
    "detector.snr_window_s": 0.5,
}


def model_of(sc: Scenario, seed: int = 1) -> CompanionModel:
    return CompanionModel.from_scenario(sc, seed, design_transmit_power(sc))


def test_regenerated_draws_are_the_engines() -> None:
    sc = load_scenario(MEDIUM, {**SHARP, **SMALL, "mission.mode": "dual-scan"})
    cfg = EngineConfig.from_scenario(sc, seed=7)
    rec = EventRecorder()
    for t in range(30):
        simulate_trial(cfg, t, rec)
    ev = rec.table().to_pandas()
    starts = ev[ev["event"] == "field_start"]
    assert len(starts) > 60
    from acqsim.physics.pointing import pointing_draw
    from acqsim.streams import fov_draw

    for row in starts.itertuples():
        rho, theta = pointing_draw(7, row.trial, row.field, row.link, sc.kappa)
        assert (rho, theta) == (row.rho_rad, row.theta_rad)
        assert fov_draw(7, row.trial, row.field, row.link, sc.field_detection_probability) is bool(
            row.in_fov
        )


def _grid_moments(m: CompanionModel, n_th: int = 1024) -> tuple[float, float]:
    """(p_field, E[X]) by brute force: Gauss-Legendre panels in rho x midpoints in theta_r,
    each node classified by :meth:`CompanionModel.link_success` (the per-trial rule)."""
    edges = np.unique(np.concatenate([np.linspace(0.0, m.rho_max, 60), m._breaks()]))
    x, w = np.polynomial.legendre.leggauss(16)
    half = (edges[1:, None] - edges[:-1, None]) / 2
    rho = (half * x + (edges[1:, None] + edges[:-1, None]) / 2).ravel()
    k2 = m.kappa**2
    wr = (half * w).ravel() * rho / k2 * np.exp(-(rho**2) / (2 * k2))
    th = (np.arange(n_th) + 0.5) / n_th * 2 * np.pi
    rr, tt = np.meshgrid(rho, th, indexing="ij")
    ok, t = m.link_success(rr, tt, np.ones_like(rr, dtype=bool))
    weight = wr[:, None] * np.full(n_th, m.p_v / n_th)
    p = float((weight * ok).sum())
    ws, ts = weight[ok], t[ok]
    if m.terminals == 1:
        return p, float((ws * ts).sum()) / p
    order = np.argsort(ts)
    ts, ws = ts[order], ws[order]
    after = p - np.cumsum(ws)  # mass of the other link strictly later
    emin = float((ws * ts * (2.0 * (after + (1.0 - p)) + ws)).sum())
    pf = 1.0 - (1.0 - p) ** 2
    return pf, emin / pf


CASES = [
    pytest.param(mode, tau, id=f"{mode}-tau{tau}")
    for mode in ("scan-stare", "dual-scan")
    for tau in (0.5, 0.3)
]


@pytest.mark.parametrize(("mode", "tau"), CASES)
def test_companion_means_against_brute_force_integration(mode: str, tau: float) -> None:
    sc = load_scenario(MEDIUM, {**SMALL, "mission.mode": mode, "scan.coverage_factor": tau})
    m = model_of(sc)
    pf, ex = _grid_moments(m)
    assert abs(pf / m.p_field - 1) < 2e-5
    assert abs(ex / m.mean_scan_time_s - 1) < 2e-5


@pytest.mark.parametrize(("mode", "tau"), CASES)
def test_companion_means_against_monte_carlo(mode: str, tau: float) -> None:
    """The companion alone, 4e5 fields drawn as the engine's law says; 4 SE."""
    sc = load_scenario(MEDIUM, {"mission.mode": mode, "scan.coverage_factor": tau})
    m = model_of(sc)
    rng = np.random.default_rng(2024)
    n = 400_000
    oks, ts = [], []
    for _ in m.links:
        rho = rng.rayleigh(m.kappa, n)
        th = rng.uniform(0, 2 * np.pi, n)
        ok, t = m.link_success(rho, th, rng.random(n) < m.p_v)
        oks.append(ok)
        ts.append(np.where(ok, t, np.inf))
    anyok = np.logical_or.reduce(oks)
    x = np.minimum.reduce(ts)[anyok]
    pf = anyok.mean()
    assert abs(pf - m.p_field) < 4 * math.sqrt(pf * (1 - pf) / n)
    assert abs(x.mean() - m.mean_scan_time_s) < 4 * x.std() / math.sqrt(x.size)


@pytest.mark.parametrize("tau", [0.5, 0.3])
def test_link_probability_closed_form_and_leading_order(tau: float) -> None:
    """p by the piecewise-exact integral equals adaptive quadrature; to leading order it
    is P_V P_U min(1, 2 tau): the FOU edge and the centre change it by about d/U."""
    sc = load_scenario(MEDIUM, {"scan.coverage_factor": tau})
    m = model_of(sc)
    assert m.p_link == pytest.approx(m.p_link_quad(), rel=1e-10)
    lead = min(1.0, 2 * tau) * model_point(sc).p_u * sc.field_detection_probability
    assert m.p_link != lead
    assert m.p_link == pytest.approx(lead, rel=0.02)


@pytest.mark.parametrize("tau", [0.5, 0.3])
def test_sub_cdf_closed_form_against_quadrature(tau: float) -> None:
    sc = load_scenario(MEDIUM, {**SMALL, "scan.coverage_factor": tau})
    m = model_of(sc)
    for r in np.linspace(0.0, m.fou, 37)[1:-1]:
        assert float(m.sub_cdf(r)[0]) == pytest.approx(m.sub_cdf_quad(r), rel=1e-8, abs=1e-14)


def test_stare_scan_time_by_the_sub_cdf_route() -> None:
    """E[X; S] = int s'(r)/v (p - G(r)) dr: a second formula for the scan-stare mean."""
    from scipy import integrate

    sc = load_scenario(MEDIUM, {**SMALL, "scan.coverage_factor": 0.3})
    m = model_of(sc)
    p = m.p_link

    def f(r: float) -> float:
        return math.sqrt(1 + (2 * math.pi * r / m.pitch) ** 2) * (p - float(m.sub_cdf(r)[0]))

    pts = list(np.arange(1, 20) * m.pitch / 2)
    val, _ = integrate.quad(f, 0, m.fou, points=pts, epsabs=0, epsrel=1e-11, limit=400)
    assert val / m.speed / p == pytest.approx(m.mean_scan_time_s, rel=1e-9)


def test_companion_is_the_issue_definition_at_table1() -> None:
    """Companion energy mean close to eq. (19) at P_SNR = 1 (same draws, sharp rule)."""
    sc = load_scenario(MEDIUM)
    m = model_of(sc)
    pt = model_point(sc, p_snr_value=1.0)
    # the companion scans along the exact arc to the nearest arm; eq. 19 uses pi rho^2/(v d)
    assert m.mean_companion_energy_J == pytest.approx(pt.stare_energy_J, rel=1e-3)


# ------------------------------------------------------------ estimator ---


def test_estimator_exact_when_values_are_linear_in_controls() -> None:
    rng = np.random.default_rng(1)
    c = rng.normal(size=(50, 2))
    y = 3.0 + c @ np.array([2.0, -1.0])
    est = cv_estimate(y, c, [0.0, 0.0])
    assert est.cv_mean == pytest.approx(3.0, abs=1e-12)
    assert est.cv_sem < 1e-12
    assert est.correlation == pytest.approx(1.0)


def test_estimator_interval_uses_students_t_quantile() -> None:
    """The interval's half-width is ``t_{0.975}(nu) cv_sem`` with SciPy's Student t
    quantile (``scipy.stats.t.ppf``; the estimator evaluates it as ``special.stdtrit``,
    which spares the run importing ``scipy.stats``): exactly, with and without the
    kurtosis degrees of freedom, and the quantile over the degrees of freedom it takes."""
    from scipy import special, stats

    rng = np.random.default_rng(5)
    c = rng.normal(size=(30, 2))
    y = 1.0 + c @ np.array([0.5, 2.0]) + rng.exponential(1.0, 30)
    est = cv_estimate(y, c, [0.0, 0.0])
    half = float(stats.t.ppf(0.975, 30 - 3)) * est.cv_sem
    assert est.cv_ci95 == (est.cv_mean - half, est.cv_mean + half)
    nus = np.concatenate([np.arange(1.0, 3000.0), np.geomspace(1.0, 1e15, 2000), [np.inf]])
    assert np.array_equal(special.stdtrit(nus, 0.975), stats.t.ppf(0.975, nus))


def test_estimator_coverage_on_synthetic_data() -> None:
    """2000 replications of 40 skewed trials; the 95 % interval covers in [93, 97] %."""
    rng = np.random.default_rng(12)
    reps, n = 2000, 40
    covered = 0
    mu = np.array([1.0, 0.5])
    for _ in range(reps):
        j = rng.geometric(0.5, n) - 1.0  # E = 1
        x = rng.uniform(0, 1, n)  # E = 0.5
        y = 10.0 * j + 4.0 * x + rng.exponential(1.0, n)  # E = 10 + 2 + 1 = 13
        est = cv_estimate(y, np.column_stack([j, x]), mu)
        covered += est.cv_ci95[0] <= 13.0 <= est.cv_ci95[1]
    assert 0.93 <= covered / reps <= 0.97


def test_paired_difference_uses_both_controls() -> None:
    rng = np.random.default_rng(3)
    n = 200
    c = rng.normal(size=n)
    ya = 5 + 2 * c + 0.1 * rng.normal(size=n)
    yb = 4 + 1.5 * c + 0.1 * rng.normal(size=n)
    out = paired_difference(ya, c, [0.0], yb, c, [0.0])  # shared control: kept once
    assert out["cv_ci95"][0] <= 1.0 <= out["cv_ci95"][1]
    # D = 1 + 0.5 c + noise of sd 0.14: cv_sem / sem = 0.14 / sqrt(0.27) = 0.27
    assert out["cv_sem"] < 0.35 * out["sem"]


def test_unavailable_companion_says_why() -> None:
    sc = load_scenario(MEDIUM, {"pointing.redraw_each_field": False})
    m = model_of(sc)
    assert not m.available
    with pytest.raises(ValueError, match="not redrawn"):
        companion_controls(m, [0, 1])


# ---------------------------------------------------------- simulations ---


def _simulate(
    sc: Scenario, seed: int, trials: int, workers: int | None = 1
) -> tuple[dict[str, Any], Any, CompanionModel]:
    """Energy, time and simulated fields of trials 0 .. trials - 1, their companions."""
    from acqsim.runner.run import run

    res = run(sc, trials=trials, seed=seed, workers=workers)
    m = CompanionModel.from_scenario(sc, seed, res.config.transmit_power_W)
    comp = companion_controls(m, range(trials))
    y = {k: res.trials[k].to_numpy(dtype=float) for k in ("energy_J", "time_s", "fields")}
    return y, comp, m


def _first_success(m: CompanionModel, trial: int, start: int) -> tuple[int, float]:
    """The companion's first success at or after field ``start``, field by field on the
    engine's one-by-one draws: (field, scan time)."""
    fld = start
    while True:
        times = []
        for k in m.links:
            rho, theta = m.draw(trial, fld, k)
            fov = fov_draw(m.seed, trial, fld, k, m.p_v)
            if m.on_path:
                ok, t = m.path_link(rho, theta, fov)
            else:
                oks, ts = m.link_success(np.array([rho]), np.array([theta]), np.array([fov]))
                ok, t = bool(oks[0]), float(ts[0])
            if ok:
                times.append(t)
        if times:
            return fld, min(times)
        fld += 1


CONTINUED_POINTS = {
    "scan-stare": {},
    "dual-scan": {"mission.mode": "dual-scan"},
    "square-spiral": {"scan.pattern": "square-spiral"},
}


@pytest.mark.parametrize("point", list(CONTINUED_POINTS))
def test_continuations_are_the_companions_next_success(point: str) -> None:
    """A search from field s is the companion's first success at or after s, field by
    field on the same draws (the spiral's rule and a pattern's path); a run's
    continuations are that search from J + 1 where the simulation ran more fields
    (s > 0) and the companion's own remainder (J - k - 1, X) where it found the
    receiver in field k < J (s < 0), zero where they agree."""
    m = model_of(load_scenario(MEDIUM, CONTINUED_POINTS[point]), seed=9)
    trials = np.arange(30)
    start = np.arange(30) % 5
    cont = companion_controls(m, trials, start=start)
    for t, s0, j, x in zip(trials, start, cont.failed, cont.scan_time_s, strict=True):
        fld, time = _first_success(m, int(t), int(s0))
        assert (j, x) == (fld - s0, time)
    comp = companion_controls(m, trials)
    shift = np.arange(30) % 3 - 1.0  # -1, 0, +1 in turn
    shift[comp.failed == 0] = np.abs(shift[comp.failed == 0])  # s < 0 needs J >= 1
    fields = comp.failed + 1.0 + shift
    got = continuations(m, fields, comp)
    for i, t in enumerate(trials):
        j = int(comp.failed[i])
        if shift[i] > 0:
            fld, time = _first_success(m, int(t), j + 1)
            want = (fld - j - 1, time)
        elif shift[i] < 0:
            want = (j - int(fields[i]), comp.scan_time_s[i])
        else:
            want = (0.0, 0.0)
        assert (got.failed[i], got.scan_time_s[i]) == want, i


@pytest.mark.parametrize(("control", "radius"), [(0.5, 0.4), (0.4, 0.5)])
def test_continuation_correction_on_a_companion_of_another_radius(
    control: float, radius: float
) -> None:
    """The correction on a 'simulation' whose mean is known exactly: the companion of
    another radius (coverage ``radius`` against the control's, on the same draws: it
    misses the control's passes between the radii, or finds receivers the control
    misses, with the field structure of a real mismatch). 4000 trials, a few hundred
    mismatches of one kind: the correction's mean within 4 standard errors of 0; the
    corrected controlled mean within 3 of its standard errors of the other companion's
    exact mean; the mismatch trials' spread about the companion's own value less than
    0.6 of the uncorrected one (measured 0.45 and 0.30; a correction of the wrong
    sign raises it 2.6x and 4.7x) and the interval narrower."""
    sc = load_scenario(MEDIUM)
    m = dataclasses.replace(model_of(sc, seed=4), coverage=control)
    sim = dataclasses.replace(m, coverage=radius)
    trials = np.arange(4000)
    comp, other = companion_controls(m, trials), companion_controls(sim, trials)
    y = sim.companion_energy_J(other.failed, other.scan_time_s)
    fields = other.failed + 1.0
    law, fix = continued_law(m, "energy_J", fields, comp)
    assert fix is not None and law.continued
    shift = fields - 1.0 - comp.failed
    odd = shift != 0
    assert odd.sum() > 100
    assert (shift >= 0).all() if radius < control else (shift <= 0).all()
    assert abs(fix.mean()) < 4 * fix.std() / math.sqrt(fix.size)
    est = calibrated_cv_estimate(y, comp.matrix, m.means, [law], fix)
    target = sim.mean_companion_energy_J
    assert abs(est.cv_mean - target) <= 3 * est.cv_sem, (est, target)
    own = m.companion_energy_J(comp.failed, comp.scan_time_s)
    assert np.var((y - fix - own)[odd]) < 0.6 * np.var((y - own)[odd])
    raw = calibrated_cv_estimate(
        y, comp.matrix, m.means, [mismatch_law(m, "energy_J", fields, comp)]
    )
    assert est.cv_sem < raw.cv_sem, (est, raw)


def test_no_continuation_under_a_time_limit() -> None:
    """A time limit cuts the simulation's wait and not the companion's: the law is the
    uncorrected one and no correction is made; a correction without a continued law
    is refused."""
    m = model_of(load_scenario(MEDIUM, {"mission.time_limit_s": 1e6}), seed=4)
    assert not m.continuable
    comp = companion_controls(m, np.arange(50))
    fields = comp.failed + 1.0 + (np.arange(50) == 3)
    law, fix = continued_law(m, "energy_J", fields, comp)
    assert fix is None and not law.continued
    y = m.companion_energy_J(comp.failed, comp.scan_time_s)
    with pytest.raises(ValueError, match="continued law"):
        calibrated_cv_estimate(y, comp.matrix, m.means, [law], np.zeros(50))


@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
def test_sharp_limit_controlled_mean_against_closed_form(mode: str) -> None:
    """300 sharp-limit trials: E_M (E~_M) within 3 cv_sem + 0.5 % (the closed forms'
    own allowance in this limit, see test_sim_vs_theory), and a variance reduction > 25."""
    sc = load_scenario(MEDIUM, {**SHARP, "mission.mode": mode})
    y, comp, m = _simulate(sc, 5, 300)
    pt = model_point(sc)
    target = pt.stare_energy_J if mode == "scan-stare" else pt.dual_energy_J
    est = cv_estimate(y["energy_J"], comp.matrix, m.means)
    assert abs(est.cv_mean - target) <= 3 * est.cv_sem + 0.005 * target, est
    assert est.variance_reduction > 25


def coverage(
    sc: Scenario, seed: int, reps: int, n: int, workers: int | None = 1
) -> dict[str, float]:
    """Coverage of the reported (calibrated) 95 % interval over ``reps`` replications of
    ``n`` trials, and of the plain regression interval beside it.

    The replications are consecutive blocks of one run's trials (independent:
    every trial has its own keys). The reference mean is the controlled
    estimate of all reps x n trials (its standard error is 1/sqrt(reps) of a
    replication's); the pooled controlled and plain means must agree within
    3 joint standard errors (checks the exact control means, which the pooled
    reference alone would share).
    """
    y, comp, m = _simulate(sc, seed, reps * n, workers)
    fields = y.pop("fields")
    out: dict[str, float] = {"mismatch_rate": float(np.mean(fields - 1 != comp.failed))}
    cont = continuations(m, fields, comp)
    for key, values in y.items():
        pooled = cv_estimate(values, comp.matrix, m.means)
        joint = math.hypot(pooled.sem, pooled.cv_sem)
        assert abs(pooled.cv_mean - pooled.mean) <= 3 * joint, (key, pooled)
        # the continuation correction has mean zero: the corrected pooled mean agrees too
        _, fix = continued_law(m, key, fields, comp, continuation=cont)
        assert fix is not None
        fixed = cv_estimate(values - fix, comp.matrix, m.means)
        assert abs(fixed.cv_mean - pooled.mean) <= 3 * math.hypot(pooled.sem, fixed.cv_sem)
        hits = plain = raw = 0
        for r in range(reps):
            s = slice(r * n, (r + 1) * n)
            sub = Companions(comp.trials[s], comp.failed[s], comp.scan_time_s[s])
            sub_cont = Companions(sub.trials, cont.failed[s], cont.scan_time_s[s])
            law, part = continued_law(m, key, fields[s], sub, continuation=sub_cont)
            est = calibrated_cv_estimate(values[s], sub.matrix, m.means, [law], part)
            hits += est.cv_ci95[0] <= pooled.cv_mean <= est.cv_ci95[1]
            law0 = mismatch_law(m, key, fields[s], sub)
            est0 = calibrated_cv_estimate(values[s], sub.matrix, m.means, [law0])
            raw += est0.cv_ci95[0] <= pooled.cv_mean <= est0.cv_ci95[1]
            reg = cv_estimate(values[s], sub.matrix, m.means)
            plain += reg.cv_ci95[0] <= pooled.cv_mean <= reg.cv_ci95[1]
        out[key] = hits / reps
        out[key + "_regression"] = plain / reps
        out[key + "_uncorrected"] = raw / reps  # the calibrated interval without continuations
        out[key + "_vr"] = pooled.variance_reduction
    return out


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
@pytest.mark.parametrize(
    ("point", "overrides", "reps"),
    [("sharp", SHARP, 1000), ("realistic", REALISTIC, 400)],
)
def test_coverage_of_controlled_intervals(
    point: str, overrides: dict[str, Any], reps: int, mode: str
) -> None:
    """Coverage of the reported interval with 40 trials a replication: >= 93 %.

    Where the companion almost never disagrees with the simulation (the sharp
    limit: ~5e-5 of the trials; the plain regression interval covers ~1 % there)
    the interval is conservative by design (a run without mismatches keeps the
    width of a Jeffreys rate of 2.51 mismatches, docs/estimators.md). The lower
    bound 93 % is 1.8 binomial SE (400 replications) below 95 %.
    """
    sc = load_scenario(MEDIUM, {**overrides, "mission.mode": mode})
    cov = coverage(sc, 17, reps, 40, workers=None)
    print(point, mode, cov)
    for key in ("energy_J", "time_s"):
        assert cov[key] >= 0.93, cov


# The issue's four points, 400 replications each (docs/estimators.md, "Coverage").
# Trials a replication: Table 1 where --precision 1% stops on it (the largest of seeds
# 1-10: its mismatches are rare and its coverage depends on how many a replication
# holds); elsewhere as many as the machine time allowed.
FOUR_POINTS = {
    "table1": ({}, 1025),
    "dual-scan": ({"mission.mode": "dual-scan"}, 50),
    "jitter-0.1Hz": ({"vibration.bandwidth_Hz": 0.1}, 50),
    "eps2": ({"detector.snr_window_s": 3.0}, 50),
}
# points whose measured coverage (these seeds and trials) is inside 93-97 % for both
# energy and time, so the upper bound is asserted there; dual-scan over-covers (100 %
# at n = 50: a replication holds 0.19 mismatches on average), which docs/estimators.md
# reports
UPPER_BOUND_HOLDS = {"table1", "eps2", "jitter-0.1Hz"}


@pytest.mark.slow
@pytest.mark.parametrize("point", list(FOUR_POINTS))
def test_coverage_at_the_four_points(point: str) -> None:
    """Coverage of the reported interval, 400 replications (seed 17): >= 93 % everywhere
    (1.8 binomial SE below 95 %), <= 97 % where the measurement supports it. Runs
    410,000 Table-1 trials and 20,000 at each other point (~140 core-minutes; all
    cores)."""
    overrides, n = FOUR_POINTS[point]
    cov = coverage(load_scenario(MEDIUM, overrides), 17, 400, n, workers=None)
    print(point, n, cov)
    for key in ("energy_J", "time_s"):
        assert cov[key] >= 0.93, cov
        if point in UPPER_BOUND_HOLDS:
            assert cov[key] <= 0.97, cov


# ------------------------------------------------------------------ CLI ---

SHARP_SET = [f"--set={k}={v}" for k, v in SHARP.items()]


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> Any:
    import json

    from acqsim.cli import main

    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_run_and_analyze_json_carry_controlled_estimates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    args = [str(MEDIUM), *SHARP_SET, "--trials", "60", "--workers", "1", "--out", str(out)]
    run = _json(capsys, ["run", *args, "--quiet", "--json"])
    ana = _json(capsys, ["analyze", str(out), "--json"])
    for summary in (run, ana):
        for key in ("energy_J", "time_s"):
            q = summary[key]
            assert q["cv_ci95"][0] <= q["cv_mean"] <= q["cv_ci95"][1]
            assert q["cv_sem"] < q["sem"]
            assert q["variance_reduction"] == pytest.approx((q["sem"] / q["cv_sem"]) ** 2)
            assert 0.9 < q["cv_correlation"] <= 1.0
            assert "mean" in q and "sem" in q  # plain estimates stay beside
    assert run["energy_J"]["cv_mean"] == pytest.approx(ana["energy_J"]["cv_mean"], rel=1e-12)


def test_run_to_precision_stops_on_schedule_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p"
    argv = ["run", str(MEDIUM), *SHARP_SET, "--set=turbulence.rytov_variance=1.0"]
    argv += ["--precision", "2%", "--pilot", "50", "--trials", "400", "--workers", "1"]
    argv += ["--out", str(out), "--quiet", "--json"]
    first = _json(capsys, argv)
    assert first["precision"] <= 0.02
    checks = first["precision_run"]["checks"]
    assert [c["trials"] for c in checks] == first["precision_run"]["schedule"][: len(checks)]
    assert first["trials"] == checks[-1]["trials"]
    assert all(c["relative_half_width"] > 0.02 for c in checks[:-1])
    again = _json(capsys, argv)  # resumes: the same checks, the same stop
    assert again["precision_run"]["checks"] == checks
    ana = _json(capsys, ["analyze", str(out), "--json"])
    assert ana["complete"] and ana["trials"] == first["trials"]


@pytest.mark.parametrize("text", ["0%", "abc", "150%", "-1"])
def test_bad_precision_is_one_line(text: str, capsys: pytest.CaptureFixture[str]) -> None:
    from acqsim.cli import main

    assert main(["run", str(MEDIUM), "--precision", text, "--trials", "10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --precision")


def test_sweep_reports_paired_differences_against_the_base_point(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from acqsim.cli import main

    out = tmp_path / "s"
    argv = ["sweep", str(MEDIUM), *SHARP_SET, "--param", "mission.mode"]
    argv += ["--values", "scan-stare,dual-scan", "--trials", "60", "--workers", "1"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    res = _json(capsys, ["analyze", str(out), "--json"])
    base, dual = res["points"]
    assert base["energy_diff_base_J"] == 0.0
    assert dual["energy_diff_base_J"] == pytest.approx(
        dual["energy_mean_J"] - base["energy_mean_J"], rel=1e-9
    )
    lo, hi = dual["energy_diff_base_cv_ci_low_J"], dual["energy_diff_base_cv_ci_high_J"]
    plain = dual["energy_diff_base_ci_high_J"] - dual["energy_diff_base_ci_low_J"]
    assert lo <= dual["energy_diff_base_cv_J"] <= hi
    # 60 sharp-limit trials hold no mismatch: the pseudo-mismatch (one field cycle, t on
    # about 2 degrees of freedom) alone sets the width, about 0.6 of the plain one here
    assert hi - lo < 0.75 * plain
    assert base["energy_diff_base_cv_ci_low_J"] == base["energy_diff_base_cv_ci_high_J"] == 0.0
    assert main(["analyze", str(out), "--base", "5"]) == 2


@pytest.mark.parametrize(
    "pointing",
    [
        {"pointing.bias_x_mrad": 0.2},
        {
            "pointing.initial_error_std_x_mrad": 1.0,
            "pointing.initial_error_std_y_mrad": 0.5,
        },
    ],
)
def test_a_pointing_law_other_than_rayleigh_has_a_sampled_companion(
    pointing: dict[str, Any],
) -> None:
    # the closed forms integrate over eq. (8); another law's means are sampled over that
    # law (tests/test_companion_laws.py), and the isotropic law keeps the closed forms
    base = load_scenario(MEDIUM)
    raw = base.to_dict()
    if "pointing.initial_error_std_x_mrad" in pointing:
        del raw["pointing"]["initial_error_std_mrad"]
    for key, value in pointing.items():
        raw[key.split(".")[0]][key.split(".")[1]] = value
    sc = scenario_from_dict(raw)
    model = model_of(sc)
    assert model.available and model.sampled and not model.on_path
    assert model.pointing == sc.pointing_error
    assert model_of(base).available and not model_of(base).sampled

"""The calibrated interval of the control-variate estimate, on a synthetic mixture.

The mixture has the structure of a run (``docs/estimators.md``, "Coverage"): fields are
independent, the companion succeeds in a field with probability p, and the simulation
agrees with it except that it misses a companion success with probability eps_more and
finds the receiver in a companion failure with probability eps_fewer. A trial's value
is ``cycle`` per failed field of the simulation plus ``rate X`` in its success field
(X ~ U(0, 1), the companion's X where both succeed in the same field, an independent
one otherwise) plus normal timing noise. The mean is known in closed form: the
simulation's fields are geometric with p_s = p (1 - eps_more) + (1 - p) eps_fewer,
so E[Y] = cycle (1 - p_s) / p_s + rate / 2. The estimator never sees p_s.

Coverage tolerances are binomial: R replications with coverage c have standard error
sqrt(c (1 - c) / R) (0.69 % at 95 % and R = 1000).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy import stats

from acqsim.analysis.cv.estimator import (
    MismatchLaw,
    calibrated_cv_estimate,
    continuation_correction,
    cv_estimate,
    jeffreys_interval,
    paired_difference,
)
from acqsim.analysis.precision import DEFAULT_GROWTH, DEFAULT_PILOT, check_schedule

CYCLE, RATE, SIGMA = 80.0, 79.0, 0.7  # Table 1: P_t T + E_a = 80 J, P_t T = 79 J
FIELDS = 80  # fields drawn a trial (P(J >= 80) < 1e-21 at p = 0.54)


@dataclass(frozen=True)
class Mixture:
    p: float = 0.54
    eps_more: float = 0.005  # Table 1: 0.5 % of trials take more fields than the companion
    eps_fewer: float = 0.0019  # and 0.16 % fewer (0.0019 a companion failure)

    @property
    def p_sim(self) -> float:
        return self.p * (1 - self.eps_more) + (1 - self.p) * self.eps_fewer

    @property
    def mean(self) -> float:
        return CYCLE * (1 - self.p_sim) / self.p_sim + RATE / 2

    @property
    def means(self) -> np.ndarray:
        return np.array([(1 - self.p) / self.p, 0.5])

    def draw(
        self, rng: np.random.Generator, n: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(values, controls (J, X), simulated fields, X of the simulation's success)."""
        comp = rng.random((n, FIELDS)) < self.p
        u = rng.random((n, FIELDS))
        sim = np.where(comp, u >= self.eps_more, u < self.eps_fewer)
        comp[:, -1] = sim[:, -1] = True
        j, js = comp.argmax(axis=1), sim.argmax(axis=1)
        x = rng.uniform(0, 1, n)
        xs = np.where(js == j, x, rng.uniform(0, 1, n))
        y = CYCLE * js + RATE * xs + rng.normal(0, SIGMA, n)
        return y, np.column_stack([j.astype(float), x]), js + 1.0, xs

    def law(
        self, controls: np.ndarray, fields: np.ndarray, sign: float = 1.0, continued: bool = False
    ) -> MismatchLaw:
        x = RATE * controls[:, 1]
        shift = fields - 1 - controls[:, 0]
        return MismatchLaw(shift, CYCLE, self.p, float(x.var(ddof=1)), sign, continued)

    def draw_continued(
        self, rng: np.random.Generator, n: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`draw` with the companion's scan time drawn for every field (the
        simulation's X is the companion's wherever it succeeds in a field the companion
        succeeds in: the same pass), and each trial's continuation correction
        (:func:`continuation_correction`): (values, controls, fields, correction)."""
        comp = rng.random((n, FIELDS)) < self.p
        u = rng.random((n, FIELDS))
        sim = np.where(comp, u >= self.eps_more, u < self.eps_fewer)
        comp[:, -1] = sim[:, -1] = True
        xall = rng.uniform(0, 1, (n, FIELDS))
        rows = np.arange(n)
        j, js = comp.argmax(axis=1), sim.argmax(axis=1)
        x = xall[rows, j]
        xs = np.where(comp[rows, js], xall[rows, js], rng.uniform(0, 1, n))
        y = CYCLE * js + RATE * xs + rng.normal(0, SIGMA, n)
        # the companion's next success after j (s > 0) or its remainder after js (s < 0)
        later = comp & (np.arange(FIELDS) > j[:, None])
        later[:, -1] = True
        j2 = later.argmax(axis=1)
        more = js > j
        failed = np.where(more, j2 - j - 1, j - js - 1).astype(float)
        time = np.where(more, xall[rows, j2], x)
        fix = continuation_correction(js - j, failed, time, CYCLE, RATE, self.means)
        return y, np.column_stack([j.astype(float), x]), js + 1.0, fix


def coverage(mix: Mixture, n: int, reps: int, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    hits = {"calibrated": 0, "regression": 0}
    for _ in range(reps):
        y, c, f, _ = mix.draw(rng, n)
        cal = calibrated_cv_estimate(y, c, mix.means, [mix.law(c, f)])
        reg = cv_estimate(y, c, mix.means)
        hits["calibrated"] += cal.cv_ci95[0] <= mix.mean <= cal.cv_ci95[1]
        hits["regression"] += reg.cv_ci95[0] <= mix.mean <= reg.cv_ci95[1]
    return {k: v / reps for k, v in hits.items()}


def continued_coverage(mix: Mixture, n: int, reps: int, seed: int) -> dict[str, float]:
    """Coverage of the calibrated interval with and without the continuation
    correction on the same replications, and their mean half-widths."""
    rng = np.random.default_rng(seed)
    hits = {"continued": 0, "uncorrected": 0}
    width = {"continued": 0.0, "uncorrected": 0.0}
    for _ in range(reps):
        y, c, f, fix = mix.draw_continued(rng, n)
        for kind, law, corr in (
            ("continued", mix.law(c, f, continued=True), fix),
            ("uncorrected", mix.law(c, f), None),
        ):
            est = calibrated_cv_estimate(y, c, mix.means, [law], corr)
            hits[kind] += est.cv_ci95[0] <= mix.mean <= est.cv_ci95[1]
            width[kind] += (est.cv_ci95[1] - est.cv_ci95[0]) / 2 / reps
    return {**{k: v / reps for k, v in hits.items()}, **{k + "_half": v for k, v in width.items()}}


def test_mixture_mean_is_the_closed_form() -> None:
    """The generator against its own closed form (4 standard errors, 2e5 trials)."""
    mix = Mixture(eps_more=0.11)
    y = mix.draw(np.random.default_rng(0), 200_000)[0]
    assert abs(y.mean() - mix.mean) < 4 * y.std() / math.sqrt(y.size)


def test_continuation_correction_has_mean_zero() -> None:
    """The corrected values keep the mean: over 2e5 trials with 11 % of companion
    successes missed and 0.4 % of failures found, the correction's mean is within 4
    standard errors of 0, and the corrected values' mean within 4 of the closed form.
    Mismatch trials' values spread far less once corrected (their geometric wait is
    replaced by its mean): their variance about the fit drops by more than half, for
    each kind of mismatch."""
    mix = Mixture(eps_more=0.11, eps_fewer=0.004)
    y, c, f, fix = mix.draw_continued(np.random.default_rng(21), 200_000)
    assert abs(fix.mean()) < 4 * fix.std() / math.sqrt(fix.size)
    z = y - fix
    assert abs(z.mean() - mix.mean) < 4 * z.std() / math.sqrt(z.size)
    fit = cv_estimate(y, c, mix.means)
    base = fit.cv_mean + (c - mix.means) @ np.array(fit.beta)
    fitc = cv_estimate(z, c, mix.means)
    basec = fitc.cv_mean + (c - mix.means) @ np.array(fitc.beta)
    shift = f - 1 - c[:, 0]
    for odd in (shift > 0, shift < 0):  # each kind (s < 0: ~700 of the trials)
        assert odd.sum() > 300
        assert np.var(z[odd] - basec[odd]) < 0.5 * np.var(y[odd] - base[odd])


def test_continued_interval_calibrated_where_mismatches_are_common() -> None:
    """11 mismatches a replication of 100, 1000 replications: the corrected interval
    covers in [93, 97] % (+-2.9 SE of 95 %) and is narrower on average than the
    uncorrected one."""
    cov = continued_coverage(Mixture(eps_more=0.11, eps_fewer=0.004), 100, 1000, seed=31)
    assert 0.93 <= cov["continued"] <= 0.97, cov
    assert cov["continued_half"] < cov["uncorrected_half"], cov


def test_continued_interval_where_mismatches_are_rare() -> None:
    """Table-1-like rates, 1000 replications of 200: the corrected interval covers at
    least 93 % (1.8 SE below 95 % at the 0.69 % binomial SE) and is narrower on average
    than the uncorrected one (its geometric spread of sizes gone, only the count's
    uncertainty and the in-field part left)."""
    cov = continued_coverage(Mixture(), 200, 1000, seed=32)
    assert cov["continued"] >= 0.93, cov
    assert cov["continued_half"] < cov["uncorrected_half"], cov


def test_stopped_interval_of_the_precision_rule_covers() -> None:
    """The interval ``--precision 1%`` stops on, on Table-1-like mixture runs: the
    default schedule (pilot 200, growth DEFAULT_GROWTH, 25-trial shards), stopped at
    the first check whose corrected calibrated interval is within 1 % of its mean on
    both sides. 600 runs: the stopped interval covers >= 93 % (measured 96.7 % on 1000
    runs, 0.73 % binomial SE at 600), and the median stop is within the schedule's
    checks of 600-1200 trials (measured 825, as on Table 1's seeds 1-10)."""
    mix = Mixture()
    rng = np.random.default_rng(41)
    schedule = check_schedule(3000, DEFAULT_PILOT, 25, DEFAULT_GROWTH)
    hits, stops = 0, []
    for _ in range(600):
        y, c, f, fix = mix.draw_continued(rng, schedule[-1])
        for n in schedule:
            law = mix.law(c[:n], f[:n], continued=True)
            est = calibrated_cv_estimate(y[:n], c[:n], mix.means, [law], fix[:n])
            lo, hi = est.cv_ci95
            if max(hi - est.cv_mean, est.cv_mean - lo) <= 0.01 * est.cv_mean:
                break
        hits += lo <= mix.mean <= hi
        stops.append(n)
    assert hits / 600 >= 0.93, hits
    assert 600 <= float(np.median(stops)) <= 1200, np.median(stops)


def test_calibrated_where_mismatches_are_common() -> None:
    """Low-frequency-jitter-like: 11 % of companion successes missed, about 11 mismatches
    a replication of 100. 1000 replications: coverage in [93, 97] %, +-2.9 SE of 95 %."""
    cov = coverage(Mixture(eps_more=0.11, eps_fewer=0.004), 100, 1000, seed=11)
    assert 0.93 <= cov["calibrated"] <= 0.97, cov


def test_calibrated_where_mismatches_are_rare() -> None:
    """Table-1-like: 1.3 mismatches a replication of 200. The regression interval, whose
    variance comes from the replication's own few mismatches, covers about 2/3 of the
    time; the calibrated one at least 93 % (measured 98 %: with about one mismatch a
    replication the count is too discrete for a 95 % interval to be exact), below 99.5 %
    (the pseudo-residual interval it replaces covers 100 % here)."""
    cov = coverage(Mixture(), 200, 1000, seed=12)
    assert cov["regression"] < 0.8, cov
    assert 0.93 <= cov["calibrated"] <= 0.995, cov


def test_no_mismatch_keeps_the_jeffreys_width() -> None:
    """A run without mismatches: each end is the agreeing trials' t half-width and the
    mismatches a Jeffreys upper rate would add (Beta(1/2, n + 1/2)'s 97.5 % quantile:
    2.50 in n = 200 trials, the Poisson chi2_1(0.975)/2 = 2.51 in the limit), of mean
    size cycle/p (a geometric number of fields), in quadrature."""
    rng = np.random.default_rng(3)
    n, p = 200, 0.5
    j = rng.geometric(p, n) - 1.0
    x = rng.uniform(0, 1, n)
    y = CYCLE * j + RATE * x + rng.normal(0, SIGMA, n)
    c = np.column_stack([j, x])
    est = calibrated_cv_estimate(y, c, [1.0, 0.5], [MismatchLaw(np.zeros(n), CYCLE, p)])
    reg = cv_estimate(y, c, [1.0, 0.5])
    t_half = reg.cv_ci95[1] - reg.cv_mean  # the regression interval, t on n - 3 dof
    upper = n * stats.beta.ppf(0.975, 0.5, n + 0.5)
    assert upper == pytest.approx(stats.chi2.ppf(0.975, 1) / 2, rel=0.01)
    rate_half = CYCLE / p * upper / n
    assert est.cv_mean == reg.cv_mean
    assert est.mismatches == (0, 0)
    for half in (est.cv_ci95[1] - est.cv_mean, est.cv_mean - est.cv_ci95[0]):
        assert half == pytest.approx(math.hypot(t_half, rate_half), rel=1e-9)


def test_jeffreys_interval_is_the_beta_posterior() -> None:
    n = 300
    for k in (0, 1, 4, 30, n):
        lo, hi = jeffreys_interval(k, n)
        post = stats.beta(k + 0.5, n - k + 0.5)
        assert hi == (n if k == n else pytest.approx(n * post.ppf(0.975), rel=1e-10))
        assert lo == (0.0 if k == 0 else pytest.approx(n * post.ppf(0.025), rel=1e-10))
    with pytest.raises(ValueError, match="count"):
        jeffreys_interval(5, 4)


def test_many_mismatches_tend_to_the_regression_interval() -> None:
    """About 1000 mismatches in 4000 trials: the interval's half-width is the regression
    one's within 10 %. Both estimate the centred second moment of the mismatches' sizes
    (the binomial count's n pi (1 - pi) m^2 plus n pi v), one from the geometric law,
    one from the residuals; the residuals' estimate has a relative standard error of
    about 3 % (sizes of 1 + geometric fields, 1000 of them)."""
    mix = Mixture(eps_more=0.2, eps_fewer=0.1)
    y, c, f, _ = mix.draw(np.random.default_rng(4), 4000)
    est = calibrated_cv_estimate(y, c, mix.means, [mix.law(c, f)])
    reg = cv_estimate(y, c, mix.means)
    assert sum(est.mismatches or ()) > 800
    half = (est.cv_ci95[1] - est.cv_ci95[0]) / 2
    assert half == pytest.approx(reg.cv_ci95[1] - reg.cv_mean, rel=0.1)


def test_paired_difference_with_both_runs_mismatches() -> None:
    """Two runs on common draws (the same companion), each with its own rare mismatches
    (Table-1 rates): the calibrated interval of the difference covers >= 93 % of 600
    replications of 200 (binomial SE 0.9 % at 95 %); the regression one does not."""
    a, b = Mixture(), Mixture(eps_more=0.01, eps_fewer=0.001)
    rng = np.random.default_rng(5)
    hits = {"calibrated": 0, "regression": 0}
    reps, n = 600, 200
    for _ in range(reps):
        comp = rng.random((n, FIELDS)) < a.p
        comp[:, -1] = True
        j = comp.argmax(axis=1)
        x = rng.uniform(0, 1, n)
        ys, fs = [], []
        for mix, scale in ((a, 1.0), (b, 2.0)):
            u = rng.random((n, FIELDS))
            sim = np.where(comp, u >= mix.eps_more, u < mix.eps_fewer)
            sim[:, -1] = True
            js = sim.argmax(axis=1)
            xs = np.where(js == j, x, rng.uniform(0, 1, n))
            ys.append(scale * (CYCLE * js + RATE * xs + rng.normal(0, SIGMA, n)))
            fs.append(js + 1.0)
        c = np.column_stack([j.astype(float), x])
        la = MismatchLaw(fs[0] - 1 - j, CYCLE, a.p, RATE**2 / 12)
        lb = MismatchLaw(fs[1] - 1 - j, 2 * CYCLE, b.p, (2 * RATE) ** 2 / 12, sign=-1.0)
        truth = a.mean - 2 * b.mean
        cal = paired_difference(ys[0], c, a.means, ys[1], c, b.means, laws=[la, lb])
        reg = paired_difference(ys[0], c, a.means, ys[1], c, b.means)
        hits["calibrated"] += cal["cv_ci95"][0] <= truth <= cal["cv_ci95"][1]
        hits["regression"] += reg["cv_ci95"][0] <= truth <= reg["cv_ci95"][1]
    assert hits["calibrated"] / reps >= 0.93, hits
    assert hits["regression"] / reps < 0.9, hits

"""Control variates: the regression estimator and paired differences.

The regression control-variate estimator (Lavenberg & Welch 1981; Glasserman,
*Monte Carlo Methods in Financial Engineering*, Sec. 4.1) of
:mod:`acqsim.analysis.cv`, its calibrated interval (the one ``run``, ``analyze``,
sweeps and ``--precision`` report: :func:`calibrated_cv_estimate`), the ``cv_*``
fields of a run, and the paired difference of two runs with their controls.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from acqsim.analysis.cv.companion import CompanionModel, Companions, companion_controls

__all__ = [
    "CVEstimate",
    "MismatchLaw",
    "calibrated_cv_estimate",
    "continuation_correction",
    "continuations",
    "continued_law",
    "cv_estimate",
    "cv_fields",
    "jeffreys_interval",
    "mismatch_law",
    "paired_difference",
    "robust_cv_estimate",
]

_Z95 = 1.959963984540054  # the 97.5 % normal quantile


@dataclass(frozen=True)
class CVEstimate:
    """The regression control-variate estimate of a mean."""

    n: int
    mean: float  # plain sample mean
    sem: float  # plain standard error
    cv_mean: float
    cv_sem: float
    cv_ci95: tuple[float, float]
    correlation: float  # multiple correlation of the values with the controls
    beta: tuple[float, ...]
    # trials where the simulation and the companion disagree on the field (calibrated
    # interval only): (more fields, fewer fields), summed over the runs of a difference
    mismatches: tuple[int, int] | None = None

    @property
    def variance_reduction(self) -> float:
        """(sem / cv_sem)^2: trials a plain estimate needs for the same interval, per trial."""
        if not (self.cv_sem > 0.0 and math.isfinite(self.sem)):
            return math.nan
        return (self.sem / self.cv_sem) ** 2

    def to_fields(self) -> dict[str, Any]:
        """The ``cv_*`` keys of ``run --json`` / ``analyze --json``."""
        out: dict[str, Any] = {
            "cv_mean": self.cv_mean,
            "cv_sem": self.cv_sem,
            "cv_ci95": list(self.cv_ci95),
            "cv_correlation": self.correlation,
            "variance_reduction": self.variance_reduction,
            "cv_beta": list(self.beta),
        }
        if self.mismatches is not None:
            out["cv_mismatches"] = {
                "more_fields": self.mismatches[0],
                "fewer_fields": self.mismatches[1],
            }
        return out


def cv_estimate(
    values: ArrayLike,
    controls: ArrayLike,
    means: ArrayLike,
    pseudo_residual: float = 0.0,
    kurtosis_dof: bool = False,
) -> CVEstimate:
    """Regression control-variate estimate of E[Y] from controls of known mean.

    Fits ``Y = alpha + beta^T (C - mu) + e`` by least squares; the estimate is
    alpha-hat, the fitted value at C = mu. Its standard error is the OLS
    standard error of that fitted value, s_e sqrt([1, 0] (Z^T Z)^-1 [1, 0]^T)
    with Z = [1, C - mu] and s_e^2 = RSS / (n - q - 1); the 95 % interval uses
    the Student-t quantile on n - q - 1 degrees of freedom (exact for
    normal residuals, asymptotically valid otherwise).

    Parameters
    ----------
    values : array_like, shape (n,)
        Per-trial outcome Y (e.g. energy, J).
    controls : array_like, shape (n, q) or (n,)
        Per-trial controls C.
    means : array_like, shape (q,)
        Exact means mu of the controls.
    pseudo_residual : float, default 0
        One pseudo-observation of this size added to the residual sum of
        squares: s_e^2 = (RSS + pseudo^2) / (n - q - 1). The residual of a
        companion is a rare-event mixture (most trials agree with it, a few
        take a whole extra field or one less); in a run that happens to hold
        none of them the plain s_e is far too small. One pseudo-mismatch of
        the size of a field cycle keeps the interval honest there and costs
        O(1/n^2) in variance otherwise (see ``docs/estimators.md``).
    kurtosis_dof : bool, default False
        Use nu = min(n - q - 1, 2 n m2^2 / (m4 - m2^2)) degrees of freedom
        (m2, m4: mean squared and fourth-power residuals, pseudo included),
        the moment match of s_e^2 to a scaled chi-square (Satterthwaite): about
        2k when k rare large residuals dominate, n for normal residuals.
    """
    fit = _Fit.of(values, controls, means)
    if not fit.ok:
        return fit.nan
    resid, n, q = fit.resid, fit.n, fit.q
    dof = n - q - 1
    s2 = (float(resid @ resid) + float(pseudo_residual) ** 2) / dof
    cv_mean = fit.alpha
    cv_sem = math.sqrt(s2 * float(fit.influence @ fit.influence))
    nu = float(dof)
    if kurtosis_dof:
        sq = np.append(resid**2, float(pseudo_residual) ** 2 if pseudo_residual else [])
        m2, m4 = float(sq.mean()), float((sq * sq).mean())
        if m4 > m2 * m2:
            nu = min(nu, max(1.0, 2.0 * sq.size * m2 * m2 / (m4 - m2 * m2)))
    half = float(special.stdtrit(nu, 0.975)) * cv_sem  # Student t's 97.5 % point (t.ppf)
    ci = (float(cv_mean - half), float(cv_mean + half))
    plain = fit.nan
    return CVEstimate(n, plain.mean, plain.sem, cv_mean, cv_sem, ci, fit.correlation, fit.beta)


@dataclass(frozen=True)
class _Fit:
    """The least-squares fit of ``Y = alpha + beta^T (C - mu) + e`` behind every estimate."""

    y: NDArray[np.float64]
    controls: NDArray[np.float64]
    resid: NDArray[np.float64]
    influence: NDArray[np.float64]  # h: alpha-hat = h^T y (sum 1)
    alpha: float
    beta: tuple[float, ...]
    nan: CVEstimate  # the plain estimates, controlled ones NaN
    ok: bool

    @property
    def n(self) -> int:
        return int(self.y.size)

    @property
    def q(self) -> int:
        return int(self.controls.shape[1])

    @property
    def correlation(self) -> float:
        ss_tot = float(((self.y - self.y.mean()) ** 2).sum())
        r2 = 1.0 - float(self.resid @ self.resid) / ss_tot if ss_tot > 0 else math.nan
        return math.sqrt(max(r2, 0.0)) if math.isfinite(r2) else math.nan

    @classmethod
    def of(cls, values: ArrayLike, controls: ArrayLike, means: ArrayLike) -> _Fit:
        y = np.asarray(values, dtype=float)
        c = np.asarray(controls, dtype=float)
        if c.ndim == 1:
            c = c[:, None]
        mu = np.atleast_1d(np.asarray(means, dtype=float))
        n, q = c.shape[0], c.shape[1]
        if y.shape != (n,) or mu.shape != (q,):
            raise ValueError("cv_estimate: values, controls and means do not match")
        mean = float(y.mean()) if n else math.nan
        sem = float(y.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
        nan = CVEstimate(n, mean, sem, math.nan, math.nan, (math.nan, math.nan), math.nan, ())
        empty = np.zeros(0)
        bad = cls(y, c, empty, empty, math.nan, (), nan, False)
        if n < q + 3:
            return bad
        z = np.column_stack([np.ones(n), c - mu])
        # scale the columns: controls of very different magnitude (fields, seconds)
        scale = np.abs(z).max(axis=0)
        scale[scale == 0.0] = 1.0
        zs = z / scale
        coef, _, rank, _ = np.linalg.lstsq(zs, y, rcond=None)
        if rank < q + 1:
            return bad
        cov = np.linalg.inv(zs.T @ zs)
        influence = (cov[0] @ zs.T) / float(scale[0])
        beta = tuple(float(b) for b in coef[1:] / scale[1:])
        return cls(y, c, y - zs @ coef, influence, float(coef[0] / scale[0]), beta, nan, True)


def robust_cv_estimate(
    values: ArrayLike, controls: ArrayLike, means: ArrayLike, cycle: float
) -> CVEstimate:
    """:func:`cv_estimate` with one pseudo-mismatch of the size of a field cycle and
    Student-t degrees of freedom from the residuals' kurtosis.

    The interval ``run`` and ``analyze`` reported before :func:`calibrated_cv_estimate`
    replaced it: conservative (coverage 99.5-100 % against nominal 95 % where the
    companion rarely disagrees with the simulation, ``docs/estimators.md``). It needs no
    per-trial field counts; the design optimiser's estimates still use it.
    """
    return cv_estimate(values, controls, means, pseudo_residual=cycle, kurtosis_dof=True)


@dataclass(frozen=True)
class MismatchLaw:
    """The trials of one run where the simulation and its companion disagree on the field.

    Attributes
    ----------
    shift : ndarray of int, shape (n,)
        Simulated fields - 1 - J per trial: 0 where they agree, > 0 where the simulation
        needed more fields than the companion, < 0 fewer.
    cycle : float
        What one more field adds to the value (:meth:`CompanionModel.field_cycle`).
    p_field : float
        The companion's success probability a field.
    in_field_var : float
        Variance of the in-field part of the value, ``scan_rate * X`` (the scan cost of
        the success field): a mismatch replaces it by an independent one.
    sign : float
        +1, or -1 for the subtracted run of a paired difference.
    continued : bool
        The values are corrected by :func:`continuation_correction`: a mismatch's
        geometric number of fields is replaced by its exact mean, and only the in-field
        part (and the simulation's further mismatches) is left of its size's variance.
    """

    shift: NDArray[np.float64]
    cycle: float
    p_field: float
    in_field_var: float = 0.0
    sign: float = 1.0
    continued: bool = False
    further_sq: float = 0.0  # mean square of the simulation's fields beyond the continuation

    def processes(self) -> list[tuple[float, int, float, float]]:
        """(effect sign, count, mean size, size variance) of the two kinds of mismatch.

        Fields are independent (the pointing is redrawn every field), so a mismatch
        costs a geometric number of fields: one where the simulation missed the field
        the companion found waits for the simulation's next success (1/p_s fields on
        average, 1/p_s = 1/p + mean shift: the simulation's own fields a trial), one
        where the simulation found the receiver in a field the companion missed waits
        for the companion's (1/p). Geometric on {1, 2, ...}: mean 1/p, variance
        (1 - p)/p^2; the in-field part adds twice its variance.

        Continued values (:func:`continued_law`) keep the mean sizes; their sizes vary
        by the in-field part once (the success field's scan cost against its exact
        mean) and, where the simulation misses again (s > 0), by its fields beyond the
        companion's continuation: each further miss of a companion success costs a
        geometric number of fields, and with delta extra fields a trial from misses
        (the mean of max(s, 0)) their second moment a mismatch is delta (2 - p)/p
        fields^2, or the run's own mean square (``further_sq``) where that is larger.
        """
        sh = np.asarray(self.shift, dtype=float)
        p = self.p_field
        inv_p = 1.0 / p
        inv_ps = max(1.0, inv_p + float(sh.mean())) if sh.size else inv_p
        out = []
        for effect, count, inv in (
            (self.sign, int((sh > 0).sum()), inv_ps),
            (-self.sign, int((sh < 0).sum()), inv_p),
        ):
            if not self.continued:
                var = self.cycle**2 * (inv * inv - inv) + 2.0 * self.in_field_var
            elif effect == self.sign:  # s > 0: the simulation's further misses
                delta = float(np.maximum(sh, 0.0).mean()) if sh.size else 0.0
                further = max(delta * (2.0 - p) * inv_p, self.further_sq)
                var = self.cycle**2 * further + self.in_field_var
            else:
                var = self.in_field_var
            out.append((effect, count, self.cycle * inv, var))
        return out


def jeffreys_interval(count: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Equal-tailed Jeffreys interval for the expected number of events in ``trials``
    Bernoulli trials after ``count`` events (as a count: ``trials`` x the proportion's).

    The quantiles of Beta(count + 1/2, trials - count + 1/2), the posterior under the
    Jeffreys prior; the lower end is 0 at count 0, the upper ``trials`` at count =
    trials (Brown, Cai & DasGupta, Stat. Sci. 16, 2001). For rare events it is the
    Poisson one, Gamma(count + 1/2) quantiles: at 0 events the upper end is 2.51
    (95 %), not 0: a run without mismatches does not show they are absent.
    """
    a = (1.0 - level) / 2.0
    k, n = int(count), int(trials)
    if not 0 <= k <= n:
        raise ValueError(f"jeffreys_interval: count {k} of {n} trials")
    lo = 0.0 if k == 0 else n * float(special.betaincinv(k + 0.5, n - k + 0.5, a))
    hi = float(n) if k == n else n * float(special.betaincinv(k + 0.5, n - k + 0.5, 1.0 - a))
    return lo, hi


def calibrated_cv_estimate(
    values: ArrayLike,
    controls: ArrayLike,
    means: ArrayLike,
    laws: Sequence[MismatchLaw],
    correction: ArrayLike | None = None,
) -> CVEstimate:
    """The regression control-variate estimate with the interval ``run`` reports.

    ``correction`` (one a trial, mean zero: :func:`continuation_correction`) is taken
    from the values before the fit; the plain mean and standard error stay those of
    ``values``.

    The estimate is :func:`cv_estimate`'s alpha-hat. Its error is sum_i h_i e_i (h the
    intercept's influence, sum 1); the residual e is a mixture, and the interval treats
    its parts apart (``docs/estimators.md``, "The reported interval"):

    * trials where the simulation and the companion agree: small timing residuals,
      a Student-t half-width t_{n0-q-1} s_0 ||h_0|| from their own residuals;
    * trials where they disagree (``laws``: the per-trial field shift), of two kinds
      per run, each a count k of mismatches in n trials, rare at a realistic point,
      whose size follows from the independence of fields
      (:meth:`MismatchLaw.processes`, mean m, variance v): the count's Jeffreys
      interval [l, u] (:func:`jeffreys_interval`, u = 2.51 at k = 0) moves the
      estimate by m (u - k)/n one way and m (k - l)/n the other, and the sizes of
      the k observed mismatches by z sqrt(k v)/n both ways.

    The parts are independent and are combined by the method of variance estimates
    recovery (MOVER, Zou & Donner 2008): each end is the estimate plus or minus the
    root sum of squares of the parts' distances to their own limits on that side. The
    interval is asymmetric; ``cv_sem`` is its mean half-width over 1.96 (so
    ``variance_reduction`` compares widths). With many mismatches it tends to the
    regression interval with the empirical variance (the binomial count's variance
    n pi (1 - pi) is what makes it the centred one); with none it keeps the width
    a rate of 2.51 mismatches in n trials would need.
    """
    y = np.asarray(values, dtype=float)
    plain = _Fit.of(y, controls, means).nan
    if correction is not None:
        if not any(law.continued for law in laws):
            raise ValueError("calibrated_cv_estimate: a correction needs a continued law")
        y = y - np.asarray(correction, dtype=float)
    fit = _Fit.of(y, controls, means)
    if not fit.ok:
        return plain
    n, q = fit.n, fit.q
    agree = np.ones(n, dtype=bool)
    for law in laws:
        shift = np.asarray(law.shift, dtype=float)
        if shift.shape != (n,):
            raise ValueError("calibrated_cv_estimate: a field shift per trial")
        agree &= shift == 0
    r0, h0 = fit.resid[agree], fit.influence[agree]
    dof = max(int(agree.sum()) - q - 1, 1)
    t = float(special.stdtrit(dof, 0.975))  # Student t's 97.5 % point (t.ppf)
    gauss = t * t * float(r0 @ r0) / dof * float(h0 @ h0)
    up = down = gauss
    counts = [0, 0]
    for law in laws:
        for j, (effect, k, m, v) in enumerate(law.processes()):
            counts[j] += k
            lo, hi = jeffreys_interval(k, n)
            more, fewer = (m * (hi - k) / n) ** 2, (m * (k - lo) / n) ** 2
            size = _Z95 * _Z95 * k * v / (n * n)
            up += size + (more if effect > 0 else fewer)
            down += size + (fewer if effect > 0 else more)
    a = fit.alpha
    ci = (a - math.sqrt(down), a + math.sqrt(up))
    sem = (ci[1] - ci[0]) / (2.0 * _Z95)
    return CVEstimate(
        n, plain.mean, plain.sem, a, sem, ci, fit.correlation, fit.beta, (counts[0], counts[1])
    )


def mismatch_law(
    model: CompanionModel,
    quantity: str,
    fields: ArrayLike,
    companions: Companions,
    sign: float = 1.0,
    continued: bool = False,
) -> MismatchLaw:
    """The :class:`MismatchLaw` of a run's trials (``fields``: simulated fields a trial,
    aligned with ``companions``) for ``energy_J`` or ``time_s`` (``continued``: of
    values corrected by :func:`continued_law`)."""
    f = np.asarray(fields, dtype=float)
    shift = f - 1.0 - np.asarray(companions.failed, dtype=float)
    x = model.scan_rate(quantity) * np.asarray(companions.scan_time_s, dtype=float)
    var = float(x.var(ddof=1)) if x.size > 1 else 0.0
    return MismatchLaw(shift, model.field_cycle(quantity), model.p_field, var, sign, continued)


def continued_law(
    model: CompanionModel,
    quantity: str,
    fields: ArrayLike,
    companions: Companions,
    sign: float = 1.0,
    continuation: Companions | None = None,
) -> tuple[MismatchLaw, NDArray[np.float64] | None]:
    """The :class:`MismatchLaw` of a run's trials and the correction
    (:func:`continuation_correction`) that :func:`calibrated_cv_estimate` takes from
    their values: each mismatch's wait replaced by its exact mean. ``continuation``:
    :func:`continuations` if already computed. Where the model has a time limit
    (:attr:`CompanionModel.continuable` false) the law of uncorrected values and None.
    """
    if not model.continuable:
        return mismatch_law(model, quantity, fields, companions, sign), None
    cont = continuations(model, fields, companions) if continuation is None else continuation
    law = mismatch_law(model, quantity, fields, companions, sign, continued=True)
    shift = np.asarray(law.shift, dtype=float)
    more = shift > 0
    if more.any():  # fields beyond the continuation: s - 1 - J'
        beyond = shift[more] - 1.0 - np.asarray(cont.failed, dtype=float)[more]
        law = replace(law, further_sq=float(np.mean(beyond * beyond)))
    cycle, rate = model.field_cycle(quantity), model.scan_rate(quantity)
    fix = continuation_correction(shift, cont.failed, cont.scan_time_s, cycle, rate, model.means)
    return law, fix


def continuations(model: CompanionModel, fields: ArrayLike, companions: Companions) -> Companions:
    """The companion's continuation past each mismatch (zeros where the trial agrees).

    A trial whose simulation ran more fields than the companion's ``J + 1`` (shift
    s > 0) gets the companion's search from field ``J + 1`` on (its *next* success:
    failures J' before it, scan time X'); one whose simulation found the receiver in
    field ``k = fields - 1 < J`` (s < 0) gets the companion's own remainder from field
    ``k + 1``: (J - k - 1, X). Which trials mismatch depends on the fields up to J
    (s > 0) or k (s < 0) only, with the turbulence and jitter there; the
    continuation on the fields after them, drawn independently: so (J', X') has the
    law of (J, X) given the mismatch, and its exact means.
    """
    f = np.asarray(fields, dtype=float)
    j = np.asarray(companions.failed, dtype=float)
    shift = f - 1.0 - j
    failed = np.zeros(j.size)
    times = np.zeros(j.size)
    more = np.flatnonzero(shift > 0)
    if more.size:
        nxt = companion_controls(model, companions.trials[more], start=j[more] + 1.0)
        failed[more], times[more] = nxt.failed, nxt.scan_time_s
    fewer = np.flatnonzero(shift < 0)
    failed[fewer] = j[fewer] - f[fewer]
    times[fewer] = np.asarray(companions.scan_time_s, dtype=float)[fewer]
    return Companions(companions.trials, failed, times)


def continuation_correction(
    shift: ArrayLike,
    failed: ArrayLike,
    scan_time: ArrayLike,
    cycle: float,
    rate: float,
    means: ArrayLike,
) -> NDArray[np.float64]:
    """The part of each trial's value the calibrated estimate removes (mean zero).

    sign(s) [c (J' - E J) + r (X' - E X)] for field shift s (0 where the trial agrees):
    c the field cycle, r the scan rate, (J', X') the continuation past the mismatch
    (:func:`continuations`) and (E J, E X) the exact means of the controls. A
    simulation that missed the companion's success (s > 0) waits for the next one,
    which costs c J' + r X' more than the first; one that found the receiver early
    (s < 0) saves the companion's c J' + r X' beyond its find. Replaced by their
    means, what is left of a mismatch is its mean size and the in-field part. The
    correction has mean zero exactly: the continuation is drawn on fields after the
    ones that decide the mismatch and has the law of (J, X) whatever happened there.
    """
    ej, ex = (float(v) for v in np.asarray(means, dtype=float)[:2])
    sh = np.sign(np.asarray(shift, dtype=float))
    step = cycle * (np.asarray(failed, dtype=float) - ej)
    step = step + rate * (np.asarray(scan_time, dtype=float) - ex)
    out: NDArray[np.float64] = np.where(sh != 0.0, sh * step, 0.0)
    return out


def cv_fields(
    model: CompanionModel,
    trials: ArrayLike,
    values: Mapping[str, ArrayLike],
    companions: Companions | None = None,
    *,
    fields: ArrayLike,
) -> dict[str, dict[str, Any]]:
    """The ``cv_*`` keys for each named per-trial quantity (``energy_J``, ``time_s``):
    :func:`calibrated_cv_estimate`, ``fields`` the simulated fields of each trial.

    An unavailable companion gives NaN fields and ``cv_note`` saying why.
    """
    if not model.available:
        empty = CVEstimate(
            0, math.nan, math.nan, math.nan, math.nan, (math.nan, math.nan), math.nan, ()
        )
        out = {}
        for k in values:
            f = empty.to_fields()
            f["cv_note"] = f"no control variate: {model.unavailable_reason}"
            out[k] = f
        return out
    comp = companions if companions is not None else companion_controls(model, trials)
    mu = model.means
    cont = continuations(model, fields, comp) if model.continuable else None
    res: dict[str, dict[str, Any]] = {}
    for k, v in values.items():
        law, fix = continued_law(model, k, fields, comp, continuation=cont)
        f = calibrated_cv_estimate(v, comp.matrix, mu, [law], fix).to_fields()
        f["cv_controls"] = "J (fields before the sharp companion's success), X (its scan time)"
        if fix is not None:
            f["cv_controls"] += "; each mismatch's wait at its exact mean (its continuation)"
        res[k] = f
    res["companion"] = {
        "p_field": model.p_field,
        "mean_failed_fields": model.mean_failed_fields,
        "mean_scan_time_s": model.mean_scan_time_s,
        "mean_energy_J": model.mean_companion_energy_J,
        "rule": model.rule,
    }
    if model.on_path:
        res["companion"]["means_accuracy"] = model.means_accuracy
    return res


def paired_difference(
    values_a: ArrayLike,
    controls_a: ArrayLike,
    means_a: ArrayLike,
    values_b: ArrayLike,
    controls_b: ArrayLike,
    means_b: ArrayLike,
    cycle: float = 0.0,
    laws: Sequence[MismatchLaw] | None = None,
    correction: ArrayLike | None = None,
) -> dict[str, Any]:
    """E[Y_a - Y_b] from paired trials (common random numbers), plain and controlled.

    Trial i of both runs shares its seed keys, so the differences D_i are
    i.i.d.; the plain estimate is their mean with a CLT interval, the
    controlled one regresses D on both runs' controls (all of known mean).
    Inputs must be aligned on the same trials. With ``laws`` (run a's with sign +1,
    run b's with -1) the interval is :func:`calibrated_cv_estimate`'s (``correction``:
    run a's continuation correction less run b's); otherwise the regression interval,
    with ``cycle > 0`` that of :func:`robust_cv_estimate`.
    """
    ya, yb = np.asarray(values_a, dtype=float), np.asarray(values_b, dtype=float)
    ca, cb = np.asarray(controls_a, dtype=float), np.asarray(controls_b, dtype=float)
    if ca.ndim == 1:
        ca = ca[:, None]
    if cb.ndim == 1:
        cb = cb[:, None]
    c = np.column_stack([ca, cb])
    mu = np.concatenate([np.atleast_1d(means_a), np.atleast_1d(means_b)]).astype(float)
    # identical columns (shared draws) would make the fit singular: keep distinct ones
    keep: list[int] = []
    for j in range(c.shape[1]):
        if not any(np.array_equal(c[:, j], c[:, i]) and mu[j] == mu[i] for i in keep):
            keep.append(j)
    d = ya - yb
    if d.size and not d.any():  # a run against itself: the difference is exactly zero
        zero = CVEstimate(d.size, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0), math.nan, ())
        return {
            "trials": d.size,
            "mean": 0.0,
            "sem": 0.0,
            "ci95": [0.0, 0.0],
            "correlation_a_b": 1.0,
            **zero.to_fields(),
        }
    if laws is not None:
        est = calibrated_cv_estimate(d, c[:, keep], mu[keep], laws, correction)
    else:
        est = cv_estimate(d, c[:, keep], mu[keep], pseudo_residual=cycle, kurtosis_dof=cycle > 0)
    z = 1.959963984540054
    return {
        "trials": est.n,
        "mean": est.mean,
        "sem": est.sem,
        "ci95": [est.mean - z * est.sem, est.mean + z * est.sem],
        "correlation_a_b": float(np.corrcoef(ya, yb)[0, 1]) if ya.size > 2 else math.nan,
        **est.to_fields(),
    }

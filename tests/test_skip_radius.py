"""The skip radius's stated bound against measured exceedances of the engine's own noise.

:func:`acqsim.skip.radius.skip_radius` skips every stretch whose nominal beam-receiver
distance exceeds a radius, with a bound on the probability that a skipped
window would have reached Q-bar. These tests measure that probability: windows
of the simulator's jitter (:class:`acqsim.physics.vibration.model.VibrationModel`, counter
streams) and Gamma-Gamma scintillation (:class:`acqsim.physics.turbulence.TurbulenceModel`)
at a fixed nominal offset D, the fraction whose mean SNR reaches theta Q-bar,
against :func:`acqsim.skip.moments.class_moment_bound` at the same D. The scenario is
scaled down (B = 1 kHz, 10-sample coherence interval, 2000-sample windows,
25 independence classes) so that exceedances of 1e-1 .. 1e-3 are observable in
a few seconds; the bound's structure is the same as for Table 1. The interval
bound (:func:`acqsim.skip.intervals.interval_bound`, the one Table 1 uses) is measured
as an exceedance profile against distance on 200-sample windows, and piece by
piece (largest interval weight, Gamma-Gamma sums, the majorisation step).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from acqsim.engine.config import EngineConfig
from acqsim.physics.turbulence import TurbulenceModel, gamma_gamma_from_rytov
from acqsim.physics.vibration.model import JitterGenerator, VibrationModel
from acqsim.scenario.model import load_scenario
from acqsim.skip.bounds import CoverWindow, TurbulenceLaw
from acqsim.skip.intervals import (
    LEVELS,
    PAIR_EDGES,
    IntervalBound,
    interval_bound,
    interval_pair_correlations,
    sum_log_moments,
)
from acqsim.skip.moments import class_moment_bound, jitter_splits
from acqsim.skip.radius import SkipBoundInputs, skip_radius
from acqsim.streams import BlockStream, stream_key

FS = 10_000.0
OMEGA = 25e-6
SIGMA = 10e-6
WINDOW = 2000
ALPHA, BETA = gamma_gamma_from_rytov(1.0)  # Table 1 medium's shapes
KP = 2.5  # peak SNR over Q-bar, as in Table 1 medium (2.54)
WINDOWS = 1500  # independent windows per distance (disjoint, 2 memory lengths apart)


def _models() -> tuple[JitterGenerator, TurbulenceModel]:
    vib = VibrationModel(SIGMA, 1000.0, FS)
    turb = TurbulenceModel(1.0, ALPHA, BETA, 1e-3, FS)
    return vib, turb


def _window_means(distance: float, seed: int) -> np.ndarray:
    """Mean of K' g z over WINDOWS disjoint windows at nominal offset ``distance``."""
    vib, turb = _models()
    gap = 2 * vib.taps_per_phase * vib.upsample
    span = WINDOW + gap
    total = WINDOWS * span
    sx = BlockStream(stream_key(seed, 0, 0, 1, 0))
    sy = BlockStream(stream_key(seed, 0, 0, 1, 1))
    st = BlockStream(stream_key(seed, 0, 0, 1, 2))
    jx, jy = vib.window(sx, sy, 0, total)
    z = turb.window(st, 0, total)
    snr = KP * np.exp(-2.0 * ((distance + jx) ** 2 + jy**2) / OMEGA**2) * z
    return np.asarray(snr.reshape(WINDOWS, span)[:, :WINDOW].mean(axis=1))


def _independence() -> int:
    vib, turb = _models()
    return max(vib.taps_per_phase * vib.upsample, turb.interval_samples)


DISTANCES_URAD = (0.0, 20.0, 40.0)


@pytest.mark.parametrize("distance_urad", DISTANCES_URAD)
def test_measured_exceedance_lies_under_the_class_moment_bound(distance_urad: float) -> None:
    """Fraction of windows reaching theta Q-bar <= the bound; a bound ignoring memory fails.

    theta is set per distance to the 90 % and 99 % quantiles of the measured
    window means (1500 windows: exceedances 0.1 and 0.01, standard errors
    0.0077 and 0.0026). The class bound must exceed measured - 3 SE at both.
    Power: the same bound computed as if every sample were independent
    (spacing 1, ignoring the jitter's memory and the coherence interval)
    must fall below measured - 3 SE at the 90 % quantile, so a bound that
    ignored the dependence would be caught by this measurement.
    """
    d = distance_urad * 1e-6
    means = _window_means(d, seed=7 + int(distance_urad))
    kw = {
        "peak_over_threshold": KP,
        "omega": OMEGA,
        "sigma": SIGMA,
        "window_samples": WINDOW,
        "turbulence": (ALPHA, BETA),
    }
    for q in (0.90, 0.99):
        theta = float(np.quantile(means, q))
        measured = float(np.mean(means >= theta))
        se = math.sqrt(measured * (1 - measured) / means.size)
        bound = class_moment_bound(
            d, independence_samples=_independence(), threshold_fraction=theta, **kw
        )
        assert measured - 3 * se <= bound, (distance_urad, q, theta, measured, bound)
        if q == 0.90:
            naive = class_moment_bound(d, independence_samples=1, threshold_fraction=theta, **kw)
            assert naive < measured - 3 * se, (distance_urad, theta, measured, naive)


def test_split_bound_under_measured_exceedance() -> None:
    """The core/tail split: measured exceedance <= bound on {tail within R} + P(tail beyond R).

    Core of 4 central low-rate taps (memory 4 L = 8 samples here, so the
    coherence interval, 10 samples, sets the spacing); R from the union bound
    over every generated sample at failure probability 1e-3. theta = the 90 %
    quantile of the window means (1500 windows, SE 0.0077); the bound plus
    1e-3 must exceed measured - 3 SE.
    """
    vib, turb = _models()
    ((memory, core_stds, tail_std),) = jitter_splits(
        vib.taps, vib.taps_per_phase, vib.upsample, cores=(4,)
    )
    total = WINDOWS * (WINDOW + 2 * vib.taps_per_phase * vib.upsample)
    tail_radius = tail_std * math.sqrt(2.0 * math.log(total / 1e-3))
    for du in (0.0, 30.0):
        d = du * 1e-6
        means = _window_means(d, seed=300 + int(du))
        theta = float(np.quantile(means, 0.90))
        measured = float(np.mean(means >= theta))
        se = math.sqrt(measured * (1 - measured) / means.size)
        bound = class_moment_bound(
            d,
            peak_over_threshold=KP,
            omega=OMEGA,
            sigma=SIGMA,
            window_samples=WINDOW,
            independence_samples=max(memory, turb.interval_samples),
            threshold_fraction=theta,
            turbulence=(ALPHA, BETA),
            core_stds=core_stds,
            tail_radius=tail_radius,
        )
        assert measured - 3 * se <= bound + 1e-3, (du, theta, measured, bound)


def _table1(name: str) -> EngineConfig:
    path = Path(__file__).resolve().parents[1] / "scenarios" / f"geo_ground_{name}.toml"
    return EngineConfig.from_scenario(load_scenario(path))


def test_table1_radius_and_its_method() -> None:
    """Table 1 medium: the interval bound gives the radius, within the issue's 58 urad.

    58 urad is what 2.5e5 detector samples a trial needs (samples grow as the
    radius squared; 72.7 urad gave 3.9e5). The radius must lie where the bound
    is just met: at it the bound is <= the per-window budget, 1 % inside it
    the bound exceeds the budget (the bisection's tolerance is 1e-4).
    """
    cfg = _table1("medium")
    skip = cfg.skip
    assert skip.method.startswith("interval bound")
    assert skip.radius <= 58e-6
    kp = cfg.snr_per_gain * cfg.peak_gain * cfg.turbulence.scale / cfg.scenario.snr_threshold
    vib = cfg.vibration
    kw = {
        "peak_over_threshold": kp,
        "omega": cfg.scenario.divergence,
        "sigma": cfg.scenario.vibration_std,
        "window_samples": cfg.scenario.window_samples + skip.cover_step_samples,
        "interval_samples": cfg.turbulence.interval_samples,
        "turbulence": (cfg.turbulence.alpha, cfg.turbulence.beta),
        "threshold_fraction": skip.threshold_fraction,
        "jitter_gain": vib.operator_norm(),
        "jitter_memory_samples": vib.taps_per_phase * vib.upsample,
        "pair_correlations": interval_pair_correlations(
            vib.taps, vib.taps_per_phase, vib.upsample, cfg.turbulence.interval_samples
        ),
    }
    assert skip.miss_per_window == pytest.approx(skip.miss_per_stretch / skip.windows_per_gap)
    assert interval_bound(skip.radius, **kw) <= skip.miss_per_window
    assert interval_bound(0.99 * skip.radius, **kw) > skip.miss_per_window


def test_table1_weak_uses_the_interval_bound_inside_the_old_radius() -> None:
    """Table 1 weak: the interval bound beats concentration + Chernoff (37.3 urad before)."""
    skip = _table1("weak").skip
    assert skip.method.startswith("interval bound")
    assert 0.0 < skip.radius < 37.3e-6


# -- the interval bound, piece by piece and whole, against sampling

# a scaled scenario in which windows reach the bound's range: 200-sample
# windows of 10 coherence intervals (2 ms), 1 kHz jitter, K' = 1
IV_WINDOW = 200
IV_WINDOWS = 40_000


def _interval_models() -> tuple[JitterGenerator, TurbulenceModel]:
    return VibrationModel(SIGMA, 1000.0, FS), TurbulenceModel(1.0, ALPHA, BETA, 2e-3, FS)


def _interval_windows(distance: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Per window (IV_WINDOWS disjoint ones): the SNR mean over Q-bar (K' = 1) and T / c_max."""
    vib, turb = _interval_models()
    span = IV_WINDOW + 2 * vib.taps_per_phase * vib.upsample
    total = IV_WINDOWS * span
    jx, jy = vib.window(
        BlockStream(stream_key(seed, 0, 0, 1, 0)),
        BlockStream(stream_key(seed, 0, 0, 1, 1)),
        0,
        total,
    )
    z = turb.window(BlockStream(stream_key(seed, 0, 0, 1, 2)), 0, total)
    g = np.exp(-2.0 * ((distance + jx) ** 2 + jy**2) / OMEGA**2).reshape(IV_WINDOWS, span)
    g = g[:, :IV_WINDOW]
    nc = turb.interval_samples
    means = (g * z.reshape(IV_WINDOWS, span)[:, :IV_WINDOW]).mean(axis=1)
    largest = g.reshape(IV_WINDOWS, IV_WINDOW // nc, nc).mean(axis=2).max(axis=1)
    return means, largest


def _interval_bound(theta: float, pairs: bool = True) -> IntervalBound:
    vib, turb = _interval_models()
    nc = turb.interval_samples
    pc = interval_pair_correlations(vib.taps, vib.taps_per_phase, vib.upsample, nc)
    window = CoverWindow(
        kp=1.0,
        omega=OMEGA,
        sigma=SIGMA,
        m_len=IV_WINDOW,
        theta=theta,
        turb=TurbulenceLaw(ALPHA, BETA, turb.interval_samples),
    )
    return IntervalBound(
        window,
        pair_correlations=pc if pairs else (),
        jitter_gain=vib.operator_norm(),
        jitter_memory=vib.taps_per_phase * vib.upsample,
    )


@pytest.mark.parametrize("distance_urad", (20.0, 30.0, 40.0))
def test_measured_exceedance_profile_lies_under_the_interval_bound(distance_urad: float) -> None:
    """Exceedance of theta = 0.3 and 0.5 against distance, 40 000 windows a distance.

    Measured fraction - 3 SE (binomial) must not exceed the bound. The bound
    is built for the deep tail (1e-14 a window) and is loose here, so the
    test also requires it to be informative (< 1) wherever a window was seen
    to exceed and the distance is at least 30 urad: the comparison then
    checks the bound's scale, not only that it is a probability.
    """
    d = distance_urad * 1e-6
    means, _ = _interval_windows(d, seed=40 + int(distance_urad))
    for theta in (0.3, 0.5):
        measured = float(np.mean(means >= theta))
        se = math.sqrt(measured * (1 - measured) / means.size)
        bound = _interval_bound(theta).bound(d)
        assert measured - 3 * se <= bound, (distance_urad, theta, measured, bound)
        if distance_urad >= 30.0:
            assert bound < 1.0, (distance_urad, theta, bound)


def test_largest_interval_weight_tail_against_sampling() -> None:
    """P_T: the union over intervals of the single-sample and pair bounds on one.

    Measured P(T > b c_max) over 40 000 windows at 20 urad for the levels b
    where it is observable; measured - 3 SE <= the bound at each level, with
    and without the pair bound (which must be the smaller where it applies).
    """
    d = 20e-6
    _, largest = _interval_windows(d, seed=91)
    with_pairs = np.exp(_interval_bound(0.5).log_tail_t(d))
    single = np.exp(_interval_bound(0.5, pairs=False).log_tail_t(d))
    for b in (0.3, 0.5, 0.7):
        i = int(np.searchsorted(LEVELS, b))
        measured = float(np.mean(largest > LEVELS[i]))
        se = math.sqrt(measured * (1 - measured) / largest.size)
        assert measured - 3 * se <= with_pairs[i] <= single[i], (b, measured, with_pairs[i])
    assert np.any(with_pairs < 0.5 * single)


def test_pair_correlations_match_the_generator() -> None:
    """The FIR's correlation between the halves of an interval, against generated jitter.

    Sample correlation of the jitter at the first sample of an interval
    against sample i' of its second half (i' = 10, 15, 19), over 200 000
    intervals 2 FIR memories apart: SE about (1 - rho^2) / sqrt(n) < 0.0023;
    the measured |rho| must lie below the upper edge of its bin and above
    the next lower edge, widened by 4 SE.
    """
    vib, turb = _interval_models()
    nc = turb.interval_samples
    ((edges, weights),) = interval_pair_correlations(vib.taps, vib.taps_per_phase, vib.upsample, nc)
    assert sum(weights) == pytest.approx(1.0)
    span = 2 * vib.taps_per_phase * vib.upsample + nc
    span += (-span) % nc  # whole intervals, every one starting at phase 0
    n = 200_000
    jx, _ = vib.window(
        BlockStream(stream_key(2, 0, 0, 1, 0)), BlockStream(stream_key(2, 0, 0, 1, 1)), 0, n * span
    )
    rows = jx.reshape(n, span)
    h = vib.taps.reshape(vib.taps_per_phase, vib.upsample)
    for i2 in (10, 15, 19):
        # exact correlation of samples 0 and i2 (phase 0 start), from the taps
        q2, p2 = divmod(i2, vib.upsample)
        exact = float(np.sum(h[: h.shape[0] - q2, 0] * h[q2:, p2])) / SIGMA**2
        measured = float(np.corrcoef(rows[:, 0], rows[:, i2])[0, 1])
        assert abs(measured - exact) < 4 * 0.0023, (i2, measured, exact)
        k = int(np.searchsorted(PAIR_EDGES, abs(exact)))
        lower = PAIR_EDGES[k - 1] if k > 0 else 0.0
        assert lower - 4 * 0.0023 <= abs(measured) <= PAIR_EDGES[k] + 4 * 0.0023, (i2, measured)
        assert float(PAIR_EDGES[k]) in edges


def test_gamma_gamma_sum_moment_bound_against_sampling() -> None:
    """q(a, m): the moment bound on P(S_m >= t), S_m a sum of m iid Gamma-Gamma.

    2e6 samples of X Y / (alpha beta); t at the measured 99.9 % quantile.
    The bound must lie above measured - 3 SE, and within a factor 30 of the
    measurement (the best-order moment bound of a stretched-exponential tail
    exceeds it by a factor that grows like sqrt(k); 6-10 here): a wrong
    moment formula (e.g. z^j without the Gamma ratios) would leave it.
    """
    rng = np.random.default_rng(5)
    n = 2_000_000
    log_s = sum_log_moments(ALPHA, BETA, 3, 128)
    k = np.arange(1, 129)
    for m in (1, 2, 3):
        z = (rng.gamma(ALPHA, size=(n, m)) * rng.gamma(BETA, size=(n, m))).sum(axis=1)
        s = z / (ALPHA * BETA)
        t = float(np.quantile(s, 0.999))
        measured = float(np.mean(s >= t))
        se = math.sqrt(measured * (1 - measured) / n)
        q = math.exp(min(0.0, float(np.min(log_s[m - 1, 1:] - k * math.log(t)))))
        assert measured - 3 * se <= q <= 30 * measured, (m, t, measured, q)


def test_concentrated_weights_bound_the_moments() -> None:
    """The majorisation step: E[(sum c_j z_j)^k] <= E[(a S_N)^k] for max c <= a, N = ceil(C/a).

    Exact moments (products of the z moment series, in the log domain) for
    random weight vectors; the inequality is the one the bound rests on.
    A lower count (N - 1 intervals at a) must fail for some vector, so the
    check would catch a bound that dropped the rounding up.
    """
    from scipy import special

    from acqsim.skip.moments import log_mul

    order = 24
    j = np.arange(order + 1, dtype=np.float64)
    log_mu = (
        special.gammaln(ALPHA + j)
        + special.gammaln(BETA + j)
        - special.gammaln(ALPHA)
        - special.gammaln(BETA)
        - j * math.log(ALPHA * BETA)
        - special.gammaln(j + 1.0)
    )
    log_s = sum_log_moments(ALPHA, BETA, 12, order)
    rng = np.random.default_rng(3)
    fewer_failed = False
    for _ in range(40):
        c = rng.uniform(0.0, 1.0, size=12) ** 3
        a = float(c.max())
        n_full = math.ceil(float(c.sum()) / a)
        series = np.full(order + 1, -np.inf)
        series[0] = 0.0
        for cj in c:  # the EGF of c_j z_j, multiplied over j
            series = log_mul(series, log_mu + j * math.log(cj))
        exact = series + special.gammaln(j + 1.0)
        worst = log_s[n_full - 1] + j * math.log(a)
        assert np.all(exact[1:] <= worst[1:] + 1e-9), c
        if n_full > 1 and np.any(exact[1:] > log_s[n_full - 2, 1:] + j[1:] * math.log(a)):
            fewer_failed = True
    assert fewer_failed


def test_interval_bound_decreases_with_distance() -> None:
    """The bisection for the radius needs the bound non-increasing in D."""
    ib = _interval_bound(0.5)
    values = [ib.bound(d * 1e-6) for d in np.linspace(0.0, 60.0, 25)]
    assert all(b <= a * (1 + 1e-12) for a, b in itertools.pairwise(values))


def test_noiseless_radius_is_the_deterministic_envelope() -> None:
    """Without jitter or scintillation the radius is exact: omega sqrt(ln(K/Q)/2)."""
    r = skip_radius(
        SkipBoundInputs(
            peak_snr=40.0,
            snr_threshold=10.0,
            omega=OMEGA,
            sigma=0.0,
            scintillation=False,
            window_samples=100,
            sample_rate_Hz=FS,
            gap_duration_s=10.0,
            averaging="sliding",
        )
    )
    assert r.exact and r.miss_per_stretch == 0.0
    exact = OMEGA * math.sqrt(math.log(4.0) / 2.0)
    assert exact < r.radius <= exact * (1 + 1e-9) + 1e-12  # a hair outside, against rounding


def test_no_jitter_with_scintillation_configures() -> None:
    """Zero jitter with Gamma-Gamma scintillation (the sharp-limit set-ups): no pair
    correlations to compute (all taps zero) and a finite radius, without a warning
    (RuntimeWarnings are errors in this suite)."""
    from acqsim.engine.config import EngineConfig
    from acqsim.scenario.model import load_scenario
    from acqsim.skip.intervals import interval_pair_correlations
    from paths import MEDIUM

    assert interval_pair_correlations(np.zeros(32 * 25), 32, 25, 100) == ()
    sc = load_scenario(MEDIUM, overrides={"vibration.std_urad": 0.0})
    skip = EngineConfig.from_scenario(sc).skip
    assert 0.0 < skip.radius < 1e-3

"""Gamma-Gamma turbulence: shapes from Rytov, density, moments, KS, random access."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from acqsim.physics.turbulence import (
    TurbulenceModel,
    gamma_gamma_cdf,
    gamma_gamma_from_rytov,
    gamma_gamma_pdf,
    scintillation_index,
)
from acqsim.streams import BlockStream, stream_key

N_INTERVALS = 200_000
WEAK, MODERATE = 0.2, 1.0  # Rytov variances


def test_rytov_to_shapes() -> None:
    alpha, beta = gamma_gamma_from_rytov(0.2)
    assert alpha == pytest.approx(11.6, abs=0.1) and beta == pytest.approx(10.1, abs=0.1)
    # Table 1's medium turbulence (α = 4.39, β = 2.56) is the plane wave at σ_R² = 1.
    alpha, beta = gamma_gamma_from_rytov(1.0)
    assert alpha == pytest.approx(4.39, abs=0.01) and beta == pytest.approx(2.56, abs=0.01)
    assert gamma_gamma_from_rytov(0.0) == (math.inf, math.inf)
    with pytest.raises(ValueError):
        gamma_gamma_from_rytov(-0.1)


def test_scintillation_index() -> None:
    assert scintillation_index(4.0, 2.0) == pytest.approx(0.25 + 0.5 + 0.125)
    assert scintillation_index(math.inf, math.inf) == 0.0


@pytest.mark.parametrize(("alpha", "beta"), [(11.65, 10.12), (4.39, 2.56), (0.8, 3.0), (2.0, 2.0)])
def test_pdf_normalised_with_mean_scale_and_cdf_agrees(alpha: float, beta: float) -> None:
    # Adaptive quadrature is good to ~1e-10 here; the documented CDF error is < 1e-9.
    scale = 0.5

    def pdf(h: float) -> float:
        return float(gamma_gamma_pdf(h, alpha, beta, scale))

    total = integrate.quad(pdf, 0, np.inf, limit=500)[0]
    mean = integrate.quad(lambda h: h * pdf(h), 0, np.inf, limit=500)[0]
    assert total == pytest.approx(1.0, abs=1e-8) and mean == pytest.approx(scale, rel=1e-8)
    h = np.array([0.005, 0.1, 0.3, 0.5, 0.7, 1.0, 2.0])
    ref = [integrate.quad(pdf, 0, x, limit=500, epsabs=1e-13)[0] for x in h]
    np.testing.assert_allclose(gamma_gamma_cdf(h, alpha, beta, scale), ref, atol=1e-8)
    assert gamma_gamma_pdf(-1.0, alpha, beta, scale) == 0.0
    assert gamma_gamma_cdf(0.0, alpha, beta, scale) == 0.0


@pytest.fixture(scope="module", params=[WEAK, MODERATE], ids=["weak", "moderate"])
def interval_sample(request: pytest.FixtureRequest) -> tuple[TurbulenceModel, np.ndarray]:
    model = TurbulenceModel.from_rytov(0.5, request.param, coherence_time_s=0.01)
    values = model.interval_values(BlockStream(stream_key(77, 5)), 0, N_INTERVALS)
    return model, values


def test_mean_and_scintillation_index(interval_sample: tuple[TurbulenceModel, np.ndarray]) -> None:
    # Interval values are iid: SE of the mean sd/sqrt(n); the scintillation index is
    # estimated as mean(h²)/γ² − 1 with the known γ, SE sd(h²)/(sqrt(n) γ²).
    # The index test also fails if X and Y were drawn from the same numbers.
    model, h = interval_sample
    n, gamma = h.size, model.scale
    assert abs(h.mean() - gamma) < 3 * h.std(ddof=1) / math.sqrt(n)
    si = np.mean(h**2) / gamma**2 - 1
    se_si = np.std(h**2, ddof=1) / (math.sqrt(n) * gamma**2)
    assert abs(si - scintillation_index(model.alpha, model.beta)) < 3 * se_si


def test_ks_against_closed_form(interval_sample: tuple[TurbulenceModel, np.ndarray]) -> None:
    model, h = interval_sample
    a, b, g = model.alpha, model.beta, model.scale
    assert stats.kstest(h, lambda x: gamma_gamma_cdf(x, a, b, g)).pvalue > 1e-3
    # The test has power: the other turbulence strength is rejected outright.
    other = gamma_gamma_from_rytov(MODERATE if a > 10 else WEAK)
    assert stats.kstest(h, lambda x: gamma_gamma_cdf(x, *other, g)).pvalue < 1e-6


def test_window_random_access_bitwise() -> None:
    model = TurbulenceModel(0.5, 4.39, 2.56, coherence_time_s=0.01, sample_rate_Hz=10_000.0)
    assert model.interval_samples == 100
    stream = BlockStream(stream_key(3, 1, 4))
    n = 300_000
    full = model.window(stream, 0, n)
    # Piecewise constant over 100-sample intervals, equal to the interval values.
    np.testing.assert_array_equal(full[::100], model.interval_values(stream, 0, n // 100))
    assert np.all(full.reshape(-1, 100) == full[::100, None])
    rng = np.random.default_rng(0)
    cases = [(0, 1), (99, 101), (100, 200), (150, 102_450), (n - 1, n)]
    cases += [(int(a), int(a) + int(rng.integers(1, 5000))) for a in rng.integers(0, n - 5000, 50)]
    for a, b in cases:
        assert np.array_equal(model.window(BlockStream(stream_key(3, 1, 4)), a, b), full[a:b])


def test_no_scintillation_is_constant() -> None:
    stream = BlockStream(stream_key(1))
    for model in (
        TurbulenceModel(0.9, None, None, 0.01),
        TurbulenceModel(0.9, math.inf, math.inf, 0.01),
        TurbulenceModel.from_rytov(0.9, 0.0, 0.01),
    ):
        assert not model.scintillating
        np.testing.assert_array_equal(model.window(stream, 12, 512), np.full(500, 0.9))


def test_interval_length_and_validation() -> None:
    assert TurbulenceModel(1.0, 4.0, 2.0, 1e-6, 10_000.0).interval_samples == 1
    assert TurbulenceModel(1.0, 4.0, 2.0, 0.01049, 10_000.0).interval_samples == 105
    for bad in [(0.0, 4.0, 2.0, 0.01), (1.0, -4.0, 2.0, 0.01), (1.0, 4.0, 2.0, 0.0)]:
        with pytest.raises(ValueError):
            TurbulenceModel(*bad)


def test_interval_values_with_a_kept_y_lane_is_bitwise_the_same() -> None:
    model = TurbulenceModel(0.5, 4.39, 2.56, coherence_time_s=0.01, sample_rate_Hz=10_000.0)
    stream = BlockStream(stream_key(3, 1, 4))
    ref = model.interval_values(stream, 0, 5000)
    y_lane = stream.on_lane(stream.lane + 1)
    parts = [
        model.interval_values(stream, a, a + 700, y_stream=y_lane) for a in range(0, 4900, 700)
    ]
    parts.append(model.interval_values(stream, 4900, 5000, y_stream=y_lane))
    assert np.array_equal(np.concatenate(parts), ref)

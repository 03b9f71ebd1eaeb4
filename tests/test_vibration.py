"""Platform jitter: variance, spectrum, exact random access, causality, Rice law (eq. 5)."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from acqsim.physics.vibration.model import JitterGenerator, VibrationModel
from acqsim.physics.vibration.psd import from_psd_file, psd_std
from acqsim.streams import BlockStream, stream_key

SIGMA = 10e-6  # rad, Table 1
BAND = 100.0  # Hz, Table 1
FS = 10_000.0  # Hz, Table 1
N = 2_000_000  # 200 s of detector samples
T = N / FS


def streams(seed: int) -> tuple[BlockStream, BlockStream]:
    return BlockStream(stream_key(seed, 0)), BlockStream(stream_key(seed, 1))


def effective_samples(model: JitterGenerator, n: int) -> float:
    """Independent-sample equivalent of n samples for variance/correlation estimates.

    Var(s^2) = 2 σ^4 Σ_k ρ(k)^2 / n for a Gaussian process, with ρ the
    autocorrelation, here exact from the taps: ρ(k) = Σ_j h_j h_{j+k} / Σ_j h_j^2
    (phase average of the upsampled process). For an ideal band-limited white
    process this is 2 B T.
    """
    h = model.taps
    rho = np.correlate(h, h, "full") / np.dot(h, h)
    return n / float(np.sum(rho**2))


@pytest.fixture(scope="module")
def model() -> JitterGenerator:
    return VibrationModel(SIGMA, BAND, FS)


@pytest.fixture(scope="module")
def series(model: JitterGenerator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return model.window(*streams(42), 0, N)


def test_design_attributes(model: JitterGenerator) -> None:
    assert model.upsample == 25 and model.low_rate_Hz == 400.0
    assert model.taps.size == 800 and model.history == 31
    # Every polyphase branch carries variance exactly σ² (stationary variance);
    # the unnormalised spread is what the module docstring reports.
    branch = np.sum(model.taps.reshape(-1, model.upsample) ** 2, axis=0)
    np.testing.assert_allclose(branch, SIGMA**2, rtol=1e-12)
    assert model.branch_energy_spread < 1e-5


def test_effective_samples_is_2BT(model: JitterGenerator) -> None:
    # The filter's exact N_eff agrees with 2 B T to within the transition band's share (~1 %).
    assert effective_samples(model, N) == pytest.approx(2 * BAND * T, rel=0.03)


def test_std_per_axis(model: JitterGenerator, series: tuple[NDArray[np.float64], ...]) -> None:
    # SE of the sample std: σ / sqrt(2 N_eff); N_eff ≈ 2BT = 40 000, so SE = 0.35 % of σ.
    se = 1.0 / np.sqrt(2 * effective_samples(model, N))
    for axis in series:
        assert abs(axis.std() / SIGMA - 1.0) < 3 * se


def test_axes_uncorrelated(model: JitterGenerator, series: tuple[NDArray[np.float64], ...]) -> None:
    # For independent processes SE(r) = 1/sqrt(N_eff) = 0.005.
    x, y = series
    r = np.corrcoef(x, y)[0, 1]
    assert abs(r) < 3 / np.sqrt(effective_samples(model, N))
    assert not np.array_equal(x, y)


def test_welch_psd(series: tuple[NDArray[np.float64], ...]) -> None:
    # Welch, Hann, 1 Hz bins, 399 half-overlapping segments: per-bin sd ≈ 0.3 dB.
    # In band (0 < f <= 0.9 B): average deviation within ±0.5 dB (the design's exact
    # response is +0.16 dB on average because σ² is exact and the transition holds a
    # little less power than the brick wall; the average of 90 bins has sd < 0.05 dB),
    # and every bin within ±2 dB (filter's worst 0.72 dB at 0.9 B plus 4 sd of noise).
    # Out of band, chosen as f >= 1.5 B: every bin at least 20 dB below σ²/B (design -55 dB).
    target = SIGMA**2 / BAND
    for axis in series:
        f, p = signal.welch(axis, fs=FS, nperseg=10_000)
        band = (f > 0) & (f <= 0.9 * BAND)
        dev_db = 10 * np.log10(p[band] / target)
        assert abs(dev_db.mean()) < 0.5
        assert np.all(np.abs(dev_db) < 2.0)
        assert np.all(10 * np.log10(p[f >= 1.5 * BAND] / target) < -20.0)


@pytest.mark.parametrize(
    ("a", "b"),
    [
        (0, 1),
        (0, 12_345),
        (1, 2),  # inside the first low-rate sample
        (24, 26),  # across a low-rate sample boundary (L = 25)
        (399, 401),  # across a matrix chunk boundary (16 x 25 = 400)
        (25_600, 25_601),  # start of the second stream block (1024 x 25)
        (25_599, 51_300),  # across stream blocks
        (777_777, 1_234_567),
        (N - 1, N),
    ],
)
def test_window_equals_slice_of_full_series_bitwise(
    model: JitterGenerator, series: tuple[NDArray[np.float64], ...], a: int, b: int
) -> None:
    x, y = model.window(*streams(42), a, b)
    assert np.array_equal(x, series[0][a:b]) and np.array_equal(y, series[1][a:b])


def test_random_windows_bitwise(
    model: JitterGenerator, series: tuple[NDArray[np.float64], ...]
) -> None:
    rng = np.random.default_rng(3)
    sx, sy = streams(42)  # one pair reused, as the engine does along a field
    for _ in range(100):
        a = int(rng.integers(0, N - 1))
        b = int(rng.integers(a + 1, min(N, a + 40_000) + 1))
        x, y = model.window(sx, sy, a, b)
        assert np.array_equal(x, series[0][a:b]) and np.array_equal(y, series[1][a:b])


class ArrayStream(BlockStream):
    """A stream whose normal entries are a given array (entry k = values[k + offset])."""

    def __init__(self, values: NDArray[np.float64], offset: int) -> None:
        super().__init__(stream_key(0))
        self.values, self.offset = values, offset

    def normals(self, start: int, stop: int) -> NDArray[np.float64]:
        return self.values[start + self.offset : stop + self.offset].copy()


def test_causal_dependence_on_low_rate_history(model: JitterGenerator) -> None:
    # Sample n depends on w[q - M + 1 .. q], q = floor(n / L), and on nothing else.
    big_l, hist = model.upsample, model.history
    offset = 2 * hist
    base = np.random.default_rng(9).standard_normal(20_000)
    n = 5_000 * big_l + 7
    q = n // big_l

    def sample(values: NDArray[np.float64]) -> float:
        x, _ = model.window(ArrayStream(values, offset), ArrayStream(values, offset), n, n + 1)
        return float(x[0])

    ref = sample(base)
    for k, changes in [(q + 1, False), (q - hist - 1, False), (q, True), (q - hist, True)]:
        bumped = base.copy()
        bumped[k + offset] += 1.0
        assert (sample(bumped) != ref) is changes, k
    # The first samples of a field use history at negative low-rate indices.
    bumped = base.copy()
    bumped[-1 + offset] += 1.0
    x0, _ = model.window(ArrayStream(bumped, offset), ArrayStream(base, offset), 0, 1)
    x1, _ = model.window(ArrayStream(base, offset), ArrayStream(base, offset), 0, 1)
    assert x0[0] != x1[0]


@pytest.mark.parametrize("offset_urad", [0.0, 15.0, 30.0])
def test_rice_law_eq5(series: tuple[NDArray[np.float64], ...], offset_urad: float) -> None:
    # E[exp(-2φ²/ω²)/ω²] with φ = |ν + jitter| equals exp(-2ν²/(ω²+4σ²))/(ω²+4σ²)
    # (eq. 5 of the seed paper). SE from 100 batch means of 2 s each: a batch is
    # 400 correlation times of the jitter, so the batch means are independent and
    # their spread gives the SE with the effective sample count of this nonlinear
    # functional (0.2-0.8 % of the value here).
    omega, nu = 25e-6, offset_urad * 1e-6
    x, y = series
    g = np.exp(-2 * ((nu + x) ** 2 + y**2) / omega**2) / omega**2
    batches = g.reshape(100, -1).mean(axis=1)
    se = batches.std(ddof=1) / np.sqrt(batches.size)
    w2 = omega**2 + 4 * SIGMA**2
    theory = np.exp(-2 * nu**2 / w2) / w2
    assert abs(g.mean() - theory) < 3 * se


def test_zero_std_gives_zeros() -> None:
    x, y = VibrationModel(0.0, BAND).window(*streams(1), 100, 200)
    assert x.shape == (100,) and not np.any(x) and not np.any(y)


def test_user_psd_std() -> None:
    # 1/f² above a 5 Hz knee, cut at B: σ must still be the requested one. Low-frequency
    # content makes N_eff small (≈ 8 500 over 200 s), so SE = 0.77 % of σ.
    f = np.linspace(0.0, BAND, 201)
    psd = 1.0 / np.maximum(f, 5.0) ** 2
    m = VibrationModel(SIGMA, BAND, FS, psd=(f, psd), method="polyphase")
    x, y = m.window(*streams(8), 0, N)
    se = 1.0 / np.sqrt(2 * effective_samples(m, N))
    assert abs(x.std() / SIGMA - 1.0) < 3 * se
    assert abs(y.std() / SIGMA - 1.0) < 3 * se


def test_user_psd_shape() -> None:
    # 1/f² above a 10 Hz knee with 128 taps a branch (resolution f_l/M ≈ 3 Hz): the
    # Welch PSD averaged over 10 Hz bands follows the target shape, normalised to σ²,
    # within ±0.5 dB. The exact filter response is within 0.11 dB in these bands
    # (largest next to the knee); the band averages scatter by sd ≤ 0.13 dB (measured
    # over 12 seeds), so the bound is ≥ 3 sd. A flat spectrum would be off by +6 dB
    # at 20 Hz and -6 dB at 80 Hz.
    f = np.linspace(0.0, BAND, 201)
    psd = 1.0 / np.maximum(f, 10.0) ** 2
    m = VibrationModel(1.0, BAND, FS, psd=(f, psd), taps_per_phase=128, method="polyphase")
    x, _ = m.window(*streams(11), 0, N)
    fw, p = signal.welch(x, fs=FS, nperseg=10_000)
    target = np.interp(fw, f, psd)
    target /= np.trapezoid(np.where(fw <= BAND, target, 0.0), fw)
    for lo in (15.0, 35.0, 55.0, 75.0):
        sel = (fw >= lo) & (fw < lo + 10.0)
        assert abs(10 * np.log10(p[sel].mean() / target[sel].mean())) < 0.5, lo


def test_psd_std_helper() -> None:
    assert psd_std([0.0, 50.0, 200.0], [4e-12, 4e-12, 4e-12], 100.0) == pytest.approx(2e-5)


def test_psd_file_good(tmp_path: Path) -> None:
    p = tmp_path / "psd.csv"
    p.write_text("frequency_Hz,psd_rad2_per_Hz\n0,1e-12\n\n50,2e-12\n100,0\n")
    f, s = from_psd_file(p)
    np.testing.assert_array_equal(f, [0.0, 50.0, 100.0])
    np.testing.assert_array_equal(s, [1e-12, 2e-12, 0.0])


@pytest.mark.parametrize(
    ("body", "row", "what"),
    [
        ("0,1e-12\n10,abc\n", 3, "not a number"),
        ("0,1e-12\n10,-1e-12\n", 3, "negative"),
        ("0,1e-12\n10,nan\n", 3, "non-finite"),
        ("0,1e-12\ninf,1e-12\n", 3, "non-finite"),
        ("0,1e-12\n10,1e-12\n10,1e-12\n", 4, "not above"),
        ("0,1e-12\n10,1e-12\n5,1e-12\n", 4, "not above"),
        ("0,1e-12,3\n", 2, "2 columns"),
    ],
)
def test_psd_file_bad_rows(tmp_path: Path, body: str, row: int, what: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("frequency_Hz,psd_rad2_per_Hz\n" + body)
    with pytest.raises(ValueError, match=f"row {row}: .*{what}") as err:
        from_psd_file(p)
    assert str(p) in str(err.value)


def test_psd_file_bad_header(tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("f,S\n0,1\n10,1\n")
    with pytest.raises(ValueError, match="row 1: header"):
        from_psd_file(p)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"std_rad": -1e-6, "bandwidth_Hz": BAND},
        {"std_rad": SIGMA, "bandwidth_Hz": 0.0},
        {"std_rad": SIGMA, "bandwidth_Hz": 3000.0},  # above f_s / low_rate_factor
        {"std_rad": SIGMA, "bandwidth_Hz": BAND, "low_rate_factor": 2.0},
        {"std_rad": SIGMA, "bandwidth_Hz": BAND, "psd": ([0.0, 10.0], [1.0, -1.0])},
        {"std_rad": SIGMA, "bandwidth_Hz": BAND, "psd": ([0.0, 10.0], [0.0, 0.0])},
        {"std_rad": SIGMA, "bandwidth_Hz": BAND, "method": "fft"},
        {"std_rad": SIGMA, "bandwidth_Hz": 1.0, "psd": ([0.0, 10.0], [0.0, 0.0])},
        {"std_rad": SIGMA, "bandwidth_Hz": 1e-7},  # needs a filter too long
    ],
)
def test_invalid_parameters(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        VibrationModel(**kwargs)  # type: ignore[arg-type]


def test_window_arguments(model: JitterGenerator) -> None:
    with pytest.raises(ValueError):
        model.window(*streams(1), -1, 10)
    x, _ = model.window(*streams(1), 10, 10)
    assert x.shape == (0,)


# ------------------------------------------------------------ multi-rate ---

LOW_FS = 100.0  # Hz: the multi-rate tests run a scaled-down platform (f_s = 4 B)
LOW_BAND = 25.0
PSD_F = np.geomspace(0.01, LOW_BAND, 200)
PSD_S = 1e-12 / PSD_F  # 1/f from 0.01 Hz to f_s / 4: 3.4 decades, four bands


@pytest.fixture(scope="module")
def lowfreq() -> JitterGenerator:
    return VibrationModel(1.0, LOW_BAND, LOW_FS, psd=(PSD_F, PSD_S))


@pytest.fixture(scope="module")
def lowfreq_series(lowfreq: JitterGenerator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return lowfreq.window(*streams(5), 0, 4_000_000)


def test_method_selection() -> None:
    # The Table-1 default keeps the polyphase design (bit-identical results); the
    # multi-rate generator takes over only where the polyphase filter would be too
    # long (flat band below ~6 Hz at 10 kHz) or too coarse for the PSD's detail.
    assert VibrationModel(SIGMA, BAND, FS).method == "polyphase"
    assert VibrationModel(SIGMA, 10.0, FS).method == "polyphase"
    assert VibrationModel(SIGMA, 1.0, FS).method == "multirate"
    assert VibrationModel(SIGMA, 0.01, FS).method == "multirate"
    coarse = ([0.0, 50.0, 100.0], [1e-12, 2e-12, 1e-12])
    assert VibrationModel(SIGMA, BAND, FS, psd=coarse).method == "polyphase"
    fine = ([0.0, 0.5, 100.0], [1e-12, 2e-12, 1e-12])
    assert VibrationModel(SIGMA, BAND, FS, psd=fine).method == "multirate"


def test_multirate_design_bounded() -> None:
    # 0.01 Hz at 10 kHz: one band, 128 taps at 0.16 Hz, interpolated by L = 62 500;
    # the design is small (the polyphase one would have 8 million taps).
    m = VibrationModel(SIGMA, 0.01, FS)
    assert len(m.bands) == 1 and m.upsample == 62_500 and m.taps.size == 128
    # a PSD with content from 0.01 Hz to f_s/4 takes six bands, each at most 2048 taps
    f = np.geomspace(0.01, 2500.0, 100)
    wide = VibrationModel(SIGMA, 2500.0, FS, psd=(f, 1.0 / f))
    assert len(wide.bands) == 6
    assert all(b.taps.size <= 2048 for b in wide.bands)
    assert sum(b.variance for b in wide.bands) == pytest.approx(SIGMA**2, rel=1e-12)
    assert wide.operator_norm() > 0.0


@pytest.mark.parametrize(
    ("band", "fs", "psd", "n"),
    [
        (0.01, FS, None, 400_000),  # L = 62 500: windows across low-rate samples
        (LOW_BAND, LOW_FS, (PSD_F, PSD_S), 60_000),  # four bands, L = 1, 1, 8, 64
    ],
)
def test_multirate_window_equals_slice_bitwise(
    band: float, fs: float, psd: tuple[NDArray[np.float64], NDArray[np.float64]] | None, n: int
) -> None:
    m = VibrationModel(SIGMA, band, fs, psd=psd)
    assert m.method == "multirate"
    full = m.window(*streams(7), 0, n)
    rng = np.random.default_rng(4)
    sx, sy = streams(7)
    cuts = [(a, b) for a, b in [(0, 1), (n - 1, n), (62_499, 62_501), (8191, 8193)] if b <= n]
    starts = rng.integers(0, n - 30_000, 40)
    cuts += [(int(a), int(a) + int(rng.integers(1, 30_000))) for a in starts]
    for a, b in cuts:
        x, y = m.window(sx, sy, a, b)
        assert np.array_equal(x, full[0][a:b]) and np.array_equal(y, full[1][a:b]), (a, b)


@pytest.mark.parametrize(("m", "big_l", "rows"), [(32, 25, 700), (7, 3, 50), (1, 4, 9), (4, 1, 33)])
def test_polyphase_fir_sums_in_its_documented_order(m: int, big_l: int, rows: int) -> None:
    """The compiled FIR equals the same sums done by NumPy in the documented order, bitwise.

    Four taps at a time, ((c0 w0 + c1 w1) + (c2 w2 + c3 w3)) added to the running sum,
    the last M mod 4 one at a time (elementwise NumPy arithmetic is exact IEEE per
    element, so the order alone decides the bits); and the matrix product to rounding.
    """
    from numpy.lib.stride_tricks import sliding_window_view

    from acqsim.physics.vibration.compiled import polyphase_fir

    rng = np.random.default_rng(m * 100 + big_l)
    mat = np.ascontiguousarray(rng.standard_normal((m, big_l)))
    w = rng.standard_normal(rows + m - 1)
    got = polyphase_fir(w, mat).reshape(rows, big_l)
    want = np.zeros((rows, big_l))
    j = 0
    while j + 4 <= m:
        c = mat[j : j + 4]
        s = [w[j + i : j + i + rows, None] * c[i] for i in range(4)]
        want += (s[0] + s[1]) + (s[2] + s[3])
        j += 4
    for jj in range(j, m):
        want += w[jj : jj + rows, None] * mat[jj]
    assert np.array_equal(got, want)
    product = sliding_window_view(w, m) @ mat
    assert np.allclose(got, product, rtol=0.0, atol=1e-13 * np.abs(product).max())


@pytest.mark.parametrize(
    ("band", "fs", "psd"), [(0.01, FS, None), (LOW_BAND, LOW_FS, (PSD_F, PSD_S))]
)
def test_multirate_direct_bands_agree_with_the_grid_and_are_exact_in_every_window(
    band: float, fs: float, psd: tuple[NDArray[np.float64], NDArray[np.float64]] | None
) -> None:
    """Bands that convolve directly (the generator of a field of 3 samples) give the grid's
    values to rounding, and any window of them equals the same slice of a long one bitwise.

    Tolerance: the FFT and the direct sum differ by rounding, ~1e-15 of the band's scale
    per value (taps x eps); 1e-12 of the series' largest value is far above that.
    """
    grid = VibrationModel(SIGMA, band, fs, psd=psd)
    direct = VibrationModel(SIGMA, band, fs, psd=psd, field_samples=3)
    assert [b.direct for b in grid.bands] == [False] * len(grid.bands)
    assert all(b.direct for b in direct.bands)
    n = 200_000
    want = grid.window(*streams(5), 0, n)
    got = direct.window(*streams(5), 0, n)
    for a, b in zip(got, want, strict=True):
        assert np.allclose(a, b, rtol=0.0, atol=1e-12 * np.abs(b).max())
    rng = np.random.default_rng(8)
    sx, sy = streams(5)
    cuts = [(0, 1), (0, 3), (n - 1, n)]
    cuts += [
        (int(a), int(a) + int(rng.integers(1, 20_000))) for a in rng.integers(0, n - 20_000, 30)
    ]
    for a, b in cuts:
        x, y = direct.window(sx, sy, a, b)
        assert np.array_equal(x, got[0][a:b]) and np.array_equal(y, got[1][a:b]), (a, b)


def test_direct_convolution_where_a_field_needs_few_values() -> None:
    """The choice per band: direct for fields of a few samples and for bands of few taps at
    a high L; the FFT grid for long fields of many taps; the grid without a field length."""
    from acqsim.physics.vibration.multirate import direct_is_cheaper

    assert direct_is_cheaper(5, 2048, 3) and direct_is_cheaper(1, 1280, 3)
    assert not direct_is_cheaper(5, 2048, 10**8) and not direct_is_cheaper(1, 1280, 10**8)
    assert direct_is_cheaper(6250, 128, 10**8)  # 0.1 Hz at 10 kHz: 128 taps a 6250 samples
    assert not direct_is_cheaper(5, 2048, None)


def test_multirate_chunk_cache_changes_no_value() -> None:
    """Windows of several fields, interleaved, equal those of a model that keeps no chunk.

    The cached model reuses the grid chunks its earlier windows computed (at most
    CACHED_CHUNKS a band); the reference model has its cache emptied before every
    window, so each of its values is computed afresh. Bitwise equal, cache bounded.
    """
    from acqsim.physics.vibration.multirate import CACHED_CHUNKS

    cached = VibrationModel(SIGMA, LOW_BAND, LOW_FS, psd=(PSD_F, PSD_S))
    fresh = VibrationModel(SIGMA, LOW_BAND, LOW_FS, psd=(PSD_F, PSD_S))
    assert cached.method == "multirate"
    rng = np.random.default_rng(11)
    fields = {seed: (streams(seed), streams(seed)) for seed in (3, 4, 5)}
    for _ in range(60):
        seed = int(rng.integers(3, 6))
        a = int(rng.integers(0, 50_000))
        b = a + int(rng.integers(1, 20_000))
        for band in fresh.bands:
            band._cache.clear()
        got = cached.window(*fields[seed][0], a, b)
        want = fresh.window(*fields[seed][1], a, b)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]), (seed, a, b)
        assert all(len(band._cache) <= CACHED_CHUNKS for band in cached.bands)


@pytest.mark.parametrize(
    ("band", "fs", "psd"),
    [(0.1, FS, None), (0.01, FS, None), (LOW_BAND, LOW_FS, (PSD_F, PSD_S)), (0.2, 2000.0, None)],
)
def test_field_start_points_count_the_ffts_of_a_field_start(
    band: float,
    fs: float,
    psd: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The work estimate's fixed work of a field: the FFT points of a two-sample window.

    Counted by wrapping scipy.fft.rfft during the window of a new field (each rfft is
    followed by an irfft of the same length; the estimate counts the pair as its length):
    the estimate (chunk + taps - 1 a pair, before rounding to a fast length; bands
    without content included) is within 15 % below and 50 % above the points done.
    """
    from scipy import fft as sfft

    from acqsim.physics.vibration.model import field_start_points

    m = VibrationModel(SIGMA, band, fs, psd=psd)
    assert m.method == "multirate"
    done = [0]
    rfft = sfft.rfft

    def counted(f):  # type: ignore[no-untyped-def]
        def wrapped(x, n, *args, **kw):  # type: ignore[no-untyped-def]
            done[0] += n
            return f(x, n, *args, **kw)

        return wrapped

    monkeypatch.setattr(sfft, "rfft", counted(rfft))
    m.window(*streams(9), 0, 2)
    monkeypatch.undo()
    estimate = field_start_points(SIGMA, band, fs, psd)
    assert 0.85 * done[0] <= estimate <= 1.5 * done[0], (estimate, done[0])
    assert field_start_points(SIGMA, 100.0, FS) == 0  # Table 1: polyphase, no fixed work
    assert field_start_points(0.0, band, fs, psd) == 0


def test_multirate_depends_on_band_lanes_only_causally() -> None:
    # Sample n of a band with L > 1 depends on that band's w[q - M - 2 .. q], q = floor(n/L).
    m = VibrationModel(1.0, 0.01, FS)
    band = m.bands[0]
    big_l, hist = band.upsample, band.history

    class Lane(BlockStream):
        def __init__(self, values: NDArray[np.float64], offset: int) -> None:
            super().__init__(stream_key(0))
            self.values, self.offset = values, offset

        def on_lane(self, lane: int) -> BlockStream:
            return self

        def normals(self, start: int, stop: int) -> NDArray[np.float64]:
            return self.values[start + self.offset : stop + self.offset].copy()

    offset = 10_000
    base = np.random.default_rng(2).standard_normal(30_000)
    n = 50 * big_l + 123
    q = n // big_l

    def sample(values: NDArray[np.float64]) -> float:
        for b in m.bands:  # the fake lanes share a key: keep no chunk of another's values
            b._cache.clear()
        x, _ = m.window(Lane(values, offset), Lane(values, offset), n, n + 1)
        return float(x[0])

    # The FFT convolution mixes a chunk's numbers by rounding (~1e-16 relative): a
    # number outside the filter's reach moves the sample by rounding only, one inside
    # it by its tap times its interpolation weight (> 1e-6 here).
    ref = sample(base)
    for k, changes in [(q + 1, False), (q - hist - 1, False), (q, True), (q - hist, True)]:
        bumped = base.copy()
        bumped[k + offset] += 1.0
        assert (abs(sample(bumped) - ref) > 1e-9 * abs(ref)) is changes, k


def test_multirate_welch_psd(lowfreq_series: tuple[NDArray[np.float64], ...]) -> None:
    # 1/f from 0.01 Hz to f_s/4 (four bands): the Welch PSD of 40 000 s (2^16-sample Hann
    # segments, 121 half-overlapping, both axes averaged) against the target shape
    # normalised to σ², in 22 logarithmic bands. Per-bin sd = 4.34/sqrt(2 x 121) dB =
    # 0.28 dB; a band of n bins (adjacent Hann bins correlated, factor 1.3) has sd
    # 0.36/sqrt(n) dB. Bound: 4 sd plus 0.1 dB for the design's own error (crossovers,
    # measured within ±0.1 dB on 12 seeds). Out of band (f > 1.5 B): below -60 dB.
    x, y = lowfreq_series
    fw, px = signal.welch(x, fs=LOW_FS, nperseg=2**16)
    _, py = signal.welch(y, fs=LOW_FS, nperseg=2**16)
    p = (px + py) / 2
    target = np.where(fw <= LOW_BAND, np.interp(fw, PSD_F, PSD_S), 0.0)
    target /= np.trapezoid(target, fw)
    edges = np.geomspace(0.01, LOW_BAND, 23)
    for lo, hi in itertools.pairwise(edges):
        sel = (fw >= lo) & (fw < hi)
        dev = 10 * np.log10(p[sel].mean() / target[sel].mean())
        assert abs(dev) < 0.1 + 4 * 0.36 / np.sqrt(sel.sum()), (lo, dev)
    inband = target[(fw >= 0.01) & (fw <= LOW_BAND)].min()
    assert 10 * np.log10(p[fw > 1.5 * LOW_BAND].max() / inband) < -60.0


def test_multirate_std(lowfreq_series: tuple[NDArray[np.float64], ...]) -> None:
    # Mean square against σ² = 1 with the SE from 40 batch means of 1000 s (100
    # correlation times of the lowest frequency 0.01 Hz, so the batches are independent).
    for axis in lowfreq_series:
        batches = (axis**2).reshape(40, -1).mean(axis=1)
        se = batches.std(ddof=1) / np.sqrt(batches.size)
        assert abs(batches.mean() - 1.0) < 3 * se


def test_preset_files() -> None:
    # Every shipped preset reads (comment lines skipped), and the scenario key finds it.
    from acqsim.scenario.model import load_scenario
    from acqsim.scenario.schema import ScenarioError, psd_presets

    medium = Path(__file__).parents[1] / "scenarios" / "geo_ground_medium.toml"
    names = psd_presets()
    assert "lowfreq-gauss-markov-1Hz" in names
    for name in names:
        sc = load_scenario(medium, [f'vibration.preset="{name}"'])
        assert sc.psd_file is not None and sc.psd_file.name == f"{name}.csv"
        f, s = from_psd_file(sc.psd_file)
        assert f.size >= 2 and np.all(s >= 0)
        head = sc.psd_file.read_text().splitlines()[0]
        assert head.startswith("#")  # the source is stated in the file
    f, s = from_psd_file(
        load_scenario(medium, ["vibration.preset=lowfreq-gauss-markov-1Hz"]).psd_file
    )
    assert psd_std(f, s, 100.0) == pytest.approx(10e-6, rel=2e-3)  # its stated level (trapezoid)
    with pytest.raises(ScenarioError, match="unknown preset"):
        load_scenario(medium, ["vibration.preset=silex"])
    with pytest.raises(ScenarioError, match="preset or psd_file, not both"):
        from acqsim.scenario.model import scenario_from_dict

        raw = load_scenario(medium).to_dict()
        raw["vibration"].update(preset="lowfreq-gauss-markov-1Hz", psd_file="x.csv")
        scenario_from_dict(raw)


def test_peak_response_bound_is_above_the_true_peak() -> None:
    """The grid peak times 1/(1 - pi d/n) (Bernstein) bounds max |H|^2 from above, and not loosely.

    200 random 32-tap filters on a deliberately coarse grid (raised to 32 M =
    1024 points): the bound must lie above the peak on a 2^18-point grid
    (within 1e-9 of the true one for 32 taps) and at most the stated factor
    1/(1 - pi 31/1024) = 1.105 above it.
    """
    from acqsim.physics.vibration.multirate import peak_response_squared

    rng = np.random.default_rng(3)
    factor = 1.0 / (1.0 - np.pi * 31 / 1024)
    for _ in range(200):
        h = rng.normal(size=32)
        bound = float(peak_response_squared(h[:, None], 64)[0])
        fine = float((np.abs(np.fft.rfft(h, n=1 << 18)) ** 2).max())
        assert fine <= bound <= factor * fine * (1 + 1e-12)


def _record_designs(monkeypatch: pytest.MonkeyPatch) -> list[NDArray[np.float64]]:
    """Check every ``firwin2`` design the generators make against ``scipy.signal.firwin2``
    on the same arguments; the list of the designs checked."""
    from acqsim.physics.vibration import multirate, polyphase

    own = multirate.firwin2
    checked: list[NDArray[np.float64]] = []

    def both(
        numtaps: int,
        freq: ArrayLike,
        gain: ArrayLike,
        *,
        kaiser_beta: float,
        fs: float,
        nfreqs: int | None = None,
    ) -> NDArray[np.float64]:
        ours = own(numtaps, freq, gain, kaiser_beta=kaiser_beta, fs=fs, nfreqs=nfreqs)
        theirs = signal.firwin2(
            numtaps, freq, gain, nfreqs=nfreqs, window=("kaiser", kaiser_beta), fs=fs
        )
        assert ours.dtype == np.float64 and ours.shape == theirs.shape == (numtaps,)
        diff = float(np.max(np.abs(ours - theirs)))
        assert np.array_equal(ours, theirs), (numtaps, diff)
        checked.append(ours)
        return ours

    monkeypatch.setattr(multirate, "firwin2", both)
    monkeypatch.setattr(polyphase, "firwin2", both)
    return checked


def _one_over_f() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    f = np.geomspace(0.01, 2500.0, 100)
    return f, 1.0 / f


# The generators' designs over their parameter range: the polyphase default at Table 1 and
# at other bands (6.5 Hz to f_s / 4; 8 to 12,500 taps, even and odd lengths; a coarse PSD
# shape, whose grid repeats B), Kaiser beta 2 to 8.6; the multi-rate bands (flat 0.01 to
# 5 Hz, the shipped low-frequency preset, a 1/f shape over six bands).
DESIGN_CASES: list[tuple[float, float, dict[str, object]]] = [
    (BAND, FS, {}),
    (37.0, FS, {}),
    (6.5, FS, {}),
    (250.0, FS, {}),
    (2500.0, FS, {}),
    (50.0, 1000.0, {}),
    (BAND, FS, {"kaiser_beta": 2.0}),
    (BAND, FS, {"kaiser_beta": 8.6}),
    (BAND, FS, {"taps_per_phase": 33}),
    (BAND, FS, {"taps_per_phase": 48}),
    (BAND, FS, {"psd": ([0.0, 50.0, 100.0], [1.0, 2.0, 1.0])}),
    (1.0, FS, {}),
    (0.01, FS, {}),
    (5.0, FS, {"kaiser_beta": 6.0}),
    (BAND, FS, {"psd": "preset"}),
    (2500.0, FS, {"psd": "1/f"}),
]


@pytest.mark.parametrize(("band", "fs", "kwargs"), DESIGN_CASES)
def test_numpy_firwin2_is_scipys_bit_for_bit(
    band: float, fs: float, kwargs: dict[str, object], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The NumPy design (:func:`acqsim.physics.vibration.multirate.firwin2`) gives
    ``scipy.signal.firwin2``'s taps exactly for every design the generators make over
    their parameter range: equal, not close (the per-trial results are compared bit for
    bit with a reference, ``tests/test_trials_reference.py``)."""
    kw = dict(kwargs)
    if kw.get("psd") == "1/f":
        kw["psd"] = _one_over_f()
    elif kw.get("psd") == "preset":
        kw["psd"] = from_psd_file(
            Path(__file__).parents[1] / "scenarios" / "psd" / "lowfreq-gauss-markov-1Hz.csv"
        )
    checked = _record_designs(monkeypatch)
    VibrationModel(SIGMA, band, fs, **kw)  # type: ignore[arg-type]
    assert checked  # at least one design was made, and compared


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((8, [0.0, 1.0, 2.0], [1.0, 1.0, 1.0]), {}, "Type II"),
        ((7, [0.0, 0.5, 0.4, 2.0], [1.0, 1.0, 0.0, 0.0]), {}, "nondecreasing"),
        ((7, [0.0, 0.5, 0.5, 0.5, 2.0], [1.0, 1.0, 0.0, 0.0, 0.0]), {}, "more than twice"),
        ((7, [0.0, 1.0, 1.9], [1.0, 1.0, 0.0]), {}, "start with 0 and end with fs/2"),
        ((7, [0.0, 1.0, 2.0], [1.0, 0.0]), {}, "same length"),
        ((9, [0.0, 1.0, 2.0], [1.0, 1.0, 0.0]), {"nfreqs": 9}, "less than nfreqs"),
    ],
)
def test_numpy_firwin2_refuses_what_scipy_refuses(
    args: tuple[object, ...], kwargs: dict[str, object], match: str
) -> None:
    from acqsim.physics.vibration.multirate import firwin2

    with pytest.raises(ValueError, match=match):
        signal.firwin2(*args, window=("kaiser", 4.0), fs=4.0, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=match):
        firwin2(*args, kaiser_beta=4.0, fs=4.0, **kwargs)  # type: ignore[arg-type]

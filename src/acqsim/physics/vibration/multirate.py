"""The multi-rate jitter generator: bands of FIRs at decreasing rates, cubic interpolation.

:class:`MultirateJitter`, built by :func:`acqsim.physics.vibration.model.VibrationModel`
for ``method="multirate"`` (low bandwidths, whose polyphase design would be too
long, and low-frequency PSD content it cannot resolve; the package notes give
the design, its accuracy and cost).
Band ``b`` holds ``[c_b / 2, 2 c_{b-1}]`` around the crossovers
``c_b = B / K^{b+1}``; each band's FIR runs at its own rate and is
interpolated to the detector rate.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from acqsim.physics.vibration.compiled import polyphase_fir
from acqsim.physics.vibration.psd import check_psd
from acqsim.streams import BlockStream

__all__ = [
    "BAND_OVERSAMPLING",
    "BAND_RATIO",
    "CACHED_CHUNKS",
    "DIRECT_MACS_PER_FFT_POINT",
    "MAX_BAND_TAPS",
    "MAX_BAND_UPSAMPLE",
    "RESOLUTION_DIVISOR",
    "MultirateBand",
    "MultirateJitter",
    "band_plan",
    "direct_is_cheaper",
    "field_start_points",
    "firwin2",
    "peak_response_squared",
    "upper_share",
    "window_range",
]

#: Frequency ratio between adjacent bands of the multi-rate generator.
BAND_RATIO = 8
#: A band is generated at >= this many times its highest frequency (cubic interpolation).
BAND_OVERSAMPLING = 16
#: Largest upsampling factor of a band (bounds the interpolation table).
MAX_BAND_UPSAMPLE = 65_536
#: Largest FIR of a band (taps at the band's rate).
MAX_BAND_TAPS = 65_536
#: Frequency resolution of a band's FIR: its lower crossover (or lowest PSD feature) / this.
RESOLUTION_DIVISOR = 8
#: Low-rate grid chunks a band keeps (the last computed, per stream): a field's later
#: windows reuse the chunks its earlier windows computed.
CACHED_CHUNKS = 4
#: Multiply-adds of a band's direct FIR that cost what one point of its FFT grid chunk
#: costs (measured on one machine: 0.12 ns a multiply-add of the compiled loop, 63 ns a
#: point of a chunk's normals, rfft and irfft); see :func:`direct_is_cheaper`.
DIRECT_MACS_PER_FFT_POINT = 500


def _smoothstep(z: NDArray[np.float64]) -> NDArray[np.float64]:
    z = np.clip(z, 0.0, 1.0)
    return z * z * (3.0 - 2.0 * z)


def upper_share(f: NDArray[np.float64], c: float) -> NDArray[np.float64]:
    """Power share of the band above crossover ``c``: 0 below c/2, 1 above 2c, smooth in log f.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies (Hz).
    c : float
        Crossover frequency (Hz).

    Returns
    -------
    numpy.ndarray
        The share (-) at each frequency, in [0, 1].
    """
    with np.errstate(divide="ignore"):
        x = np.log2(np.maximum(f, 1e-300) / c)
    return _smoothstep((x + 1.0) / 2.0)


def _lagrange_weights(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cubic Lagrange weights on nodes -1, 0, 1, 2 at positions ``t`` in [0, 1) (rows)."""
    return np.stack(
        [
            -t * (t - 1.0) * (t - 2.0) / 6.0,
            (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
            -(t + 1.0) * t * (t - 2.0) / 2.0,
            (t + 1.0) * t * (t - 1.0) / 6.0,
        ],
        axis=1,
    )


def firwin2(
    numtaps: int,
    freq: ArrayLike,
    gain: ArrayLike,
    *,
    kaiser_beta: float,
    fs: float,
    nfreqs: int | None = None,
) -> NDArray[np.float64]:
    """An FIR by frequency sampling, Kaiser-windowed: ``scipy.signal.firwin2`` in NumPy.

    The design of ``scipy.signal.firwin2(numtaps, freq, gain, nfreqs=nfreqs,
    window=("kaiser", kaiser_beta), fs=fs)`` for a symmetric filter (types I and
    II), step for step: the gain interpolated linearly on ``nfreqs`` points from 0
    to ``fs / 2`` (a frequency given twice is first split by ``eps fs / 2`` either
    way), the phase shift of a delay of ``(numtaps - 1) / 2`` taps, the inverse real
    FFT, its first ``numtaps`` values times the Kaiser window. NumPy's inverse FFT
    and Kaiser window are the ones SciPy's design uses in value (the same pocketfft,
    the same Cephes series), so the taps are SciPy's bit for bit on the designs of
    both generators (``tests/test_vibration.py`` compares them over their parameter
    range); it spares the run's processes importing ``scipy.signal`` (about a second).

    Parameters
    ----------
    numtaps : int
        Filter length (>= 1).
    freq, gain : array_like
        Frequencies (Hz, from 0 to ``fs / 2``, nondecreasing, none more than twice) and
        the amplitude at each.
    kaiser_beta : float
        Kaiser window parameter.
    fs : float
        Sample rate (Hz).
    nfreqs : int, optional
        Points of the frequency grid (> ``numtaps``; default ``1 + 2^ceil(log2 numtaps)``).

    Returns
    -------
    numpy.ndarray
        The ``numtaps`` taps.

    Raises
    ------
    ValueError
        The inputs ``scipy.signal.firwin2`` refuses, with its messages.
    """
    f = np.array(freq, dtype=np.float64)
    g = np.asarray(gain, dtype=np.float64)
    if not (math.isfinite(fs) and fs > 0.0):
        raise ValueError(f"Sampling frequency fs={fs} must be positive.")
    nyq = 0.5 * fs
    if f.shape[0] != g.shape[0]:
        raise ValueError("freq and gain must be of same length.")
    if nfreqs is not None and numtaps >= nfreqs:
        raise ValueError(
            f"ntaps must be less than nfreqs, but firwin2 was called with "
            f"ntaps={numtaps} and nfreqs={nfreqs}"
        )
    if f[0] != 0 or f[-1] != nyq:
        raise ValueError("freq must start with 0 and end with fs/2.")
    d = f[1:] - f[:-1]
    if np.any(d < 0):
        raise ValueError("The values in freq must be nondecreasing.")
    if np.any(d[:-1] + d[1:] == 0):
        raise ValueError("A value in freq must not occur more than twice.")
    if f[1] == 0:
        raise ValueError("Value 0 must not be repeated in freq")
    if f[-2] == nyq:
        raise ValueError("Value fs/2 must not be repeated in freq")
    if numtaps % 2 == 0 and g[-1] != 0.0:
        raise ValueError("A Type II filter must have zero gain at the Nyquist frequency.")
    if nfreqs is None:
        nfreqs = 1 + 2 ** math.ceil(math.log(numtaps, 2))
    if np.any(d == 0):  # split a repeated frequency so that the interpolation sees a step
        eps = np.finfo(np.float64).eps * nyq
        for k in range(f.shape[0] - 1):
            if f[k] == f[k + 1]:
                f[k] = f[k] - eps
                f[k + 1] = f[k + 1] + eps
        if np.any(f[1:] - f[:-1] <= 0):
            raise ValueError(
                "freq cannot contain numbers that are too close (within eps * (fs/2): "
                f"{eps}) to a repeated value"
            )
    x = np.linspace(0.0, nyq, nfreqs)
    fx = np.interp(x, f, g)
    # the same expression as SciPy's, so the same rounding
    shift = np.exp(-(numtaps - 1) / 2.0 * 1j * np.pi * x / nyq)
    out_full = np.fft.irfft(fx * shift)
    taps: NDArray[np.float64] = out_full[:numtaps] * np.kaiser(numtaps, kaiser_beta)
    return taps


def peak_response_squared(taps: NDArray[np.float64], points: int) -> NDArray[np.float64]:
    """Upper bound on ``max_f |H(f)|^2`` of FIR(s) ``taps`` (along axis 0), from a grid.

    ``T(w) = |H(e^{iw})|^2`` is a real trigonometric polynomial of degree
    ``d = M - 1`` (``M`` taps). On a grid of ``n`` points (spacing ``2 pi / n``)
    the maximiser lies within ``pi / n`` of a node, and Bernstein's inequality
    ``max |T'| <= d max |T|`` gives ``max T <= max_grid T / (1 - pi d / n)``.
    ``n`` is raised to at least ``32 M`` (the factor is then below 1.11; 1.012
    for the 32-tap polyphase branches on 8192 points).
    """
    m = taps.shape[0]
    n = max(int(points), 32 * m)
    grid = np.abs(np.fft.rfft(taps, n=n, axis=0)) ** 2
    factor = 1.0 / (1.0 - math.pi * (m - 1) / n)
    result: NDArray[np.float64] = grid.max(axis=0) * factor
    return result


def window_range(n0: int, n1: int) -> tuple[int, int]:
    """``(n0, n1)`` as ints, checked ``0 <= n0 <= n1`` (both generators' windows)."""
    n0, n1 = int(n0), int(n1)
    if not 0 <= n0 <= n1:
        raise ValueError(f"VibrationModel.window: need 0 <= n0 <= n1, got {n0}, {n1}")
    return n0, n1


def _grid(taps: int) -> tuple[int, int]:
    """A band's grid chunk (low-rate values) and its FFT length before rounding up."""
    chunk = max(4096, 4 * taps)
    return chunk, chunk + taps - 1


def _field_values(big_l: int, field_samples: int) -> int:
    """Low-rate values the windows of a field of ``field_samples`` samples need."""
    return field_samples // big_l + 2 + (3 if big_l > 1 else 0)


def _fft_points(big_l: int, taps: int, field_samples: int) -> int:
    """FFT points a field's windows compute on the grid (whole chunks, and the chunk
    before sample 0 when the band interpolates), counted as :func:`field_start_points`."""
    chunk, points = _grid(taps)
    chunks = _field_values(big_l, field_samples) // chunk + 1 + (1 if big_l > 1 else 0)
    return chunks * points


def direct_is_cheaper(big_l: int, taps: int, field_samples: int | None) -> bool:
    """Whether a band computes a field's low-rate values by direct convolution.

    Direct: ``taps`` multiply-adds a value, only the values a window needs; the grid:
    whole FFT chunks. Direct where its multiply-adds for a field are fewer than
    :data:`DIRECT_MACS_PER_FFT_POINT` times the grid's FFT points for it: fields of a few
    samples (whose grid chunks cost milliseconds) and bands of few taps. ``None`` (no
    field length known): the grid.
    """
    if field_samples is None:
        return False
    n = max(1, int(field_samples))
    return _field_values(big_l, n) * taps < DIRECT_MACS_PER_FFT_POINT * _fft_points(big_l, taps, n)


class MultirateBand:
    """One band of the multi-rate generator: an FIR at ``f_b = f_s / L`` and cubic interpolation.

    Low-rate values ``u[k] = sum_j g[j] w[k - j]`` (``w`` white N(0, 1) on the
    band's lane), computed by FFT on a fixed grid of ``chunk`` outputs
    anchored at ``k = 0``. Detector sample ``n = q L + p`` is

        y[n] = sum_{i=0}^{3} W[p, i] u[q - 3 + i],

    ``W`` the cubic Lagrange weights at ``t = p / L`` on nodes ``q-3 .. q``
    (position ``q - 2 + t``), each phase scaled so that ``Var y[n]`` is exactly
    the band's variance; the interpolation runs on a fixed grid of ``rows``
    low-rate rows as one matrix product. ``L = 1``: ``y[n] = u[n]``.

    Parameters
    ----------
    lane : int
        The :class:`acqsim.streams.BlockStream` lane of the band's white numbers.
    upsample : int
        L, detector samples per low-rate value.
    sample_rate_Hz : float
        Detector sample rate ``f_s`` (Hz).
    amplitude : numpy.ndarray
        Target amplitude response on a uniform grid from 0 to the band's Nyquist.
    variance : float
        The band's variance (rad²).
    n_taps : int
        FIR length at the band's rate.
    kaiser_beta : float
        Kaiser window parameter of the ``firwin2`` design.
    field_samples : int, optional
        Detector samples of the fields the band serves: where direct convolution costs
        less for such fields (:func:`direct_is_cheaper`), every value is computed that
        way (:attr:`direct`), else on the FFT grid. Either way a value is computed by
        the same arithmetic in every window.
    """

    def __init__(
        self,
        lane: int,
        upsample: int,
        sample_rate_Hz: float,
        amplitude: NDArray[np.float64],
        variance: float,
        n_taps: int,
        kaiser_beta: float,
        field_samples: int | None = None,
    ) -> None:
        self.lane = lane
        self.upsample = upsample
        self.rate_Hz = sample_rate_Hz / upsample
        nyq = self.rate_Hz / 2.0
        grid = np.linspace(0.0, nyq, amplitude.size)
        g = firwin2(n_taps, grid, amplitude, kaiser_beta=kaiser_beta, fs=self.rate_Hz)
        energy = float(np.dot(g, g))
        if not energy > 0.0:
            raise ValueError("VibrationModel: a band's filter is empty; raise the resolution")
        self.taps = g * math.sqrt(variance / energy)
        self.variance = variance
        m = n_taps
        from scipy import fft as sfft  # imported where a band is built (not by polyphase runs)

        self.chunk, points = _grid(m)
        self.nfft = int(sfft.next_fast_len(points, real=True))
        self.direct = direct_is_cheaper(upsample, m, field_samples)
        # the direct FIR's matrix: row j multiplies w[k - m + 1 + j] (polyphase_fir's order)
        self._reversed = (
            np.ascontiguousarray(self.taps[::-1].reshape(m, 1)) if self.direct else None
        )
        self._spectrum = sfft.rfft(self.taps, self.nfft)
        big_l = upsample
        if big_l > 1:
            rho = np.array([float(np.dot(g[: m - k], g[k:])) / energy for k in range(4)])
            w = _lagrange_weights(np.arange(big_l) / big_l)
            cov = rho[np.abs(np.subtract.outer(np.arange(4), np.arange(4)))]
            var = np.einsum("pi,ij,pj->p", w, cov, w)
            self.weights = np.ascontiguousarray((w / np.sqrt(var)[:, None]).T)  # (4, L)
            self.rows = max(1, -(-8192 // big_l))
        else:
            self.weights = np.ones((1, 1))
            self.rows = 1
        # history of low-rate numbers before floor(n / L) that sample n needs
        self.history = m - 1 + (3 if big_l > 1 else 0)
        # the last grid chunks computed, keyed by (stream, chunk): a chunk's values are
        # the same whichever window asks for them, so reusing one changes no value
        self._cache: dict[tuple[tuple[bytes, int, int], int], NDArray[np.float64]] = {}

    def gain_squared(self, nfft: int = 8192) -> float:
        """Bound on ``||y||^2 / ||w||^2``: interpolation gain^2 times the FIR's peak response^2."""
        interp = float(np.sum(np.sum(np.abs(self.weights), axis=0) ** 2))
        return interp * float(peak_response_squared(self.taps, max(nfft, 16 * self.taps.size)))

    def lowrate(self, stream: BlockStream, k0: int, k1: int) -> NDArray[np.float64]:
        """``u[k0 .. k1-1]``, each value computed in its grid chunk (or directly).

        Direct (:attr:`direct`): each value the compiled fixed-order sum over its taps
        (:func:`acqsim.physics.vibration.compiled.polyphase_fir`). On the grid: the last
        :data:`CACHED_CHUNKS` chunks computed are kept (keyed by the stream's key, block
        size and lane, and the chunk): the windows of one field that fall in one chunk
        compute it once.
        """
        if self._reversed is not None:  # direct
            w = stream.normals(k0 - self.taps.size + 1, k1)
            return polyphase_fir(w, self._reversed)
        from scipy import fft as sfft

        c, m = self.chunk, self.taps.size
        c0, c1 = k0 // c, (k1 - 1) // c + 1
        out = np.empty((c1 - c0) * c)
        ident = (stream.key.tobytes(), stream.block_size, stream.lane)
        cache = self._cache
        for i, cc in enumerate(range(c0, c1)):
            got = cache.get((ident, cc))
            if got is None:
                w = stream.normals(cc * c - m + 1, (cc + 1) * c)
                conv = sfft.irfft(sfft.rfft(w, self.nfft) * self._spectrum, self.nfft)
                got = conv[m - 1 : m - 1 + c].copy()
                if len(cache) >= CACHED_CHUNKS:
                    del cache[next(iter(cache))]  # the oldest
                cache[(ident, cc)] = got
            out[i * c : (i + 1) * c] = got
        result: NDArray[np.float64] = out[k0 - c0 * c : k1 - c0 * c]
        return result

    def window(self, stream: BlockStream, n0: int, n1: int) -> NDArray[np.float64]:
        """The band's detector samples ``y[n0 .. n1-1]`` (rad), each in its grid chunk."""
        big_l = self.upsample
        if big_l == 1:
            return self.lowrate(stream, n0, n1)
        if self.direct:
            # only the rows the window needs, interpolated in the FIR's fixed order
            q0, q1 = n0 // big_l, (n1 - 1) // big_l + 1
            direct = polyphase_fir(self.lowrate(stream, q0 - 3, q1), self.weights)
            return direct[n0 - q0 * big_l : n1 - q0 * big_l]
        r = self.rows
        c0 = (n0 // big_l) // r
        c1 = ((n1 - 1) // big_l) // r + 1
        u = self.lowrate(stream, c0 * r - 3, c1 * r)
        rows = sliding_window_view(u, 4).reshape(c1 - c0, r, 4)
        y: NDArray[np.float64] = (rows @ self.weights).reshape(-1)
        a = n0 - c0 * r * big_l
        return y[a : a + n1 - n0]


def band_plan(
    bandwidth_Hz: float, sample_rate_Hz: float, lowest_Hz: float
) -> list[tuple[float, float | None, float | None, int, int]]:
    """The bands: (top frequency, upper crossover, lower crossover, L, taps) each, top band first.

    Band ``b`` holds ``[c_b / 2, 2 c_{b-1}]`` with crossovers
    ``c_b = B / K^{b+1}`` (``K`` = :data:`BAND_RATIO`); the last band reaches
    DC. Enough bands that the last one resolves ``lowest_Hz`` (the lowest
    frequency at which the PSD has detail; ``B`` for a flat spectrum).

    Parameters
    ----------
    bandwidth_Hz : float
        Upper band edge ``B`` (Hz).
    sample_rate_Hz : float
        Detector sample rate ``f_s`` (Hz).
    lowest_Hz : float
        Lowest frequency to resolve (Hz).

    Returns
    -------
    list of (float, float or None, float or None, int, int)
        Per band: top frequency (Hz), upper and lower crossover (Hz; None for
        the top band's upper and the last band's lower), upsampling factor L
        and number of FIR taps.

    Raises
    ------
    ValueError
        If a band would need more than :data:`MAX_BAND_TAPS` taps.
    """
    band, fs, k = bandwidth_Hz, sample_rate_Hz, float(BAND_RATIO)
    ratio = band / lowest_Hz
    nb = 1 if ratio <= 1.0 else max(1, math.ceil(math.log(ratio) / math.log(k) - 1e-9))
    plan: list[tuple[float, float | None, float | None, int, int]] = []
    for b in range(nb):
        upper = None if b == 0 else band / k**b
        lower = band / k ** (b + 1) if b < nb - 1 else None
        top = band if upper is None else min(band, 2.0 * upper)
        big_l = max(1, min(MAX_BAND_UPSAMPLE, math.floor(fs / (BAND_OVERSAMPLING * top))))
        rate = fs / big_l
        res = (lower if lower is not None else min(lowest_Hz, band)) / RESOLUTION_DIVISOR
        taps = math.ceil(rate / res)
        if taps > MAX_BAND_TAPS:
            raise ValueError(
                f"VibrationModel: the spectrum's detail at {lowest_Hz:g} Hz needs a {taps}-tap"
                f" filter (at most {MAX_BAND_TAPS}); the band is too narrow for"
                f" sample_rate_Hz {fs:g}"
            )
        plan.append((top, upper, lower, big_l, taps))
    return plan


def field_start_points(
    bandwidth_Hz: float, sample_rate_Hz: float, lowest_Hz: float, field_samples: int | None = None
) -> int:
    """FFT points a field's first jitter window computes, both axes (an estimate).

    A band on the grid computes its chunks whole: a window at a field's start needs
    the chunk before sample 0 too when the band interpolates (``L > 1``, three earlier
    low-rate values), so two chunks a band an axis, each an ``rfft`` and ``irfft`` of
    ``chunk + taps - 1`` points (rounded up to a fast length by the generator), the
    pair counted as its length. This is the fixed work of a field, whatever its
    samples: the work estimate counts it. A band that convolves directly for fields
    of ``field_samples`` (:func:`direct_is_cheaper`) counts its field's multiply-adds
    over :data:`DIRECT_MACS_PER_FFT_POINT` instead. Bands without content are counted
    too (the plan does not know the PSD).
    """
    points = 0.0
    for _top, _upper, _lower, big_l, taps in band_plan(bandwidth_Hz, sample_rate_Hz, lowest_Hz):
        if field_samples is not None and direct_is_cheaper(big_l, taps, field_samples):
            macs = _field_values(big_l, max(1, int(field_samples))) * taps
            points += 2 * macs / DIRECT_MACS_PER_FFT_POINT
        else:
            points += 2 * _fft_points(big_l, taps, 1)  # a field's first window, two axes
    return int(math.ceil(points))


class MultirateJitter:
    """Two jitter axes, each the sum of :class:`MultirateBand` outputs (package notes).

    Built by :func:`acqsim.physics.vibration.model.VibrationModel`, which checks
    the inputs and finds ``lowest_Hz``.

    Parameters
    ----------
    std_rad, bandwidth_Hz, sample_rate_Hz, psd
        σ (rad), ``B`` (Hz), ``f_s`` (Hz) and the PSD shape (or None), as for
        :func:`acqsim.physics.vibration.model.VibrationModel`.
    lowest_Hz : float
        The PSD's lowest frequency of detail below ``B`` (Hz,
        :func:`acqsim.physics.vibration.psd.lowest_detail_Hz`).
    kaiser_beta : float
        Kaiser window parameter of the band FIRs.
    field_samples : int, optional
        Detector samples of a field, for each band's choice of direct convolution or
        the FFT grid (:class:`MultirateBand`).

    Attributes
    ----------
    method : str
        ``"multirate"``.
    bands : list of MultirateBand
        The bands with content, top band first.
    upsample, low_rate_Hz, taps, taps_per_phase
        Those of the top band (L, its rate in Hz, its FIR, the FIR's length).
    history : int
        The largest over the bands.
    branch_energy_spread : float
        0 (every interpolation phase is scaled exactly).
    """

    method = "multirate"

    def __init__(
        self,
        std_rad: float,
        bandwidth_Hz: float,
        sample_rate_Hz: float,
        psd: tuple[ArrayLike, ArrayLike] | None,
        *,
        lowest_Hz: float,
        kaiser_beta: float,
        field_samples: int | None = None,
    ) -> None:
        self.std_rad = float(std_rad)
        self.bandwidth_Hz = float(bandwidth_Hz)
        self.sample_rate_Hz = fs = float(sample_rate_Hz)
        plan = band_plan(self.bandwidth_Hz, fs, lowest_Hz)
        specs = []
        for top, upper, lower, big_l, taps in plan:
            rate = fs / big_l
            nfreqs = 1 + 2 ** max(16, math.ceil(math.log2(taps)) + 1)
            f = np.linspace(0.0, rate / 2.0, nfreqs)
            share = np.ones_like(f)
            if lower is not None:
                share *= upper_share(f, lower)
            if upper is not None:
                share *= 1.0 - upper_share(f, upper)
            s = self._target(psd, f) * share * (f <= top)
            specs.append((big_l, taps, s, float(np.trapezoid(s, f))))
        total = sum(p for *_, p in specs)
        if not total > 0.0:
            raise ValueError("VibrationModel: the PSD is zero over [0, bandwidth_Hz]")
        self.bands: list[MultirateBand] = []
        for lane, (big_l, taps, s, power) in enumerate(specs, start=1):
            if power <= 0.0:
                continue  # no content in this band
            amp = np.sqrt(s / s.max())
            var = self.std_rad**2 * power / total
            self.bands.append(
                MultirateBand(lane, big_l, fs, amp, var, taps, kaiser_beta, field_samples)
            )
        first = self.bands[0]
        self.upsample = first.upsample
        self.low_rate_Hz = first.rate_Hz
        self.taps_per_phase = first.taps.size
        self.taps: NDArray[np.float64] = first.taps
        self.history = max(b.history for b in self.bands)
        self.branch_energy_spread = 0.0

    def _target(
        self, psd: tuple[ArrayLike, ArrayLike] | None, f: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Target PSD shape at ``f`` (held at the table's ends, zero above B)."""
        if psd is None:
            s = np.ones_like(f)
        else:
            ft, st = check_psd(*psd)
            s = np.interp(f, ft, st)
        return np.where(f <= self.bandwidth_Hz, s, 0.0)

    def __repr__(self) -> str:
        return (
            f"MultirateJitter(std_rad={self.std_rad!r}, bandwidth_Hz={self.bandwidth_Hz!r},"
            f" sample_rate_Hz={self.sample_rate_Hz!r}, bands={len(self.bands)})"
        )

    def design_bytes(self) -> int:
        """Estimated peak memory (bytes) of the design (the largest band's ``firwin2``)."""
        design = 0
        for b in self.bands:
            nfreqs = 1 + 2 ** max(16, math.ceil(math.log2(b.taps.size)) + 1)
            design = max(design, 80 * nfreqs + 32 * b.weights.size)
        return design

    def operator_norm(self, nfft: int = 8192) -> float:
        """Bound on the gain from the white numbers to detector samples (rad).

        The bands have independent inputs: ``G^2`` is the sum of the bands'
        ``G_b^2`` (:meth:`MultirateBand.gain_squared`).
        """
        if self.std_rad == 0.0:
            return 0.0
        return math.sqrt(sum(b.gain_squared(nfft) for b in self.bands))

    def memory_bytes(self, samples: int) -> int:
        """Estimated peak memory (bytes) for windows of ``samples`` samples.

        The bands' tables (FIRs, FFT spectra, interpolation weights) plus the
        temporaries of one :meth:`window` call (both axes). Rounded up from
        tracemalloc measurements (see ``tests/test_vibration.py``).
        """
        n = max(1, int(samples))
        total = 24 * n  # the two accumulated axes and one band output
        for b in self.bands:
            big_l, m = b.upsample, b.taps.size
            tables = 8 * b.weights.size + 16 * b.nfft + 8 * m
            covered = n + 2 * b.rows * big_l
            low = covered // big_l + 2 * b.chunk + m + 8
            temps = 8 * (2 * covered + 2 * low) + 16 * 4 * b.nfft
            total += tables + temps
        return int(total)

    def window(
        self, stream_x: BlockStream, stream_y: BlockStream, n0: int, n1: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jitter of both axes at detector samples ``n0 .. n1-1`` of a field (rad).

        Band ``b`` of an axis draws from lane ``b.lane`` of the axis's stream.
        See :meth:`acqsim.physics.vibration.model.JitterGenerator.window`.
        """
        n0, n1 = window_range(n0, n1)
        if n1 == n0 or self.std_rad == 0.0:
            return np.zeros(n1 - n0), np.zeros(n1 - n0)
        axes = []
        for stream in (stream_x, stream_y):
            total = np.zeros(n1 - n0)
            for band in self.bands:
                total += band.window(stream.on_lane(band.lane), n0, n1)
            axes.append(total)
        return axes[0], axes[1]

"""Platform jitter: two-axis coloured Gaussian noise, random access by sample index.

Kasdin's shaping-filter view of coloured noise (N. J. Kasdin, "Discrete
simulation of colored noise and stochastic processes and 1/f^α power law
noise generation", Proc. IEEE 83(5), 802-827, 1995): white Gaussian noise
through a linear filter whose amplitude response is the square root of the
target PSD. The seed paper synthesises the same process in the frequency
domain (random amplitudes and phases, inverse FFT); a causal FIR gives the
same second-order statistics and, unlike an FFT of the whole field, lets any
stretch of an hours-long field be generated alone.

Design
------
* The jitter is band-limited (``B`` = 100 Hz in Table 1) but the detector
  samples at ``f_s`` = 10 kHz. White N(0, 1) numbers are drawn at the low
  rate ``f_l = f_s / L`` (``L = floor(f_s / (low_rate_factor B))``, default
  factor 4: ``f_l`` = 400 Hz, ``L`` = 25) and upsampled by one polyphase FIR
  ``h`` of ``N = M L`` taps at ``f_s``: sample ``n = q L + p`` of an axis is

      y[n] = sum_{m=0}^{M-1} w[q - m] h[p + m L],

  so it depends only on low-rate numbers ``w[q - M + 1] .. w[q]``, with
  ``q = floor(n / L)`` (causal; :attr:`VibrationModel.history` = ``M - 1``
  numbers before the field start, drawn from the same stream at negative
  indices). Only ``1/L`` random numbers per detector sample are drawn.
* ``h`` is designed at ``f_s`` by frequency sampling (``scipy.signal.firwin2``)
  with amplitude ``sqrt(S(f))`` up to ``B`` and 0 above (the paper's
  band-limited spectrum), Kaiser window ``beta`` (default 4). The zero-stuffed
  low-rate noise is white at ``f_s``, so the output PSD is ``|H(f)|^2`` times a
  constant: there are no images to remove beyond the filter's own stopband,
  which also covers everything above ``f_l / 2``.
* Normalisation: the variance at phase ``p`` is the energy of branch
  ``h[p::L]``. Each branch is scaled to energy ``σ²``, so every sample has
  variance exactly ``σ²``. Before scaling the branch energies differ by
  :attr:`VibrationModel.branch_energy_spread` (max/min − 1; 8e-7 for the
  default design), which bounds the residual cyclostationarity: the scaling
  is a periodic gain ``1 + O(spread)`` at ``f_l`` and its harmonics.
* Default ``M = ceil(8 f_l / B)`` (32 for Table 1; ``N`` = 800 taps): the
  frequency resolution is about ``f_l / M`` = 12.5 Hz = ``B / 8``.

Accuracy of the default Table-1 design (``M`` = 32, ``beta`` = 4, from the
filter's exact response): in-band level +0.16 dB on average over
``0 < f <= 0.9 B`` (σ² is exact; the transition band holds a little less power
than the brick wall), worst bin 0.72 dB (near ``0.9 B``, the start of the
transition), −45 dB at ``1.2 B``, −55 dB for ``f >= 1.5 B``. Longer filters
sharpen the edge: ``M`` = 40 gives 0.26 dB worst in band, ``M`` = 48 gives
0.17 dB; ``beta`` trades stopband depth for transition width. Spectral detail
finer than ``f_l / M`` (e.g. a 1/f² rise below 10 Hz) is smoothed: raise
``taps_per_phase`` for such PSDs.

Cost per detector sample (two axes, Table 1): the FIR is a batched matrix
product (rows of ``M`` low-rate numbers times the ``M x L`` polyphase matrix,
BLAS), about 4 ns; the normals about 1 ns. See ``benchmarks/sample_cost.py``.

Multi-rate generator (low bandwidths, low-frequency PSD content)
-----------------------------------------------------------------
The polyphase filter has ``M L`` taps with ``L ~ f_s / (4 B)``: 8 million taps
for a 0.01 Hz band at 10 kHz (and its design and skip-bound response grew past
24 GB), and its resolution ``f_l / M ~ B / 8`` cannot follow PSD detail far
below ``B``. ``method="auto"`` (the default) keeps the polyphase design where
it has at most :data:`MAX_POLYPHASE_TAPS` taps and resolves the PSD's lowest
point below ``B`` -- the Table-1 default (flat, 100 Hz) is unchanged, bit for
bit -- and otherwise uses the multi-rate generator:

* The band ``[0, B]`` is split into bands ``b = 0, 1, ...`` with crossovers
  ``c_b = B / 8^{b+1}`` (smooth in log f over ``[c_b / 2, 2 c_b]``; the power
  shares of adjacent bands sum to 1), as many as needed for the last band
  (which reaches DC) to resolve the PSD's lowest positive frequency below
  ``B`` (one band for a flat spectrum).
* Band ``b`` is generated at its own rate ``f_b = f_s / L_b``, at least 16
  times its highest frequency, by an FIR designed at ``f_b`` (``firwin2``,
  Kaiser) with frequency resolution ``c_b / 8`` (the PSD's lowest point / 8
  for the last band), from its own white stream (lane ``b + 1`` of the
  axis's key), and interpolated to ``f_s`` by cubic Lagrange interpolation
  on the four latest low-rate values (causal, a delay of two low-rate
  samples); each interpolation phase is scaled so that every sample has
  exactly the band's variance, and the band variances sum to ``σ²``.
* Cost per detector sample: four multiply-adds a band plus the band FIRs at
  their low rates (by FFT on fixed chunks), a geometric sum over bands: it
  does not grow as the lowest frequency falls. Memory: the FIRs (at most a few
  thousand taps each), one ``4 x L_b`` interpolation table a band and one
  window's temporaries (:meth:`VibrationModel.memory_bytes`); tens of MB for
  0.01 Hz at 10 kHz, where the polyphase design needed tens of GB.

Spectral accuracy of the multi-rate generator. Flat band (any ``B`` at
``f_s / B >= 64``; the design is scale-invariant), from the exact response of
the FIR times the interpolator: in-band level +0.04 dB on average over
``0 < f <= 0.9 B``, worst bin 0.26 dB, at most -52 dB for ``f >= 1.5 B``, the
first interpolation image below -82 dB. A 1/f PSD from 0.01 Hz to ``f_s/4``
(four bands; ``tests/test_vibration.py::test_multirate_welch_psd``): the
Welch PSD of 40 000 s, in 22 logarithmic bands from 0.01 to 25 Hz, within
±0.2 dB of the target (the bound tested is 0.1 dB plus 4 standard errors of
the estimate), out of band below -60 dB. Random access is exact as for the
polyphase design (fixed chunk grids anchored at index 0); the band FIRs run
by FFT, so a white number inside a chunk but outside a sample's filter reach
changes that sample by rounding only (~1e-16 relative): the dependence is
causal in value, not bit for bit.

Exactness: the products are computed on a grid of fixed chunks of
:attr:`VibrationModel.chunk` low-rate rows anchored at low-rate index 0, every
chunk the same matrix shape. A sample is therefore computed by the same
arithmetic whatever window contains it: ``window(a, b)`` equals
``window(0, N)[a:b]`` bitwise (within one build of NumPy/BLAS on one CPU
type; across machines values agree to rounding).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from acqsim.physics.vibration.multirate import (
    MultirateBand,
    band_plan,
    peak_response_squared,
    upper_share,
)
from acqsim.physics.vibration.psd import (
    check_psd,
    lowest_detail_Hz,
)
from acqsim.streams import BlockStream

__all__ = [
    "MAX_POLYPHASE_TAPS",
    "METHODS",
    "VibrationModel",
    "generator_bytes",
]

#: Polyphase designs longer than this many taps (flat spectra at low
#: bandwidths) go to the multi-rate generator under ``method="auto"``.
MAX_POLYPHASE_TAPS = 16_384
METHODS = ("auto", "polyphase", "multirate")


def generator_bytes(
    std_rad: float,
    bandwidth_Hz: float,
    sample_rate_Hz: float,
    psd: tuple[ArrayLike, ArrayLike] | None,
    samples: int,
) -> int:
    """Estimated peak memory (bytes) of building the jitter generator and using it.

    The maximum of the design (for a polyphase filter: ``firwin2`` on a grid
    of ``nfreqs`` points and the ``rfft`` of the branches in
    :meth:`VibrationModel.operator_norm`) and :meth:`VibrationModel.memory_bytes`
    for windows of ``samples`` samples. Never builds a design larger than the
    multi-rate one (those are small), so it is safe to call on any input.
    """
    model = VibrationModel(std_rad, bandwidth_Hz, sample_rate_Hz, psd=psd)
    design = 0
    if model.method == "multirate":
        for b in model.bands:
            nfreqs = 1 + 2 ** max(16, math.ceil(math.log2(b.taps.size)) + 1)
            design = max(design, 80 * nfreqs + 32 * b.weights.size)
    else:
        n_taps = model.taps.size
        nfreqs = 1 + 2 ** max(16, math.ceil(math.log2(n_taps)) + 1)
        norm_rows = max(8192, 4 * model.taps_per_phase) // 2 + 1
        design = max(80 * nfreqs, 48 * norm_rows * model.upsample)
    return int(design + model.memory_bytes(samples))


class VibrationModel:
    """Two independent jitter axes with std σ each, coloured by a PSD.

    Parameters
    ----------
    std_rad : float
        Per-axis standard deviation σ (rad), >= 0. 0 gives zeros.
    bandwidth_Hz : float
        Band edge ``B`` (Hz): the PSD is zero above it.
    sample_rate_Hz : float, default 10 000
        Detector sample rate ``f_s`` (Hz).
    psd : (array_like, array_like), optional
        One-sided PSD shape ``(frequency_Hz, psd_rad2_per_Hz)``, interpolated
        linearly, held at its end values outside the given frequencies, cut at
        ``B``. Only the shape is used; the level is set by ``std_rad`` (see
        :func:`psd_std` to take σ from the PSD). Default: flat up to ``B``.
    low_rate_factor : float, default 4
        The low rate is the largest ``f_s / L`` with ``f_l >= low_rate_factor B``
        (``L`` integer >= 1); must be > 2 so the band fits below ``f_l / 2``.
    taps_per_phase : int, optional
        Taps per polyphase branch ``M`` (filter length ``M L``); default
        ``ceil(8 f_l / B)``.
    kaiser_beta : float, default 4
        Kaiser window parameter of the design.
    method : {"auto", "polyphase", "multirate"}, default "auto"
        The generator (module notes): ``auto`` keeps the polyphase design
        where it is short enough and resolves the PSD, else multi-rate.

    Attributes
    ----------
    upsample : int
        ``L``, detector samples per low-rate number.
    low_rate_Hz : float
        ``f_l = f_s / L`` (Hz).
    taps : numpy.ndarray
        The ``M L`` FIR taps (rad per unit low-rate number), branch-normalised.
    history : int
        Low-rate numbers before ``floor(n / L)`` that sample ``n`` needs (``M - 1``).
    branch_energy_spread : float
        Relative spread of the polyphase branch energies before normalisation.
    chunk : int
        Low-rate rows per matrix product (fixes the arithmetic; see module notes).
    method : str
        ``polyphase`` or ``multirate``. For ``multirate`` the attributes above
        (``upsample``, ``low_rate_Hz``, ``taps``, ``taps_per_phase``) are those
        of the top band, ``history`` the largest over bands, and ``bands`` the
        bands.
    """

    chunk = 16

    def __init__(
        self,
        std_rad: float,
        bandwidth_Hz: float,
        sample_rate_Hz: float = 10_000.0,
        psd: tuple[ArrayLike, ArrayLike] | None = None,
        *,
        low_rate_factor: float = 4.0,
        taps_per_phase: int | None = None,
        kaiser_beta: float = 4.0,
        method: str = "auto",
    ) -> None:
        fs, band = float(sample_rate_Hz), float(bandwidth_Hz)
        if not (math.isfinite(std_rad) and std_rad >= 0.0):
            raise ValueError(f"VibrationModel: std_rad must be finite and >= 0, got {std_rad}")
        if not (math.isfinite(fs) and fs > 0.0):
            raise ValueError(f"VibrationModel: sample_rate_Hz must be > 0, got {sample_rate_Hz}")
        if not (math.isfinite(low_rate_factor) and low_rate_factor > 2.0):
            raise ValueError(f"VibrationModel: low_rate_factor must be > 2, got {low_rate_factor}")
        if not (0.0 < band and low_rate_factor * band <= fs):
            raise ValueError(
                f"VibrationModel: bandwidth_Hz must be in (0, sample_rate_Hz / low_rate_factor]"
                f" = (0, {fs / low_rate_factor:g}], got {bandwidth_Hz}"
            )
        if method not in METHODS:
            raise ValueError(f"VibrationModel: method must be one of {METHODS}, got {method!r}")
        self.std_rad = float(std_rad)
        self.bandwidth_Hz = band
        self.sample_rate_Hz = fs
        self.upsample = max(1, math.floor(fs / (low_rate_factor * band) * (1 + 1e-12)))
        self.low_rate_Hz = fs / self.upsample
        m = (
            math.ceil(8.0 * self.low_rate_Hz / band)
            if taps_per_phase is None
            else int(taps_per_phase)
        )
        if m < 1:
            raise ValueError(f"VibrationModel: taps_per_phase must be >= 1, got {taps_per_phase}")
        lowest = lowest_detail_Hz(band, psd)
        if method == "auto":
            fits = m * self.upsample <= MAX_POLYPHASE_TAPS
            resolves = psd is None or lowest >= self.low_rate_Hz / m
            method = "polyphase" if fits and resolves else "multirate"
        self.method = method
        self.bands: list[MultirateBand] = []
        if method == "multirate":
            self._build_multirate(psd, lowest, kaiser_beta)
            return
        self.taps_per_phase = m
        self.history = m - 1
        self._build_polyphase(psd, m, kaiser_beta)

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

    def _build_multirate(
        self, psd: tuple[ArrayLike, ArrayLike] | None, lowest: float, kaiser_beta: float
    ) -> None:
        fs = self.sample_rate_Hz
        plan = band_plan(self.bandwidth_Hz, fs, lowest)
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
        for lane, (big_l, taps, s, power) in enumerate(specs, start=1):
            if power <= 0.0:
                continue  # no content in this band
            amp = np.sqrt(s / s.max())
            var = self.std_rad**2 * power / total
            self.bands.append(MultirateBand(lane, big_l, fs, amp, var, taps, kaiser_beta))
        first = self.bands[0]
        self.upsample = first.upsample
        self.low_rate_Hz = first.rate_Hz
        self.taps_per_phase = first.taps.size
        self.taps: NDArray[np.float64] = first.taps
        self.history = max(b.history for b in self.bands)
        self.branch_energy_spread = 0.0

    def _build_polyphase(
        self, psd: tuple[ArrayLike, ArrayLike] | None, m: int, kaiser_beta: float
    ) -> None:
        fs, band = self.sample_rate_Hz, self.bandwidth_Hz
        big_l = self.upsample
        if psd is None:
            freq = np.array([0.0, band, band, fs / 2])
            gain = np.array([1.0, 1.0, 0.0, 0.0])
        else:
            f, s = check_psd(*psd)
            grid = np.unique(np.concatenate([np.linspace(0.0, band, 1025), f[f < band]]))
            amp = np.sqrt(np.interp(grid, f, s))
            if not np.any(amp > 0.0):
                raise ValueError("VibrationModel: the PSD is zero over [0, bandwidth_Hz]")
            freq = np.concatenate([grid, [band, fs / 2]])
            gain = np.concatenate([amp / amp.max(), [0.0, 0.0]])
        n_taps = m * big_l
        nfreqs = 1 + 2 ** max(16, math.ceil(math.log2(n_taps)) + 1)
        h = np.asarray(
            signal.firwin2(
                n_taps, freq, gain, nfreqs=nfreqs, window=("kaiser", kaiser_beta), fs=fs
            ),
            dtype=np.float64,
        )
        branches = h.reshape(m, big_l)  # branches[j, p] = h[p + j L]
        energy = np.sum(branches**2, axis=0)
        if not np.all(energy > 0.0):
            raise ValueError("VibrationModel: a polyphase branch is empty; raise taps_per_phase")
        self.branch_energy_spread = float(energy.max() / energy.min() - 1.0)
        branches = branches * (self.std_rad / np.sqrt(energy))
        self.taps = branches.reshape(-1)
        # Row j multiplies w[q - M + 1 + j] (sliding-window order).
        self._matrix = np.ascontiguousarray(branches[::-1])

    def __repr__(self) -> str:
        return (
            f"VibrationModel(std_rad={self.std_rad!r}, bandwidth_Hz={self.bandwidth_Hz!r},"
            f" sample_rate_Hz={self.sample_rate_Hz!r}, upsample={self.upsample},"
            f" taps_per_phase={self.taps_per_phase}, method={self.method!r},"
            f" bands={len(self.bands)})"
        )

    def operator_norm(self, nfft: int = 8192) -> float:
        """Bound on the gain from the low-rate white numbers to detector samples (rad).

        For any window, ``||y||_2 <= G ||w||_2`` per axis with
        ``G^2 = sum_p max_f |H_p(f)|^2``, the polyphase branches' peak responses
        (each branch filters ``w`` at the low rate), each peak bounded from above
        from a frequency grid (:func:`acqsim.physics.vibration.multirate.peak_response_squared`).
        Used by the detector's skip
        bound (Gaussian concentration, :func:`acqsim.skip.radius.skip_radius`).
        """
        if self.std_rad == 0.0:
            return 0.0
        if self.method == "multirate":
            # bands have independent inputs: G^2 = sum of the bands' G_b^2
            return math.sqrt(sum(b.gain_squared(nfft) for b in self.bands))
        branches = self.taps.reshape(self.taps_per_phase, self.upsample)
        peaks = peak_response_squared(branches, max(nfft, 4 * self.taps_per_phase))
        return float(math.sqrt(float(np.sum(peaks))))

    def memory_bytes(self, samples: int) -> int:
        """Estimated peak memory (bytes) of this generator for windows of ``samples`` samples.

        Its tables (taps, interpolation weights, FFT spectra) plus the
        temporaries of one :meth:`window` call (both axes): the low-rate numbers,
        the chunks of the fixed grid that cover the window and the outputs.
        Rounded up from tracemalloc measurements (see ``tests/test_vibration.py``).
        """
        n = max(1, int(samples))
        if self.method == "polyphase":
            big_l, m, c = self.upsample, self.taps_per_phase, self.chunk
            tables = 16 * m * big_l
            per_axis = 8 * (3 * (n + 2 * c * big_l) + 2 * (n // big_l + 2 * c + m))
            return int(tables + 2 * per_axis)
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
        """Jitter of both axes at detector samples ``n0 .. n1-1`` of a field.

        Parameters
        ----------
        stream_x, stream_y : BlockStream
            The axes' low-rate white-noise streams (independent keys); entry
            ``k`` is the low-rate number ``w[k]``, negative ``k`` before the field.
        n0, n1 : int
            Detector sample indices from the field start, ``0 <= n0 <= n1``.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            ``n1 - n0`` jitter angles (rad) per axis; bitwise the same values
            as the same slice of any longer window.
        """
        n0, n1 = int(n0), int(n1)
        if not 0 <= n0 <= n1:
            raise ValueError(f"VibrationModel.window: need 0 <= n0 <= n1, got {n0}, {n1}")
        if n1 == n0 or self.std_rad == 0.0:
            return np.zeros(n1 - n0), np.zeros(n1 - n0)
        if self.method == "multirate":
            axes = []
            for stream in (stream_x, stream_y):
                total = np.zeros(n1 - n0)
                for band in self.bands:
                    total += band.window(stream.on_lane(band.lane), n0, n1)
                axes.append(total)
            return axes[0], axes[1]
        big_l, m, c = self.upsample, self.taps_per_phase, self.chunk
        c0 = (n0 // big_l) // c
        c1 = ((n1 - 1) // big_l) // c + 1
        q0, q1 = c0 * c, c1 * c
        a, b = n0 - q0 * big_l, n1 - q0 * big_l
        out = []
        for stream in (stream_x, stream_y):
            w = stream.normals(q0 - m + 1, q1)
            rows = sliding_window_view(w, m).reshape(c1 - c0, c, m)
            out.append((rows @ self._matrix).reshape(-1)[a:b])
        return out[0], out[1]

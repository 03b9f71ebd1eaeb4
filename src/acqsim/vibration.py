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

Exactness: the products are computed on a grid of fixed chunks of
:attr:`VibrationModel.chunk` low-rate rows anchored at low-rate index 0, every
chunk the same matrix shape. A sample is therefore computed by the same
arithmetic whatever window contains it: ``window(a, b)`` equals
``window(0, N)[a:b]`` bitwise (within one build of NumPy/BLAS on one CPU
type; across machines values agree to rounding).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from acqsim.streams import BlockStream

__all__ = ["VibrationModel", "from_psd_file", "psd_std"]

PSD_HEADER = ("frequency_Hz", "psd_rad2_per_Hz")


def _check_psd(
    frequency_Hz: ArrayLike, psd_rad2_per_Hz: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    f = np.asarray(frequency_Hz, dtype=np.float64)
    s = np.asarray(psd_rad2_per_Hz, dtype=np.float64)
    if f.ndim != 1 or f.shape != s.shape or f.size < 2:
        raise ValueError("PSD: frequency and psd must be 1-D arrays of equal length >= 2")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(s))):
        raise ValueError("PSD: values must be finite")
    if f[0] < 0.0 or np.any(np.diff(f) <= 0.0):
        raise ValueError("PSD: frequencies must be >= 0 and strictly increasing")
    if np.any(s < 0.0):
        raise ValueError("PSD: densities must be >= 0")
    return f, s


def psd_std(frequency_Hz: ArrayLike, psd_rad2_per_Hz: ArrayLike, bandwidth_Hz: float) -> float:
    """Per-axis std (rad) of a one-sided PSD cut at ``bandwidth_Hz``.

    The PSD is interpolated linearly and held at its end values outside the
    given frequencies, as :class:`VibrationModel` does; the result is
    ``sqrt(∫_0^B S(f) df)`` (trapezoid on the PSD's own points plus ``0`` and ``B``).
    Use it to take σ from a measured PSD's level.

    Parameters
    ----------
    frequency_Hz, psd_rad2_per_Hz : array_like
        One-sided PSD (Hz, rad²/Hz).
    bandwidth_Hz : float
        Upper band edge ``B`` (Hz).
    """
    f, s = _check_psd(frequency_Hz, psd_rad2_per_Hz)
    grid = np.unique(np.concatenate([[0.0, bandwidth_Hz], f[f < bandwidth_Hz]]))
    return math.sqrt(float(np.trapezoid(np.interp(grid, f, s), grid)))


def from_psd_file(path: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read a one-sided jitter PSD from a CSV file.

    The file has the header row ``frequency_Hz,psd_rad2_per_Hz`` and one
    ``frequency, density`` pair a row (Hz, rad²/Hz); blank lines are skipped.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Frequencies (Hz, strictly increasing, >= 0) and densities (rad²/Hz, >= 0).

    Raises
    ------
    ValueError
        Naming the file and the row (1-based line number and its text) for a
        wrong header, a row that is not two numbers, a non-finite or negative
        value, or a frequency not above the previous one; or if fewer than two
        rows.
    """
    p = Path(path)
    freqs: list[float] = []
    dens: list[float] = []
    with p.open(newline="", encoding="utf-8-sig") as fh:
        rows = [(i, r) for i, r in enumerate(csv.reader(fh), start=1) if any(c.strip() for c in r)]
    if not rows or tuple(c.strip() for c in rows[0][1]) != PSD_HEADER:
        got = ",".join(rows[0][1]) if rows else "(empty file)"
        raise ValueError(f"{p}: row 1: header must be '{','.join(PSD_HEADER)}', got '{got}'")
    for lineno, row in rows[1:]:
        text = ",".join(row)

        def bad(what: str, lineno: int = lineno, text: str = text) -> ValueError:
            return ValueError(f"{p}: row {lineno}: {what}: '{text}'")

        if len(row) != 2:
            raise bad("expected 2 columns")
        try:
            fr, de = float(row[0]), float(row[1])
        except ValueError:
            raise bad("not a number") from None
        if not (math.isfinite(fr) and math.isfinite(de)):
            raise bad("non-finite value")
        if fr < 0.0 or de < 0.0:
            raise bad("negative value")
        if freqs and fr <= freqs[-1]:
            raise bad(f"frequency not above the previous row's {freqs[-1]:g} Hz")
        freqs.append(fr)
        dens.append(de)
    if len(freqs) < 2:
        raise ValueError(f"{p}: need at least 2 data rows, got {len(freqs)}")
    return np.array(freqs), np.array(dens)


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
        self.taps_per_phase = m
        self.history = m - 1

        big_l = self.upsample
        if psd is None:
            freq = np.array([0.0, band, band, fs / 2])
            gain = np.array([1.0, 1.0, 0.0, 0.0])
        else:
            f, s = _check_psd(*psd)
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
        self.taps: NDArray[np.float64] = branches.reshape(-1)
        # Row j multiplies w[q - M + 1 + j] (sliding-window order).
        self._matrix = np.ascontiguousarray(branches[::-1])

    def __repr__(self) -> str:
        return (
            f"VibrationModel(std_rad={self.std_rad!r}, bandwidth_Hz={self.bandwidth_Hz!r},"
            f" sample_rate_Hz={self.sample_rate_Hz!r}, upsample={self.upsample},"
            f" taps_per_phase={self.taps_per_phase})"
        )

    def operator_norm(self, nfft: int = 8192) -> float:
        """Bound on the gain from the low-rate white numbers to detector samples (rad).

        For any window, ``||y||_2 <= G ||w||_2`` per axis with
        ``G^2 = sum_p max_f |H_p(f)|^2``, the polyphase branches' peak responses
        (each branch filters ``w`` at the low rate). Used by the detector's skip
        bound (Gaussian concentration, :func:`acqsim.channel.skip_radius`).
        """
        if self.std_rad == 0.0:
            return 0.0
        branches = self.taps.reshape(self.taps_per_phase, self.upsample)
        resp = np.abs(np.fft.rfft(branches, n=max(nfft, 4 * self.taps_per_phase), axis=0)) ** 2
        return float(math.sqrt(float(np.sum(resp.max(axis=0)))))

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

"""The polyphase jitter generator: white numbers at a low rate through one upsampling FIR.

Used by :func:`acqsim.physics.vibration.model.VibrationModel` for ``method="polyphase"``
(the default where the design is short enough and resolves the PSD).

Design
------
* The jitter is band-limited (``B`` = 100 Hz in Table 1) but the detector
  samples at ``f_s`` = 10 kHz. White N(0, 1) numbers are drawn at the low
  rate ``f_l = f_s / L`` (``L = floor(f_s / (low_rate_factor B))``, default
  factor 4: ``f_l`` = 400 Hz, ``L`` = 25) and upsampled by one polyphase FIR
  ``h`` of ``N = M L`` taps at ``f_s``: sample ``n = q L + p`` of an axis is

      y[n] = sum_{m=0}^{M-1} w[q - m] h[p + m L],

  so it depends only on low-rate numbers ``w[q - M + 1] .. w[q]``, with
  ``q = floor(n / L)`` (causal; :attr:`PolyphaseJitter.history` = ``M - 1``
  numbers before the field start, drawn from the same stream at negative
  indices). Only ``1/L`` random numbers per detector sample are drawn.
* ``h`` is designed at ``f_s`` by frequency sampling (``scipy.signal.firwin2``'s
  design, in NumPy: :func:`acqsim.physics.vibration.multirate.firwin2`)
  with amplitude ``sqrt(S(f))`` up to ``B`` and 0 above (the paper's
  band-limited spectrum), Kaiser window ``beta`` (default 4). The zero-stuffed
  low-rate noise is white at ``f_s``, so the output PSD is ``|H(f)|^2`` times a
  constant: there are no images to remove beyond the filter's own stopband,
  which also covers everything above ``f_l / 2``.
* Normalisation: the variance at phase ``p`` is the energy of branch
  ``h[p::L]``. Each branch is scaled to energy ``σ²``, so every sample has
  variance exactly ``σ²``. Before scaling the branch energies differ by
  :attr:`PolyphaseJitter.branch_energy_spread` (max/min − 1; 8e-7 for the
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
:attr:`PolyphaseJitter.chunk` low-rate rows anchored at low-rate index 0, every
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

from acqsim.physics.vibration.multirate import firwin2, peak_response_squared, window_range
from acqsim.physics.vibration.psd import check_psd
from acqsim.streams import BlockStream

__all__ = ["PolyphaseJitter"]


class PolyphaseJitter:
    """Two jitter axes from one polyphase upsampling FIR (module notes).

    :func:`acqsim.physics.vibration.model.VibrationModel` checks the inputs, derives
    ``upsample`` and ``taps_per_phase`` and builds it.

    Parameters
    ----------
    std_rad, bandwidth_Hz, sample_rate_Hz, psd
        As for :func:`acqsim.physics.vibration.model.VibrationModel`: σ (rad), ``B``
        (Hz), ``f_s`` (Hz), the PSD shape or None (flat).
    upsample : int
        ``L``, detector samples per low-rate number.
    taps_per_phase : int
        ``M``, taps per polyphase branch.
    kaiser_beta : float
        Kaiser window parameter of the design.

    Attributes
    ----------
    method : str
        ``"polyphase"``.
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
    method = "polyphase"

    def __init__(
        self,
        std_rad: float,
        bandwidth_Hz: float,
        sample_rate_Hz: float,
        psd: tuple[ArrayLike, ArrayLike] | None,
        *,
        upsample: int,
        taps_per_phase: int,
        kaiser_beta: float,
    ) -> None:
        self.std_rad = float(std_rad)
        self.bandwidth_Hz = float(bandwidth_Hz)
        self.sample_rate_Hz = float(sample_rate_Hz)
        self.upsample = int(upsample)
        self.low_rate_Hz = self.sample_rate_Hz / self.upsample
        m = int(taps_per_phase)
        self.taps_per_phase = m
        self.history = m - 1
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
        h = firwin2(n_taps, freq, gain, nfreqs=nfreqs, kaiser_beta=kaiser_beta, fs=fs)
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
            f"PolyphaseJitter(std_rad={self.std_rad!r}, bandwidth_Hz={self.bandwidth_Hz!r},"
            f" sample_rate_Hz={self.sample_rate_Hz!r}, upsample={self.upsample},"
            f" taps_per_phase={self.taps_per_phase})"
        )

    def design_bytes(self) -> int:
        """Estimated peak memory (bytes) of the design (``firwin2``'s grid, :meth:`operator_norm`)."""
        nfreqs = 1 + 2 ** max(16, math.ceil(math.log2(self.taps.size)) + 1)
        norm_rows = max(8192, 4 * self.taps_per_phase) // 2 + 1
        return int(max(80 * nfreqs, 48 * norm_rows * self.upsample))

    def operator_norm(self, nfft: int = 8192) -> float:
        """Bound on the gain from the low-rate white numbers to detector samples (rad).

        For any window, ``||y||_2 <= G ||w||_2`` per axis with
        ``G^2 = sum_p max_f |H_p(f)|^2``, the polyphase branches' peak responses
        (each branch filters ``w`` at the low rate), each peak bounded from above
        from a frequency grid (:func:`acqsim.physics.vibration.multirate.peak_response_squared`).
        Used by the detector's skip bound (Gaussian concentration,
        :func:`acqsim.skip.radius.skip_radius`).
        """
        if self.std_rad == 0.0:
            return 0.0
        branches = self.taps.reshape(self.taps_per_phase, self.upsample)
        peaks = peak_response_squared(branches, max(nfft, 4 * self.taps_per_phase))
        return float(math.sqrt(float(np.sum(peaks))))

    def memory_bytes(self, samples: int) -> int:
        """Estimated peak memory (bytes) for windows of ``samples`` samples.

        The taps plus the temporaries of one :meth:`window` call (both axes):
        the low-rate numbers, the chunks of the fixed grid that cover the
        window and the outputs. Rounded up from tracemalloc measurements (see
        ``tests/test_vibration.py``).
        """
        n = max(1, int(samples))
        big_l, m, c = self.upsample, self.taps_per_phase, self.chunk
        tables = 16 * m * big_l
        per_axis = 8 * (3 * (n + 2 * c * big_l) + 2 * (n // big_l + 2 * c + m))
        return int(tables + 2 * per_axis)

    def window(
        self, stream_x: BlockStream, stream_y: BlockStream, n0: int, n1: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jitter of both axes at detector samples ``n0 .. n1-1`` of a field (rad).

        See :meth:`acqsim.physics.vibration.model.JitterGenerator.window`.
        """
        n0, n1 = window_range(n0, n1)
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

"""Platform jitter: two-axis coloured Gaussian noise, random access by sample index.

Kasdin's shaping-filter view of coloured noise (N. J. Kasdin, "Discrete
simulation of colored noise and stochastic processes and 1/f^α power law
noise generation", Proc. IEEE 83(5), 802-827, 1995): white Gaussian noise
through a linear filter whose amplitude response is the square root of the
target PSD. The seed paper synthesises the same process in the frequency
domain (random amplitudes and phases, inverse FFT); a causal FIR gives the
same second-order statistics and, unlike an FFT of the whole field, lets any
stretch of an hours-long field be generated alone.

Generators
----------
Two generators sit behind one small protocol, :class:`JitterGenerator`
(``window``, ``operator_norm``, ``memory_bytes``, ``design_bytes`` and the
design's attributes); :func:`VibrationModel` checks the inputs and builds one:

* :class:`acqsim.physics.vibration.polyphase.PolyphaseJitter`: white numbers
  at a low rate ``f_l = f_s / L`` upsampled by one polyphase FIR of ``M L``
  taps (its module notes give the design, accuracy, cost and exactness);
* :class:`acqsim.physics.vibration.multirate.MultirateJitter`: bands of FIRs
  at decreasing rates, interpolated to ``f_s`` (below).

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
  their low rates (by FFT on fixed chunks, or directly, below), a geometric sum
  over bands: it does not grow as the lowest frequency falls. A band on the FFT
  grid computes whole chunks (4096 or more low-rate values), so the first window
  of a field costs a chunk or two a band and an axis whatever the field's length
  (1.3-10 ms measured, the fixed work that the work estimate counts); a band keeps
  its last chunks a stream, so a field's later windows do not compute them again.
  Where the engine's fields need fewer low-rate values than a chunk's FFT is worth
  (fields of a few samples; bands of few taps at a high ``L``), a band convolves
  directly instead -- the compiled fixed-order sum over its taps for just the
  values a window needs, and the same interpolation
  (:func:`acqsim.physics.vibration.multirate.direct_is_cheaper`; the generator
  built with ``field_samples``). Memory: the FIRs (at most a few
  thousand taps each), one ``4 x L_b`` interpolation table a band and one
  window's temporaries (:meth:`JitterGenerator.memory_bytes`); tens of MB for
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

Exactness: both generators compute on grids of fixed chunks anchored at
low-rate index 0, every chunk the same shape, or (a direct multi-rate band) in one
fixed order a value, so a sample is computed by the same arithmetic whatever window
contains it (within one build of NumPy/BLAS on one CPU type; across machines values
agree to rounding). A direct band and the same band on the
grid agree to rounding (``tests/test_vibration.py``).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acqsim.physics.vibration import multirate
from acqsim.physics.vibration.multirate import MultirateJitter
from acqsim.physics.vibration.polyphase import PolyphaseJitter
from acqsim.physics.vibration.psd import lowest_detail_Hz
from acqsim.streams import BlockStream

__all__ = [
    "MAX_POLYPHASE_TAPS",
    "METHODS",
    "JitterGenerator",
    "VibrationModel",
    "field_start_points",
    "generator_bytes",
]

#: Polyphase designs longer than this many taps (flat spectra at low
#: bandwidths) go to the multi-rate generator under ``method="auto"``.
MAX_POLYPHASE_TAPS = 16_384
METHODS = ("auto", "polyphase", "multirate")


class JitterGenerator(Protocol):
    """What the engine and the skip bound use of a jitter generator (SI).

    Attributes
    ----------
    std_rad : float
        Per-axis standard deviation σ (rad).
    bandwidth_Hz, sample_rate_Hz : float
        Band edge ``B`` and detector sample rate ``f_s`` (Hz).
    method : str
        ``polyphase`` or ``multirate``.
    upsample : int
        ``L``, detector samples per low-rate number (the top band's, multi-rate).
    low_rate_Hz : float
        ``f_l = f_s / L`` (Hz).
    taps : numpy.ndarray
        The FIR taps (rad per unit low-rate number; the top band's, multi-rate).
    taps_per_phase : int
        ``M`` (multi-rate: the top band's FIR length).
    history : int
        Low-rate numbers before ``floor(n / L)`` that sample ``n`` needs.
    branch_energy_spread : float
        Relative spread of the polyphase branch energies before normalisation.
    """

    std_rad: float
    bandwidth_Hz: float
    sample_rate_Hz: float
    method: str
    upsample: int
    low_rate_Hz: float
    taps: NDArray[np.float64]
    taps_per_phase: int
    history: int
    branch_energy_spread: float

    def window(
        self, stream_x: BlockStream, stream_y: BlockStream, n0: int, n1: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jitter of both axes at detector samples ``n0 .. n1-1`` of a field.

        Parameters
        ----------
        stream_x, stream_y : BlockStream
            The axes' white-noise streams (independent keys); entry ``k`` is
            the low-rate number ``w[k]``, negative ``k`` before the field.
        n0, n1 : int
            Detector sample indices from the field start, ``0 <= n0 <= n1``.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            ``n1 - n0`` jitter angles (rad) per axis; bitwise the same values
            as the same slice of any longer window (polyphase; multi-rate to
            rounding of values outside a sample's filter reach).
        """
        ...

    def operator_norm(self, nfft: int = 8192) -> float:
        """Bound G on the gain from the white numbers to detector samples (rad)."""
        ...

    def memory_bytes(self, samples: int) -> int:
        """Estimated peak memory (bytes) for windows of ``samples`` samples."""
        ...

    def design_bytes(self) -> int:
        """Estimated peak memory (bytes) of building the design."""
        ...


def generator_bytes(
    std_rad: float,
    bandwidth_Hz: float,
    sample_rate_Hz: float,
    psd: tuple[ArrayLike, ArrayLike] | None,
    samples: int,
) -> int:
    """Estimated peak memory (bytes) of building the jitter generator and using it.

    The maximum of the design (for a polyphase filter: ``firwin2`` on a grid
    of ``nfreqs`` points and the ``rfft`` of the branches in ``operator_norm``)
    and ``memory_bytes`` for windows of ``samples`` samples. Never builds a
    design larger than the multi-rate one (those are small), so it is safe to
    call on any input.
    """
    model = VibrationModel(std_rad, bandwidth_Hz, sample_rate_Hz, psd=psd)
    return int(model.design_bytes() + model.memory_bytes(samples))


def _polyphase_layout(
    fs: float, band: float, low_rate_factor: float, taps_per_phase: int | None
) -> tuple[int, float, int]:
    """``L``, ``f_l`` (Hz) and ``M`` of the polyphase design (see :func:`VibrationModel`)."""
    upsample = max(1, math.floor(fs / (low_rate_factor * band) * (1 + 1e-12)))
    low_rate = fs / upsample
    m = math.ceil(8.0 * low_rate / band) if taps_per_phase is None else int(taps_per_phase)
    return upsample, low_rate, m


def _chosen_method(
    method: str,
    m: int,
    upsample: int,
    psd: tuple[ArrayLike, ArrayLike] | None,
    lowest: float,
    low_rate: float,
) -> str:
    """``method``, with ``auto`` resolved (see :func:`VibrationModel`)."""
    if method != "auto":
        return method
    fits = m * upsample <= MAX_POLYPHASE_TAPS
    resolves = psd is None or lowest >= low_rate / m
    return "polyphase" if fits and resolves else "multirate"


def field_start_points(
    std_rad: float,
    bandwidth_Hz: float,
    sample_rate_Hz: float = 10_000.0,
    psd: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    low_rate_factor: float = 4.0,
    field_samples: int | None = None,
) -> int:
    """FFT points of a field's first jitter window (the fixed work of a field; 0 if none).

    The multi-rate generator computes its bands' grid chunks whole, so a field of two
    samples costs as much jitter as one of a chunk
    (:func:`acqsim.physics.vibration.multirate.field_start_points`); the polyphase
    generator's work follows the samples (0 here). Decides the method as
    :func:`VibrationModel` does with its defaults, without building a design; the
    inputs are assumed valid (checked by :func:`VibrationModel`).
    """
    fs, band = float(sample_rate_Hz), float(bandwidth_Hz)
    if std_rad == 0.0:
        return 0
    upsample, low_rate, m = _polyphase_layout(fs, band, low_rate_factor, None)
    lowest = lowest_detail_Hz(band, psd)
    if _chosen_method("auto", m, upsample, psd, lowest, low_rate) != "multirate":
        return 0
    return multirate.field_start_points(band, fs, lowest, field_samples)


def VibrationModel(
    std_rad: float,
    bandwidth_Hz: float,
    sample_rate_Hz: float = 10_000.0,
    psd: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    low_rate_factor: float = 4.0,
    taps_per_phase: int | None = None,
    kaiser_beta: float = 4.0,
    method: str = "auto",
    field_samples: int | None = None,
) -> JitterGenerator:
    """Two independent jitter axes with std σ each, coloured by a PSD: the generator.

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
        :func:`acqsim.physics.vibration.psd.psd_std` to take σ from the PSD).
        Default: flat up to ``B``.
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
        where it has at most :data:`MAX_POLYPHASE_TAPS` taps and resolves the
        PSD, else multi-rate.

    field_samples : int, optional
        Detector samples of a field (the engine's): a multi-rate band convolves directly
        where that costs less for such fields than its FFT grid
        (:func:`acqsim.physics.vibration.multirate.direct_is_cheaper`). The values are
        the same to rounding either way; in one generator every window is exact.

    Returns
    -------
    JitterGenerator
        A :class:`~acqsim.physics.vibration.polyphase.PolyphaseJitter` or a
        :class:`~acqsim.physics.vibration.multirate.MultirateJitter`.

    Raises
    ------
    ValueError
        On an invalid input or a design that cannot be built.
    """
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
    upsample, low_rate, m = _polyphase_layout(fs, band, low_rate_factor, taps_per_phase)
    if m < 1:
        raise ValueError(f"VibrationModel: taps_per_phase must be >= 1, got {taps_per_phase}")
    lowest = lowest_detail_Hz(band, psd)
    method = _chosen_method(method, m, upsample, psd, lowest, low_rate)
    if method == "multirate":
        return MultirateJitter(
            float(std_rad),
            band,
            fs,
            psd,
            lowest_Hz=lowest,
            kaiser_beta=kaiser_beta,
            field_samples=field_samples,
        )
    return PolyphaseJitter(
        float(std_rad), band, fs, psd, upsample=upsample, taps_per_phase=m, kaiser_beta=kaiser_beta
    )

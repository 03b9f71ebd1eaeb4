"""Platform jitter PSDs: validation, the std of a PSD, and PSD files.

Plain NumPy on SI floats; the one-sided PSDs here (Hz, rad²/Hz) shape the
generator of :class:`acqsim.physics.vibration.model.VibrationModel`.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PSD_HEADER", "check_psd", "from_psd_file", "lowest_detail_Hz", "psd_std"]

#: Header row of a PSD file (:func:`from_psd_file`).
PSD_HEADER = ("frequency_Hz", "psd_rad2_per_Hz")


def check_psd(
    frequency_Hz: ArrayLike, psd_rad2_per_Hz: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a one-sided PSD and return it as float arrays.

    Parameters
    ----------
    frequency_Hz, psd_rad2_per_Hz : array_like
        One-sided PSD (Hz, rad²/Hz).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Frequencies (Hz) and densities (rad²/Hz) as float64.

    Raises
    ------
    ValueError
        If the arrays are not 1-D of equal length >= 2, hold a non-finite
        value, the frequencies are negative or not strictly increasing, or a
        density is negative.
    """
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
    f, s = check_psd(frequency_Hz, psd_rad2_per_Hz)
    grid = np.unique(np.concatenate([[0.0, bandwidth_Hz], f[f < bandwidth_Hz]]))
    return math.sqrt(float(np.trapezoid(np.interp(grid, f, s), grid)))


def from_psd_file(path: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read a one-sided jitter PSD from a CSV file.

    The file has the header row ``frequency_Hz,psd_rad2_per_Hz`` and one
    ``frequency, density`` pair a row (Hz, rad²/Hz); blank lines and lines
    starting with ``#`` (comments: source, units) are skipped.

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
        rows = [
            (i, r)
            for i, r in enumerate(csv.reader(fh), start=1)
            if any(c.strip() for c in r) and not r[0].lstrip().startswith("#")
        ]
    if not rows or tuple(c.strip() for c in rows[0][1]) != PSD_HEADER:
        got = ",".join(rows[0][1]) if rows else "(empty file)"
        first = rows[0][0] if rows else 1
        raise ValueError(f"{p}: row {first}: header must be '{','.join(PSD_HEADER)}', got '{got}'")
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


def lowest_detail_Hz(bandwidth_Hz: float, psd: tuple[ArrayLike, ArrayLike] | None) -> float:
    """Lowest frequency the generator must resolve: the PSD's lowest positive point below B.

    Parameters
    ----------
    bandwidth_Hz : float
        Upper band edge ``B`` (Hz).
    psd : (array_like, array_like) or None
        One-sided PSD (Hz, rad²/Hz); None for a flat spectrum.

    Returns
    -------
    float
        That frequency (Hz); ``B`` for a flat spectrum or no point inside (0, B).
    """
    if psd is None:
        return bandwidth_Hz
    f, _ = check_psd(*psd)
    inside = f[(f > 0.0) & (f < bandwidth_Hz)]
    return float(inside.min()) if inside.size else bandwidth_Hz

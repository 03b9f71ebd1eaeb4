"""A polyphase FIR as a compiled loop (numba, loaded on first use).

:func:`polyphase_fir` computes, for low-rate rows ``q = 0 .. nq-1`` and phases
``p = 0 .. L-1``,

    out[q L + p] = sum_{j=0}^{M-1} mat[j, p] w[q + j],

the branches' taps ``mat`` (``(M, L)``, row ``j`` multiplying ``w[q - M + 1 + j]``
of the stream) against the low-rate numbers ``w`` (``nq + M - 1`` of them). Each
output is summed in one fixed order -- four taps at a time,
``((c0 w0 + c1 w1) + (c2 w2 + c3 w3))`` added to the running sum in ``j`` order, the
last ``M mod 4`` taps one at a time -- that does not depend on ``nq`` or on where
the rows start, so a sample has the same value in every window that contains it
(no fused multiply-add: numba compiles without fast-math). Loop order: per phase,
a block of taps over all rows (the inner loop runs along ``w`` and vectorises).

Used by the multi-rate bands that convolve directly
(:func:`acqsim.physics.vibration.multirate.direct_is_cheaper`: their taps, and the
cubic interpolation's four weights). Not by the polyphase generator: measured by
``benchmarks/sample_cost.py`` (allocator tuned as in the engine's shards, Table 1,
2e5-sample windows, three alternate runs a version), the polyphase FIR through this loop
cost 10.2-11.2 ns a detector sample for both axes against 8.7-8.9 ns for the batched
matrix product on 16-row chunks, which it keeps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["polyphase_fir"]


def _polyphase_fir(
    w: NDArray[np.float64],
    mat: NDArray[np.float64],
    acc: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Compiled body of :func:`polyphase_fir` (see there)."""
    m, big_l = mat.shape
    nq = acc.size
    for p in range(big_l):
        for q in range(nq):
            acc[q] = 0.0
        j = 0
        while j + 4 <= m:
            c0 = mat[j, p]
            c1 = mat[j + 1, p]
            c2 = mat[j + 2, p]
            c3 = mat[j + 3, p]
            for q in range(nq):
                acc[q] += (c0 * w[q + j] + c1 * w[q + j + 1]) + (
                    c2 * w[q + j + 2] + c3 * w[q + j + 3]
                )
            j += 4
        while j < m:
            c = mat[j, p]
            for q in range(nq):
                acc[q] += c * w[q + j]
            j += 1
        for q in range(nq):
            out[q * big_l + p] = acc[q]


_compiled: list[Any] = []


def polyphase_fir(w: NDArray[np.float64], mat: NDArray[np.float64]) -> NDArray[np.float64]:
    """The polyphase FIR's outputs for ``w.size - M + 1`` low-rate rows (module notes).

    Parameters
    ----------
    w : numpy.ndarray
        Low-rate numbers, float64, contiguous; at least ``M`` of them.
    mat : numpy.ndarray
        ``(M, L)`` branch taps, float64, C-contiguous.

    Returns
    -------
    numpy.ndarray
        ``(w.size - M + 1) * L`` outputs, row-major in ``(q, p)``.
    """
    if not _compiled:
        import numba

        _compiled.append(numba.njit(cache=True, nogil=True, boundscheck=False)(_polyphase_fir))
    m, big_l = mat.shape
    nq = w.size - m + 1
    out = np.empty(nq * big_l)
    _compiled[0](w, mat, np.empty(nq), out)
    return out

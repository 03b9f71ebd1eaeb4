"""Concentration and Chernoff bounds for the skip radius.

Plain NumPy/SciPy on SI floats. The Gamma-Gamma gain's truncated moment
generating function, a Chernoff quantile of sums of its powers, and the
Gaussian-concentration bound on the window mean of the jitter's SNR used by
:func:`acqsim.skip.radius.skip_radius` (derivations in ``docs/model.md``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import special

from acqsim.physics.turbulence import gamma_gamma_pdf

__all__ = [
    "CoverWindow",
    "TurbulenceLaw",
    "concentration_mean_bound",
    "gamma_gamma_log_moments",
    "sum_quantile",
]


@dataclass(frozen=True)
class TurbulenceLaw:
    """The Gamma-Gamma scintillation seen by the skip bounds.

    Attributes
    ----------
    alpha, beta : float
        Gamma-Gamma shape parameters of z = h_c/gamma (E z = 1).
    interval_samples : int
        Samples per coherence interval (z is constant within one, independent
        across them).
    """

    alpha: float
    beta: float
    interval_samples: int


@dataclass(frozen=True)
class CoverWindow:
    """One cover window as the per-window bounds see it (the inputs they share).

    Attributes
    ----------
    kp : float
        K', peak SNR (h_c = gamma, no offset) over Q-bar (-).
    omega : float
        Divergence (rad).
    sigma : float
        Per-axis jitter std (rad).
    m_len : int
        M, samples in the cover window.
    theta : float
        Threshold fraction of Q-bar the cover window must reach (-).
    turb : TurbulenceLaw or None
        The Gamma-Gamma law and its coherence interval when h_c scintillates.
    """

    kp: float
    omega: float
    sigma: float
    m_len: int
    theta: float
    turb: TurbulenceLaw | None = None


def gamma_gamma_log_moments(
    alpha: float, beta: float, j: NDArray[np.float64]
) -> NDArray[np.float64]:
    """log E[z^j] of the unit-mean Gamma-Gamma z: Gamma(a+j) Gamma(b+j) / (Gamma(a) Gamma(b) (a b)^j)."""
    out: NDArray[np.float64] = (
        special.gammaln(alpha + j)
        + special.gammaln(beta + j)
        - special.gammaln(alpha)
        - special.gammaln(beta)
        - j * math.log(alpha * beta)
    )
    return out


@functools.lru_cache(maxsize=16)
def _gg_table(
    alpha: float, beta: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The Gamma-Gamma law of z (E z = 1) on a log grid: nodes, masses, upper tails.

    Tabulated from the closed-form density between 1e-12 and 1e5, so tail masses
    far below 1e-16 are summed, not differenced.
    """
    grid = np.geomspace(1e-12, 1e5, 20001)
    w = gamma_gamma_pdf(grid, alpha, beta) * grid * math.log(grid[1] / grid[0])
    w[0] *= 0.5
    w[-1] *= 0.5
    w /= w.sum()
    tail = np.cumsum(w[::-1])[::-1]  # tail[i] = P(z >= grid[i])
    return grid, w, tail


def _log_mgf_truncated(
    turb: TurbulenceLaw, power: int, tail_mass: float, lam: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    """log E[exp(lam min(z^p, T))] for a vector of lam, with P(z^p > T) <= tail_mass; and T."""
    grid, w, tail = _gg_table(turb.alpha, turb.beta)
    idx = int(np.searchsorted(-tail, -tail_mass))  # first node with tail <= tail_mass
    idx = min(max(idx, 1), grid.size - 1)
    cap = float(grid[idx]) ** power
    y = grid[:idx] ** power
    caps = np.full(idx, cap)
    mgf_scaled = np.empty(lam.size)
    # rows of lam in blocks of ~4 MB: the full (lam x grid) table is up to 190 MB
    step = max(1, (1 << 19) // max(idx, 1))
    for a in range(0, lam.size, step):
        block = lam[a : a + step]
        body = np.exp(np.outer(block, y) - np.outer(block, caps))  # scaled by e^{-lam T}
        mgf_scaled[a : a + step] = body @ w[:idx]
    mgf_scaled += float(tail[idx])
    return np.log(mgf_scaled) + lam * cap, cap


def sum_quantile(turb: TurbulenceLaw, power: int, count: int, target: float) -> float:
    """s with P(sum of ``count`` iid z^power >= s) <= target, z ~ Gamma-Gamma, E z = 1.

    Truncation at T (count P(z^p > T) <= target/2) plus a Chernoff bound on the
    truncated sum: P(sum min(z^p, T) >= s) <= exp(-lambda s) E[exp(lambda min(z^p, T))]^count.

    Parameters
    ----------
    turb : TurbulenceLaw
        The Gamma-Gamma law of z.
    power : int
        p, the power of z summed.
    count : int
        Number of iid terms in the sum.
    target : float
        Probability bound on the sum reaching the quantile.

    Returns
    -------
    float
        The quantile bound s (-).
    """
    half = target / 2.0
    _, cap = _log_mgf_truncated(turb, power, half / count, np.array([0.0]))
    lam = np.geomspace(1e-3, 200.0, 400) / cap
    log_m, _ = _log_mgf_truncated(turb, power, half / count, lam)
    return float(np.min((count * log_m - math.log(half)) / lam))


def concentration_mean_bound(window: CoverWindow, *, gain: float, per_window: float) -> float:
    """Largest m(D) (mean SNR over Q at distance >= D) for which a cover window
    of ``m_len`` samples reaches ``theta`` Q with probability <= ``per_window``
    (jitter without scintillation).

    C = K'/M sum_i g_i (g = exp(-2|u|^2/omega^2)) is a function of the
    jitter's white numbers with |grad C|^2 <= kappa C, kappa = 8 K' G^2/(e omega^2 M)
    (|grad g|^2 <= 8 g/(e omega^2)), so sqrt(C) is sqrt(kappa)/2-Lipschitz and
    P(C >= C*) <= exp(-2 (sqrt C* - sqrt m)^2 / kappa); also C is Lipschitz with
    K' L_g G / sqrt(M) (the plain Tsirelson-Ibragimov-Sudakov bound). Without
    scintillation the window reaches theta Q only if C >= theta. (With
    scintillation the interval bound, :mod:`acqsim.skip.intervals`, uses the
    same two tails of C.)

    Parameters
    ----------
    window : CoverWindow
        K' (``kp``), divergence, M (``m_len``) and theta of the cover window.
    gain : float
        G, the jitter FIR's gain (rad per unit white number).
    per_window : float
        Allowed probability per cover window.

    Returns
    -------
    float
        The largest admissible mean m(D) (-); -inf if none.
    """
    kp, omega, m_len, theta = window.kp, window.omega, window.m_len, window.theta
    kappa = 8.0 * kp * gain**2 / (math.e * omega**2 * m_len)
    lip = kp * (2.0 * math.exp(-0.5) / omega) * gain / math.sqrt(m_len)
    log_b = math.log(1.0 / per_window)
    best = -math.inf
    root = math.sqrt(theta) - math.sqrt(kappa * log_b / 2.0)
    if root > 0:
        best = root * root
    return max(best, theta - lip * math.sqrt(2.0 * log_b))

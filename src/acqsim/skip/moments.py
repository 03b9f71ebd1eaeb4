"""The class moment bound for the skip radius, and core/tail splits of the jitter.

Plain NumPy/SciPy on SI floats. Samples farther apart than the jitter FIR's
memory and the coherence interval are independent; the moment bound over
their residue classes (derived in ``docs/model.md``) is used by
:func:`acqsim.skip.radius.skip_radius`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray
from scipy import special

from acqsim.skip.bounds import CoverWindow, TurbulenceLaw, gamma_gamma_log_moments

__all__ = [
    "class_moment_bound",
    "jitter_splits",
    "log_gain_moments",
    "log_moment_class_bound",
    "log_mul",
    "log_poly_power",
]


@functools.lru_cache(maxsize=8)
def _lags(deg: int) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """Index k - i (clipped) and the mask k < i of a degree-``deg`` series product."""
    idx = np.arange(deg + 1)
    lag = idx[:, None] - idx[None, :]
    return np.clip(lag, 0, deg), lag < 0


def log_mul(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """log of the coefficients of the product of two series, truncated to the degree of ``a``.

    Coefficient k is sum_{i <= k} e^{a_i + b_{k-i}}, summed in the log domain.
    """
    lagc, below = _lags(a.size - 1)
    terms = a[None, :] + b[lagc]
    terms[below] = -np.inf
    top = terms.max(axis=1)
    return np.asarray(top + np.log(np.exp(terms - top[:, None]).sum(axis=1)))


def log_poly_power(log_c: NDArray[np.float64], power: int) -> NDArray[np.float64]:
    """log of the coefficients of (sum_j c_j t^j)^power up to the degree of ``log_c``.

    ``log_c[0]`` must be 0 (c_0 = 1). Log-domain convolution (:func:`log_mul`),
    binary powering. Shared by the class moment and the interval bounds.
    """
    result = np.full(log_c.size, -np.inf)
    result[0] = 0.0
    base = log_c
    while power > 0:
        if power & 1:
            result = log_mul(result, base)
        power >>= 1
        if power:
            base = log_mul(base, base)
    return result


def log_gain_moments(
    distance: float,
    omega: float,
    sigmas: tuple[float, ...],
    tail_radius: float,
    j: NDArray[np.float64],
) -> NDArray[np.float64]:
    """log of bounds on E[g^j], g = exp(-2 (|D + u| - R)_+^2 / omega^2), u ~ N(0, s^2 I_2).

    For each s in ``sigmas`` (the per-phase stds of the jitter's core) and the
    largest over them. With R = ``tail_radius`` > 0,
    ((r - R)_+)^2 >= (1 - eps) r^2 - (1/eps - 1) R^2 for 0 < eps < 1, so
    E[g^j] <= exp(2 j (1/eps - 1) R^2/omega^2) E[exp(-2 j |D + u|^2 / w^2)],
    w^2 = omega^2/(1 - eps), and E[exp(-c |D + u|^2)] = exp(-c D^2/(1 + 2 c s^2))
    / (1 + 2 c s^2); the smallest over a grid of eps (each eps is a valid bound).
    """
    eps = np.zeros(1) if tail_radius == 0.0 else np.linspace(0.025, 0.95, 38)
    sd2 = np.asarray(sigmas, dtype=np.float64)[:, None, None] ** 2
    w2 = (omega**2 / (1.0 - eps))[None, :, None]
    jj = j[None, None, :]
    lg = -np.log1p(4.0 * jj * sd2 / w2) - 2.0 * jj * distance**2 / (w2 + 4.0 * jj * sd2)
    if tail_radius > 0.0:
        lg = lg + (2.0 * (1.0 / eps - 1.0) * tail_radius**2 / omega**2)[None, :, None] * jj
    # smallest over eps (each a valid bound), largest over the phases' stds
    best: NDArray[np.float64] = lg.min(axis=1).max(axis=0)
    best[0] = 0.0
    return best


def log_moment_class_bound(
    window: CoverWindow,
    *,
    distance: float,
    spacing: int,
    kmax: int = 64,
    core_sigmas: tuple[float, ...] | None = None,
    tail_radius: float = 0.0,
) -> float:
    """log of a bound on P(A/Q >= theta) for a cover window at nominal distance >= D.

    A/Q = sum_i X_i over the M = ``m_len`` samples of the window, X_i = (K'/M) g_i z_i,
    g_i = exp(-2|D_i + u_i|^2/omega^2) (|D_i| >= D), z_i = h_c/gamma. Samples
    ``spacing`` apart are independent (the jitter FIR's memory and the coherence
    interval), so the residue classes r mod ``spacing`` split the sum into
    chi = ``spacing`` sums S_r of at most n = ceil(M/chi) independent terms, and by
    convexity (sum_r S_r)^k <= chi^(k-1) sum_r S_r^k:
    E[(A/Q)^k] <= max_r E[(chi S_r)^k] <= k! [t^k] (sum_j mu_j t^j / j!)^n with
    mu_j = (chi K'/M)^j E[g^j] E[z^j] (independent jitter and gain at one sample),
    E[g^j] = exp(-2 j D^2/(omega^2 + 4 j sigma^2)) / (1 + 4 j sigma^2/omega^2)
    (Gaussian jitter, per-axis std sigma, largest at the nearest offset D),
    E[z^j] = Gamma(a+j) Gamma(b+j) / (Gamma(a) Gamma(b) (a b)^j). Markov on the
    k-th power, optimised over integer k in 1..kmax.

    With ``core_sigmas`` and ``tail_radius`` R the jitter is split into a core
    (the FIR's central taps: memory ``spacing``, per-phase stds ``core_sigmas``)
    and a tail assumed (by the caller's union bound) to stay within R; g is then
    bounded by exp(-2 (|D + u_core| - R)_+^2 / omega^2) (:func:`log_gain_moments`).

    Parameters
    ----------
    window : CoverWindow
        K' (``kp``), divergence and jitter std (rad), M (``m_len``), theta and
        the Gamma-Gamma law (``turb``, None without scintillation).
    distance : float
        D (rad), the smallest nominal beam-receiver distance in the window.
    spacing : int
        Spacing beyond which samples are independent.
    kmax : int
        Largest moment order tried.
    core_sigmas : tuple of float, optional
        Per-phase stds of the jitter's core (rad); ``sigma`` alone if None.
    tail_radius : float
        R (rad), the radius the jitter's tail stays within.

    Returns
    -------
    float
        log of the bound on P(A/Q >= theta).
    """
    kp, omega, m_len, theta, turb = window.kp, window.omega, window.m_len, window.theta, window.turb
    chi = max(1, int(spacing))
    n = -(-int(m_len) // chi)
    j = np.arange(kmax + 1, dtype=np.float64)
    sigmas = (window.sigma,) if core_sigmas is None else core_sigmas
    log_g = log_gain_moments(distance, omega, sigmas, tail_radius, j)
    if turb is None:
        log_z = np.zeros_like(j)
    else:
        log_z = gamma_gamma_log_moments(turb.alpha, turb.beta, j)
    # coefficients of the exponential generating function, scaled by theta^-j
    log_c = j * math.log(chi * kp / (m_len * theta)) + log_g + log_z - special.gammaln(j + 1.0)
    log_c[0] = 0.0
    log_moment = log_poly_power(log_c, n) + special.gammaln(j + 1.0)
    return float(np.min(log_moment[1:]))


def class_moment_bound(
    distance: float,
    *,
    peak_over_threshold: float,
    omega: float,
    sigma: float,
    window_samples: int,
    independence_samples: int,
    threshold_fraction: float = 1.0,
    turbulence: tuple[float, float] | None = None,
    max_order: int = 64,
    core_stds: tuple[float, ...] | None = None,
    tail_radius: float = 0.0,
) -> float:
    """Bound on P(window mean of SNR >= theta Q-bar) at nominal distance >= D (-).

    The moment bound of :func:`skip_radius` for one window of M samples
    (see ``log_moment_class_bound``): samples ``independence_samples`` apart are
    independent; E[(A/Q)^k] is bounded through the residue classes of that
    spacing and Markov's inequality is applied to the k-th power, k = 1..max_order.

    Parameters
    ----------
    distance : float
        D (rad), the smallest nominal beam-receiver distance in the window.
    peak_over_threshold : float
        K' = K / Q-bar, peak SNR (h_c = gamma, no offset) over the threshold.
    omega, sigma : float
        Divergence and per-axis jitter std (rad).
    window_samples : int
        M, samples in the window.
    independence_samples : int
        Spacing beyond which samples are independent (jitter memory and
        coherence interval, whichever is longer).
    threshold_fraction : float
        theta.
    turbulence : (float, float), optional
        Gamma-Gamma shapes (alpha, beta) when h_c scintillates.
    max_order : int
        Largest moment order tried.
    core_stds, tail_radius : tuple of float, float, optional
        With a core/tail split of the jitter (:func:`jitter_splits`): the core's
        per-phase stds (rad) and the radius R (rad) the tail stays within; the
        bound then holds on the event that it does (``independence_samples``
        is the core's memory).
    """
    turb = None if turbulence is None else TurbulenceLaw(turbulence[0], turbulence[1], 1)
    window = CoverWindow(
        peak_over_threshold, omega, sigma, window_samples, threshold_fraction, turb
    )
    return math.exp(
        log_moment_class_bound(
            window,
            distance=distance,
            spacing=independence_samples,
            kmax=max_order,
            core_sigmas=core_stds,
            tail_radius=tail_radius,
        )
    )


def jitter_splits(
    taps: NDArray[np.float64], taps_per_phase: int, upsample: int, cores: tuple[int, ...] = (4, 8)
) -> tuple[tuple[int, tuple[float, ...], float], ...]:
    """Core/tail splits of a polyphase jitter FIR for the skip bound.

    The jitter at sample n = qL + p is sum_m w[q - m] h[p + mL] (m = 0..M-1,
    :class:`acqsim.physics.vibration.model.VibrationModel`). For a core of c consecutive
    central taps, samples c L apart have independent cores.

    Parameters
    ----------
    taps : numpy.ndarray
        The M L taps (rad per unit white number), ``h[p + m L]``.
    taps_per_phase, upsample : int
        M and L.
    cores : tuple of int
        Core sizes c (low-rate taps) to offer.

    Returns
    -------
    tuple of (int, tuple of float, float)
        Per core: its memory c L (samples), the core's std at each phase (rad),
        and the tail's largest std over the phases (rad).
    """
    h = np.asarray(taps, dtype=np.float64).reshape(int(taps_per_phase), int(upsample))
    m = h.shape[0]
    out = []
    for c in cores:
        if not 0 < c < m:
            continue
        m0 = (m - c) // 2
        energy = np.sum(h**2, axis=0)
        core = np.sum(h[m0 : m0 + c] ** 2, axis=0)
        tail = np.maximum(energy - core, 0.0)
        stds = tuple(sorted({float(x) for x in np.sqrt(core)}))
        out.append((c * int(upsample), stds, float(np.sqrt(tail.max()))))
    return tuple(out)

"""The interval bound for the skip radius: the Gamma-Gamma window sum given the jitter.

Plain NumPy/SciPy on SI floats. A cover window's averaged SNR over Q-bar is
A/Q = sum_j c_j z_j over the coherence intervals j it meets, with
c_j = (K'/M) sum_{i in interval j} g_i the jitter's weight of interval j and
z_j iid Gamma-Gamma (E z = 1), independent of the jitter. Given the jitter,
E[phi(A/Q)] for a convex increasing phi is largest when the weights are
concentrated (majorisation), so the window reduces to ceil(C/T) intervals at
the largest weight T = max_j c_j, where C = sum_j c_j; the bound then needs
only tail bounds on the two jitter quantities T and C. Derivation in
``docs/model.md`` ("Interval bound"); used by :func:`acqsim.skip.radius.skip_radius`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray
from scipy import special

from acqsim.skip.bounds import CoverWindow, TurbulenceLaw, gamma_gamma_log_moments
from acqsim.skip.moments import log_gain_moments, log_mul, log_poly_power

__all__ = [
    "IntervalBound",
    "interval_bound",
    "interval_pair_correlations",
    "interval_radius",
    "jitter_class_log_moments",
    "sum_log_moments",
]

#: moment orders of the Gamma-Gamma sums (q_m) and of the jitter sum C
SUM_ORDERS = 128
JITTER_ORDERS = 64
#: levels of the largest interval weight T, as fractions of its cap K' n_c / M:
#: dense near the cap, where the bound is spent (any grid is valid, and the
#: shortest path over it never makes a finer one worse)
LEVELS = np.unique(np.concatenate((np.geomspace(1e-3, 0.1, 8), np.geomspace(0.1, 1.0, 40))))
LEVELS[-1] = 1.0  # the cap itself: no interval weight exceeds it
#: orders l (real, >= 1: Jensen's step (mean g)^l <= mean g^l needs convexity)
#: tried in the moment bound on one interval's mean jitter gain
GAIN_ORDERS = np.geomspace(1.0, 400.0, 120)


def _lower_envelope(
    intercepts: NDArray[np.float64], slopes: NDArray[np.float64], x: NDArray[np.float64]
) -> NDArray[np.float64]:
    """min_k (intercepts[k] + slopes[k] x) at every x, exactly, through the lower envelope.

    ``slopes`` must be strictly decreasing. The envelope of the lines (convex
    hull trick, O(K)) has breakpoints b_1 < b_2 < ...; each x is evaluated on
    its segment's line only, so the cost is O(K + x.size log K) instead of
    O(K x.size).
    """
    hull: list[int] = []
    cuts: list[float] = []  # x where hull[i] takes over from hull[i - 1]
    for k in range(intercepts.size):
        if not math.isfinite(intercepts[k]):
            continue
        while hull:
            h = hull[-1]
            # line k is below line h for x > cut
            cut = (intercepts[k] - intercepts[h]) / (slopes[h] - slopes[k])
            if cuts and cut <= cuts[-1]:
                hull.pop()
                cuts.pop()
                continue
            cuts.append(cut)
            break
        hull.append(k)
    lines = np.asarray(hull)
    seg = np.searchsorted(np.asarray(cuts), x, side="right")
    pick = lines[seg]
    return np.asarray(intercepts[pick] + slopes[pick] * x)


def sum_log_moments(alpha: float, beta: float, count: int, orders: int) -> NDArray[np.float64]:
    """log E[S_m^k] for S_m the sum of m iid Gamma-Gamma z (E z = 1), m = 1..count, k = 0..orders.

    E[S_m^k] = k! [t^k] (sum_j E[z^j] t^j / j!)^m (the moment generating
    polynomial of m independent terms), E[z^j] = Gamma(a+j) Gamma(b+j) /
    (Gamma(a) Gamma(b) (a b)^j); exact up to rounding, in the log domain.
    Row m - 1 holds S_m. Read-only: rows are computed for the next power of
    two >= ``count`` and cached, so windows of several lengths share one table.
    """
    rows = 1 << max(0, int(count) - 1).bit_length()
    return _sum_table(float(alpha), float(beta), rows, int(orders))[:count]


@functools.lru_cache(maxsize=16)
def _sum_table(alpha: float, beta: float, count: int, orders: int) -> NDArray[np.float64]:
    """:func:`sum_log_moments` for exactly ``count`` rows (cached)."""
    j = np.arange(orders + 1, dtype=np.float64)
    log_fact = special.gammaln(j + 1.0)
    base = gamma_gamma_log_moments(alpha, beta, j) - log_fact
    out = np.empty((count, orders + 1))
    cur = base
    out[0] = cur
    for m in range(1, count):
        cur = log_mul(cur, base)
        out[m] = cur
    out += log_fact[None, :]
    out.setflags(write=False)
    return out


def jitter_class_log_moments(
    window: CoverWindow,
    *,
    distance: float,
    spacing: int,
    orders: int = JITTER_ORDERS,
) -> NDArray[np.float64]:
    """log of bounds on E[C^k], k = 0..orders, C = (K'/M) sum_i g_i over a window (jitter only).

    The class bound of :func:`acqsim.skip.moments.log_moment_class_bound`
    without scintillation: samples ``spacing`` apart are independent (the
    jitter FIR's memory), so by convexity E[C^k] <= k! [t^k] (sum_j mu_j t^j/j!)^n,
    n = ceil(M/chi), chi = spacing, mu_j = (chi K'/M)^j E[g^j] at distance D.
    """
    chi = max(1, int(spacing))
    kp, m_len = window.kp, window.m_len
    n = -(-int(m_len) // chi)
    j = np.arange(orders + 1, dtype=np.float64)
    log_g = log_gain_moments(distance, window.omega, (window.sigma,), 0.0, j)
    log_c = j * math.log(chi * kp / m_len) + log_g - special.gammaln(j + 1.0)
    log_c[0] = 0.0
    return np.asarray(log_poly_power(log_c, n) + special.gammaln(j + 1.0))


#: upper edges of the bins of |rho| in the pair bound (dense near 1)
PAIR_EDGES = np.concatenate((1.0 - np.geomspace(1.0, 1e-4, 63), [1.0]))


def interval_pair_correlations(
    taps: NDArray[np.float64], taps_per_phase: int, upsample: int, interval_samples: int
) -> tuple[tuple[tuple[float, ...], tuple[float, ...]], ...]:
    """The jitter's correlations between the two halves of a coherence interval.

    For each start phase of an interval on the polyphase grid (interval j
    starts at sample j n_c, phase (j n_c) mod L), the per-axis correlation
    rho of every pair (i, i') with i in the first half (floor(n_c/2)
    samples) and i' in the second, from the FIR: sample n = q L + p is
    sum_m w[q - m] h[p + m L], so cov(y_n, y_n') = sum of products of the
    taps on shared white numbers. Returned per start phase as a histogram of
    |rho|: the bins' upper edges (``PAIR_EDGES``) and the fraction of pairs
    in each bin (empty bins left out).

    Parameters
    ----------
    taps, taps_per_phase, upsample
        The polyphase FIR (its ``M L`` taps, M and L), as for
        :func:`acqsim.skip.moments.jitter_splits`.
    interval_samples : int
        n_c, samples per coherence interval (>= 2).
    """
    big_m, big_l, nc = int(taps_per_phase), int(upsample), int(interval_samples)
    h = np.asarray(taps, dtype=np.float64).reshape(big_m, big_l)  # [m, p] = h[p + m L]
    half = nc // 2
    out = []
    for start in sorted({(j * nc) % big_l for j in range(big_l)}):
        n = start + np.arange(nc)
        q, ph = n // big_l, n % big_l
        width = int(q[-1]) + big_m
        rows = np.zeros((nc, width))
        for t in range(nc):
            # white number w[q - m] sits in column q - m + M - 1
            rows[t, q[t] - np.arange(big_m) + big_m - 1] = h[:, ph[t]]
        cov = rows @ rows.T
        sd = np.sqrt(np.diag(cov))
        if not np.all(sd > 0.0):
            return ()  # no jitter (all taps zero): no pair information to give
        rho = np.abs(cov[:half, half:] / np.outer(sd[:half], sd[half:])).ravel()
        idx = np.searchsorted(PAIR_EDGES, np.minimum(rho, 1.0), side="left")
        counts = np.bincount(idx, minlength=PAIR_EDGES.size)
        keep = counts > 0
        out.append(
            (
                tuple(float(x) for x in PAIR_EDGES[keep]),
                tuple(float(x) for x in counts[keep] / rho.size),
            )
        )
    return tuple(out)


class IntervalBound:
    """The interval bound for cover windows of one length and threshold fraction.

    Parameters
    ----------
    window : CoverWindow
        K' (``kp``), divergence and jitter std (rad, sigma > 0), M
        (``m_len``), theta, and the Gamma-Gamma law with its coherence
        interval n_c (``turb``, required).
    jitter_gain : float, optional
        G (rad), the jitter generator's gain from its white numbers
        (:meth:`acqsim.physics.vibration.model.VibrationModel.operator_norm`); enables the
        Gaussian-concentration tail of C.
    jitter_memory : int, optional
        Samples beyond which two jitter samples are independent (the polyphase
        FIR's memory); enables the class-moment tail of C.
    pair_correlations : tuple, optional
        :func:`interval_pair_correlations` of the jitter FIR; enables the
        pair bound on a whole interval's mean gain in P_T.

    Notes
    -----
    The window meets at most J = ceil(M/n_c) + 1 intervals, each of weight
    c_j <= c_max = K' n_c / M. On levels a_i = c_max b_i (``LEVELS``),

      P(A/Q >= theta) <= sum_i [ q(a_i, 1) P_T(a_{i-1})
                         + sum_{m>=2} (q(a_i, m) - q(a_i, m-1)) min(P_T(a_{i-1}), P_C((m-1) a_i)) ],

    P_T(a) >= P(T > a) (P_T(a_{-1}) = 1), P_C(x) >= P(C > x), and
    q(a, m) >= P(a S_m >= theta), nondecreasing in m and <= 1 (moments of S_m
    optimised over their order). See ``docs/model.md``.
    """

    def __init__(
        self,
        window: CoverWindow,
        *,
        jitter_gain: float | None = None,
        jitter_memory: int | None = None,
        pair_correlations: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = (),
    ) -> None:
        turb = window.turb
        if window.sigma <= 0.0:
            raise ValueError("IntervalBound: needs jitter (sigma > 0)")
        if turb is None:
            raise ValueError("IntervalBound: needs the Gamma-Gamma law (window.turb)")
        self.window = CoverWindow(
            kp=float(window.kp),
            omega=float(window.omega),
            sigma=float(window.sigma),
            m_len=int(window.m_len),
            theta=float(window.theta),
            turb=turb,
        )
        self.kp, self.omega, self.sigma = self.window.kp, self.window.omega, self.window.sigma
        self.m_len, self.theta = self.window.m_len, self.window.theta
        self.gain = jitter_gain
        self.memory = jitter_memory
        self.pairs = [
            (np.asarray(e, dtype=np.float64), np.log(np.asarray(w, dtype=np.float64)))
            for e, w in pair_correlations
        ]
        nc = max(1, int(turb.interval_samples))
        self.nc = nc
        self.count = -(-self.m_len // nc) + 1  # J, intervals the window meets
        self.c_max = self.kp * nc / self.m_len
        self.levels = self.c_max * LEVELS  # a_i
        log_s = sum_log_moments(turb.alpha, turb.beta, self.count, SUM_ORDERS)
        k = np.arange(1, SUM_ORDERS + 1, dtype=np.float64)
        log_scale = np.log(self.levels / self.theta)
        lq = np.empty((LEVELS.size, self.count))
        for i, ls in enumerate(log_scale):
            lq[i] = np.min(log_s[:, 1:] + k[None, :] * ls, axis=1)
        # q(a, m): capped at 1, made nondecreasing in m (P(a S_m >= theta) is)
        q = np.exp(np.minimum(np.maximum.accumulate(lq, axis=1), 0.0))
        self.q_first = q[:, 0]
        self.q_step = np.diff(q, axis=1)  # [i, m-2] = q(a_i, m) - q(a_i, m-1), m = 2..J
        # log of (m - 1) a_i, where P_C is needed
        self.log_x = np.log(self.levels)[:, None] + np.log(np.arange(1, self.count))[None, :]

    def log_tail_t(self, distance: float) -> NDArray[np.float64]:
        """log P_T(a_i) >= log P(T > a_i): union over the J intervals of bounds on one.

        Single sample: (c_j / c_max)^l <= the mean of g^l over the interval's
        samples (Jensen, l >= 1), so P(c_j > c_max b) <= min_l E[g^l](D) / b^l,
        E[g^l] = exp(-2 l D^2 / (omega^2 + 4 l sigma^2)) / (1 + 4 l sigma^2/omega^2).

        Pairs (with ``pair_correlations``, for the J - 2 intervals wholly in
        the window): a mean >= b over n_c samples puts the means of the halves
        A, B (g <= 1) at >= beta_A = (n_c b - |B|)/|A| and beta_B likewise,
        and (mean_A g)^l (mean_B g)^l <= the mean over pairs of g_i^l g_i'^l,
        whose expectation for per-axis correlation rho is at most
        exp(-4 l D^2 / (omega^2 (1 + s (1 + |rho|)))) / ((1 + s(1 + rho))(1 + s(1 - rho))),
        s = 4 l sigma^2 / omega^2 (increasing in |rho|: each bin is taken at
        its upper edge).
        """
        el = GAIN_ORDERS
        w2 = self.omega**2
        s2 = self.sigma**2
        log_b = np.log(LEVELS)
        log_g = -2.0 * el * distance**2 / (w2 + 4.0 * el * s2) - np.log1p(4.0 * el * s2 / w2)
        one = np.min(log_g[None, :] - el[None, :] * log_b[:, None], axis=1)
        if not self.pairs or self.count < 3:
            return np.asarray(np.minimum(one + math.log(self.count), 0.0))
        s = (4.0 * el * s2 / w2)[:, None]
        worst = np.full(el.size, -np.inf)
        for edges, log_w in self.pairs:
            r = edges[None, :]
            lp = (
                -np.log1p(s * (1.0 + r))
                - np.log1p(s * (1.0 - r))
                - 4.0 * el[:, None] * distance**2 / (w2 * (1.0 + s * (1.0 + r)))
                + log_w[None, :]
            )
            top = lp.max(axis=1)
            worst = np.maximum(worst, top + np.log(np.exp(lp - top[:, None]).sum(axis=1)))
        n_a = self.nc // 2
        n_b = self.nc - n_a
        beta_a = (self.nc * LEVELS - n_b) / n_a
        beta_b = (self.nc * LEVELS - n_a) / n_b
        pair = np.zeros(LEVELS.size)
        ok = (beta_a > 0.0) & (beta_b > 0.0)
        log_bb = np.log(beta_a[ok] * beta_b[ok])
        pair[ok] = np.min(worst[None, :] - el[None, :] * log_bb[:, None], axis=1)
        full = np.minimum(one, pair)
        # J - 2 whole intervals, up to 2 cut by the window's edges (single-sample bound)
        total = np.logaddexp(full + math.log(self.count - 2), one + math.log(2.0))
        return np.asarray(np.minimum(total, 0.0))

    def log_tail_c(self, distance: float) -> NDArray[np.float64]:
        """log P_C((m-1) a_i) >= log P(C > (m-1) a_i), the smallest of the enabled bounds."""
        log_x = self.log_x
        out = np.zeros_like(log_x)
        w2 = self.omega**2 + 4.0 * self.sigma**2
        mean = self.kp * self.omega**2 / w2 * math.exp(-2.0 * distance**2 / w2)
        if self.gain is not None and self.gain > 0.0:
            # sqrt(C) is sqrt(kappa)/2-Lipschitz, C is lip-Lipschitz in the white numbers
            kappa = 8.0 * self.kp * self.gain**2 / (math.e * self.omega**2 * self.m_len)
            lip = self.kp * 2.0 * math.exp(-0.5) / self.omega * self.gain / math.sqrt(self.m_len)
            x = np.exp(log_x)
            t_sq = np.maximum(np.sqrt(x) - math.sqrt(mean), 0.0)
            t_lin = np.maximum(x - mean, 0.0)
            out = np.minimum(out, -2.0 * t_sq**2 / kappa)
            out = np.minimum(out, -(t_lin**2) / (2.0 * lip**2))
        if self.memory is not None:
            lm = jitter_class_log_moments(self.window, distance=distance, spacing=self.memory)
            k = np.arange(1, lm.size, dtype=np.float64)
            # min_k (log E[C^k] - k log x): Markov on the k-th power, best k
            env = _lower_envelope(lm[1:], -k, log_x.ravel())
            out = np.minimum(out, env.reshape(log_x.shape))
        return out

    def bound(self, distance: float) -> float:
        """The bound on P(A/Q >= theta) for a cover window at nominal distance >= D (-).

        Any subset of the levels that keeps the cap a = c_max partitions T's
        range into cells (a_p, a_i]; the cell's term is
        q(a_i, 1) P_T(a_p) + sum_m (q(a_i, m) - q(a_i, m-1)) min(P_T(a_p), P_C((m-1) a_i)).
        The smallest total over all such subsets (a shortest path over the
        levels, O(L^2)) is returned: a finer grid never makes it worse.
        """
        p_t = np.concatenate(([1.0], np.exp(self.log_tail_t(distance))))  # P_T(a_p), p = -1..L-1
        p_c = np.exp(self.log_tail_c(distance))
        n_lv = LEVELS.size
        # term[p + 1, i]: the cell (a_p, a_i]; sum_m d_m min(t, c_m) = sum_{c_m < t} d_m c_m
        # + t sum_{c_m >= t} d_m, from the sorted c_m of row i
        order = np.argsort(p_c, axis=1)
        c_sorted = np.take_along_axis(p_c, order, axis=1)
        d_sorted = np.take_along_axis(self.q_step, order, axis=1)
        zero = np.zeros((n_lv, 1))
        cum_dc = np.concatenate((zero, np.cumsum(d_sorted * c_sorted, axis=1)), axis=1)
        cum_d = np.concatenate((zero, np.cumsum(d_sorted, axis=1)), axis=1)
        term = np.empty((n_lv + 1, n_lv))
        for i in range(n_lv):
            below = np.searchsorted(c_sorted[i], p_t[: i + 1], side="left")
            term[: i + 1, i] = (
                self.q_first[i] * p_t[: i + 1]
                + cum_dc[i, below]
                + p_t[: i + 1] * (cum_d[i, -1] - cum_d[i, below])
            )
        best = np.empty(n_lv + 1)  # best[p + 1]: the cheapest cover of (0, a_p]
        best[0] = 0.0
        for i in range(n_lv):
            best[i + 1] = float(np.min(best[: i + 1] + term[: i + 1, i]))
        return float(best[n_lv])


def interval_bound(
    distance: float,
    *,
    peak_over_threshold: float,
    omega: float,
    sigma: float,
    window_samples: int,
    interval_samples: int,
    turbulence: tuple[float, float],
    threshold_fraction: float = 1.0,
    jitter_gain: float | None = None,
    jitter_memory_samples: int | None = None,
    pair_correlations: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = (),
) -> float:
    """Bound on P(window mean of SNR >= theta Q-bar) at nominal distance >= D (-).

    The interval bound of :func:`acqsim.skip.radius.skip_radius` (:class:`IntervalBound`)
    for one window of M = ``window_samples`` samples.

    Parameters
    ----------
    distance : float
        D (rad), the smallest nominal beam-receiver distance in the window.
    peak_over_threshold : float
        K' = K / Q-bar.
    omega, sigma : float
        Divergence and per-axis jitter std (rad), sigma > 0.
    window_samples : int
        M.
    interval_samples : int
        n_c, samples per coherence interval.
    turbulence : (float, float)
        Gamma-Gamma shapes (alpha, beta).
    threshold_fraction : float
        theta.
    jitter_gain : float, optional
        G (rad), the jitter generator's gain (Gaussian-concentration tail of C).
    jitter_memory_samples : int, optional
        The jitter FIR's memory (class-moment tail of C).
    pair_correlations : tuple, optional
        :func:`interval_pair_correlations` (pair bound on an interval's mean gain).
    """
    law = TurbulenceLaw(turbulence[0], turbulence[1], int(interval_samples))
    window = CoverWindow(peak_over_threshold, omega, sigma, window_samples, threshold_fraction, law)
    return IntervalBound(
        window,
        jitter_gain=jitter_gain,
        jitter_memory=jitter_memory_samples,
        pair_correlations=pair_correlations,
    ).bound(distance)


def interval_radius(
    bound: IntervalBound, per_window: float, upper: float, guess: float | None = None
) -> float:
    """Smallest D (to 1e-4 relative) at which ``bound`` is <= ``per_window``; inf if ``upper`` fails.

    The bound decreases in D (every tail bound in it does), so the root of
    f(D) = log bound(D) - log per_window is bracketed by [lo, hi] with
    f(lo) > 0 >= f(hi) (starting from ``guess`` +- 3 % when given, else
    [0, upper]). Each step takes the secant in D^2 (f is close to linear in
    D^2), or the midpoint when the secant is unusable, then probes 5e-5
    relative on the far side of it, so the bracket closes once the secant
    lands near the root. The returned D is a point where the bound was met.
    """
    target = math.log(per_window)

    def f(d: float) -> float:
        b = bound.bound(d)
        return (math.log(b) if b > 0.0 else -math.inf) - target

    if not math.isfinite(upper):
        return math.inf
    lo, hi = 0.0, upper
    f_lo, f_hi = math.nan, math.nan
    if guess is not None and 0.0 < guess < upper:
        a = 0.97 * guess
        f_a = f(a)
        if f_a <= 0.0:
            hi, f_hi = a, f_a
        else:
            lo, f_lo = a, f_a
            b = min(1.03 * guess, upper)
            f_b = f(b)
            if f_b <= 0.0:
                hi, f_hi = b, f_b
            else:
                lo, f_lo = b, f_b
    if math.isnan(f_hi):
        f_hi = f(hi)
        if f_hi > 0.0:
            return math.inf
    if math.isnan(f_lo):
        f_lo = f(lo)
        if f_lo <= 0.0:
            return lo
    while hi - lo > 1e-4 * hi:
        x_lo, x_hi = lo * lo, hi * hi
        mid = 0.5 * (lo + hi)
        if math.isfinite(f_hi) and f_lo > f_hi:
            x = x_hi - f_hi * (x_hi - x_lo) / (f_hi - f_lo)
            mid = math.sqrt(min(max(x, x_lo), x_hi))
        mid = min(max(mid, lo + 1e-5 * hi), hi - 1e-5 * hi)
        f_mid = f(mid)
        if f_mid <= 0.0:
            hi, f_hi = mid, f_mid
            probe = max(lo, mid * (1.0 - 5e-5))
        else:
            lo, f_lo = mid, f_mid
            probe = min(hi, mid * (1.0 + 5e-5))
        if lo < probe < hi:
            f_p = f(probe)
            if f_p <= 0.0:
                hi, f_hi = probe, f_p
            else:
                lo, f_lo = probe, f_p
    return hi

"""The skip radius: where the detector may skip, and the bound on what it misses.

Plain NumPy/SciPy on SI floats. :func:`skip_radius` gives the nominal
beam-receiver distance beyond which the detector skips, with a stated bound on
the probability that a skipped stretch of a field would have reached Q-bar;
the bounds (Markov, Chernoff, Gaussian concentration, class moments with and
without a core/tail split of the jitter, the interval bound) are derived in ``docs/model.md``
and measured in ``tests/test_skip_radius.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from acqsim.skip.bounds import TurbulenceLaw, concentration_mean_bound, sum_quantile
from acqsim.skip.intervals import (
    IntervalBound,
    interval_radius,
)
from acqsim.skip.moments import log_moment_class_bound

__all__ = [
    "SkipRadius",
    "skip_radius",
]


@dataclass(frozen=True)
class SkipRadius:
    """Where the detector may skip: the beam farther than ``radius`` from the receiver.

    ``radius`` (rad) is the nominal beam-receiver distance beyond which an
    aligned cover window's averaged SNR reaches ``threshold_fraction`` Q-bar
    with probability at most ``miss_per_window``; ``windows_per_gap`` cover
    windows (step ``cover_step_samples``) cover any skipped stretch of a field,
    so the probability that a skipped stretch would have reached Q-bar is at
    most ``miss_per_stretch``. ``exact`` marks the noiseless case, where the
    bound is deterministic (probability zero).
    """

    radius: float
    miss_per_stretch: float
    miss_per_window: float
    windows_per_gap: int
    threshold_fraction: float
    cover_step_samples: int
    exact: bool
    method: str


def _moment_radius(
    *,
    kp: float,
    omega: float,
    sigma: float,
    m_len: int,
    spacing: int,
    theta: float,
    per_window: float,
    turb: TurbulenceLaw | None,
    upper: float,
    core_sigmas: tuple[float, ...] | None = None,
    tail_radius: float = 0.0,
) -> float:
    """Smallest D (bisection, to 1e-4 relative) whose class moment bound is <= per_window."""
    target = math.log(per_window)

    def ok(d: float) -> bool:
        return (
            log_moment_class_bound(
                distance=d,
                kp=kp,
                omega=omega,
                sigma=sigma,
                m_len=m_len,
                spacing=spacing,
                theta=theta,
                turb=turb,
                core_sigmas=core_sigmas,
                tail_radius=tail_radius,
            )
            <= target
        )

    if not math.isfinite(upper) or not ok(upper):
        return math.inf
    if ok(0.0):
        return 0.0
    lo, hi = 0.0, upper
    while hi - lo > 1e-4 * hi:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


#: sliding cover windows: steps S = N // k for these k (the smallest radius wins)
COVER_DIVISORS = (4, 8, 16, 32, 64)

_CONCENTRATION = (
    "Gaussian concentration of the jitter's contribution (+ Chernoff on the Gamma-Gamma gain)"
)
_CHERNOFF = "Chernoff bound on the window mean of the Gamma-Gamma gain"
_MOMENTS = "moment bound over independent sample classes (jitter memory, coherence interval)"
_INTERVALS = (
    "interval bound: Gamma-Gamma window sum given the largest interval weight and the"
    " jitter's window sum"
)
_MOMENTS_SPLIT = (
    "moment bound over independent sample classes of the jitter's core"
    " (tail bounded over the field)"
)


@functools.lru_cache(maxsize=64)
def skip_radius(
    *,
    peak_snr: float,
    snr_threshold: float,
    omega: float,
    sigma: float,
    scintillation: bool,
    window_samples: int,
    sample_rate_Hz: float,
    gap_duration_s: float,
    averaging: str,
    miss_probability: float = 1e-9,
    vibration_gain: float | None = None,
    turbulence: tuple[float, float, int] | None = None,
    jitter_memory_samples: int | None = None,
    jitter_split: tuple[tuple[int, tuple[float, ...], float], ...] = (),
    jitter_pairs: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = (),
) -> SkipRadius:
    """The radius outside which the detector skips, with its miss bound.

    Parameters
    ----------
    peak_snr : SNR at zero pointing offset with h_c = gamma, K = 2 P_t h_t(0) gamma P_L R_r^2/N0.
    snr_threshold : Q-bar, linear.
    omega, sigma : divergence and per-axis jitter std (rad).
    scintillation : whether h_c fluctuates (Gamma-Gamma) or is the constant gamma.
    window_samples : N, samples per averaging window.
    sample_rate_Hz : f_s.
    gap_duration_s : the longest stretch that can be skipped at once (a field).
    averaging : "sliding" or "block".
    miss_probability : bound on the probability that a skipped stretch would
        have reached Q-bar (default 1e-9).
    vibration_gain : G (rad), the jitter generator's gain from its white numbers
        (:meth:`acqsim.physics.vibration.VibrationModel.operator_norm`); enables the
        concentration bound.
    turbulence : (alpha, beta, samples per coherence interval) when h_c scintillates.
    jitter_memory_samples : detector samples beyond which two jitter samples are
        independent (the FIR's memory, ``taps_per_phase * upsample`` of
        :class:`acqsim.physics.vibration.VibrationModel`); enables the moment bound.
    jitter_split : core/tail splits of the jitter FIR (:func:`jitter_splits`):
        the moment bound is also tried with each core's shorter memory, the
        tail bounded over the whole field by a union bound that takes half of
        ``miss_probability``.
    jitter_pairs : the jitter FIR's correlations between the halves of a
        coherence interval (:func:`acqsim.skip.intervals.interval_pair_correlations`);
        tightens the interval bound's tail of the largest interval weight.

    Notes
    -----
    *Cover.* A sliding window of N samples lies inside one of the aligned cover
    windows of M = N + S samples (step S), whose average is then at least
    N/M of it, so a crossing in a skipped stretch implies a cover window
    reaching theta = N/M of Q-bar; block windows are their own cover
    (theta = 1). A field has at most T f_s / S + 2 cover windows; the union
    bound over them gives the stated probability per stretch.

    *Noiseless* (sigma = 0, no scintillation): SNR <= K exp(-2 D^2/omega^2) at
    distance >= D, so no window reaches Q-bar beyond omega sqrt(ln(K/Q)/2): exact.

    *Markov:* the mean SNR at distance >= D is at most
    m(D) = K omega^2/(w2 Q) exp(-2 D^2/w2) times Q (eq. 5 with E[h_c] = gamma),
    so P(A >= theta Q) <= m(D)/theta.

    *Gaussian concentration* (jitter without scintillation; used when it gives
    the smaller radius): a cover window's average over Q-bar is a function F(w)
    of the standard-normal numbers w that generate the jitter (x = G w, with
    G = ``vibration_gain`` bounding the generator's gain). F is Lipschitz with
    constant L = K' L_g G / sqrt(M), where K' = K/Q and L_g = 2 e^{-1/2}/omega
    bounds the gradient of exp(-2|u|^2/omega^2), so (Tsirelson-Ibragimov-
    Sudakov) P(F - E F >= t) <= exp(-t^2/(2 L^2)), with E F <= m(D).

    *Chernoff* (scintillation without jitter): A/Q <= K' exp(-2 D^2/omega^2)
    mean(z), z = h_c/gamma; mean(z) over a window is bounded by a Chernoff
    bound on the sum of the iid coherence-interval values (truncated
    Gamma-Gamma law).

    *Concentration + Chernoff* (formerly for jitter and scintillation: the
    jitter's C by concentration, then a Chernoff bound on the truncated
    Gamma-Gamma law; Table 1 weak 37.3 urad) is replaced by the interval
    bound below and no longer computed.

    *Class moments* (needs ``jitter_memory_samples``): samples S =
    max(jitter memory, coherence interval) apart are independent, so the
    window sum splits into S residue classes of at most ceil(M/S)
    independent terms; E[(A/Q)^k] is bounded exactly through the classes'
    moment generating polynomials (``log_moment_class_bound``) and Markov's
    inequality is applied to the k-th power, k optimised (Table 1 medium:
    85.6 urad, where Markov gives 129 urad). With ``jitter_split`` the same
    bound runs on the jitter's core (central FIR taps, shorter memory), the
    tail bounded over the whole field with half the budget (Table 1 medium:
    72.7 urad).

    *Interval bound* (jitter and scintillation; supersedes concentration +
    Chernoff, which is then not computed): A/Q = sum_j c_j z_j over the
    coherence intervals; given the jitter, a convex increasing function of it
    has its largest mean when the weights are concentrated (majorisation), so
    P(A/Q >= theta | jitter) <= q(a, ceil(C/a)) for any a >= T = max_j c_j,
    C = sum_j c_j, q a moment bound on a sum of iid Gamma-Gamma values; tail
    bounds on T (union over intervals) and C (class moments, Gaussian
    concentration) on a grid of levels of T finish it
    (:class:`acqsim.skip.intervals.IntervalBound`; Table 1 medium 54.46 urad,
    weak 30.26 urad). Derivations in ``docs/model.md``.

    Every candidate that applies is computed for each cover step and the
    smallest radius is used; ``method`` names the winner.
    """
    if peak_snr <= 0 or snr_threshold <= 0:
        raise ValueError("peak_snr and snr_threshold must be > 0")
    n = max(1, int(window_samples))
    field_samples = gap_duration_s * sample_rate_Hz
    kp = peak_snr / snr_threshold
    if sigma == 0.0 and not scintillation:
        radius = omega * math.sqrt(max(0.0, math.log(kp)) / 2.0) if kp > 1 else 0.0
        step = max(1, n // 8) if averaging == "sliding" else n
        return SkipRadius(
            radius=radius * (1 + 1e-9) + 1e-12,  # a hair outside, against rounding
            miss_per_stretch=0.0,
            miss_per_window=0.0,
            windows_per_gap=int(math.ceil(field_samples / step)) + 2,
            threshold_fraction=1.0,
            cover_step_samples=step,
            exact=True,
            method="deterministic envelope",
        )
    if averaging == "sliding":
        steps = sorted({max(1, n // k) for k in COVER_DIVISORS}, reverse=True)
    elif averaging == "block":
        steps = [n]
    else:
        raise ValueError(f"unknown averaging {averaging!r}")
    w2 = omega**2 + 4.0 * sigma**2
    m_coef = kp * omega**2 / w2  # m(D) = m_coef exp(-2 D^2 / w2)

    def radius_for(mean_bound: float) -> float:
        """Smallest D with m(D) <= mean_bound."""
        if mean_bound <= 0:
            return math.inf
        arg = m_coef / mean_bound
        return math.sqrt(w2 / 2.0 * math.log(arg)) if arg > 1 else 0.0

    best: SkipRadius | None = None
    turb = TurbulenceLaw(*turbulence) if (scintillation and turbulence is not None) else None
    previous_interval: float | None = None  # the last step's interval radius, a bracket guess
    for step in steps:
        theta = n / (n + step) if averaging == "sliding" else 1.0
        m_len = n + step if averaging == "sliding" else n
        windows = int(math.ceil(field_samples / step)) + 2
        per_window = miss_probability / windows
        candidates = [(radius_for(theta * per_window), "Markov bound on the window mean")]
        if sigma == 0.0 and turb is not None:
            # scintillation only: A <= K' exp(-2 D^2/omega^2) mean(z); Chernoff on mean(z)
            nc = max(1, turb.interval_samples)
            count = int(math.ceil(m_len / nc)) + 1
            a_bound = nc * sum_quantile(turb, 1, count, per_window) / m_len
            candidates.append((radius_for(theta / a_bound), _CHERNOFF))
        elif sigma > 0.0 and turb is not None:
            # jitter and scintillation: the interval bound (it replaced concentration +
            # Chernoff, 37.3 urad for Table 1 weak against 30.2, whose truncated-MGF
            # table cost ~0.5 s a step)
            ib = IntervalBound(
                kp=kp,
                omega=omega,
                sigma=sigma,
                m_len=m_len,
                theta=theta,
                turb=turb,
                jitter_gain=vibration_gain,
                jitter_memory=jitter_memory_samples,
                pair_correlations=jitter_pairs,
            )
            upper = min(c[0] for c in candidates)
            found = interval_radius(ib, per_window, upper, guess=previous_interval)
            previous_interval = found if math.isfinite(found) else None
            candidates.append((found, _INTERVALS))
        elif sigma > 0.0 and vibration_gain is not None and not scintillation:
            bound = concentration_mean_bound(
                kp=kp,
                omega=omega,
                gain=vibration_gain,
                m_len=m_len,
                theta=theta,
                per_window=per_window,
            )
            if bound > 0:
                candidates.append((radius_for(bound), _CONCENTRATION))
        if jitter_memory_samples is not None and (turb is not None or not scintillation):
            spacing = max(
                int(jitter_memory_samples) if sigma > 0.0 else 1,
                turb.interval_samples if turb is not None else 1,
            )
            moment = _moment_radius(
                kp=kp,
                omega=omega,
                sigma=sigma,
                m_len=m_len,
                spacing=spacing,
                theta=theta,
                per_window=per_window,
                turb=turb,
                upper=min(c[0] for c in candidates),
            )
            candidates.append((moment, _MOMENTS))
            for core_memory, core_sigmas, tail_sigma in jitter_split if sigma > 0.0 else ():
                # P(|u_tail| > R at some sample of the field) <= F exp(-R^2 / (2 s_t^2))
                half = miss_probability / 2.0
                tail_radius = tail_sigma * math.sqrt(2.0 * math.log(max(field_samples, 1) / half))
                split = _moment_radius(
                    kp=kp,
                    omega=omega,
                    sigma=sigma,
                    m_len=m_len,
                    spacing=max(core_memory, turb.interval_samples if turb is not None else 1),
                    theta=theta,
                    per_window=half / windows,
                    turb=turb,
                    upper=min(c[0] for c in candidates),
                    core_sigmas=core_sigmas,
                    tail_radius=tail_radius,
                )
                candidates.append((split, _MOMENTS_SPLIT))
        radius, method = min(candidates)
        # the split spends half the budget on its tail event, half on the windows
        window_share = per_window / 2.0 if method == _MOMENTS_SPLIT else per_window
        cand = SkipRadius(
            radius=radius,
            miss_per_stretch=miss_probability,
            miss_per_window=window_share,
            windows_per_gap=windows,
            threshold_fraction=theta,
            cover_step_samples=step,
            exact=False,
            method=method + ", union over cover windows",
        )
        if best is None or cand.radius < best.radius:
            best = cand
    assert best is not None
    return best

"""The skip radius: where the detector may skip, and the bound on what it misses.

Plain NumPy/SciPy on SI floats. :func:`skip_radius` gives the nominal
beam-receiver distance beyond which the detector skips, with a stated bound on
the probability that a skipped stretch of a field would have reached Q-bar,
from the inputs bundled in :class:`SkipBoundInputs`. It tries, per cover
step, one helper per bound candidate (deterministic envelope, Markov,
Chernoff, Gaussian concentration, class moments, the interval bound) and keeps
the smallest radius;
the bounds (Markov, Chernoff, Gaussian concentration, class moments with and
without a core/tail split of the jitter, the interval bound) are derived in ``docs/model.md``
and measured in ``tests/test_skip_radius.py``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from acqsim.skip.bounds import CoverWindow, TurbulenceLaw, concentration_mean_bound, sum_quantile
from acqsim.skip.intervals import IntervalBound, interval_radius
from acqsim.skip.moments import log_moment_class_bound

__all__ = [
    "SkipBoundInputs",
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


@dataclass(frozen=True)
class SkipBoundInputs:
    """What the skip bound needs, in one bundle (SI; hashable, so radii are cached).

    Attributes
    ----------
    peak_snr : float
        K, the SNR at zero pointing offset with h_c = gamma (-),
        K = 2 P_t h_t(0) gamma P_L R_r^2 / N0.
    snr_threshold : float
        Q-bar, linear (-).
    omega : float
        Divergence (rad).
    sigma : float
        Per-axis jitter std (rad).
    scintillation : bool
        Whether h_c fluctuates (Gamma-Gamma) or is the constant gamma.
    window_samples : int
        N, samples per averaging window.
    sample_rate_Hz : float
        f_s (Hz).
    gap_duration_s : float
        The longest stretch that can be skipped at once, a field (s).
    averaging : str
        ``sliding`` or ``block``.
    miss_probability : float, default 1e-9
        Bound on the probability that a skipped stretch would have reached Q-bar.
    vibration_gain : float, optional
        G (rad), the jitter generator's gain from its white numbers
        (``operator_norm`` of :func:`acqsim.physics.vibration.model.VibrationModel`);
        enables the concentration bound.
    turbulence : (float, float, int), optional
        (alpha, beta, samples per coherence interval) when h_c scintillates.
    jitter_memory_samples : int, optional
        Detector samples beyond which two jitter samples are independent (the
        polyphase FIR's memory, ``taps_per_phase * upsample``); enables the
        moment bound.
    jitter_split : tuple, default ()
        Core/tail splits of the jitter FIR (:func:`acqsim.skip.moments.jitter_splits`):
        the moment bound is also tried with each core's shorter memory, the
        tail bounded over the whole field by a union bound that takes half of
        ``miss_probability``.
    jitter_pairs : tuple, default ()
        The jitter FIR's correlations between the halves of a coherence
        interval (:func:`acqsim.skip.intervals.interval_pair_correlations`);
        tightens the interval bound's tail of the largest interval weight.
    """

    peak_snr: float
    snr_threshold: float
    omega: float
    sigma: float
    scintillation: bool
    window_samples: int
    sample_rate_Hz: float
    gap_duration_s: float
    averaging: str
    miss_probability: float = 1e-9
    vibration_gain: float | None = None
    turbulence: tuple[float, float, int] | None = None
    jitter_memory_samples: int | None = None
    jitter_split: tuple[tuple[int, tuple[float, ...], float], ...] = ()
    jitter_pairs: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = ()

    @property
    def kp(self) -> float:
        """K', peak SNR over Q-bar (-)."""
        return self.peak_snr / self.snr_threshold

    @property
    def window(self) -> int:
        """N, at least 1."""
        return max(1, int(self.window_samples))

    @property
    def field_samples(self) -> float:
        """Detector samples in the longest skipped stretch, T f_s."""
        return self.gap_duration_s * self.sample_rate_Hz

    @property
    def turbulence_law(self) -> TurbulenceLaw | None:
        """The Gamma-Gamma law seen by the bounds; None without scintillation."""
        if self.scintillation and self.turbulence is not None:
            return TurbulenceLaw(*self.turbulence)
        return None


@dataclass(frozen=True)
class _Cover:
    """One cover step: its windows per field, per-window budget and the window's inputs."""

    step: int
    windows: int
    per_window: float
    window: CoverWindow


#: sliding cover windows: steps S = N // k for these k (the smallest radius wins)
COVER_DIVISORS = (4, 8, 16, 32, 64)

_MARKOV = "Markov bound on the window mean"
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


def _deterministic_radius(inputs: SkipBoundInputs) -> SkipRadius:
    """Noiseless: no window reaches Q-bar beyond omega sqrt(ln(K/Q)/2) (exact)."""
    n, kp = inputs.window, inputs.kp
    omega = inputs.omega
    radius = omega * math.sqrt(max(0.0, math.log(kp)) / 2.0) if kp > 1 else 0.0
    step = max(1, n // 8) if inputs.averaging == "sliding" else n
    return SkipRadius(
        radius=radius * (1 + 1e-9) + 1e-12,  # a hair outside, against rounding
        miss_per_stretch=0.0,
        miss_per_window=0.0,
        windows_per_gap=int(math.ceil(inputs.field_samples / step)) + 2,
        threshold_fraction=1.0,
        cover_step_samples=step,
        exact=True,
        method="deterministic envelope",
    )


def _cover_steps(inputs: SkipBoundInputs) -> list[int]:
    """Cover steps S to try: N // k for ``COVER_DIVISORS`` (sliding), N (block)."""
    n = inputs.window
    if inputs.averaging == "sliding":
        return sorted({max(1, n // k) for k in COVER_DIVISORS}, reverse=True)
    if inputs.averaging == "block":
        return [n]
    raise ValueError(f"unknown averaging {inputs.averaging!r}")


def _cover(inputs: SkipBoundInputs, step: int) -> _Cover:
    """Cover windows of step S: M = N + S samples, theta = N/M (block: M = N, theta = 1)."""
    n = inputs.window
    sliding = inputs.averaging == "sliding"
    theta = n / (n + step) if sliding else 1.0
    m_len = n + step if sliding else n
    windows = int(math.ceil(inputs.field_samples / step)) + 2
    window = CoverWindow(inputs.kp, inputs.omega, inputs.sigma, m_len, theta, inputs.turbulence_law)
    return _Cover(step, windows, inputs.miss_probability / windows, window)


def _mean_radius(inputs: SkipBoundInputs, mean_bound: float) -> float:
    """Smallest D with m(D) <= ``mean_bound``, m(D) = K' omega^2/w2 exp(-2 D^2/w2)."""
    w2 = inputs.omega**2 + 4.0 * inputs.sigma**2
    m_coef = inputs.kp * inputs.omega**2 / w2
    if mean_bound <= 0:
        return math.inf
    arg = m_coef / mean_bound
    return math.sqrt(w2 / 2.0 * math.log(arg)) if arg > 1 else 0.0


def _markov_radius(inputs: SkipBoundInputs, cover: _Cover) -> float:
    """Markov: P(A >= theta Q) <= m(D)/theta."""
    return _mean_radius(inputs, cover.window.theta * cover.per_window)


def _chernoff_radius(inputs: SkipBoundInputs, cover: _Cover, turb: TurbulenceLaw) -> float:
    """Scintillation only: A <= K' exp(-2 D^2/omega^2) mean(z); Chernoff on mean(z)."""
    m_len = cover.window.m_len
    nc = max(1, turb.interval_samples)
    count = int(math.ceil(m_len / nc)) + 1
    a_bound = nc * sum_quantile(turb, 1, count, cover.per_window) / m_len
    return _mean_radius(inputs, cover.window.theta / a_bound)


def _concentration_radius(inputs: SkipBoundInputs, cover: _Cover, gain: float) -> float | None:
    """Jitter only: Gaussian concentration of the window mean; None if it gives no bound."""
    bound = concentration_mean_bound(cover.window, gain=gain, per_window=cover.per_window)
    return _mean_radius(inputs, bound) if bound > 0 else None


def _interval_radius(
    inputs: SkipBoundInputs, cover: _Cover, upper: float, guess: float | None
) -> float:
    """Jitter and scintillation: the interval bound (:class:`IntervalBound`).

    It replaced concentration + Chernoff (37.3 urad for Table 1 weak against
    30.2, whose truncated-MGF table cost ~0.5 s a step).
    """
    ib = IntervalBound(
        cover.window,
        jitter_gain=inputs.vibration_gain,
        jitter_memory=inputs.jitter_memory_samples,
        pair_correlations=inputs.jitter_pairs,
    )
    return interval_radius(ib, cover.per_window, upper, guess=guess)


def _moment_radius(
    window: CoverWindow,
    *,
    spacing: int,
    per_window: float,
    upper: float,
    core_sigmas: tuple[float, ...] | None = None,
    tail_radius: float = 0.0,
) -> float:
    """Smallest D (bisection, to 1e-4 relative) whose class moment bound is <= per_window."""
    target = math.log(per_window)

    def ok(d: float) -> bool:
        return (
            log_moment_class_bound(
                window,
                distance=d,
                spacing=spacing,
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


def _class_moment_radii(
    inputs: SkipBoundInputs, cover: _Cover, memory: int, upper: float
) -> list[tuple[float, str]]:
    """Class moments over the whole jitter, then over each core of ``jitter_split``.

    Each search is bracketed by the smallest radius found so far (``upper``).
    A split spends half of ``miss_probability`` on its tail event (the tail
    leaves radius R at some sample of the field, a union bound
    F exp(-R^2 / (2 s_t^2))), half on the windows.
    """
    window = cover.window
    turb = window.turb
    nc = turb.interval_samples if turb is not None else 1
    spacing = max(int(memory) if inputs.sigma > 0.0 else 1, nc)
    moment = _moment_radius(window, spacing=spacing, per_window=cover.per_window, upper=upper)
    out = [(moment, _MOMENTS)]
    upper = min(upper, moment)
    half = inputs.miss_probability / 2.0
    for core_memory, core_sigmas, tail_sigma in inputs.jitter_split if inputs.sigma > 0.0 else ():
        tail_radius = tail_sigma * math.sqrt(2.0 * math.log(max(inputs.field_samples, 1) / half))
        split = _moment_radius(
            window,
            spacing=max(core_memory, nc),
            per_window=half / cover.windows,
            upper=upper,
            core_sigmas=core_sigmas,
            tail_radius=tail_radius,
        )
        out.append((split, _MOMENTS_SPLIT))
        upper = min(upper, split)
    return out


def _cover_radius(
    inputs: SkipBoundInputs, cover: _Cover, guess: float | None
) -> tuple[SkipRadius, float | None]:
    """The smallest radius of the candidates that apply at one cover step.

    Returns the step's :class:`SkipRadius` and the interval radius found (a
    bracket guess for the next step; ``guess`` unchanged when not computed).
    """
    sigma, turb, gain = inputs.sigma, cover.window.turb, inputs.vibration_gain
    candidates = [(_markov_radius(inputs, cover), _MARKOV)]
    if sigma == 0.0 and turb is not None:
        candidates.append((_chernoff_radius(inputs, cover, turb), _CHERNOFF))
    elif sigma > 0.0 and turb is not None:
        found = _interval_radius(inputs, cover, min(c[0] for c in candidates), guess)
        guess = found if math.isfinite(found) else None
        candidates.append((found, _INTERVALS))
    elif sigma > 0.0 and gain is not None and not inputs.scintillation:
        concentration = _concentration_radius(inputs, cover, gain)
        if concentration is not None:
            candidates.append((concentration, _CONCENTRATION))
    memory = inputs.jitter_memory_samples
    if memory is not None and (turb is not None or not inputs.scintillation):
        candidates += _class_moment_radii(inputs, cover, memory, min(c[0] for c in candidates))
    radius, method = min(candidates)
    # the split spends half the budget on its tail event, half on the windows
    window_share = cover.per_window / 2.0 if method == _MOMENTS_SPLIT else cover.per_window
    result = SkipRadius(
        radius=radius,
        miss_per_stretch=inputs.miss_probability,
        miss_per_window=window_share,
        windows_per_gap=cover.windows,
        threshold_fraction=cover.window.theta,
        cover_step_samples=cover.step,
        exact=False,
        method=method + ", union over cover windows",
    )
    return result, guess


@functools.lru_cache(maxsize=64)
def skip_radius(inputs: SkipBoundInputs) -> SkipRadius:
    """The radius outside which the detector skips, with its miss bound.

    Parameters
    ----------
    inputs : SkipBoundInputs
        The link's SNR scale, jitter, scintillation, averaging and budget.

    Returns
    -------
    SkipRadius
        The smallest radius over the cover steps and the candidates that apply.

    Raises
    ------
    ValueError
        If the peak SNR or the threshold is not positive, or the averaging unknown.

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
    if inputs.peak_snr <= 0 or inputs.snr_threshold <= 0:
        raise ValueError("peak_snr and snr_threshold must be > 0")
    if inputs.sigma == 0.0 and not inputs.scintillation:
        return _deterministic_radius(inputs)
    best: SkipRadius | None = None
    guess: float | None = None  # the last step's interval radius, a bracket guess
    for step in _cover_steps(inputs):
        cand, guess = _cover_radius(inputs, _cover(inputs, step), guess)
        if best is None or cand.radius < best.radius:
            best = cand
    assert best is not None
    return best

"""Passes of the spiral beam by a receiver: closest approaches and the windows within a radius.

The spiral is that of :mod:`acqsim.scan.spiral`. Passes are found in the unwrapped angle θ, where the squared beam–receiver
distance for a receiver at polar ``(ρ, θ_r)`` is, free of cancellation,

    D(θ) = (aθ − ρ)² + 4aθρ·sin²((θ − θ_r)/2),   a = d/(2π),

and ``D'(θ) = 2a·g(θ)`` with ``g(θ) = aθ − ρ cos φ + θρ sin φ``, ``φ = θ − θ_r``.
Writing ``g = ρ·sqrt(1 + θ²)·(sin ψ + c)``, with ``ψ = φ − atan(1/θ)``
strictly increasing (``1 < dψ/dθ ≤ 2``) and ``c = aθ/(ρ·sqrt(1 + θ²)) < a/ρ``
slowly increasing, gives the structure used for ``ρ > radius`` and ``ρ ≥ d/π``
(so ``c < 1/2``):

* on each stretch ``ψ ∈ [2πk − π/2, 2πk + π/2]`` (arm ``k``) ``g`` changes sign
  once, from − to +: one local minimum of the distance per arm, near
  ``θ = θ_r + 2πk``;
* in between, ``g`` has a single + to − change (a local maximum);
* at ``ψ = 2πk ± π``, ``D ≥ ρ² + a²θ² > radius²``, so the entry and exit
  crossings of ``distance = radius`` are each bracketed uniquely between
  these points and the minimum.

Only the arms whose radius is within the acquisition radius of ``ρ`` are
visited, so the cost depends on ``radius/d`` and not on the number of
revolutions in the field. Closer to the centre (``ρ ≤ radius`` or ``ρ < d/π``)
the critical points of ``D`` are located from the sign changes of ``g`` sampled
at 256 points per revolution over the few revolutions concerned, and the
windows are split at the local maxima between minima; in both cases the
windows of the passes tile the set of times where the distance is at most the
radius. All roots (minima and crossings) are refined by Newton's method
safeguarded by bisection, to a few units in the last place of θ; the resulting
closest-approach distances are good to ~1e-18 rad and the times to ~1e-11 s
(Table-1 field), far below the 1e-12 rad and 1 µs checked against brute force.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from acqsim.scan.spiral import FloatArray, check_positive, check_rho, field_duration, theta_max

__all__ = ["Pass", "find_passes", "intervals_within"]

_TWO_PI = 2.0 * math.pi
_FOUR_PI = 4.0 * math.pi
#: Samples of g per revolution in the near-centre search.
_DENSE_SAMPLES_PER_REV = 256
#: Root-finding tolerances on θ: absolute (rad) and relative.
_XTOL = 1e-15
_RTOL = 4.0 * float(np.finfo(np.float64).eps)


# --------------------------------------------------------------------------- #
# passes
# --------------------------------------------------------------------------- #
@dataclass(frozen=True, slots=True)
class Pass:
    """One pass of the spiral beam by a receiver.

    Attributes
    ----------
    revolution : int
        Arm index k: the closest approach is near ``θ = θ_r + 2πk``, k ≥ 0.
        Within about one pitch of the centre a pass of the first partial turn
        is labelled 0 as well, so two passes may share k = 0.
    t_closest : float
        Time of the closest approach within the field (s). For a pass cut by
        the end of the field this is the field end.
    theta_closest : float
        Unwrapped spiral angle of the closest approach (rad).
    cross_track : float
        Minimum beam–receiver distance in the pass (rad).
    t_enter, t_exit : float
        Interval during which the distance is at most the radius (s), clipped
        to the field. When the distance stays within the radius from one
        minimum to the next, the windows meet at the intervening maximum.
    """

    revolution: int
    t_closest: float
    theta_closest: float
    cross_track: float
    t_enter: float
    t_exit: float


class _Receiver:
    """Scalar distance functions in θ for a receiver at polar (ρ, θ_r)."""

    __slots__ = ("a", "rho", "theta_r")

    def __init__(self, rho: float, theta_r: float, a: float) -> None:
        self.rho = rho
        self.theta_r = theta_r
        self.a = a

    def dist2(self, theta: float) -> float:
        """Squared beam–receiver distance D(θ) (rad²)."""
        r = self.a * theta
        half = math.sin(0.5 * (theta - self.theta_r))
        return (r - self.rho) ** 2 + 4.0 * r * self.rho * half * half

    def slope(self, theta: float) -> float:
        """g(θ) = D'(θ)/(2a) (rad)."""
        phi = theta - self.theta_r
        return self.a * theta - self.rho * math.cos(phi) + theta * self.rho * math.sin(phi)

    def slope_and_curvature(self, theta: float) -> tuple[float, float]:
        """g(θ) and g'(θ) = D''(θ)/(2a)."""
        phi = theta - self.theta_r
        c = math.cos(phi)
        s = math.sin(phi)
        g = self.a * theta - self.rho * c + theta * self.rho * s
        return g, self.a + 2.0 * self.rho * s + theta * self.rho * c

    def excess_of(self, radius: float) -> Callable[[float], tuple[float, float]]:
        """Function θ ↦ (distance − radius, its θ-derivative)."""
        a = self.a
        rho = self.rho
        theta_r = self.theta_r

        def excess(theta: float) -> tuple[float, float]:
            half = 0.5 * (theta - theta_r)
            sh = math.sin(half)
            ch = math.cos(half)
            r = a * theta
            dist = math.sqrt((r - rho) ** 2 + 4.0 * r * rho * sh * sh)
            if dist == 0.0:
                return -radius, 0.0
            # g = aθ − ρ cos φ + θρ sin φ, with the half-angle forms of cos φ, sin φ.
            g = r - rho * (1.0 - 2.0 * sh * sh) + 2.0 * theta * rho * sh * ch
            return dist - radius, a * g / dist

        return excess

    def slope_array(self, theta: FloatArray) -> FloatArray:
        phi = theta - self.theta_r
        out: FloatArray = self.a * theta - self.rho * np.cos(phi) + theta * self.rho * np.sin(phi)
        return out

    def psi(self, theta: float) -> float:
        """ψ(θ) = θ − θ_r − atan(1/θ), strictly increasing (rad)."""
        return theta - self.theta_r - math.atan2(1.0, theta)

    def theta_of_psi(self, psi: FloatArray) -> FloatArray:
        """Invert ψ(θ); targets below ψ(0) = −θ_r − π/2 map to θ = 0."""
        target = psi + self.theta_r
        # θ − atan(1/θ) is concave and increasing: Newton from the left (θ = max(T, 0))
        # increases monotonically to the root.
        theta = np.maximum(target, 0.0)
        for _ in range(4):
            f = theta - np.arctan2(1.0, theta) - target
            theta = theta - f / (1.0 + 1.0 / (1.0 + theta * theta))
        out: FloatArray = np.maximum(theta, 0.0)
        return out


def _solve(
    fun: Callable[[float], tuple[float, float]],
    lo: float,
    hi: float,
    guess: float,
    lo_negative: bool,
) -> float:
    """Root of a function with a sign change on [lo, hi], by safeguarded Newton.

    `fun` returns the value and the derivative; `lo_negative` tells whether the
    function is negative (else positive) at `lo`, and it has the other sign at
    `hi`. Any Newton step that would leave
    the current bracket is replaced by bisection, so convergence is guaranteed;
    the iteration stops once the step is below a few units in the last place.
    """
    x = guess if lo < guess < hi else 0.5 * (lo + hi)
    for _ in range(200):
        f, df = fun(x)
        if f == 0.0:
            return x
        if (f < 0.0) == lo_negative:
            lo = x
        else:
            hi = x
        tol = _XTOL + _RTOL * abs(x)
        x_new = x - f / df if df != 0.0 else math.nan
        if lo <= x_new <= hi:
            if abs(x_new - x) <= tol:
                return x_new
        else:
            x_new = 0.5 * (lo + hi)
        if hi - lo <= tol:
            return x_new
        x = x_new
    return x  # pragma: no cover - bisection reaches the tolerance well before


def _arm_index(rec: _Receiver, theta: float) -> int:
    return max(0, math.floor((rec.psi(theta) + math.pi) / _TWO_PI))


def _passes_far(
    rec: _Receiver, radius: float, theta_lo: float, theta_hi: float, theta_u: float
) -> list[tuple[int, float, float, float]]:
    """Passes for ρ > radius and ρ ≥ d/π: one minimum per arm, see module docstring.

    Returns (k, θ_closest, θ_enter, θ_exit) tuples.
    """
    r2 = radius * radius
    k_first = math.floor((rec.psi(theta_lo) + math.pi) / _TWO_PI)
    k_last = math.floor((rec.psi(theta_hi) + math.pi) / _TWO_PI)
    ks = np.arange(k_first, k_last + 1, dtype=np.float64)
    # Per arm: cell start (ψ = 2πk − π), arm stretch (2πk ∓ π/2), cell end (2πk + π).
    offsets = np.array([-math.pi, -0.5 * math.pi, 0.5 * math.pi, math.pi])
    bounds = rec.theta_of_psi((_TWO_PI * ks)[:, None] + offsets[None, :])
    bounds = np.minimum(bounds, theta_u)

    out: list[tuple[int, float, float, float]] = []
    for k, (c_lo, s_lo, s_hi, c_hi) in zip(ks.tolist(), bounds.tolist(), strict=True):
        if c_lo >= c_hi:
            continue
        closest: float | None = None
        if s_lo < s_hi:
            g_lo = rec.slope(s_lo)
            g_hi = rec.slope(s_hi)
            if g_lo < 0.0 < g_hi:
                # g is increasing on the arm stretch; the minimum is close to the
                # crossing of the receiver's polar angle.
                closest = _solve(
                    rec.slope_and_curvature, s_lo, s_hi, rec.theta_r + _TWO_PI * k, True
                )
            elif g_lo == 0.0:
                closest = s_lo
            elif g_hi <= 0.0 and s_hi == theta_u:
                closest = theta_u  # still approaching when the field ends
        elif s_lo >= theta_u and rec.slope(theta_u) < 0.0:
            closest = theta_u  # field ends between the maximum and the arm
        if closest is None:
            continue
        d2 = rec.dist2(closest)
        if d2 > r2:
            continue
        # Straight-track estimate of the half-width of the window, in θ.
        half = math.sqrt(r2 - d2) / (rec.a * math.sqrt(1.0 + closest * closest))
        if rec.dist2(c_lo) <= r2:
            enter = c_lo
        else:
            enter = _solve(rec.excess_of(radius), c_lo, closest, closest - half, False)
        if closest >= theta_u or rec.dist2(c_hi) <= r2:
            exit_ = c_hi
        else:
            exit_ = _solve(rec.excess_of(radius), closest, c_hi, closest + half, True)
        out.append((max(0, int(k)), closest, enter, exit_))
    return out


def _passes_near(
    rec: _Receiver, radius: float, theta_lo: float, theta_hi: float, theta_u: float
) -> list[tuple[int, float, float, float]]:
    """Passes near the centre: sampled critical points of D, refined by Newton.

    Returns (k, θ_closest, θ_enter, θ_exit) tuples.
    """
    r2 = radius * radius
    n = max(64, math.ceil((theta_hi - theta_lo) / _TWO_PI * _DENSE_SAMPLES_PER_REV)) + 1
    grid = np.linspace(theta_lo, theta_hi, n)
    positive = rec.slope_array(grid) >= 0.0  # D non-decreasing
    # Extrema of D restricted to [theta_lo, theta_hi], in order: (θ, is_minimum).
    extrema: list[tuple[float, bool]] = [(theta_lo, bool(positive[0]))]
    for i in np.flatnonzero(positive[1:] != positive[:-1]).tolist():
        lo, hi = float(grid[i]), float(grid[i + 1])
        rising = bool(positive[i + 1])  # g < 0 at lo: a minimum of D
        extrema.append((_solve(rec.slope_and_curvature, lo, hi, 0.5 * (lo + hi), rising), rising))
    extrema.append((theta_hi, not bool(positive[-1])))

    excess = rec.excess_of(radius)
    out: list[tuple[int, float, float, float]] = []
    last = len(extrema) - 1
    for j, (theta, is_min) in enumerate(extrema):
        if not is_min or rec.dist2(theta) > r2:
            continue
        # A minimum at an end of the search range counts only at an end of the field;
        # elsewhere the distance there is at least the radius.
        if (j == 0 and theta > 0.0) or (j == last and theta < theta_u):
            continue
        if j == 0:
            enter = theta
        else:
            left = extrema[j - 1][0]
            enter = left if rec.dist2(left) <= r2 else _solve(excess, left, theta, theta, False)
        if j == last:
            exit_ = theta
        else:
            right = extrema[j + 1][0]
            exit_ = right if rec.dist2(right) <= r2 else _solve(excess, theta, right, theta, True)
        out.append((_arm_index(rec, theta), theta, enter, exit_))
    return out


def find_passes(
    rho: float, theta_r: float, pitch: float, speed: float, fou: float, radius: float
) -> list[Pass]:
    """All passes of the spiral beam within a given radius of a receiver.

    A pass is a local minimum of the beam–receiver distance along the path,
    restricted to the field ``[0, field_duration]`` (so a pass cut by the end of
    the field has its closest approach at the field end), whose distance is at
    most `radius`. The beam follows the Archimedean spiral scan, eq. of
    Fig. 2 / Sec. 3 of the seed paper (scan length πρ²/d); the arm of
    revolution k crosses the receiver's polar angle at ``θ = θ_r + 2πk``, and
    far from the centre the cross-track distance is ≈ ``|ρ − d(θ_r/2π + k)|``.
    The minima and the crossings ``distance = radius`` are computed to a few
    units in the last place (see the module docstring).

    Parameters
    ----------
    rho : float
        Radial offset ρ ≥ 0 of the receiver from the field centre (rad).
    theta_r : float
        Polar angle of the receiver (rad), reduced to [0, 2π).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam (rad/s).
    fou : float
        Half-angle U of the field of uncertainty (rad); the field ends at r = U.
    radius : float
        Acquisition radius around the receiver (rad).

    Returns
    -------
    list of Pass
        Passes in order of time; empty if the receiver is never within
        `radius` of the beam (e.g. beyond ``U + radius``). The union of the
        ``[t_enter, t_exit]`` windows is the set of times in the field at
        which the distance is at most `radius`; windows do not overlap (they
        may touch).
    """
    rho = check_rho(rho)
    pitch = check_positive("pitch", pitch)
    speed = check_positive("speed", speed)
    fou = check_positive("fou", fou)
    radius = check_positive("radius", radius)
    theta_r = float(theta_r)
    if not math.isfinite(theta_r):
        raise ValueError(f"theta_r must be finite, got {theta_r!r}")
    theta_r = math.fmod(theta_r, _TWO_PI)
    if theta_r < 0.0:
        theta_r += _TWO_PI
    if theta_r >= _TWO_PI:
        theta_r = 0.0
    a = pitch / _TWO_PI
    theta_u = theta_max(fou, pitch)
    # Outside the annulus |aθ − ρ| ≤ radius the distance exceeds the radius.
    theta_lo = max(0.0, (rho - radius) / a)
    theta_hi = min(theta_u, (rho + radius) / a)
    if theta_lo > theta_hi:
        return []
    rec = _Receiver(rho, theta_r, a)
    if rho > radius and rho >= 2.0 * a:
        raw = _passes_far(rec, radius, theta_lo, theta_hi, theta_u)
    else:
        raw = _passes_near(rec, radius, theta_lo, theta_hi, theta_u)

    k_arc = pitch / _FOUR_PI
    t_end = field_duration(fou, pitch, speed)

    def time_of(theta: float) -> float:
        t = k_arc * (theta * math.sqrt(1.0 + theta * theta) + math.asinh(theta)) / speed
        return min(t, t_end)

    return [
        Pass(
            revolution=k,
            t_closest=t_end if closest >= theta_u else time_of(closest),
            theta_closest=closest,
            cross_track=math.sqrt(rec.dist2(closest)),
            t_enter=time_of(enter),
            t_exit=t_end if exit_ >= theta_u else time_of(exit_),
        )
        for k, closest, enter, exit_ in raw
    ]


def intervals_within(
    rho: float, theta_r: float, pitch: float, speed: float, fou: float, radius: float
) -> list[tuple[float, float]]:
    """Merged time intervals during which the beam is within `radius` of a receiver.

    The union of the windows of `find_passes` (Archimedean spiral scan, eq. of
    Fig. 2 / Sec. 3 of the seed paper, scan length πρ²/d), sorted and with
    touching windows merged.

    Parameters
    ----------
    rho, theta_r, pitch, speed, fou, radius : float
        The receiver's offset ρ and polar angle θ_r (rad), the pitch d (rad),
        speed v (rad/s), FOU U (rad) and acquisition radius (rad), as for
        :func:`find_passes`.

    Returns
    -------
    list of (float, float)
        Disjoint ``(t_start, t_end)`` intervals (s), sorted by time.
    """
    merged: list[tuple[float, float]] = []
    for p in find_passes(rho, theta_r, pitch, speed, fou, radius):
        if merged and p.t_enter <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], p.t_exit))
        else:
            merged.append((p.t_enter, p.t_exit))
    return merged

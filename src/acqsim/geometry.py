"""Geometry of the Archimedean spiral scan: arc length, beam position and passes.

The transmitter scans its field of uncertainty (FOU) along an Archimedean spiral
(Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the seed paper, scan length
πρ²/d). The convention, shared by every module of the package, is

* polar radius ``r = d·θ/(2π)`` with ``d`` the spiral pitch (rad) and ``θ ≥ 0``
  the unwrapped polar angle, ``θ = 0`` at the centre of the field;
* nominal beam direction ``(x, y) = (r cos θ, r sin θ)`` (rad);
* the curve is traversed from the centre at a constant path speed ``v`` (rad/s),
  so the beam is at arc length ``s = v·t`` at time ``t`` since the field start;
* the field ends when ``r = U`` (the FOU half-angle), i.e. at ``θ_U = 2πU/d``.

Method and accuracy
-------------------
Arc length is the exact closed form
``s(θ) = d/(4π)·[θ·sqrt(1 + θ²) + asinh θ]``. Its inverse ``θ(s)`` starts from
an asymptotic guess (``θ² + 1/2 + ln 2θ ≈ 4πs/d`` for large θ, ``θ ≈ 2πs/d``
near the centre), takes two Halley steps and one Newton step (a fixed count,
so it vectorises: ~0.13 s for 10⁶ points). The target ``4πs/d`` and the final
residual are formed with error-free products (Dekker), so for large θ the
result is within about half a unit in the last place of the exact θ: against 40-digit references the error is ≤ 4.6e-13 rad over θ ≤ 2π·5 mrad/5 µrad
≈ 6300 and ≤ 3 ulp (≤ 6e-16 relative) near the centre.

Passes are found in the unwrapped angle θ, where the squared beam–receiver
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

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import overload

import numpy as np
import numpy.typing as npt

__all__ = [
    "Pass",
    "arc_length",
    "distance",
    "field_duration",
    "field_duration_approx",
    "field_duration_relative_error",
    "find_passes",
    "intervals_within",
    "position",
    "sample_positions",
    "theta_of_arc",
]

FloatArray = npt.NDArray[np.float64]

_TWO_PI = 2.0 * math.pi
_FOUR_PI = 4.0 * math.pi
#: 4π − _FOUR_PI, the part of 4π beyond double precision.
_FOUR_PI_LO = 4.0 * 1.2246467991473532e-16
#: Dekker's splitting constant 2²⁷ + 1.
_SPLITTER = 134217729.0
#: Samples of g per revolution in the near-centre search.
_DENSE_SAMPLES_PER_REV = 256
#: Root-finding tolerances on θ: absolute (rad) and relative.
_XTOL = 1e-15
_RTOL = 4.0 * float(np.finfo(np.float64).eps)


# --------------------------------------------------------------------------- #
# validation helpers
# --------------------------------------------------------------------------- #
def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _non_negative_array(name: str, values: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(values, dtype=np.float64)
    if np.any(arr < 0.0) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite and non-negative")
    return arr


# --------------------------------------------------------------------------- #
# arc length and its inverse
# --------------------------------------------------------------------------- #
def _sigma(theta: FloatArray) -> FloatArray:
    """Return θ·sqrt(1 + θ²) + asinh θ, i.e. 4π·s/d."""
    out: FloatArray = theta * np.sqrt(1.0 + theta * theta) + np.arcsinh(theta)
    return out


def _two_product_error(x: FloatArray, y: FloatArray | float, p: FloatArray) -> FloatArray:
    """Exact rounding error x·y − p of p = fl(x·y), by Dekker's splitting."""
    cx = _SPLITTER * x
    x_hi = cx - (cx - x)
    x_lo = x - x_hi
    cy = _SPLITTER * y
    y_hi = cy - (cy - y)
    y_lo = y - y_hi
    err: FloatArray = ((x_hi * y_hi - p) + x_hi * y_lo + x_lo * y_hi) + x_lo * y_lo
    return err


def _theta_of_arc_array(s: FloatArray, pitch: float) -> FloatArray:
    """Invert the arc length for s ≥ 0: solve σ(θ) = θ·sqrt(1 + θ²) + asinh θ = 4πs/d."""
    # Target σ = 4πs/d as an unevaluated sum sig + sig_lo (π to 2 doubles).
    prod = s * _FOUR_PI
    prod_lo = _two_product_error(s, _FOUR_PI, prod) + s * _FOUR_PI_LO
    sig = prod / pitch
    quot_err = _two_product_error(sig, pitch, sig * pitch)
    sig_lo = ((prod - sig * pitch) - quot_err + prod_lo) / pitch
    # Initial guess: series 2θ + θ³/3 near 0, asymptote θ² + 1/2 + ln 2θ beyond.
    large = np.sqrt(np.maximum(sig - 0.5 - 0.5 * np.log(4.0 * np.maximum(sig, 1.0)), 0.25))
    theta: FloatArray = np.where(sig < 2.0, 0.5 * sig * (1.0 - sig * sig / 48.0), large)
    # Two Halley steps (σ' = 2q, σ''/σ' = θ/q² with q = sqrt(1 + θ²)) ...
    for _ in range(2):
        q = np.sqrt(1.0 + theta * theta)
        newton = (theta * q + np.arcsinh(theta) - sig) / (2.0 * q)
        theta = theta - newton / (1.0 - 0.5 * newton * theta / (q * q))
    # ... and a Newton step on a residual free of rounding in its large terms:
    # θ·sqrt(1 + θ²) = θ² + θ/(θ + sqrt(1 + θ²)), with θ² = sq + sq_err exactly.
    q = np.sqrt(1.0 + theta * theta)
    sq = theta * theta
    sq_err = _two_product_error(theta, theta, sq)
    resid = (sq - sig) + (sq_err - sig_lo) + (theta / (theta + q) + np.arcsinh(theta))
    theta = theta - resid / (2.0 * q)
    out: FloatArray = np.maximum(theta, 0.0)
    return out


@overload
def arc_length(theta: float, pitch: float) -> float: ...
@overload
def arc_length(theta: npt.ArrayLike, pitch: float) -> FloatArray: ...
def arc_length(theta: npt.ArrayLike, pitch: float) -> float | FloatArray:
    """Arc length of the spiral from the centre to the unwrapped angle θ.

    Exact length of the Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the
    seed paper (scan length πρ²/d):
    ``s(θ) = d/(4π)·[θ·sqrt(1 + θ²) + asinh θ]``.

    Parameters
    ----------
    theta : float or array_like
        Unwrapped polar angle θ ≥ 0 (rad).
    pitch : float
        Spiral pitch d, the radial step per revolution (rad).

    Returns
    -------
    float or ndarray
        Arc length s (rad of beam path), same shape as `theta`.
    """
    pitch = _positive("pitch", pitch)
    th = _non_negative_array("theta", theta)
    s = (pitch / _FOUR_PI) * _sigma(th)
    if s.ndim == 0:
        return float(s)
    return s


@overload
def theta_of_arc(s: float, pitch: float) -> float: ...
@overload
def theta_of_arc(s: npt.ArrayLike, pitch: float) -> FloatArray: ...
def theta_of_arc(s: npt.ArrayLike, pitch: float) -> float | FloatArray:
    """Unwrapped spiral angle reached after a path length s (inverse of `arc_length`).

    Inverts the exact arc length of the Archimedean spiral scan, eq. of
    Fig. 2 / Sec. 3 of the seed paper (scan length πρ²/d), by an asymptotic
    initial guess and a fixed number of Halley/Newton steps. The result is
    within about half a unit in the last place for large θ (≤ 4.6e-13 rad for
    θ ≤ 6300) and within 3 ulp near the centre (see the module docstring).

    Parameters
    ----------
    s : float or array_like
        Arc length along the spiral from the centre, s ≥ 0 (rad).
    pitch : float
        Spiral pitch d (rad).

    Returns
    -------
    float or ndarray
        Unwrapped polar angle θ ≥ 0 (rad), same shape as `s`.
    """
    pitch = _positive("pitch", pitch)
    s_arr = _non_negative_array("s", s)
    theta = _theta_of_arc_array(s_arr, pitch)
    if theta.ndim == 0:
        return float(theta)
    return theta


def position(t: npt.ArrayLike, pitch: float, speed: float) -> tuple[FloatArray, FloatArray]:
    """Nominal beam direction at time t since the start of the field.

    The beam follows the Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the
    seed paper (scan length πρ²/d), from the centre at constant path speed.

    Parameters
    ----------
    t : float or array_like
        Time since the field start, t ≥ 0 (s).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam along the spiral (rad/s).

    Returns
    -------
    x, y : ndarray
        Beam direction components (rad), each of the shape of `t` (NumPy
        scalars for a scalar `t`).
    """
    pitch = _positive("pitch", pitch)
    speed = _positive("speed", speed)
    t_arr = _non_negative_array("t", t)
    theta = _theta_of_arc_array(speed * t_arr, pitch)
    r = (pitch / _TWO_PI) * theta
    x: FloatArray = r * np.cos(theta)
    y: FloatArray = r * np.sin(theta)
    return x, y


@overload
def distance(t: float, rho: float, theta_r: float, pitch: float, speed: float) -> float: ...
@overload
def distance(
    t: npt.ArrayLike, rho: float, theta_r: float, pitch: float, speed: float
) -> FloatArray: ...
def distance(
    t: npt.ArrayLike, rho: float, theta_r: float, pitch: float, speed: float
) -> float | FloatArray:
    """Angular distance between the nominal beam and a receiver, at times t.

    Uses ``D = (r − ρ)² + 4rρ·sin²((θ − θ_r)/2)``, which has no cancellation
    when the beam is close to the receiver; the beam follows the Archimedean
    spiral scan, eq. of Fig. 2 / Sec. 3 of the seed paper (scan length πρ²/d).

    Parameters
    ----------
    t : float or array_like
        Time since the field start, t ≥ 0 (s).
    rho : float
        Radial offset ρ ≥ 0 of the receiver from the field centre (rad).
    theta_r : float
        Polar angle of the receiver (rad).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam (rad/s).

    Returns
    -------
    float or ndarray
        Beam–receiver distance (rad), same shape as `t`.
    """
    pitch = _positive("pitch", pitch)
    speed = _positive("speed", speed)
    rho = _check_rho(rho)
    t_arr = _non_negative_array("t", t)
    theta = _theta_of_arc_array(speed * t_arr, pitch)
    r = (pitch / _TWO_PI) * theta
    half = np.sin(0.5 * (theta - float(theta_r)))
    dist = np.sqrt((r - rho) ** 2 + 4.0 * r * rho * half * half)
    if dist.ndim == 0:
        return float(dist)
    out: FloatArray = dist
    return out


def _check_rho(rho: float) -> float:
    rho = float(rho)
    if not (rho >= 0.0 and math.isfinite(rho)):
        raise ValueError(f"rho must be finite and non-negative, got {rho!r}")
    return rho


# --------------------------------------------------------------------------- #
# field duration
# --------------------------------------------------------------------------- #
def _theta_max(fou: float, pitch: float) -> float:
    return _TWO_PI * fou / pitch


def field_duration(fou: float, pitch: float, speed: float) -> float:
    """Exact time to scan the field, from the centre out to radius U.

    Exact arc length of the Archimedean spiral scan (eq. of Fig. 2 / Sec. 3 of
    the seed paper, scan length πρ²/d) up to ``θ_U = 2πU/d``, divided by v.

    Parameters
    ----------
    fou : float
        Half-angle U of the field of uncertainty (rad).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam (rad/s).

    Returns
    -------
    float
        Field duration (s).
    """
    fou = _positive("fou", fou)
    pitch = _positive("pitch", pitch)
    speed = _positive("speed", speed)
    return arc_length(_theta_max(fou, pitch), pitch) / speed


def field_duration_approx(fou: float, pitch: float, speed: float) -> float:
    """Field duration in the seed paper's approximation πU²/(v·d).

    Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the seed paper (scan
    length πρ²/d, the area of the field divided by the pitch).

    Parameters
    ----------
    fou : float
        Half-angle U of the field of uncertainty (rad).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam (rad/s).

    Returns
    -------
    float
        Approximate field duration (s).
    """
    fou = _positive("fou", fou)
    pitch = _positive("pitch", pitch)
    speed = _positive("speed", speed)
    return math.pi * fou * fou / (speed * pitch)


def field_duration_relative_error(fou: float, pitch: float, speed: float) -> float:
    """Signed relative error of πU²/(v·d) against the exact field duration.

    The approximation (Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the
    seed paper, scan length πρ²/d) omits ``(1/2 + ln 2θ_U)/θ_U²`` of the exact
    length, so the result is negative, of magnitude ~``(d/2πU)²·ln(4πU/d)``.

    Parameters
    ----------
    fou : float
        Half-angle U of the field of uncertainty (rad).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam (rad/s).

    Returns
    -------
    float
        ``(approx − exact)/exact`` (dimensionless).
    """
    exact = field_duration(fou, pitch, speed)
    return (field_duration_approx(fou, pitch, speed) - exact) / exact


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
    rho = _check_rho(rho)
    pitch = _positive("pitch", pitch)
    speed = _positive("speed", speed)
    fou = _positive("fou", fou)
    radius = _positive("radius", radius)
    theta_r = float(theta_r)
    if not math.isfinite(theta_r):
        raise ValueError(f"theta_r must be finite, got {theta_r!r}")
    theta_r = math.fmod(theta_r, _TWO_PI)
    if theta_r < 0.0:
        theta_r += _TWO_PI
    if theta_r >= _TWO_PI:
        theta_r = 0.0
    a = pitch / _TWO_PI
    theta_u = _theta_max(fou, pitch)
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
    rho : float
        Radial offset ρ ≥ 0 of the receiver from the field centre (rad).
    theta_r : float
        Polar angle of the receiver (rad).
    pitch : float
        Spiral pitch d (rad).
    speed : float
        Path speed v of the beam (rad/s).
    fou : float
        Half-angle U of the field of uncertainty (rad).
    radius : float
        Acquisition radius around the receiver (rad).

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


# --------------------------------------------------------------------------- #
# detector-rate trajectory
# --------------------------------------------------------------------------- #
NODE_SAMPLES = 50
"""Detector samples per interpolation node of :func:`sample_positions`."""
_NODE_BATCH = 64


@functools.lru_cache(maxsize=8)
def _hermite_basis(g: int) -> FloatArray:
    u = np.arange(g, dtype=np.float64) / g
    u2, u3 = u * u, u * u * u
    return np.ascontiguousarray(
        np.stack([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2], axis=1)
    )


def sample_positions(
    n0: int, n1: int, sample_rate: float, pitch: float, speed: float, node: int = NODE_SAMPLES
) -> tuple[FloatArray, FloatArray]:
    """Nominal beam direction at detector samples ``n0 .. n1-1`` (sample n at t = n/f_s).

    The exact position and velocity (from :func:`theta_of_arc`) are computed
    at nodes every ``node`` samples, on a grid anchored at the field start,
    and joined by cubic Hermite interpolation; a sample's value therefore does
    not depend on the range it is requested in (elementwise arithmetic only).
    The interpolation error is below ``h^4/384 max|P''''|`` with ``h = node/f_s``,
    i.e. ``v^4 h^4 / (384 R^3)`` for a local radius of curvature ``R``: about
    1e-20 rad for Table 1 (at least 1e-15 rad within a pitch of the centre).

    Parameters
    ----------
    n0, n1 : int
        Sample indices from the field start, ``0 <= n0 <= n1``.
    sample_rate : float
        Detector sample rate f_s (Hz).
    pitch, speed : float
        Spiral pitch d (rad) and path speed v (rad/s).
    node : int, default 50
        Samples per interpolation node.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        x and y of the beam direction (rad).
    """
    if not 0 <= n0 <= n1:
        raise ValueError(f"sample_positions: need 0 <= n0 <= n1, got {n0}, {n1}")
    if n1 == n0:
        return np.zeros(0), np.zeros(0)
    g = int(node)
    k0, k1 = n0 // g, (n1 - 1) // g + 1  # nodes k0 .. k1 (inclusive) bracket the range
    t = np.arange(k0, k1 + 1, dtype=np.float64) * (g / sample_rate)
    theta = theta_of_arc(speed * t, pitch)
    c, s = np.cos(theta), np.sin(theta)
    a = pitch / _TWO_PI
    px, py = a * theta * c, a * theta * s
    norm = (speed * g / sample_rate) / np.sqrt(1.0 + theta * theta)  # h v / |dP/dθ| * a
    vx, vy = norm * (c - theta * s), norm * (s + theta * c)
    basis = _hermite_basis(g)  # (g, 4)
    # nodes in fixed batches of _NODE_BATCH anchored at node 0: every product has
    # the same shape, so a sample is computed by the same arithmetic in any range
    kb0 = k0 // _NODE_BATCH * _NODE_BATCH
    kb1 = -(-k1 // _NODE_BATCH) * _NODE_BATCH  # exclusive end, >= k1
    lo = k0 - kb0
    out = []
    for p, v in ((px, vx), (py, vy)):
        coef = np.zeros((4, kb1 - kb0 + 1))
        coef[0, lo : lo + p.size] = p
        coef[1, lo : lo + v.size] = v
        coef[2, lo : lo + p.size - 1] = p[1:]
        coef[3, lo : lo + v.size - 1] = v[1:]
        batches = coef[:, :-1].reshape(4, -1, _NODE_BATCH).transpose(1, 0, 2)  # (nb, 4, batch)
        grid = np.matmul(basis, batches)  # (nb, g, batch)
        flat = grid.transpose(0, 2, 1).reshape(-1)
        out.append(flat[n0 - kb0 * g : n1 - kb0 * g])
    return out[0], out[1]

"""The Archimedean spiral scan: arc length, beam position, field duration, sampled positions.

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

Pass finding is in :mod:`acqsim.scan.passes`.
"""

from __future__ import annotations

import functools
import math
from typing import overload

import numpy as np
import numpy.typing as npt

__all__ = [
    "NODE_CHOICES",
    "NODE_GRID",
    "NODE_PATH_PITCHES",
    "NODE_SAMPLES",
    "FloatArray",
    "arc_length",
    "check_field",
    "check_positive",
    "check_rho",
    "distance",
    "field_duration",
    "field_duration_approx",
    "field_duration_relative_error",
    "hermite_basis",
    "node_samples",
    "position",
    "position_nodes",
    "sample_positions",
    "theta_max",
    "theta_of_arc",
]

FloatArray = npt.NDArray[np.float64]

_TWO_PI = 2.0 * math.pi
_FOUR_PI = 4.0 * math.pi
#: 4π − _FOUR_PI, the part of 4π beyond double precision.
_FOUR_PI_LO = 4.0 * 1.2246467991473532e-16
#: Dekker's splitting constant 2²⁷ + 1.
_SPLITTER = 134217729.0


# --------------------------------------------------------------------------- #
# validation helpers
# --------------------------------------------------------------------------- #
def check_positive(name: str, value: float) -> float:
    """``value`` as a float; :class:`ValueError` naming ``name`` unless positive and finite."""
    value = float(value)
    if not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def check_field(fou: float, pitch: float, speed: float) -> tuple[float, float, float]:
    """``(fou, pitch, speed)`` as floats, each checked by :func:`check_positive`."""
    return (
        check_positive("fou", fou),
        check_positive("pitch", pitch),
        check_positive("speed", speed),
    )


def _non_negative_array(name: str, values: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(values, dtype=np.float64)
    if np.any(arr < 0.0) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite and non-negative")
    return arr


# --------------------------------------------------------------------------- #
# arc length and its inverse
# --------------------------------------------------------------------------- #
def _scalar_or_array(values: FloatArray) -> float | FloatArray:
    """A float for a 0-d result (scalar input), else the array itself."""
    if values.ndim == 0:
        return float(values)
    return values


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
    pitch = check_positive("pitch", pitch)
    th = _non_negative_array("theta", theta)
    s = (pitch / _FOUR_PI) * _sigma(th)
    return _scalar_or_array(s)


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
    pitch = check_positive("pitch", pitch)
    s_arr = _non_negative_array("s", s)
    theta = _theta_of_arc_array(s_arr, pitch)
    return _scalar_or_array(theta)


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
    pitch = check_positive("pitch", pitch)
    speed = check_positive("speed", speed)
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
    pitch = check_positive("pitch", pitch)
    speed = check_positive("speed", speed)
    rho = check_rho(rho)
    t_arr = _non_negative_array("t", t)
    theta = _theta_of_arc_array(speed * t_arr, pitch)
    r = (pitch / _TWO_PI) * theta
    half = np.sin(0.5 * (theta - float(theta_r)))
    dist = np.sqrt((r - rho) ** 2 + 4.0 * r * rho * half * half)
    return _scalar_or_array(dist)


def check_rho(rho: float) -> float:
    """``rho`` as a float; :class:`ValueError` unless finite and non-negative."""
    rho = float(rho)
    if not (rho >= 0.0 and math.isfinite(rho)):
        raise ValueError(f"rho must be finite and non-negative, got {rho!r}")
    return rho


# --------------------------------------------------------------------------- #
# field duration
# --------------------------------------------------------------------------- #
def theta_max(fou: float, pitch: float) -> float:
    """The unwrapped angle where the spiral reaches the FOU: θ_U = 2πU/d (rad)."""
    return _TWO_PI * fou / pitch


def field_duration(fou: float, pitch: float, speed: float) -> float:
    """Exact time to scan the field, from the centre out to radius U.

    Exact arc length of the Archimedean spiral scan (eq. of Fig. 2 / Sec. 3 of
    the seed paper, scan length πρ²/d) up to ``θ_U = 2πU/d``, divided by v.

    Parameters
    ----------
    fou : float
        Half-angle U of the field of uncertainty (rad).
    pitch, speed : float
        Spiral pitch d (rad) and path speed v of the beam (rad/s).

    Returns
    -------
    float
        Field duration (s).
    """
    fou, pitch, speed = check_field(fou, pitch, speed)
    return arc_length(theta_max(fou, pitch), pitch) / speed


def field_duration_approx(fou: float, pitch: float, speed: float) -> float:
    """Field duration in the seed paper's approximation πU²/(v·d).

    Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the seed paper (scan
    length πρ²/d, the area of the field divided by the pitch).

    Parameters
    ----------
    fou, pitch, speed : float
        U (rad), d (rad) and v (rad/s), as for :func:`field_duration`.

    Returns
    -------
    float
        Approximate field duration (s).
    """
    fou, pitch, speed = check_field(fou, pitch, speed)
    return math.pi * fou * fou / (speed * pitch)


def field_duration_relative_error(fou: float, pitch: float, speed: float) -> float:
    """Signed relative error of πU²/(v·d) against the exact field duration.

    The approximation (Archimedean spiral scan, eq. of Fig. 2 / Sec. 3 of the
    seed paper, scan length πρ²/d) omits ``(1/2 + ln 2θ_U)/θ_U²`` of the exact
    length, so the result is negative, of magnitude ~``(d/2πU)²·ln(4πU/d)``.
    Takes the parameters of :func:`field_duration` (U and d in rad, v in
    rad/s) and returns ``(approx − exact)/exact`` (dimensionless).
    """
    exact = field_duration(fou, pitch, speed)
    return (field_duration_approx(fou, pitch, speed) - exact) / exact


# --------------------------------------------------------------------------- #
# detector-rate trajectory
# --------------------------------------------------------------------------- #
NODE_SAMPLES = 50
"""Detector samples per interpolation node of :func:`sample_positions` and
:func:`position_nodes` when no spacing is given (the engine passes
:func:`node_samples`)."""

#: Every node spacing :func:`node_samples` chooses divides this many samples, and the
#: compiled kernel's chunks are multiples of it (``tests/test_geometry.py``), so chunks
#: aligned to the field start add no node at their seams.
NODE_GRID = 800
#: Node spacings :func:`node_samples` chooses from, the widest first: divisors of
#: :data:`NODE_GRID`.
NODE_CHOICES = (800, 400, 200, 160, 100, 50, 25, 10, 5, 2, 1)
#: Largest path between nodes, in pitches: the Hermite error grows as the fourth power
#: of the path between nodes; at most d/160 it is within 1e-12 rad (measured 6.6e-13 at
#: worst, d = 60 urad at 23 urad/s, over the first ten turns, where the curvature is
#: largest; ``tests/test_geometry.py``), a millionth of the narrowest beam. (Until
#: 1/256, at most 50 samples: 1.1e-13 rad, a node every 50 samples at Table 1.)
NODE_PATH_PITCHES = 1.0 / 160.0


def node_samples(sample_rate: float, pitch: float, speed: float) -> int:
    """Detector samples per interpolation node for a scan: the largest of
    :data:`NODE_CHOICES` whose path between nodes, ``g v / f_s``, is at most
    :data:`NODE_PATH_PITCHES` of the pitch (1 when even one sample is farther).

    Table 1 (d = 30 urad, v = 10 urad/s, f_s = 10 kHz): 160. A fast scan of a fine
    pitch -- v / f_s a sizeable part of d -- gets exact nodes at every sample.
    """
    step = speed / sample_rate
    for g in NODE_CHOICES:
        if g * step <= NODE_PATH_PITCHES * pitch:
            return g
    return 1


_NODE_BATCH = 64


@functools.lru_cache(maxsize=8)
def _hermite_basis_cached(g: int) -> FloatArray:
    u = np.arange(g, dtype=np.float64) / g
    u2, u3 = u * u, u * u * u
    basis = np.ascontiguousarray(
        np.stack([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2], axis=1)
    )
    basis.setflags(write=False)
    return basis


def hermite_basis(node: int = NODE_SAMPLES) -> FloatArray:
    """Cubic Hermite basis at the ``node`` sample phases ``u = r / node`` of a node interval.

    Row ``r`` holds ``(h00, h10, h01, h11)(u)``: the weights of the position
    and scaled velocity at the interval's start node and at its end node, so
    that ``P(u) = h00 p_k + h10 v_k + h01 p_{k+1} + h11 v_{k+1}`` (read-only,
    shape ``(node, 4)``).
    """
    return _hermite_basis_cached(int(node))


def position_nodes(
    k0: int, k1: int, sample_rate: float, pitch: float, speed: float, node: int = NODE_SAMPLES
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Exact position and scaled velocity at interpolation nodes ``k0 .. k1`` (inclusive).

    Node ``k`` lies at sample ``k * node`` (time ``k node / f_s``); the velocity
    is scaled by the node spacing ``h = node / f_s`` (the Hermite convention of
    :func:`hermite_basis`). Elementwise in ``k``: a node's values do not depend
    on the range requested.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray)
        ``px, vx, py, vy`` (rad), ``k1 - k0 + 1`` values each.
    """
    g = int(node)
    t = np.arange(k0, k1 + 1, dtype=np.float64) * (g / sample_rate)
    theta = theta_of_arc(speed * t, pitch)
    c, s = np.cos(theta), np.sin(theta)
    a = pitch / _TWO_PI
    px, py = a * theta * c, a * theta * s
    norm = (speed * g / sample_rate) / np.sqrt(1.0 + theta * theta)  # h v / |dP/dθ| * a
    vx, vy = norm * (c - theta * s), norm * (s + theta * c)
    return px, vx, py, vy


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
    px, vx, py, vy = position_nodes(k0, k1, sample_rate, pitch, speed, g)
    basis = hermite_basis(g)  # (g, 4)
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

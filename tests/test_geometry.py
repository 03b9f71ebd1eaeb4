"""Tests of the scan geometry (acqsim.scan): spiral arc length, beam kinematics and pass finding.

The pass finder works on the unwrapped angle with a polar distance formula; the
brute-force reference here samples the beam in time, measures Cartesian
distances and refines its minima by root finding on (P − R)·dP/dθ.
"""

from __future__ import annotations

import itertools
import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from acqsim.scan import spiral
from acqsim.scan.passes import Pass, find_passes, intervals_within
from acqsim.scan.spiral import (
    arc_length,
    distance,
    field_duration,
    field_duration_approx,
    field_duration_relative_error,
    position,
    theta_of_arc,
)

# Table 1 of the seed paper: FOU half-angle, spiral pitch, scan speed.
U = 1.3e-3
PITCH = 30e-6
SPEED = 10e-6
TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------- #
# arc length and its inverse
# --------------------------------------------------------------------------- #
def test_arc_length_matches_quadrature() -> None:
    a = PITCH / TWO_PI
    for theta in (0.0, 1e-6, 0.3, 1.0, 7.5, 100.0, 2.0 * math.pi * U / PITCH):
        ref, _ = quad(lambda x: a * math.sqrt(1.0 + x * x), 0.0, theta, epsabs=0.0, epsrel=1e-13)
        assert arc_length(theta, PITCH) == pytest.approx(ref, rel=1e-12, abs=1e-30)


def test_arc_length_large_theta_is_scan_length() -> None:
    # Far from the centre s ≈ πr²/d, the paper's scan length for radius r.
    theta = 1e5
    r = PITCH * theta / TWO_PI
    assert arc_length(theta, PITCH) == pytest.approx(math.pi * r * r / PITCH, rel=1e-8)


def test_round_trip_over_table1_field() -> None:
    theta_u = TWO_PI * U / PITCH
    theta = np.linspace(0.0, theta_u, 1_000_000)
    back = theta_of_arc(arc_length(theta, PITCH), PITCH)
    assert np.max(np.abs(back - theta)) <= 1e-12

    s = np.linspace(0.0, arc_length(theta_u, PITCH), 1_000_000)
    s_back = arc_length(theta_of_arc(s, PITCH), PITCH)
    assert s_back[0] == 0.0
    assert np.max(np.abs(s_back[1:] / s[1:] - 1.0)) <= 1e-9


def test_theta_of_arc_against_mpmath_at_the_extreme_range() -> None:
    # U = 5 mrad, d = 5 µrad: θ up to ~6300, where 1e-12 rad is about one ulp.
    pitch = 5e-6
    theta_u = TWO_PI * 5e-3 / pitch
    s_max = arc_length(theta_u, pitch)
    rng = np.random.default_rng(12)
    s = np.concatenate([rng.uniform(0.0, s_max, 120), np.geomspace(1e-15, s_max, 80), [0.0, s_max]])
    theta = theta_of_arc(s, pitch)
    mpmath.mp.dps = 40
    scale = mpmath.mpf(pitch) / (4 * mpmath.pi)
    for s_i, th_i in zip(s.tolist(), theta.tolist(), strict=True):
        target = mpmath.mpf(s_i) / scale

        def sigma(x: mpmath.mpf, target: mpmath.mpf = target) -> mpmath.mpf:
            return x * mpmath.sqrt(1 + x * x) + mpmath.asinh(x) - target

        exact = mpmath.findroot(sigma, mpmath.mpf(th_i)) if s_i > 0 else mpmath.mpf(0)
        err = abs(float(exact - mpmath.mpf(th_i)))
        assert err <= 1e-12
        assert err <= 4e-16 * float(exact)


def test_scalar_and_array_forms_agree() -> None:
    theta = np.array([0.0, 0.5, 50.0])
    s = arc_length(theta, PITCH)
    assert isinstance(arc_length(0.5, PITCH), float)
    assert isinstance(theta_of_arc(float(s[1]), PITCH), float)
    assert arc_length(0.5, PITCH) == s[1]
    assert np.array_equal(theta_of_arc(s, PITCH)[1:2], [theta_of_arc(float(s[1]), PITCH)])


def test_invalid_arguments_raise() -> None:
    with pytest.raises(ValueError):
        arc_length(1.0, -PITCH)
    with pytest.raises(ValueError):
        theta_of_arc(-1e-9, PITCH)
    with pytest.raises(ValueError):
        position(-1.0, PITCH, SPEED)
    with pytest.raises(ValueError):
        find_passes(-1e-6, 0.0, PITCH, SPEED, U, 50e-6)
    with pytest.raises(ValueError):
        find_passes(1e-3, 0.0, PITCH, SPEED, U, 0.0)


# --------------------------------------------------------------------------- #
# kinematics and field duration
# --------------------------------------------------------------------------- #
def test_beam_speed_is_constant_along_the_field() -> None:
    """Fourth-order centred differences of P(t): |dP/dt| = v to 1e-9."""
    a = PITCH / TWO_PI
    t_end = field_duration(U, PITCH, SPEED)
    t = np.linspace(1e-2, t_end - 1e-2, 20_001)
    theta = theta_of_arc(SPEED * t, PITCH)
    # A step of 1e-3 rad of polar angle balances truncation and rounding.
    h = 1e-3 * a * np.sqrt(1.0 + theta * theta) / SPEED
    x_p1, y_p1 = position(t + h, PITCH, SPEED)
    x_m1, y_m1 = position(t - h, PITCH, SPEED)
    x_p2, y_p2 = position(t + 2 * h, PITCH, SPEED)
    x_m2, y_m2 = position(t - 2 * h, PITCH, SPEED)
    vx = (8.0 * (x_p1 - x_m1) - (x_p2 - x_m2)) / (12.0 * h)
    vy = (8.0 * (y_p1 - y_m1) - (y_p2 - y_m2)) / (12.0 * h)
    assert np.max(np.abs(np.hypot(vx, vy) / SPEED - 1.0)) <= 1e-9


def test_position_follows_the_spiral_convention() -> None:
    t = np.linspace(0.0, field_duration(U, PITCH, SPEED), 1001)
    x, y = position(t, PITCH, SPEED)
    theta = theta_of_arc(SPEED * t, PITCH)
    r = PITCH * theta / TWO_PI
    assert np.allclose(np.hypot(x, y), r, rtol=1e-14, atol=0.0)
    assert x[0] == 0.0 and y[0] == 0.0
    # Counter-clockwise from the +x axis: the beam starts along +x, then turns to +y.
    x1, y1 = position(np.array([1e-3, 0.2]), PITCH, SPEED)
    assert x1[0] > 0.0 and abs(y1[0]) < x1[0] * 1e-2 and y1[1] > 0.0
    # The field ends at r = U.
    assert r[-1] == pytest.approx(U, rel=1e-13)


def test_field_duration_approximation_table1() -> None:
    exact = field_duration(U, PITCH, SPEED)
    approx = field_duration_approx(U, PITCH, SPEED)
    rel = field_duration_relative_error(U, PITCH, SPEED)
    print(
        f"\nTable 1 field duration: exact {exact:.6f} s, πU²/(v d) {approx:.6f} s, "
        f"relative error {rel:.3e}"
    )
    assert abs(rel) < 1e-4
    assert rel == pytest.approx((approx - exact) / exact, rel=1e-12)
    # The approximation drops (1/2 + ln 2θ_U)/θ_U² of the exact length.
    theta_u = TWO_PI * U / PITCH
    assert -rel == pytest.approx((0.5 + math.log(2.0 * theta_u)) / theta_u**2, rel=1e-3)
    assert approx == pytest.approx(math.pi * U * U / (SPEED * PITCH), rel=1e-15)
    assert exact == pytest.approx(arc_length(theta_u, PITCH) / SPEED, rel=1e-15)


def test_distance_matches_cartesian() -> None:
    rho, theta_r = 0.9e-3, 4.0
    t = np.linspace(0.0, field_duration(U, PITCH, SPEED), 10_001)
    x, y = position(t, PITCH, SPEED)
    ref = np.hypot(x - rho * math.cos(theta_r), y - rho * math.sin(theta_r))
    assert np.max(np.abs(distance(t, rho, theta_r, PITCH, SPEED) - ref)) <= 1e-15
    assert isinstance(distance(3.0, rho, theta_r, PITCH, SPEED), float)


# --------------------------------------------------------------------------- #
# brute-force reference for the passes
# --------------------------------------------------------------------------- #
def _cartesian_distance(
    t: np.ndarray, rho: float, theta_r: float, pitch: float, speed: float
) -> np.ndarray:
    x, y = position(t, pitch, speed)
    return np.hypot(x - rho * math.cos(theta_r), y - rho * math.sin(theta_r))


def _approach_rate(t: float, rho: float, theta_r: float, pitch: float, speed: float) -> float:
    """(P − R)·dP/dθ at time t: negative while the beam approaches the receiver."""
    theta = theta_of_arc(speed * t, pitch)
    a = pitch / TWO_PI
    c, s = math.cos(theta), math.sin(theta)
    dx = a * theta * c - rho * math.cos(theta_r)
    dy = a * theta * s - rho * math.sin(theta_r)
    return dx * a * (c - theta * s) + dy * a * (s + theta * c)


def _sampled_windows(
    rho: float, theta_r: float, pitch: float, speed: float, fou: float, radius: float, dt: float
) -> list[tuple[float, float]]:
    """Time windows outside which the distance provably exceeds the radius.

    The distance is at least |r − ρ| (annulus) and, for ρ > radius, at least
    ρ·sin Δ where Δ is the polar angle between beam and receiver.
    """
    a = pitch / TWO_PI
    theta_u = TWO_PI * fou / pitch
    t_end = field_duration(fou, pitch, speed)
    lo, hi = max(0.0, (rho - radius) / a), min(theta_u, (rho + radius) / a)
    if lo > hi:
        return []
    if rho <= radius * (1.0 + 1e-9):
        spans = [(lo, hi)]
    else:
        alpha = math.asin(radius / rho)
        k0 = math.floor((lo - theta_r - alpha) / TWO_PI)
        k1 = math.ceil((hi - theta_r + alpha) / TWO_PI)
        spans = []
        for k in range(k0, k1 + 1):
            centre = theta_r + TWO_PI * k
            s0, s1 = max(lo, centre - alpha), min(hi, centre + alpha)
            if s0 <= s1:
                spans.append((s0, s1))
    windows: list[tuple[float, float]] = []
    for s0, s1 in spans:
        t0 = max(0.0, arc_length(s0, pitch) / speed - 3 * dt)
        t1 = min(t_end, arc_length(s1, pitch) / speed + 3 * dt)
        if windows and t0 <= windows[-1][1]:
            windows[-1] = (windows[-1][0], max(windows[-1][1], t1))
        else:
            windows.append((t0, t1))
    return windows


def _brute_force(
    rho: float, theta_r: float, pitch: float, speed: float, fou: float, radius: float, dt: float
) -> tuple[list[tuple[float, float]], list[tuple[np.ndarray, np.ndarray]]]:
    """Refined (t, distance) minima within the radius, and the sampled (t, distance)."""
    t_end = field_duration(fou, pitch, speed)
    minima: list[tuple[float, float]] = []
    samples: list[tuple[np.ndarray, np.ndarray]] = []

    def rate(t: float) -> float:
        return _approach_rate(t, rho, theta_r, pitch, speed)

    for w0, w1 in _sampled_windows(rho, theta_r, pitch, speed, fou, radius, dt):
        # Steps of dt in time, refined to 2π/4096 in polar angle near the centre.
        th0, th1 = theta_of_arc(speed * w0, pitch), theta_of_arc(speed * w1, pitch)
        m = math.ceil((th1 - th0) / TWO_PI * 4096) + 2
        th_grid = np.linspace(th0, th1, m)
        if w0 == 0.0:  # and geometrically from the very centre
            th_grid = np.concatenate([th_grid, np.geomspace(1e-10, 0.1, 400)])
        t_theta = arc_length(th_grid, pitch) / speed
        t = np.unique(np.concatenate([np.arange(w0, w1, dt), np.clip(t_theta, w0, w1), [w1]]))
        d = _cartesian_distance(t, rho, theta_r, pitch, speed)
        samples.append((t, d))
        n = len(t)
        if n < 2:
            continue
        found: list[float] = []
        interior = np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] < d[2:])) + 1
        for i in interior.tolist():
            lo, hi = float(t[i - 1]), float(t[i + 1])
            if rate(lo) < 0.0 < rate(hi):
                found.append(brentq(rate, lo, hi, xtol=1e-12, rtol=4 * np.finfo(float).eps))
            else:  # pragma: no cover - only for a sampled minimum without a sign change
                found.append(float(t[i]))
        if w0 == 0.0 and d[0] < d[1]:  # receding at the start
            if rate(0.0) >= 0.0:
                found.append(0.0)
            elif rate(float(t[1])) > 0.0:
                found.append(brentq(rate, 0.0, float(t[1])))
        if w1 == t_end and d[-1] <= d[-2]:  # approaching at the end
            if rate(t_end) <= 0.0:
                found.append(t_end)
            elif rate(float(t[-2])) < 0.0:
                found.append(brentq(rate, float(t[-2]), t_end))
        for tm in sorted(set(found)):
            dm = float(_cartesian_distance(np.array([tm]), rho, theta_r, pitch, speed)[0])
            if dm <= radius:
                minima.append((tm, dm))
    return sorted(minima), samples


def _inside(t: np.ndarray, intervals: list[tuple[float, float]]) -> np.ndarray:
    if not intervals:
        return np.zeros(t.shape, dtype=bool)
    starts = np.array([s for s, _ in intervals])
    ends = np.array([e for _, e in intervals])
    j = np.searchsorted(starts, t, side="right") - 1
    return (j >= 0) & (t <= ends[np.maximum(j, 0)])


def _check_against_brute_force(
    rho: float, theta_r: float, pitch: float, radius: float, fou: float = U, dt: float = 0.01
) -> list[Pass]:
    speed = SPEED
    t_end = field_duration(fou, pitch, speed)
    passes = find_passes(rho, theta_r, pitch, speed, fou, radius)
    intervals = intervals_within(rho, theta_r, pitch, speed, fou, radius)
    minima, samples = _brute_force(rho, theta_r, pitch, speed, fou, radius, dt)

    # Passes: same count, closest approach in time and distance. A pass that only
    # grazes the radius (to rounding) may be counted by one side and not the other.
    def clear_of_radius(dist: float) -> bool:
        return abs(dist - radius) > 1e-13

    kept = [p for p in passes if clear_of_radius(p.cross_track)]
    minima = [(tm, dm) for tm, dm in minima if clear_of_radius(dm)]
    assert len(kept) == len(minima), (passes, minima)
    for p, (tm, dm) in zip(kept, minima, strict=True):
        assert abs(p.t_closest - tm) <= 1e-6
        assert abs(p.cross_track - dm) <= 1e-12
        assert p.cross_track <= radius
        assert 0.0 <= p.t_enter <= p.t_closest <= p.t_exit <= t_end
        assert p.revolution >= 0
    for p, q in itertools.pairwise(passes):
        assert p.t_exit <= q.t_enter
        assert p.revolution <= q.revolution

    # Windows: their union is `intervals`, and it agrees with the samples.
    union: list[tuple[float, float]] = []
    for p in passes:
        if union and p.t_enter <= union[-1][1]:
            union[-1] = (union[-1][0], p.t_exit)
        else:
            union.append((p.t_enter, p.t_exit))
    assert union == intervals
    for t, d in samples:
        mine = _inside(t, intervals)
        clear = np.abs(d - radius) > 1e-13
        assert np.array_equal(mine[clear], (d <= radius)[clear])
    windows = _sampled_windows(rho, theta_r, pitch, speed, fou, radius, dt)
    for s, e in intervals:
        assert any(w0 <= s and e <= w1 for w0, w1 in windows)
        ends = np.array([x for x in (s, e) if 0.0 < x < t_end])
        if ends.size:
            d_ends = _cartesian_distance(ends, rho, theta_r, pitch, speed)
            assert np.max(np.abs(d_ends - radius)) <= 1e-12
    return passes


@settings(max_examples=60, deadline=None)
@given(
    # Half the receivers anywhere up to 1.5 U, half near the centre.
    rho=st.one_of(st.floats(0.0, 1.5 * U), st.floats(0.0, 250e-6)),
    theta_r=st.floats(0.0, TWO_PI, exclude_max=True),
    radius=st.floats(20e-6, 150e-6),
    pitch=st.floats(10e-6, 80e-6),
)
def test_passes_agree_with_brute_force(
    rho: float, theta_r: float, radius: float, pitch: float
) -> None:
    _check_against_brute_force(rho, theta_r, pitch, radius)


@pytest.mark.parametrize(
    ("rho", "theta_r", "pitch", "radius"),
    [
        (1.0e-3, 1.0, PITCH, 100e-6),  # typical Table-1 receiver
        (50e-6, 3.0, PITCH, 100e-6),  # near the centre: windows meet at maxima
        (12e-6, 5.5, PITCH, 30e-6),  # within a pitch of the centre
        (1.35e-3, 2.0, PITCH, 130e-6),  # between U and U + radius: partial passes
        (0.3e-3, 0.0, PITCH, 40e-6),
        (4.2803e-6, 1.2463, 78.298e-6, 4.1522e-6),  # radius ~ ρ < d/π: not one pass per arm
    ],
)
def test_selected_receivers_agree_with_brute_force(
    rho: float, theta_r: float, pitch: float, radius: float
) -> None:
    passes = _check_against_brute_force(rho, theta_r, pitch, radius)
    assert passes


@pytest.mark.parametrize(
    ("rho", "theta_r", "radius"), [(4.0e-3, 0.7, 40e-6), (4.99e-3, 5.9, 60e-6), (30e-6, 1.0, 20e-6)]
)
def test_large_field_agrees_with_brute_force(rho: float, theta_r: float, radius: float) -> None:
    # U = 5 mrad, d = 5 µrad: a thousand revolutions, θ up to ~6300.
    passes = _check_against_brute_force(rho, theta_r, 5e-6, radius, fou=5e-3)
    # About one pass per arm with |r − ρ| ≤ radius.
    assert len(passes) == pytest.approx((min(rho + radius, 5e-3) - (rho - radius)) / 5e-6, abs=2)


def test_far_field_cross_track_and_arm_index() -> None:
    rho, theta_r, radius = 1.0e-3, 1.0, 100e-6
    passes = find_passes(rho, theta_r, PITCH, SPEED, U, radius)
    for p in passes:
        nominal = abs(rho - PITCH * (theta_r / TWO_PI + p.revolution))
        assert p.cross_track == pytest.approx(nominal, abs=0.05 * PITCH)
        assert abs(p.theta_closest - (theta_r + TWO_PI * p.revolution)) < 0.1
    # Consecutive arms, about radius/d on each side of the receiver.
    ks = [p.revolution for p in passes]
    assert ks == list(range(ks[0], ks[0] + len(ks)))
    assert len(ks) == pytest.approx(2 * radius / PITCH, abs=1.5)


# --------------------------------------------------------------------------- #
# edge cases
# --------------------------------------------------------------------------- #
def test_receiver_at_the_centre() -> None:
    radius = 40e-6
    passes = find_passes(0.0, 0.0, PITCH, SPEED, U, radius)
    assert len(passes) == 1
    (p,) = passes
    assert p.revolution == 0
    assert p.t_closest == 0.0 and p.t_enter == 0.0 and p.cross_track == 0.0
    theta_exit = radius / (PITCH / TWO_PI)
    assert p.t_exit == pytest.approx(arc_length(theta_exit, PITCH) / SPEED, rel=1e-12)
    assert intervals_within(0.0, 1.234, PITCH, SPEED, U, radius) == [(0.0, p.t_exit)]


def test_receiver_beyond_the_field() -> None:
    radius = 50e-6
    rho = U + radius * (1.0 + 1e-9)
    for theta_r in (0.0, 1.0, 4.0):
        assert find_passes(rho, theta_r, PITCH, SPEED, U, radius) == []
        assert intervals_within(rho, theta_r, PITCH, SPEED, U, radius) == []
    assert find_passes(5 * U, 0.0, PITCH, SPEED, U, radius) == []


def test_receiver_just_inside_reach_of_the_last_arm() -> None:
    radius = 50e-6
    t_end = field_duration(U, PITCH, SPEED)
    theta_u = TWO_PI * U / PITCH
    # The field ends at polar angle θ_U; put the receiver just outside on that ray.
    theta_r = math.fmod(theta_u, TWO_PI)
    passes = find_passes(U + 0.5 * radius, theta_r, PITCH, SPEED, U, radius)
    assert passes and passes[-1].t_exit == t_end
    assert passes[-1].t_closest == t_end  # cut by the end of the field
    assert passes[-1].cross_track == pytest.approx(0.5 * radius, rel=1e-6)
    # Slightly further round, the arm's closest approach is beyond the field end.
    late = find_passes(U + 0.5 * radius, theta_r + 0.02, PITCH, SPEED, U, radius)
    assert late[-1].t_closest == t_end and late[-1].t_exit == t_end
    assert late[-1].cross_track > 0.5 * radius


@pytest.mark.parametrize("k", [0, 3, 20, 42])
def test_receiver_exactly_on_an_arm(k: int) -> None:
    theta_r = 2.5
    theta_arm = theta_r + TWO_PI * k
    rho = PITCH * theta_arm / TWO_PI
    passes = find_passes(rho, theta_r, PITCH, SPEED, U, 45e-6)
    # (For k = 0 the start of the field, at ρ from the receiver, is a pass of its own.)
    p = min(passes, key=lambda q: q.cross_track)
    assert p.revolution == k
    assert p.cross_track <= 1e-15
    assert p.theta_closest == pytest.approx(theta_arm, abs=1e-9)
    assert p.t_closest == pytest.approx(arc_length(theta_arm, PITCH) / SPEED, abs=1e-6)
    # The neighbouring arms pass at one pitch; those at two pitches are beyond 45 µrad.
    others = [q for q in passes if q is not p and q.theta_closest > 0.0]
    assert others and all(q.cross_track > 0.9 * PITCH for q in others)


def test_angle_is_reduced_modulo_two_pi() -> None:
    a = find_passes(0.8e-3, 0.5, PITCH, SPEED, U, 70e-6)
    b = find_passes(0.8e-3, 0.5 + TWO_PI, PITCH, SPEED, U, 70e-6)
    assert len(a) == len(b) > 0
    assert [p.revolution for p in a] == [p.revolution for p in b]
    assert [p.t_closest for p in a] == pytest.approx([p.t_closest for p in b], rel=1e-12)
    assert [p.cross_track for p in a] == pytest.approx([p.cross_track for p in b], rel=1e-9)


# ---------------------------------------------------------------- sample_positions ---


@pytest.mark.parametrize("n0", [0, 3, 1_000, 17_000_000, 176_990_000])
def test_sample_positions_match_exact(n0: int) -> None:
    """Hermite interpolation between exact nodes equals position() to 1e-14 rad (Table 1)."""
    fs, d, v = 1e4, 30e-6, 10e-6
    n1 = n0 + 20_000
    x, y = spiral.sample_positions(n0, n1, fs, d, v)
    ex, ey = spiral.position(np.arange(n0, n1) / fs, d, v)
    assert np.max(np.abs(x - ex)) < 1e-14
    assert np.max(np.abs(y - ey)) < 1e-14


def test_sample_positions_bitwise_slices() -> None:
    """A sample's value does not depend on the range it is requested in."""
    fs, d, v = 1e4, 30e-6, 10e-6
    fx, fy = spiral.sample_positions(0, 300_000, fs, d, v)
    rng = np.random.default_rng(7)
    for _ in range(40):
        a, b = sorted(rng.integers(0, 300_000, size=2))
        x, y = spiral.sample_positions(int(a), int(b), fs, d, v)
        assert np.array_equal(x, fx[a:b]) and np.array_equal(y, fy[a:b])


@pytest.mark.parametrize("pitch", [8e-6, 30e-6, 60e-6])
@pytest.mark.parametrize("speed", [3e-6, 10e-6, 23e-6, 47e-6, 400e-6, 8000e-6])
def test_node_spacing_keeps_positions_within_1e_12_rad(pitch: float, speed: float) -> None:
    """sample_positions at the engine's node spacing (spiral.node_samples) against the exact
    positions over the first ten turns (largest curvature): within 1e-12 rad."""
    fs = 10_000.0
    g = spiral.node_samples(fs, pitch, speed)
    assert g in spiral.NODE_CHOICES and spiral.NODE_GRID % g == 0
    n = int(min(2e6, spiral.field_duration(10 * pitch, pitch, speed) * fs))
    x, y = spiral.sample_positions(0, n, fs, pitch, speed, g)
    xe, ye = spiral.position(np.arange(n) / fs, pitch, speed)
    assert float(np.max(np.hypot(x - xe, y - ye))) <= 1e-12


def test_node_spacing_of_table_1_and_the_kernels_chunks() -> None:
    from acqsim.engine import kernel

    assert spiral.node_samples(10_000.0, 30e-6, 10e-6) == 160  # d / 187.5 between nodes
    assert all(spiral.NODE_GRID % g == 0 for g in spiral.NODE_CHOICES)
    assert kernel.CHUNK % spiral.NODE_GRID == 0 and kernel.CHUNK_NEAR % spiral.NODE_GRID == 0
    assert spiral.node_samples(2_000.0, 8e-6, 8000e-6) == 1  # 4 urad a sample: every sample a node

"""Control variates: the sharp-threshold companion of a trial and its controls' exact means.

:class:`CompanionModel` regenerates a run's pointing and field-of-view draws
(:func:`acqsim.physics.pointing.pointing_draw`, :func:`acqsim.streams.fov_draw`) and
defines the companion acquisition of :mod:`acqsim.analysis.cv`;
its means E[J] and E[X] are computed by adaptive quadrature over the pointing
law. :func:`companion_controls` gives the per-trial controls (J, X).

Under any other Gaussian pointing law, ``N(b, diag(s_x^2, s_y^2))`` (``pointing.
initial_error_std_x_mrad``/``_y_mrad``, ``bias_x_mrad``/``_y_mrad``), the spiral keeps its
nearest-arm rule and the per-trial draws are the engine's for that law; the means of the
rule are integrals over the law by scrambled Sobol' points
(:func:`acqsim.analysis.cv.pattern_means.rule_moments`), with the measured error the
patterns' means carry. The isotropic law keeps the closed forms, bit for bit.

Every other scan pattern (``scan.pattern``) has the companion of its scan-path
protocol: a link succeeds in a field when the line of sight is in the field of view
and ``path.passes(x, y, tau d)`` is not empty (for a receiver drifting at a constant
rate, :func:`acqsim.scan.relative.moving_windows`), at the first pass's entry time;
its means are integrals over the pointing law (any Gaussian law) of that outcome
(:mod:`acqsim.analysis.cv.pattern_means`, randomised quasi-Monte Carlo with a
measured error). A receiver drifting on the Archimedean spiral is taken the same way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from acqsim.analysis.cv.draws import fov_draws, pointing_draws
from acqsim.analysis.cv.entries import chords_of
from acqsim.analysis.cv.pattern_means import Law, PatternMoments, pattern_moments, rule_moments
from acqsim.physics.motion import LinearDrift
from acqsim.physics.pointing import pointing_draw
from acqsim.scan.relative import moving_windows
from acqsim.scan.spiral import arc_length, field_duration
from acqsim.scenario.model import Scenario, scan_path

__all__ = [
    "CompanionModel",
    "Companions",
    "companion_controls",
]

_TWO_PI = 2.0 * math.pi
_QUAD: dict[str, Any] = {"epsabs": 0.0, "epsrel": 1e-12, "limit": 400}


@dataclass(frozen=True)
class CompanionModel:
    """What the companion needs of a run (SI): the pointing law, the scan, the costs.

    Build it with :meth:`from_scenario`; :attr:`available` says whether the
    companion is defined (pointing redrawn every field, U >= d). ``law`` is the
    pointing law (s_x, s_y, b_x, b_y) (rad) the engine draws from (None: isotropic
    Rayleigh of scale ``kappa``).
    """

    mode: str
    seed: int
    kappa: float
    fou: float
    pitch: float
    speed: float
    p_v: float
    coverage: float
    redraw: bool
    field_duration_s: float
    transmit_power_W: float
    reset_energy_J: float
    reset_duration_s: float
    isotropic: bool = True
    pattern: str = "archimedean"
    drift: tuple[float, float] = (0.0, 0.0)
    drift_random: bool = False
    geometry: tuple[Any, ...] = ()
    path: Any = field(default=None, compare=False, repr=False)
    path_error: str | None = None
    law: Law | None = None
    limited: bool = False  # a time limit (mission.time_limit_s, an orbit's window)

    @property
    def continuable(self) -> bool:
        """Whether a mismatch's wait may be replaced by its exact mean
        (:func:`acqsim.analysis.cv.estimator.continued_law`): only without a time
        limit, where the simulation may run every field the companion's
        continuation needs (a limit cuts the simulation's wait, not the companion's)."""
        return not self.limited

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, seed: int, transmit_power_W: float, mode: str | None = None
    ) -> CompanionModel:
        """The companion of ``scenario`` run with master ``seed`` at the logged power."""
        wx, wy, wstd = scenario.drift
        if scenario.pattern != "archimedean" or wx != 0.0 or wy != 0.0 or wstd != 0.0:
            return cls._of_path(scenario, seed, transmit_power_W, mode)
        return cls(
            mode=scenario.mode if mode is None else mode,
            seed=int(seed),
            kappa=scenario.kappa,
            fou=scenario.fou,
            pitch=scenario.pitch,
            speed=scenario.speed,
            p_v=scenario.field_detection_probability,
            coverage=scenario.coverage,
            redraw=scenario.redraw_each_field,
            field_duration_s=field_duration(scenario.fou, scenario.pitch, scenario.speed),
            transmit_power_W=float(transmit_power_W),
            reset_energy_J=scenario.reset_energy_J,
            reset_duration_s=scenario.reset_duration_s,
            limited=scenario.time_limit_s is not None or "orbit" in scenario.values,
            isotropic=scenario.pointing_law.rayleigh,
            law=scenario.pointing_error,
        )

    @classmethod
    def _of_path(
        cls, scenario: Scenario, seed: int, transmit_power_W: float, mode: str | None
    ) -> CompanionModel:
        """The companion of a pattern's scan path (or of a drifting receiver)."""
        wx, wy, wstd = scenario.drift
        sc = scenario.values["scan"]
        geometry = (
            scenario.pattern,
            scenario.pitch,
            scenario.fou,
            scenario.speed,
            scenario.coverage,
            scenario.fou_y,
            sc.get("dwell_s"),
            str(sc.get("lattice", "hexagonal")),
            sc.get("lissajous_phase_deg", 90.0),
        )
        path, error = None, None
        try:
            path = scan_path(scenario)
        except ValueError as exc:
            error = str(exc)
        return cls(
            mode=scenario.mode if mode is None else mode,
            seed=int(seed),
            kappa=scenario.kappa,
            fou=scenario.fou,
            pitch=scenario.pitch,
            speed=scenario.speed,
            p_v=scenario.field_detection_probability,
            coverage=scenario.coverage,
            redraw=scenario.redraw_each_field,
            field_duration_s=float(path.duration) if path is not None else math.nan,
            transmit_power_W=float(transmit_power_W),
            reset_energy_J=scenario.reset_energy_J,
            reset_duration_s=scenario.reset_duration_s,
            limited=scenario.time_limit_s is not None or "orbit" in scenario.values,
            isotropic=scenario.pointing_law.rayleigh,
            pattern=scenario.pattern,
            drift=(wx, wy),
            drift_random=wstd != 0.0,
            geometry=geometry,
            path=path,
            path_error=error,
            law=scenario.pointing_error,
        )

    # -- definition
    @property
    def on_path(self) -> bool:
        """Whether the companion is the scan-path protocol's (not the spiral's closed forms)."""
        return self.path is not None or self.path_error is not None

    @property
    def sampled(self) -> bool:
        """Whether the means are sampled over the law (a scan path, or the spiral under a
        law that is not isotropic Rayleigh) rather than the spiral's closed forms."""
        return self.on_path or not self.isotropic

    @property
    def pointing(self) -> Law:
        """The pointing law (s_x, s_y, b_x, b_y) (rad) of the engine's draws."""
        return (self.kappa, self.kappa, 0.0, 0.0) if self.law is None else self.law

    def draw(self, trial: int, fld: int, link: int) -> tuple[float, float]:
        """(rho, theta) of ``link`` in field ``fld`` of ``trial``: the engine's pointing draw."""
        return pointing_draw(self.seed, trial, fld, link, *self.pointing)

    @property
    def rule(self) -> str:
        """The companion's success rule, in words."""
        if self.on_path:
            moving = " of the drifting receiver" if self.drift != (0.0, 0.0) else ""
            return f"in FOV and the {self.pattern} path passes within tau d{moving}"
        return "in FOV and radial offset to the nearest arm <= tau d"

    @property
    def links(self) -> tuple[int, ...]:
        return (1,) if self.mode == "scan-stare" else (1, 2)

    @property
    def terminals(self) -> int:
        """Scanning terminals m (1 scan-stare, 2 dual-scan)."""
        return len(self.links)

    @property
    def rho_max(self) -> float:
        """Receivers farther than U + tau d are never found by the companion (rad)."""
        return self.fou + self.coverage * self.pitch

    @property
    def unavailable_reason(self) -> str | None:
        if self.on_path:
            return self._path_reason()
        if not self.redraw:
            return "the pointing error is not redrawn every field"
        if self.fou < self.pitch:
            return "the FOU is smaller than one spiral pitch"
        return None

    def _path_reason(self) -> str | None:
        if self.path_error is not None:
            return f"the scan path is not defined ({self.path_error})"
        if not self.redraw:
            return "the pointing error is not redrawn every field"
        if self.drift_random:
            return "the receiver's drift is drawn per trial (motion.drift_std_urad_per_s)"
        return None

    @property
    def available(self) -> bool:
        return self.unavailable_reason is None

    # -- the scan-path companion
    @property
    def radius(self) -> float:
        """The sharp threshold's radius tau d (rad)."""
        return self.coverage * self.pitch

    @cached_property
    def _reach(self) -> tuple[float, float, float, float]:
        """A box outside which no direction is passed within tau d (rad)."""
        x0, x1, y0, y1 = chords_of(self.path, self.radius, self.drift).bbox()
        r = self.radius
        return x0 - r, x1 + r, y0 - r, y1 + r

    def path_link(self, rho: float, theta: float, in_fov: bool) -> tuple[bool, float]:
        """(success, entry time of the first pass in s) of one link on the scan path."""
        if not in_fov:
            return False, math.nan
        x, y = rho * math.cos(theta), rho * math.sin(theta)
        x0, x1, y0, y1 = self._reach
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return False, math.nan
        if self.drift == (0.0, 0.0):
            passes = self.path.passes(x, y, self.radius)
        else:
            track = LinearDrift(x, y, self.drift[0], self.drift[1])
            passes = moving_windows(self.path, track, self.radius)
        if not passes:
            return False, math.nan
        return True, float(passes[0].t_enter)

    @cached_property
    def moments(self) -> PatternMoments:
        """The first-entry sample over the pointing law (:mod:`acqsim.analysis.cv.pattern_means`):
        the pattern's passes, or the spiral's nearest-arm rule under a law that is not
        isotropic."""
        if self.on_path:
            return pattern_moments(
                self.geometry, self.path, self.radius, self.kappa, self.drift, law=self.law
            )
        key = ("archimedean", self.pitch, self.fou, self.speed, self.coverage)
        return rule_moments(key, self._rule_outcome, self.pointing, self.field_duration_s)

    def _rule_outcome(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """The spiral's nearest-arm rule for directions (x, y) in the field of view."""
        rho = np.hypot(x, y)
        theta = np.mod(np.arctan2(y, x), _TWO_PI)
        return self.link_success(rho, theta, np.ones(rho.shape, dtype=bool))

    @cached_property
    def _summary(self) -> dict[str, Any]:
        return self.moments.summary(self.p_v, self.terminals)

    @property
    def means_accuracy(self) -> dict[str, Any]:
        """Relative standard errors of the computed means (0: closed forms, spiral)."""
        if not self.sampled:
            return {"method": "closed form and adaptive quadrature", "rel_se": 0.0}
        s = self._summary
        e = self.mean_companion_energy_J
        cyc = self.field_cycle("energy_J")
        se_e = math.hypot(
            cyc * s["rel_se"]["mean_failed_fields"] * s["mean_failed_fields"],
            self.terminals
            * self.transmit_power_W
            * s["rel_se"]["mean_scan_time_s"]
            * s["mean_scan_time_s"],
        )
        return {
            "method": "scrambled Sobol' points over the pointing law, SE from scramblings",
            "points": s["points"],
            "scramblings": s["scramblings"],
            "rel_se": dict(s["rel_se"], mean_energy_J=se_e / e if e > 0 else 0.0),
        }

    @property
    def _a(self) -> float:
        return self.pitch / _TWO_PI

    @property
    def theta_fou(self) -> float:
        return _TWO_PI * self.fou / self.pitch

    def _window(self, rho: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Radii [lo, hi] of a theta* that succeeds, for receivers at ``rho`` (rad).

        a theta* is uniform on [aL, aL + d); the rule keeps |a theta* - rho| <= tau d.
        """
        d = self.pitch
        tau = self.coverage
        al = np.clip(rho - 0.5 * d, 0.0, self.fou - d)
        centre = rho <= tau * d  # within tau d of the scan's start: always found
        lo = np.where(centre, al, np.maximum(al, rho - tau * d))
        hi = np.where(centre, al + d, np.minimum(al + d, rho + tau * d))
        return lo, hi

    def nearest_arm(self, rho: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """theta*: the unwrapped angle where the beam crosses the receiver's direction
        on the arm nearest to it (inside [0, theta_U]), for receivers at (rho, theta)."""
        r = np.asarray(rho, dtype=float)
        t = np.mod(np.asarray(theta, dtype=float), _TWO_PI)
        lower = np.clip(r - 0.5 * self.pitch, 0.0, self.fou - self.pitch) / self._a
        out: NDArray[np.float64] = t + _TWO_PI * np.ceil((lower - t) / _TWO_PI)
        return out

    def link_success(
        self, rho: ArrayLike, theta: ArrayLike, in_fov: ArrayLike
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """(success, scan time s(theta*)/v in s) of links with these draws."""
        r = np.asarray(rho, dtype=float)
        arm = self.nearest_arm(r, theta)
        near = self.coverage * self.pitch
        ok = np.asarray(in_fov, dtype=bool) & ((np.abs(self._a * arm - r) <= near) | (r <= near))
        t = np.asarray(arc_length(np.maximum(arm, 0.0), self.pitch), dtype=float) / self.speed
        return ok, t

    # -- exact means
    def _density(self, rho: float) -> float:
        k2 = self.kappa * self.kappa
        return rho / k2 * math.exp(-0.5 * rho * rho / k2)

    def _breaks(self, extra: Sequence[float] = ()) -> list[float]:
        d, u, tau = self.pitch, self.fou, self.coverage
        pts = [0.5 * d, u - 0.5 * d, u, *extra]
        pts += [tau * d, d - tau * d, u - d + tau * d, u - tau * d]
        top = self.rho_max
        return sorted({p for p in pts if 0.0 < p < top})

    def _quad(self, f: Any, a: float, b: float, points: Sequence[float]) -> float:
        # scipy.integrate (and the scipy.optimize it imports, about a second) is loaded by
        # the scan-stare means, after a run's trials, not by a run's start
        from scipy import integrate

        inner = [p for p in points if a < p < b]
        value, _ = integrate.quad(f, a, b, points=inner or None, **_QUAD)
        return float(value)

    def _s_antiderivative(self, theta: float) -> float:
        """A primitive of s(theta) = d/(4 pi) [theta sqrt(1+theta^2) + asinh theta] in theta."""
        q = math.sqrt(1.0 + theta * theta)
        return self.pitch / (4.0 * math.pi) * (q**3 / 3.0 + theta * math.asinh(theta) - q)

    def _mass(self, rho: float) -> float:
        lo, hi = self._window(np.array([rho]))
        return max(0.0, float(hi[0] - lo[0])) / self.pitch

    @cached_property
    def p_link(self) -> float:
        """P(a link succeeds in a field): P_V P(cross-track rule) (exact)."""
        if self.sampled:
            return self.p_v * float(self.moments.found().mean())
        x = np.array([0.0, *self._breaks(), self.rho_max])

        def mass(y: NDArray[np.float64]) -> NDArray[np.float64]:
            lo, hi = self._window(y)
            out: NDArray[np.float64] = np.clip(hi - lo, 0.0, None) / self.pitch
            return out

        return self.p_v * self._piecewise_linear_integral(x, mass)

    def p_link_quad(self) -> float:
        """:attr:`p_link` by adaptive quadrature (an independent check; isotropic law)."""
        f = lambda r: self._density(r) * self._mass(r)  # noqa: E731
        return self.p_v * self._quad(f, 0.0, self.rho_max, self._breaks())

    @property
    def p_field(self) -> float:
        """P(the companion succeeds in a field): P_S, or 1 - (1 - P_S)^2 in dual-scan."""
        if self.sampled:
            return float(self._summary["p_field"])
        p = self.p_link
        return p if self.terminals == 1 else p * (2.0 - p)

    @property
    def mean_failed_fields(self) -> float:
        """E[J] = (1 - p) / p, J geometric (fields before the companion's success)."""
        p = self.p_field
        return (1.0 - p) / p

    def _partial_time(self, rho: float) -> float:
        """E[s(theta*)/v; success of the rule | rho] (s), P_V not included."""
        lo, hi = self._window(np.array([rho]))
        lo_, hi_ = float(lo[0]), float(hi[0])
        if hi_ <= lo_:
            return 0.0
        a = self._a
        # theta* uniform on a window of length 2 pi: density 1/(2 pi) in theta
        diff = self._s_antiderivative(hi_ / a) - self._s_antiderivative(lo_ / a)
        return diff / _TWO_PI / self.speed

    def _pass_mass(
        self, rho: NDArray[np.float64], r: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """P(success of the rule, a theta* <= r | rho), piecewise linear in rho."""
        lo, hi = self._window(rho)
        out: NDArray[np.float64] = np.clip(np.minimum(r, hi) - lo, 0.0, None) / self.pitch
        return out

    def sub_cdf(self, r: ArrayLike) -> NDArray[np.float64]:
        """G(r) = P(a link succeeds with pass radius a theta* <= r), P_V included
        (the isotropic Rayleigh law of eq. 8).

        The mass is piecewise linear in rho between the breakpoints of the
        window and of r (r +- d/2, r +- tau d), so the integral against the
        Rayleigh density is exact on every piece:
        int rho p = [-rho e] + kappa sqrt(pi/2) [erf(rho / (sqrt2 kappa))].
        Vectorised over ``r`` (rad).
        """
        rr = np.atleast_1d(np.asarray(r, dtype=float))[:, None]
        d, tau = self.pitch, self.coverage
        static = np.array([0.0, *self._breaks()])
        dyn = rr + np.array([-0.5 * d, 0.5 * d, -tau * d, tau * d])
        # receivers beyond r + max(d/2, tau d) pass at radii > r
        top = np.minimum(self.rho_max, rr + max(1.0, tau) * d)
        nodes = np.concatenate([np.broadcast_to(static, (rr.shape[0], static.size)), dyn, top], 1)
        nodes = np.sort(np.clip(nodes, 0.0, top), axis=1)
        g = self.p_v * self._piecewise_linear_rows(nodes, lambda y: self._pass_mass(y, rr))
        out: NDArray[np.float64] = np.where(
            rr[:, 0] <= 0.0, 0.0, np.where(rr[:, 0] >= self.fou, self.p_link, g)
        )
        return out

    def _piecewise_linear_rows(self, x: NDArray[np.float64], mass: Any) -> NDArray[np.float64]:
        """Row-wise :meth:`_piecewise_linear_integral` over sorted nodes ``x`` (R, K)."""
        k = self.kappa
        dx = np.diff(x, axis=1)
        x1, x2 = x[:, :-1] + dx / 3.0, x[:, :-1] + 2.0 * dx / 3.0
        m1, m2 = mass(x1), mass(x2)
        slope = (m2 - m1) / np.where(dx > 0, dx / 3.0, 1.0)
        icept = m1 - slope * x1
        e = np.exp(-0.5 * (x / k) ** 2)
        cdf = special.ndtr(x / k)
        i0 = e[:, :-1] - e[:, 1:]
        i1 = (x[:, :-1] * e[:, :-1] - x[:, 1:] * e[:, 1:]) + k * math.sqrt(2.0 * math.pi) * np.diff(
            cdf, axis=1
        )
        out: NDArray[np.float64] = (icept * i0 + slope * i1).sum(axis=1)
        return out

    def _piecewise_linear_integral(self, x: NDArray[np.float64], mass: Any) -> float:
        """int p_R(rho) m(rho) d rho for m linear on each piece between the nodes ``x``.

        ``mass`` maps radii to m; it is evaluated at 1/3 and 2/3 of every piece,
        so a jump of m at a node is integrated correctly (exact on linear pieces).
        """
        k = self.kappa
        x = np.unique(x)
        dx = np.diff(x)
        x1, x2 = x[:-1] + dx / 3.0, x[:-1] + 2.0 * dx / 3.0
        m1, m2 = mass(x1), mass(x2)
        slope = (m2 - m1) / np.where(dx > 0, dx / 3.0, 1.0)
        icept = m1 - slope * x1
        e = np.exp(-0.5 * (x / k) ** 2)
        cdf = special.ndtr(x / k)  # 1/2 (1 + erf(x / (sqrt2 k)))
        i0 = e[:-1] - e[1:]  # int p_R
        i1 = (x[:-1] * e[:-1] - x[1:] * e[1:]) + k * math.sqrt(2.0 * math.pi) * np.diff(cdf)
        return float((icept * i0 + slope * i1).sum())

    def sub_cdf_quad(self, r: float) -> float:
        """:meth:`sub_cdf` by adaptive quadrature (an independent check, slower)."""
        if r <= 0.0:
            return 0.0
        if r >= self.fou:
            return self.p_link
        d, tau = self.pitch, self.coverage
        extra = [r - d, r - 0.5 * d, r, r + 0.5 * d, r + d, r - tau * d, r + tau * d]
        f = lambda rho: self._density(rho) * float(self._pass_mass(np.array([rho]), r)[0])  # noqa: E731
        top = min(self.rho_max, r + max(1.0, tau) * d)
        return self.p_v * self._quad(f, 0.0, top, self._breaks(extra))

    @cached_property
    def mean_scan_time_s(self) -> float:
        """E[X]: the companion's scan time in the field it succeeds in (s), exact."""
        if self.sampled:
            return float(self._summary["mean_scan_time_s"])
        p = self.p_link
        if self.terminals == 1:
            f = lambda r: self._density(r) * self._partial_time(r)  # noqa: E731
            return self.p_v * self._quad(f, 0.0, self.rho_max, self._breaks()) / p
        # dual-scan: E[min(X1, X2); any] = int s'(r)/v [(1 - G)^2 - (1 - p)^2] dr,
        # Gauss-Legendre (16 nodes) on panels of d/2 whose edges hold every kink of G
        return self._dual_integral(16) / self.speed / self.p_field

    def _dual_integral(self, order: int) -> float:
        d, u, tau = self.pitch, self.fou, self.coverage
        q = (1.0 - self.p_link) ** 2
        special_pts = [tau * d, d - tau * d, 0.5 * d, d, 1.5 * d, u - d, u - d + tau * d]
        special_pts += [u - 0.5 * d, u - tau * d, u - 1.5 * d]
        grid = np.arange(0.0, u, 0.5 * d)
        edges = np.unique(np.clip(np.concatenate([grid, special_pts, [u]]), 0.0, u))
        x, w = np.polynomial.legendre.leggauss(order)
        half = np.diff(edges)[:, None] / 2.0
        r = (half * x + (edges[1:, None] + edges[:-1, None]) / 2.0).ravel()
        wr = (half * w).ravel()
        surv = 1.0 - self.sub_cdf(r)
        f = np.sqrt(1.0 + (_TWO_PI * r / d) ** 2) * (surv * surv - q)
        return float((wr * f).sum())

    @property
    def means(self) -> NDArray[np.float64]:
        """Exact means of the controls (J, X)."""
        return np.array([self.mean_failed_fields, self.mean_scan_time_s])

    def companion_energy_J(self, failed: ArrayLike, scan_time_s: ArrayLike) -> NDArray[np.float64]:
        """Energy of the companion acquisition, m (P_t T + E_a) J + m P_t X (J)."""
        m, p_t = self.terminals, self.transmit_power_W
        cycle = p_t * self.field_duration_s + self.reset_energy_J
        out: NDArray[np.float64] = m * (
            cycle * np.asarray(failed, dtype=float) + p_t * np.asarray(scan_time_s, dtype=float)
        )
        return out

    def field_cycle(self, quantity: str) -> float:
        """What one more field costs: m (P_t T + E_a) for ``energy_J``, T + t_a for ``time_s``."""
        if quantity == "energy_J":
            return self.terminals * (
                self.transmit_power_W * self.field_duration_s + self.reset_energy_J
            )
        return self.field_duration_s + self.reset_duration_s

    def scan_rate(self, quantity: str) -> float:
        """What one second of scanning costs: m P_t for ``energy_J``, 1 for ``time_s``
        (the coefficient of X in the companion's value)."""
        if quantity == "energy_J":
            return self.terminals * self.transmit_power_W
        return 1.0

    @property
    def mean_companion_energy_J(self) -> float:
        return float(self.companion_energy_J(self.mean_failed_fields, self.mean_scan_time_s))


@dataclass(frozen=True)
class Companions:
    """Per-trial controls of a run: J (fields before success) and X (scan time, s)."""

    trials: NDArray[np.int64]
    failed: NDArray[np.float64]
    scan_time_s: NDArray[np.float64]

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The controls as an (n, 2) array, columns (J, X)."""
        return np.column_stack([self.failed, self.scan_time_s])


def companion_controls(
    model: CompanionModel,
    trials: ArrayLike,
    max_fields: int = 100_000,
    start: ArrayLike | None = None,
) -> Companions:
    """Regenerate each trial's draws field after field until the companion succeeds.

    The draws are those of :func:`acqsim.physics.pointing.pointing_draw` (under the
    run's pointing law, :attr:`CompanionModel.pointing`) and
    :func:`acqsim.streams.fov_draw` with the run's seed, so they are the
    engine's for every field it reached, and the ones it would have made beyond.
    They are made a field at a time for all the trials still without a success
    (:mod:`acqsim.analysis.cv.draws`, the same values), and the rule is evaluated on
    all of them at once.

    ``start`` (one field index a trial, default 0) begins the search at that field:
    ``failed`` then counts the fields from ``start`` before the success (the
    companion's *continuation*: fields are drawn independently, so from a start
    decided by the fields before it -- a stopping time -- the continuation has the
    law of (J, X) itself).
    """
    if not model.available:
        raise ValueError(f"no companion: {model.unavailable_reason}")
    idx = np.asarray(trials, dtype=np.int64).reshape(-1)
    first = np.zeros(idx.size, dtype=np.int64) if start is None else np.asarray(start)
    first = first.astype(np.int64).reshape(-1)
    if first.shape != idx.shape or (first < 0).any():
        raise ValueError("companion_controls: one start field >= 0 a trial")
    outcome = _path_outcome if model.on_path else _spiral_outcome
    failed = np.zeros(idx.size)
    times = np.zeros(idx.size)
    todo = np.arange(idx.size)  # positions in idx of the trials without a success yet
    for step in range(max_fields):
        if todo.size == 0:
            break
        best = np.full(todo.size, math.inf)
        fld = first[todo] + step
        for f in np.unique(fld).tolist():
            sel = np.flatnonzero(fld == f)
            best[sel] = outcome(model, idx[todo[sel]], int(f))
        won = best < math.inf
        failed[todo[won]] = step
        times[todo[won]] = best[won]
        todo = todo[~won]
    else:  # pragma: no cover - P(J >= 1e5) is negligible for any usable scenario
        if todo.size:
            trial = int(idx[todo[0]])
            raise RuntimeError(f"trial {trial}: no companion success in {max_fields} fields")
    return Companions(idx, failed, times)


def _spiral_outcome(
    model: CompanionModel, trials: NDArray[np.int64], fld: int
) -> NDArray[np.float64]:
    """The earliest successful link's scan time in field ``fld`` of each trial (inf: none)."""
    ok, t = _field_outcomes(model, trials, fld)
    out: NDArray[np.float64] = np.where(ok, t, np.inf).min(axis=1)
    return out


def _field_outcomes(
    model: CompanionModel, trials: NDArray[np.int64], fld: int
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """(success, scan time) of every link (columns) of ``trials`` (rows) in field ``fld``."""
    rho = np.empty((trials.size, model.terminals))
    theta = np.empty_like(rho)
    fov = np.empty(rho.shape, dtype=bool)
    for j, link in enumerate(model.links):
        rho[:, j], theta[:, j] = pointing_draws(model.seed, trials, fld, link, *model.pointing)
        fov[:, j] = fov_draws(model.seed, trials, fld, link, model.p_v)
    return model.link_success(rho, theta, fov)


def _path_outcome(
    model: CompanionModel, trials: NDArray[np.int64], fld: int
) -> NDArray[np.float64]:
    """:func:`_spiral_outcome` on the scan path: a link's outcome is
    :meth:`CompanionModel.path_link` of its draws."""
    best = np.full(trials.size, math.inf)
    for link in model.links:
        rho, theta = pointing_draws(model.seed, trials, fld, link, *model.pointing)
        fov = fov_draws(model.seed, trials, fld, link, model.p_v)
        draws = zip(rho.tolist(), theta.tolist(), fov.tolist(), strict=True)
        for i, (r, th, f) in enumerate(draws):
            ok, t = model.path_link(r, th, f)
            if ok:
                best[i] = min(best[i], t)
    return best

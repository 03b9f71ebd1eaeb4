"""Initial pointing error: the receiver's offset from the nominal pointing, and its law.

The seed paper draws the offset from an isotropic, unbiased Gaussian: its
modulus is Rayleigh(kappa), its angle uniform (eq. 8), so
``P_U = 1 - exp(-U^2 / (2 kappa^2))`` (eq. 9). Real terminals have different
uncertainties across the two axes (attitude against ephemeris) and a
systematic bias. Here the offset is

    (x, y) ~ N((b_x, b_y), diag(s_x^2, s_y^2)),

and :func:`fou_moments` gives what the closed forms need, by numerical
integration:

* ``P_U = P(rho <= U)``, ``rho = |(x, y)|``;
* ``E[rho^2 ; rho <= U]`` (the in-field scan time is ``pi rho^2 / (v d)``);
* ``int_0^{U^2} F(t)^2 dt`` with ``F(t) = P(rho^2 <= t)`` (the dual-scan race).

Plain NumPy/SciPy on SI floats (rad); no scenario, no simulation.

Integration
-----------
``P(rho <= r) = int_{-r}^{r} phi_x(x) [Phi(h_+) - Phi(h_-)] dx`` with
``h_± = (±sqrt(r^2 - x^2) - b_y) / s_y``; the substitution ``x = r sin u``
removes the square-root endpoint behaviour, so the integrand is smooth on
``u in [-pi/2, pi/2]`` and ``scipy.integrate.quad`` reaches ~1e-14. The
second moment uses the closed form of ``E[Y^2 ; a < Y < b]`` for a normal
``Y`` inside the same integral. The dual-scan integral is a nested ``quad``
(relative tolerance 1e-11).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from acqsim.streams import StreamKind, stream_seed

__all__ = ["OffsetLaw", "draw_offset", "fou_moments", "offset_cdf", "pointing_draw"]


@dataclass(frozen=True)
class OffsetLaw:
    """The offset's law: per-axis standard deviations and bias (rad).

    ``std_x == std_y`` and zero bias is the paper's Rayleigh case (eq. 8).
    """

    std_x: float
    std_y: float
    bias_x: float = 0.0
    bias_y: float = 0.0

    def __post_init__(self) -> None:
        for name in ("std_x", "std_y"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"OffsetLaw: {name} must be finite and > 0, got {v}")
        for name in ("bias_x", "bias_y"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"OffsetLaw: {name} must be finite, got {v}")

    @property
    def rayleigh(self) -> bool:
        """True for the isotropic unbiased case (eq. 8)."""
        return self.std_x == self.std_y and self.bias_x == 0.0 and self.bias_y == 0.0

    @property
    def kappa(self) -> float:
        """RMS per-axis standard deviation ``sqrt((s_x^2 + s_y^2) / 2)`` (rad); kappa if isotropic."""
        if self.std_x == self.std_y:
            return self.std_x
        return math.sqrt(0.5 * (self.std_x**2 + self.std_y**2))


def draw_offset(
    rng: np.random.Generator, std_x: float, std_y: float, bias_x: float = 0.0, bias_y: float = 0.0
) -> tuple[float, float]:
    """Draw the receiver's offset (rho, theta) (rad) for one field.

    Isotropic and unbiased (``std_x == std_y``, zero bias): ``rho ~
    Rayleigh(std_x)``, ``theta ~ U(0, 2 pi)``, in that order from ``rng``
    (eq. 8; the draw the engine always made). Otherwise ``x = b_x + s_x z_1``,
    ``y = b_y + s_y z_2`` from two standard normals, and
    ``rho = hypot(x, y)``, ``theta = atan2(y, x)`` in ``[0, 2 pi)``.
    """
    if std_x == std_y and bias_x == 0.0 and bias_y == 0.0:
        rho = float(rng.rayleigh(std_x))
        theta = float(rng.uniform(0.0, 2.0 * math.pi))
        return rho, theta
    z = rng.standard_normal(2)
    x = bias_x + std_x * float(z[0])
    y = bias_y + std_y * float(z[1])
    return math.hypot(x, y), math.atan2(y, x) % (2.0 * math.pi)


def pointing_draw(
    seed: int,
    trial: int,
    field: int,
    link: int,
    std_x: float,
    std_y: float | None = None,
    bias_x: float = 0.0,
    bias_y: float = 0.0,
) -> tuple[float, float]:
    """The pointing error of one link in one field: (rho, theta) (rad).

    :func:`draw_offset` from a generator keyed by
    :func:`acqsim.streams.stream_seed` with :attr:`acqsim.streams.StreamKind.POINTING`
    (``SeedSequence(seed, spawn_key=(trial, field, link, 0))``). The engine draws
    every field's pointing error through this function, so an analysis can
    regenerate the draw of any field, reached by the trial or not.

    Parameters
    ----------
    seed, trial, field, link : int
        Master seed, trial index, field index (0 for every field when the
        pointing error persists) and link (named by its scanning terminal,
        1 or 2: :class:`acqsim.streams.Terminal`).
    std_x, std_y : float
        Per-axis standard deviations (rad); ``std_y`` defaults to ``std_x``
        (isotropic: Rayleigh of scale ``std_x``, eq. 8).
    bias_x, bias_y : float
        Systematic offset (rad).

    Returns
    -------
    tuple of float
        ``(rho, theta)``: radial offset (rad) and polar angle in ``[0, 2 pi)``.
    """
    rng = np.random.default_rng(stream_seed(seed, trial, field, link, StreamKind.POINTING))
    sy = std_x if std_y is None else std_y
    return draw_offset(rng, std_x, sy, bias_x, bias_y)


def _phi(z: float) -> float:
    return math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)


def _slab(law: OffsetLaw, r: float, u: float, moment: bool, ndtr: Callable[[float], Any]) -> float:
    """Integrand over u (x = r sin u) of P(rho <= r), or of E[rho^2; rho <= r].

    ``ndtr`` is the standard normal CDF (``scipy.special.ndtr``, passed by :func:`_quad`).
    """
    x = r * math.sin(u)
    h = r * math.cos(u)
    zx = (x - law.bias_x) / law.std_x
    dens = _phi(zx) / law.std_x * r * math.cos(u)
    if dens == 0.0:
        return 0.0
    a = (-h - law.bias_y) / law.std_y
    b = (h - law.bias_y) / law.std_y
    # Phi(b) - Phi(a) without cancellation in the upper tail
    mass = float(ndtr(b) - ndtr(a)) if a < 0.0 else float(ndtr(-a) - ndtr(-b))
    if not moment:
        return dens * mass
    mu, s = law.bias_y, law.std_y
    pa, pb = _phi(a), _phi(b)
    y2 = (mu * mu + s * s) * mass + 2.0 * mu * s * (pa - pb) + s * s * (a * pa - b * pb)
    return dens * (x * x * mass + y2)


def _quad(law: OffsetLaw, r: float, moment: bool, rtol: float) -> float:
    from scipy import integrate, special  # SciPy on first use (start-up)

    if r <= 0.0:
        return 0.0
    val, _ = integrate.quad(
        lambda u: _slab(law, r, u, moment, special.ndtr),
        -0.5 * math.pi,
        0.5 * math.pi,
        epsabs=0.0,
        epsrel=rtol,
        limit=200,
    )
    return float(val)


def offset_cdf(law: OffsetLaw, radius: float, rtol: float = 1e-13) -> float:
    """``P(rho <= radius)`` for the offset law (exact, eq. 9, in the Rayleigh case)."""
    if law.rayleigh:
        return -math.expm1(-(radius**2) / (2.0 * law.std_x**2))
    return min(1.0, max(0.0, _quad(law, radius, False, rtol)))


@dataclass(frozen=True)
class FouMoments:
    """What the closed forms need of the offset law inside the FOU ``U`` (SI)."""

    fou: float
    p_u: float  # P(rho <= U)
    m2: float  # E[rho^2 ; rho <= U] (rad^2)
    f2: float  # int_0^{U^2} F(t)^2 dt (rad^2), F(t) = P(rho^2 <= t)

    @property
    def mean_sq_inside(self) -> float:
        """``E[rho^2 | rho <= U]`` (rad^2)."""
        return self.m2 / self.p_u if self.p_u > 0.0 else math.nan


def fou_moments(law: OffsetLaw, fou: float, rtol: float = 1e-13) -> FouMoments:
    """P_U, ``E[rho^2; rho <= U]`` and ``int_0^{U^2} F(t)^2 dt`` for the offset law.

    In the Rayleigh case (eta = U^2/(2 kappa^2)): ``P_U = 1 - e^-eta``,
    ``m2 = 2 kappa^2 [1 - e^-eta (1 + eta)]`` and
    ``f2 = 2 kappa^2 [eta - 2 (1 - e^-eta) + (1 - e^-2eta)/2]``, in closed form.
    Otherwise by numerical integration (module notes).
    """
    if law.rayleigh:
        k2 = law.std_x**2
        eta = fou**2 / (2.0 * k2)
        e = math.exp(-eta)
        p_u = -math.expm1(-eta)
        m2 = 2.0 * k2 * (p_u - eta * e)
        f2 = 2.0 * k2 * (eta - 2.0 * p_u - 0.5 * math.expm1(-2.0 * eta))
        return FouMoments(fou, p_u, m2, f2)
    from scipy import integrate  # SciPy on first use (start-up)

    p_u = offset_cdf(law, fou, rtol)
    m2 = _quad(law, fou, True, rtol)

    def f_sq(r: float) -> float:
        # d(t) = 2 r dr: int_0^{U^2} F(t)^2 dt = int_0^U 2 r F(r)^2 dr
        return 2.0 * r * offset_cdf(law, r, 1e-12) ** 2

    f2, _ = integrate.quad(f_sq, 0.0, fou, epsabs=0.0, epsrel=1e-11, limit=200)
    return FouMoments(fou, p_u, m2, float(f2))

"""Gamma-Gamma scintillation, piecewise constant over coherence intervals.

The turbulence gain ``h_c`` of the seed paper (eq. 6) is Gamma-Gamma
distributed (Al-Habash, Andrews & Phillips, "Mathematical model for the
irradiance probability density function of a laser beam propagating through
turbulent media", Opt. Eng. 40(8), 1554-1562, 2001): ``h_c = γ X Y`` with
independent ``X ~ Γ(α, 1/α)`` (large-scale eddies) and ``Y ~ Γ(β, 1/β)``
(small-scale), so ``E[h_c] = γ`` and the scintillation index is
``1/α + 1/β + 1/(αβ)``.

Time correlation: ``h_c`` is held constant over consecutive intervals of
``n_c = max(1, round(τ_c f_s))`` detector samples (``τ_c`` the coherence
time) and drawn afresh for each interval, interval ``j`` covering samples
``j n_c .. (j+1) n_c - 1`` of the field. ``α X_j`` is entry ``j`` of the
stream's standard-gamma sequence of shape α on the stream's lane ``k``,
``β Y_j`` entry ``j`` of shape β on lane ``k + 1`` (:mod:`acqsim.streams`), so
any stretch is generated alone and equals the same stretch of the whole field
bitwise.

The hold-and-redraw model gives the right one-point statistics and a
correlation that falls linearly to 0 over ``τ_c`` (on average over interval
phase); it does not model the spectrum of scintillation (Taylor frozen flow).
With Table 1 (τ_c = 10 ms, T_stat = 1 s) a detection average spans ~100
independent values, which is what the averaged-SNR statistics depend on.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from acqsim.streams import BlockStream

__all__ = [
    "TurbulenceModel",
    "gamma_gamma_cdf",
    "gamma_gamma_from_rytov",
    "gamma_gamma_pdf",
    "scintillation_index",
]


def gamma_gamma_from_rytov(rytov_variance: float) -> tuple[float, float]:
    """Gamma-Gamma shapes (α, β) of a plane wave from the Rytov variance.

    Andrews & Phillips, *Laser Beam Propagation Through Random Media*, 2nd ed.
    (2005); Al-Habash et al. (2001), with zero inner scale::

        α = [exp(0.49 σ_R² / (1 + 1.11 σ_R^{12/5})^{7/6}) − 1]^{-1}
        β = [exp(0.51 σ_R² / (1 + 0.69 σ_R^{12/5})^{5/6}) − 1]^{-1}

    Parameters
    ----------
    rytov_variance : float
        σ_R² (-), >= 0. 0 (no turbulence) gives ``(inf, inf)``.

    Returns
    -------
    (float, float)
        α, β (-). σ_R² = 0.2 gives (11.6, 10.1).
    """
    s2 = float(rytov_variance)
    if not (math.isfinite(s2) and s2 >= 0.0):
        raise ValueError(
            f"gamma_gamma_from_rytov: Rytov variance must be finite and >= 0, got {s2}"
        )
    if s2 == 0.0:
        return math.inf, math.inf
    s125 = s2 ** (6.0 / 5.0)  # σ_R^{12/5}
    alpha = 1.0 / math.expm1(0.49 * s2 / (1.0 + 1.11 * s125) ** (7.0 / 6.0))
    beta = 1.0 / math.expm1(0.51 * s2 / (1.0 + 0.69 * s125) ** (5.0 / 6.0))
    return alpha, beta


def scintillation_index(alpha: float, beta: float) -> float:
    """Scintillation index ``E[h²]/E[h]² − 1 = 1/α + 1/β + 1/(αβ)`` (-); 0 if α = β = inf."""
    return 1.0 / alpha + 1.0 / beta + 1.0 / (alpha * beta)


def _check_shapes(alpha: float, beta: float, scale: float) -> None:
    if not (alpha > 0.0 and beta > 0.0 and math.isfinite(alpha) and math.isfinite(beta)):
        raise ValueError(f"Gamma-Gamma: alpha and beta must be finite and > 0, got {alpha}, {beta}")
    if not (math.isfinite(scale) and scale > 0.0):
        raise ValueError(f"Gamma-Gamma: scale must be finite and > 0, got {scale}")


def gamma_gamma_pdf(
    h: ArrayLike, alpha: float, beta: float, scale: float = 1.0
) -> NDArray[np.float64]:
    """Gamma-Gamma density of ``h = scale X Y`` (Al-Habash et al. 2001, eq. 8).

    ``f(h) = 2 (αβ)^{(α+β)/2} / (Γ(α) Γ(β) γ) (h/γ)^{(α+β)/2 − 1} K_{α−β}(2 sqrt(αβ h/γ))``,
    evaluated in logs with the scaled Bessel function ``kve`` so that large
    shapes (weak turbulence) do not overflow.

    Parameters
    ----------
    h : array_like
        Gain values (-); the density is 0 for ``h <= 0``.
    alpha, beta : float
        Shapes (-), finite, > 0.
    scale : float, default 1
        γ, the mean of ``h`` (-).

    Returns
    -------
    numpy.ndarray
        Density (1/unit of h), same shape as ``h``.
    """
    from scipy import special  # SciPy on first use (start-up)

    _check_shapes(alpha, beta, scale)
    x = np.asarray(h, dtype=np.float64) / scale
    pos = x > 0.0
    xs = np.where(pos, x, 1.0)
    z = 2.0 * np.sqrt(alpha * beta * xs)
    log_f = (
        math.log(2.0)
        + 0.5 * (alpha + beta) * math.log(alpha * beta)
        - special.gammaln(alpha)
        - special.gammaln(beta)
        - math.log(scale)
        + (0.5 * (alpha + beta) - 1.0) * np.log(xs)
        + np.log(special.kve(alpha - beta, z))
        - z
    )
    return np.where(pos, np.exp(log_f), 0.0)


def gamma_gamma_cdf(
    h: ArrayLike, alpha: float, beta: float, scale: float = 1.0, nodes: int = 4097
) -> NDArray[np.float64]:
    """Gamma-Gamma distribution function ``P(scale X Y <= h)``, by quadrature of the density.

    The density is integrated in ``u = log(h/γ)`` with cumulative Simpson on
    ``nodes`` equispaced points between ``x_lo = q_α(ε) q_β(ε)`` and
    ``x_hi = q̄_α(ε) q̄_β(ε)`` (``q``, ``q̄`` the lower/upper ε-quantiles of the
    two unit-mean gamma factors, ε = 1e-14, so at most 2ε of probability lies
    outside), then interpolated by cubic Hermite splines with the exact
    derivative ``h f(h)``. Absolute error below 1e-9 for shapes 0.5-200
    (checked against adaptive quadrature of :func:`gamma_gamma_pdf`).

    Parameters
    ----------
    h : array_like
        Gain values (-).
    alpha, beta : float
        Shapes (-), finite, > 0.
    scale : float, default 1
        γ, the mean of ``h`` (-).
    nodes : int, default 4097
        Quadrature points (odd).

    Returns
    -------
    numpy.ndarray
        ``F(h)``, same shape as ``h``; 0 for ``h <= γ x_lo``.
    """
    from scipy import integrate, interpolate, special  # SciPy on first use (start-up)

    _check_shapes(alpha, beta, scale)
    eps = 1e-14
    lo = special.gammaincinv(alpha, eps) / alpha * special.gammaincinv(beta, eps) / beta
    hi = special.gammainccinv(alpha, eps) / alpha * special.gammainccinv(beta, eps) / beta
    u = np.linspace(math.log(lo), math.log(hi), nodes)
    x = np.exp(u)
    dfdu = gamma_gamma_pdf(x, alpha, beta) * x
    cdf_grid = integrate.cumulative_simpson(dfdu, x=u, initial=0.0)
    spline = interpolate.CubicHermiteSpline(u, cdf_grid, dfdu)
    xs = np.clip(np.asarray(h, dtype=np.float64) / scale, lo, hi)
    return np.clip(np.asarray(spline(np.log(xs)), dtype=np.float64), 0.0, 1.0)


class TurbulenceModel:
    """Turbulence gain ``h_c`` of a field, piecewise constant over coherence intervals.

    Parameters
    ----------
    scale : float
        γ, the mean gain (-), > 0 (0.9 weak, 0.5 medium in Table 1).
    alpha, beta : float or None
        Gamma-Gamma shapes (-). ``None`` (either) or ``inf`` (both) means no
        scintillation: ``h_c ≡ scale``.
    coherence_time_s : float
        τ_c (s), > 0: duration over which ``h_c`` is held.
    sample_rate_Hz : float, default 10 000
        Detector sample rate (Hz).

    Attributes
    ----------
    interval_samples : int
        ``n_c = max(1, round(τ_c f_s))``, samples per interval.
    scintillating : bool
        False when ``h_c`` is the constant ``scale``.
    """

    def __init__(
        self,
        scale: float,
        alpha: float | None,
        beta: float | None,
        coherence_time_s: float,
        sample_rate_Hz: float = 10_000.0,
    ) -> None:
        if not (math.isfinite(coherence_time_s) and coherence_time_s > 0.0):
            raise ValueError(
                f"TurbulenceModel: coherence_time_s must be > 0, got {coherence_time_s}"
            )
        if not (math.isfinite(sample_rate_Hz) and sample_rate_Hz > 0.0):
            raise ValueError(f"TurbulenceModel: sample_rate_Hz must be > 0, got {sample_rate_Hz}")
        self.scintillating = not (
            alpha is None or beta is None or (math.isinf(alpha) and math.isinf(beta))
        )
        if self.scintillating:
            assert alpha is not None and beta is not None
            _check_shapes(alpha, beta, scale)
        elif not (math.isfinite(scale) and scale > 0.0):
            raise ValueError(f"TurbulenceModel: scale must be finite and > 0, got {scale}")
        self.scale = float(scale)
        self.alpha = math.inf if alpha is None else float(alpha)
        self.beta = math.inf if beta is None else float(beta)
        self.coherence_time_s = float(coherence_time_s)
        self.sample_rate_Hz = float(sample_rate_Hz)
        self.interval_samples = max(1, round(self.coherence_time_s * self.sample_rate_Hz))

    @classmethod
    def from_rytov(
        cls,
        scale: float,
        rytov_variance: float,
        coherence_time_s: float,
        sample_rate_Hz: float = 10_000.0,
    ) -> TurbulenceModel:
        """Model with (α, β) from :func:`gamma_gamma_from_rytov` (Rytov 0: no scintillation)."""
        alpha, beta = gamma_gamma_from_rytov(rytov_variance)
        return cls(scale, alpha, beta, coherence_time_s, sample_rate_Hz)

    def __repr__(self) -> str:
        return (
            f"TurbulenceModel(scale={self.scale!r}, alpha={self.alpha!r}, beta={self.beta!r},"
            f" coherence_time_s={self.coherence_time_s!r}, sample_rate_Hz={self.sample_rate_Hz!r})"
        )

    def interval_values(
        self, stream: BlockStream, j0: int, j1: int, y_stream: BlockStream | None = None
    ) -> NDArray[np.float64]:
        """``h_c`` of intervals ``j0 .. j1-1`` (-): ``(γ / (α β)) (α X_j) (β Y_j)``.

        The one place the interval values are computed: the engine's compiled
        path calls it too, so both paths give the same numbers bitwise.

        Parameters
        ----------
        stream : BlockStream
            The field's turbulence stream: ``X`` comes from its lane ``k``, ``Y``
            from lane ``k + 1`` of the same key.
        j0, j1 : int
            Interval indices, ``j0 <= j1``.
        y_stream : BlockStream, optional
            ``stream.on_lane(stream.lane + 1)``, given by a caller that keeps it
            between calls (its last block is then not drawn again); made here
            if omitted.
        """
        if j1 < j0:
            raise ValueError(f"TurbulenceModel.interval_values: j1 ({j1}) < j0 ({j0})")
        if not self.scintillating:
            return np.full(j1 - j0, self.scale)
        if y_stream is None:
            y_stream = stream.on_lane(stream.lane + 1)
        x = stream.gammas(self.alpha, j0, j1)
        y = y_stream.gammas(self.beta, j0, j1)
        return (self.scale / (self.alpha * self.beta)) * (x * y)

    def window(self, stream: BlockStream, n0: int, n1: int) -> NDArray[np.float64]:
        """``h_c`` at detector samples ``n0 .. n1-1`` of the field (-).

        Parameters
        ----------
        stream : BlockStream
            The field's turbulence stream (see :meth:`interval_values`).
        n0, n1 : int
            Sample indices from the field start, ``0 <= n0 <= n1``.

        Returns
        -------
        numpy.ndarray
            ``n1 - n0`` values, bitwise the same slice of any longer window.
        """
        if not 0 <= n0 <= n1:
            raise ValueError(f"TurbulenceModel.window: need 0 <= n0 <= n1, got {n0}, {n1}")
        if not self.scintillating or n1 == n0:
            return np.full(n1 - n0, self.scale)
        nc = self.interval_samples
        j0, j1 = n0 // nc, (n1 - 1) // nc + 1
        values = self.interval_values(stream, j0, j1)
        return np.repeat(values, nc)[n0 - j0 * nc : n1 - j0 * nc]

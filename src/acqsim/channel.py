"""The optical channel: link budget, Gaussian beam, coherent SNR, skip radius.

Plain NumPy on SI floats. The link budget that sizes the transmit power
(eqs. 3-7 of the seed paper) lives here because both the closed-form model
(:mod:`acqsim.theory`) and the simulator (:mod:`acqsim.engine`) need it; the
engine must not import :mod:`acqsim.theory`.

Notation: omega is the 1/e^2 divergence, sigma the per-axis jitter std,
``w2 = omega**2 + 4 sigma**2`` the effective beam width squared of eq. (5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from acqsim.scenario import Scenario

__all__ = [
    "LinkBudget",
    "design_transmit_power",
    "link_budget",
    "skip_radius",
]


@dataclass(frozen=True)
class LinkBudget:
    """Everything between the transmitter and the detector current.

    Parameters (SI)
    ----------
    distance_m : link distance R (m)
    transmitter_loss, receiver_loss : s_t, s_r (-)
    split_ratio : s_s, share of the received beam used for acquisition (-)
    aperture_m : receiver aperture diameter D_r (m)
    responsivity : R_r (A/W)
    noise_psd : N0 = sigma_n^2 (A^2)
    local_oscillator_W : P_L (W)
    snr_threshold : Q-bar, linear (-)
    turbulence_scale : gamma = E[h_c] (-), eq. (6)
    """

    distance_m: float
    transmitter_loss: float
    receiver_loss: float
    split_ratio: float
    aperture_m: float
    responsivity: float
    noise_psd: float
    local_oscillator_W: float
    snr_threshold: float
    turbulence_scale: float

    @property
    def losses(self) -> float:
        """s_t s_r s_s."""
        return self.transmitter_loss * self.receiver_loss * self.split_ratio

    @property
    def B(self) -> float:
        """B of eq. (7), W/rad^2: Q N0 R^2 / (P_L R_r^2 s_t s_r s_s gamma D_r^2)."""
        return (
            self.snr_threshold
            * self.noise_psd
            * self.distance_m**2
            / (
                self.local_oscillator_W
                * self.responsivity**2
                * self.losses
                * self.turbulence_scale
                * self.aperture_m**2
            )
        )

    def transmit_power(self, omega: float, sigma: float, pitch: float, coverage: float) -> float:
        """Transmit power meeting the average-SNR threshold at ``tau d``, eq. (7) (W).

        P_t = B (omega^2 + 4 sigma^2) exp(2 tau^2 d^2 / (omega^2 + 4 sigma^2)).
        """
        w2 = omega**2 + 4.0 * sigma**2
        return self.B * w2 * math.exp(2.0 * coverage**2 * pitch**2 / w2)

    def gain(self, phi: ArrayLike, omega: float) -> NDArray[np.float64]:
        """Gaussian-beam transmission gain h_t(phi), eq. (4) (-).

        h_t = s_t s_r s_s D_r^2 / (2 R^2 omega^2) exp(-2 phi^2 / omega^2), phi in rad.
        """
        phi = np.asarray(phi, dtype=float)
        peak = self.losses * self.aperture_m**2 / (2.0 * self.distance_m**2 * omega**2)
        return np.asarray(peak * np.exp(-2.0 * phi**2 / omega**2))

    def gain_sq(self, phi2: NDArray[np.float64], omega: float) -> NDArray[np.float64]:
        """h_t of eq. (4) from the squared pointing deviation phi^2 (rad^2), no sqrt."""
        return np.asarray(self.peak_gain(omega) * np.exp(phi2 * (-2.0 / omega**2)))

    def peak_gain(self, omega: float) -> float:
        """h_t(0) (-)."""
        return self.losses * self.aperture_m**2 / (2.0 * self.distance_m**2 * omega**2)

    def mean_gain(self, offset: ArrayLike, omega: float, sigma: float) -> NDArray[np.float64]:
        """E[h_t] at a nominal offset under Gaussian jitter (Rice law), eq. (5) (-).

        ``offset`` (rad) is the nominal beam-receiver distance (the paper's tau d).
        """
        nu = np.asarray(offset, dtype=float)
        w2 = omega**2 + 4.0 * sigma**2
        k = self.losses * self.aperture_m**2 / (2.0 * self.distance_m**2)
        return np.asarray(k / w2 * np.exp(-2.0 * nu**2 / w2))

    def snr_per_gain(self, transmit_power_W: float) -> float:
        """Coherent SNR per unit of h_t h_c: 2 P_t P_L R_r^2 / N0 (eqs. 2-3)."""
        return (
            2.0
            * transmit_power_W
            * self.local_oscillator_W
            * self.responsivity**2
            / self.noise_psd
        )

    def snr(self, transmit_power_W: float, h_t: ArrayLike, h_c: ArrayLike) -> NDArray[np.float64]:
        """Instantaneous coherent SNR 2 P_t h_t h_c P_L R_r^2 / N0 (-)."""
        return np.asarray(
            self.snr_per_gain(transmit_power_W) * np.asarray(h_t) * np.asarray(h_c)
        )


def link_budget(scenario: Scenario) -> LinkBudget:
    """The :class:`LinkBudget` of a scenario."""
    return LinkBudget(
        distance_m=scenario.distance_m,
        transmitter_loss=scenario.transmitter_loss,
        receiver_loss=scenario.receiver_loss,
        split_ratio=scenario.split_ratio,
        aperture_m=scenario.aperture_m,
        responsivity=scenario.responsivity,
        noise_psd=scenario.noise_psd,
        local_oscillator_W=scenario.local_oscillator_W,
        snr_threshold=scenario.snr_threshold,
        turbulence_scale=scenario.turbulence_scale,
    )


def design_transmit_power(scenario: Scenario) -> float:
    """The transmit power a scenario flies with: fixed, or eq. (7) at its (omega, d, tau)."""
    fixed = scenario.fixed_transmit_power_W
    if fixed is not None:
        return fixed
    return link_budget(scenario).transmit_power(
        scenario.divergence, scenario.vibration_std, scenario.pitch, scenario.coverage
    )


@dataclass(frozen=True)
class SkipRadius:
    """Where the detector may skip: the beam farther than ``radius`` from the receiver.

    ``radius`` (rad) is the nominal beam-receiver distance beyond which a
    window's averaged SNR reaches ``threshold_fraction`` Q-bar with probability
    at most ``miss_per_window``; ``windows_per_gap`` such windows cover any
    skipped stretch of at most one revolution, so the probability that a
    skipped stretch would have reached Q-bar is at most ``miss_per_stretch``.
    ``exact`` marks the noiseless case, where the bound is deterministic
    (probability zero).
    """

    radius: float
    miss_per_stretch: float
    miss_per_window: float
    windows_per_gap: int
    threshold_fraction: float
    cover_step_samples: int
    exact: bool
    method: str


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
    gap_duration_s : the longest stretch that can be skipped at once (one revolution
        at the FOU edge is enough: consecutive passes are at most one revolution apart).
    averaging : "sliding" or "block".
    miss_probability : the bound on the probability that a skipped stretch would
        have reached Q-bar (default 1e-9).

    Notes
    -----
    Noiseless (sigma = 0, no scintillation): SNR(t) <= K exp(-2 D^2/omega^2)
    whenever the beam is at distance >= D, so no window can reach Q-bar beyond
    D_0 = omega sqrt(ln(K/Q)/2); the skip is exact.

    Otherwise, Markov's inequality on the window average A: the mean SNR of a
    sample at nominal distance >= D is at most K omega^2/w2 exp(-2 D^2/w2)
    (eq. 5 with E[h_c] = gamma), so P(A >= theta Q) <= m(D)/theta with
    m(D) = K omega^2 / (w2 Q) exp(-2 D^2/w2). A sliding window of N samples lies
    inside one of the aligned cover windows of N + S samples (step S = N/8),
    whose average is then at least N/(N+S) of it, so theta = N/(N+S) and a
    skipped stretch of T seconds needs T f_s/S + 2 cover windows; block windows
    are their own cover (theta = 1). The union bound over the cover windows gives
    the stated miss probability per stretch. Markov ignores the averaging over
    the window and is conservative (the radius is larger than needed); it is
    rigorous under the model.
    """
    if peak_snr <= 0 or snr_threshold <= 0:
        raise ValueError("peak_snr and snr_threshold must be > 0")
    n = max(1, int(window_samples))
    if averaging == "sliding":
        step = max(1, n // 8)
        theta = n / (n + step)
    elif averaging == "block":
        step = n
        theta = 1.0
    else:
        raise ValueError(f"unknown averaging {averaging!r}")
    windows = int(math.ceil(gap_duration_s * sample_rate_Hz / step)) + 2
    if sigma == 0.0 and not scintillation:
        ratio = peak_snr / snr_threshold
        radius = omega * math.sqrt(max(0.0, math.log(ratio)) / 2.0) if ratio > 1 else 0.0
        # a hair outside, against rounding in the sampled SNR
        return SkipRadius(
            radius=radius * (1 + 1e-9) + 1e-12,
            miss_per_stretch=0.0,
            miss_per_window=0.0,
            windows_per_gap=windows,
            threshold_fraction=1.0,
            cover_step_samples=step,
            exact=True,
            method="deterministic envelope",
        )
    w2 = omega**2 + 4.0 * sigma**2
    per_window = miss_probability / windows
    # m(D)/theta <= per_window  <=>  D^2 >= (w2/2) ln(K omega^2 / (w2 Q theta per_window))
    arg = peak_snr * omega**2 / (w2 * snr_threshold * theta * per_window)
    radius = math.sqrt(max(0.0, w2 / 2.0 * math.log(arg))) if arg > 1 else 0.0
    return SkipRadius(
        radius=radius,
        miss_per_stretch=miss_probability,
        miss_per_window=per_window,
        windows_per_gap=windows,
        threshold_fraction=theta,
        cover_step_samples=step,
        exact=False,
        method="Markov bound on the window mean, union over cover windows",
    )

"""The optical channel: link budget, Gaussian beam, coherent SNR.

Plain NumPy on SI floats (no scenario: :func:`acqsim.scenario.model.link_budget`
and :func:`acqsim.scenario.model.design_transmit_power` turn a scenario into these
numbers). The link budget that sizes the transmit power (eqs. 3-7 of the seed
paper) lives here because both the closed-form model (:mod:`acqsim.theory`)
and the simulator (:mod:`acqsim.engine`) need it; the engine must not import
:mod:`acqsim.theory`.

The skip radius and its probability bounds are in :mod:`acqsim.skip`.

Notation: omega is the 1/e^2 divergence, sigma the per-axis jitter std,
``w2 = omega**2 + 4 sigma**2`` the effective beam width squared of eq. (5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "LinkBudget",
]


@dataclass(frozen=True)
class LinkBudget:
    """Everything between the transmitter and the detector current (SI).

    Parameters
    ----------
    distance_m : float
        Link distance R (m).
    transmitter_loss, receiver_loss : float
        s_t, s_r (-).
    split_ratio : float
        s_s, share of the received beam used for acquisition (-).
    aperture_m : float
        Receiver aperture diameter D_r (m).
    responsivity : float
        R_r (A/W).
    noise_psd : float
        N0 = sigma_n^2 (A^2).
    local_oscillator_W : float
        P_L (W).
    snr_threshold : float
        Q-bar, linear (-).
    turbulence_scale : float
        gamma = E[h_c] (-), eq. (6).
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
        return np.asarray(self.peak_gain(omega) * np.exp(-2.0 * phi**2 / omega**2))

    def gain_sq(
        self, phi2: NDArray[np.float64], omega: float, out: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """h_t of eq. (4) from the squared pointing deviation phi^2 (rad^2), no sqrt.

        ``out`` (may be ``phi2`` itself) receives the result in place.
        """
        res = np.multiply(phi2, self.gain_exponent(omega), out=out)
        np.exp(res, out=res)
        res *= self.peak_gain(omega)
        return res

    @staticmethod
    def gain_exponent(omega: float) -> float:
        """c in h_t = h_t(0) exp(c phi^2) of eq. (4): c = -2 / omega^2 (rad^-2).

        The engine's compiled path forms ``c phi^2`` per sample and exponentiates it,
        as :meth:`gain_sq` does.
        """
        return -2.0 / omega**2

    def peak_gain(self, omega: float) -> float:
        """h_t(0) = s_t s_r s_s D_r^2 / (2 R^2 omega^2), eq. (4) (-)."""
        return self.peak_gain_of_width2(omega**2)

    def peak_gain_of_width2(self, width2: float) -> float:
        """s_t s_r s_s D_r^2 / (2 R^2 w^2) for a beam width squared ``width2`` (rad^2).

        The one peak-gain formula: :meth:`peak_gain` (w = omega, eq. 4) and
        :meth:`mean_gain` (w^2 = omega^2 + 4 sigma^2, eq. 5) use it.
        """
        return self.losses * self.aperture_m**2 / (2.0 * self.distance_m**2 * width2)

    def mean_gain(self, offset: ArrayLike, omega: float, sigma: float) -> NDArray[np.float64]:
        """E[h_t] at a nominal offset under Gaussian jitter (Rice law), eq. (5) (-).

        ``offset`` (rad) is the nominal beam-receiver distance (the paper's tau d).
        """
        nu = np.asarray(offset, dtype=float)
        w2 = omega**2 + 4.0 * sigma**2
        return np.asarray(self.peak_gain_of_width2(w2) * np.exp(-2.0 * nu**2 / w2))

    def snr_per_gain(self, transmit_power_W: float) -> float:
        """Coherent SNR per unit of h_t h_c: 2 P_t P_L R_r^2 / N0 (eqs. 2-3)."""
        return (
            2.0 * transmit_power_W * self.local_oscillator_W * self.responsivity**2 / self.noise_psd
        )

    def snr(
        self,
        transmit_power_W: float,
        h_t: ArrayLike,
        h_c: ArrayLike,
        out: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Instantaneous coherent SNR 2 P_t h_t h_c P_L R_r^2 / N0 (-).

        ``out`` (may be ``h_t`` itself) receives the result in place.
        """
        res = np.multiply(h_t, h_c, out=out)
        res *= self.snr_per_gain(transmit_power_W)
        return np.asarray(res)

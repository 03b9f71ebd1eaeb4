"""The engine's configuration: what a trial needs, derived once from a scenario."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from acqsim.engine.kernel import KERNELS, default_kernel
from acqsim.errors import InputError
from acqsim.physics.channel import LinkBudget
from acqsim.physics.turbulence import TurbulenceModel
from acqsim.physics.vibration.model import JitterGenerator, VibrationModel
from acqsim.physics.vibration.polyphase import PolyphaseJitter
from acqsim.physics.vibration.psd import from_psd_file
from acqsim.scan import spiral
from acqsim.scan.pattern import ScanPath
from acqsim.scenario.model import Scenario, design_transmit_power, link_budget, scan_path
from acqsim.scenario.schema import DRIFT_KEYS
from acqsim.skip.intervals import interval_pair_correlations
from acqsim.skip.moments import jitter_splits
from acqsim.skip.radius import SkipBoundInputs, SkipRadius, skip_radius
from acqsim.streams import Terminal

if TYPE_CHECKING:  # the orbit layer (SciPy, skyfield) is imported by orbit missions only
    from acqsim.physics.ephemeris import EphemerisGeometry

__all__ = ["SAMPLING_MODES", "EngineConfig"]

SAMPLING_MODES = ("windowed", "full")


def field_sample_count(duration_s: float, sample_rate_Hz: float) -> int:
    """Detector samples of a field of ``duration_s`` (samples 0 .. floor(T f_s))."""
    return int(math.floor(duration_s * sample_rate_Hz)) + 1


@dataclass(frozen=True)
class EngineConfig:
    """Everything a trial needs, derived once from a scenario (SI).

    The scenario's own values (mode, geometry, thresholds, reset cost) are
    read from :attr:`scenario` under the scenario's names, SI (e.g.
    ``cfg.scenario.divergence``, ``cfg.scenario.snr_threshold``,
    ``cfg.scenario.window_samples``); the config holds only what is derived:
    the transmit power (eq. 7), the link budget, the noise models, the skip
    radius and the field's duration and sample count. :meth:`parameters`
    writes both under the log metadata's names (unit-suffixed, e.g.
    ``divergence_rad``).
    """

    scenario: Scenario
    sampling: str
    seed: int
    kernel: str
    transmit_power_W: float
    budget: LinkBudget
    vibration: JitterGenerator
    turbulence: TurbulenceModel
    skip: SkipRadius
    field_duration_s: float
    field_samples: int
    node_samples: int  # detector samples per spiral interpolation node (scan.spiral.node_samples)
    path: ScanPath  # the scan pattern's path (scan.pattern)
    peak_gain: float  # h_t(0) of eq. (4)
    snr_per_gain: float  # SNR per unit of h_t h_c, eqs. (2-3)
    ephemeris: EphemerisGeometry | None = None  # the orbit's sampled geometry ([orbit])
    position_error_std_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # radial, in-track, cross
    given: Scenario | None = None  # the scenario as given, when an orbit resolved it
    force_rho: float | None = None
    force_theta: float | None = None
    max_fields: int = 10_000

    @classmethod
    def from_scenario(
        cls,
        scenario: Scenario,
        *,
        sampling: str = "windowed",
        seed: int | None = None,
        miss_probability: float = 1e-9,
        force_receiver: tuple[float, float] | None = None,
        kernel: str | None = None,
    ) -> EngineConfig:
        """Derive the engine's configuration.

        Parameters
        ----------
        scenario : Scenario
            The mission.
        sampling : {"windowed", "full"}
            Evaluate only the stretches within the skip radius, or every sample.
        seed : int, optional
            Master seed (default: the scenario's, else 0).
        miss_probability : float
            Bound on the probability that a skipped stretch would have reached
            Q-bar (:func:`acqsim.skip.radius.skip_radius`).
        force_receiver : (float, float), optional
            (rho, theta) pinning the receiver for every field and link
            (deterministic tests); normally the pointing error is random.
        kernel : {"numba", "numpy"}, optional
            Sample-evaluation kernel (:mod:`acqsim.engine.kernel`); default from the
            ``ACQSIM_KERNEL`` environment variable, else ``numba``.
        """
        ephemeris = None
        given = None
        ric_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
        if "orbit" in scenario.values:
            # the range, FOU and window the orbit sets (scenario.orbit.resolved_scenario)
            from acqsim.scenario import orbit

            drift = [k for k in DRIFT_KEYS if k in (scenario.values.get("motion") or {})]
            if drift:
                raise InputError(
                    f"{scenario.source}: motion.{drift[0]}: give a drift ([motion]) or an "
                    "orbit ([orbit]), not both"
                )
            ephemeris = orbit.ephemeris_geometry(scenario)
            std = orbit.position_error_std_m(scenario)
            ric_std = (float(std[0]), float(std[1]), float(std[2]))
            given, scenario = scenario, orbit.resolved_scenario(scenario)
        if sampling not in SAMPLING_MODES:
            raise ValueError(f"sampling must be one of {SAMPLING_MODES}, got {sampling!r}")
        kernel = default_kernel() if kernel is None else kernel
        if kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
        fs = scenario.sample_rate_Hz
        psd = None
        if scenario.psd_file is not None:
            psd = from_psd_file(scenario.psd_file)
        path = scan_path(scenario)
        t_field = path.duration
        field_samples = field_sample_count(t_field, fs)
        vib = VibrationModel(
            scenario.vibration_std,
            scenario.vibration_bandwidth_Hz,
            fs,
            psd=psd,
            field_samples=field_samples,
        )
        shape = scenario.turbulence_shape
        turb = TurbulenceModel(
            scenario.turbulence_scale,
            None if shape is None else shape[0],
            None if shape is None else shape[1],
            scenario.coherence_time_s,
            fs,
        )
        budget = link_budget(scenario)
        p_t = design_transmit_power(scenario)
        peak_gain = budget.peak_gain(scenario.divergence)
        snr_per_gain = budget.snr_per_gain(p_t)
        peak_snr = float(snr_per_gain * peak_gain * turb.scale)
        if ephemeris is not None:
            # the skip bound holds at the window's smallest range (the largest received power)
            r_min = ephemeris.range_extremes(0.0, scenario.time_limit_s)[0]
            peak_snr *= (ephemeris.range_ref_m / r_min) ** 2
        skip = skip_radius(
            _skip_bound_inputs(
                scenario, vib, turb, peak_snr, t_field, miss_probability=miss_probability
            )
        )
        seed = scenario.resolve_seed(seed)
        return cls(
            scenario=scenario,
            sampling=sampling,
            seed=int(seed),
            kernel=kernel,
            transmit_power_W=p_t,
            budget=budget,
            vibration=vib,
            turbulence=turb,
            skip=skip,
            field_duration_s=t_field,
            field_samples=field_samples,
            node_samples=spiral.node_samples(fs, scenario.pitch, scenario.speed),
            path=path,
            ephemeris=ephemeris,
            position_error_std_m=ric_std,
            given=given,
            peak_gain=peak_gain,
            snr_per_gain=snr_per_gain,
            force_rho=None if force_receiver is None else float(force_receiver[0]),
            force_theta=None if force_receiver is None else float(force_receiver[1]),
        )

    @property
    def archimedean(self) -> bool:
        """Whether the scan is the seed paper's spiral (its interpolated fast path)."""
        return self.path.name == "archimedean"

    @property
    def moving(self) -> bool:
        """Whether the receiver's direction moves during a field (``[motion]``, ``[orbit]``)."""
        wx, wy, std = self.scenario.drift
        return wx != 0.0 or wy != 0.0 or std > 0.0 or self.ephemeris is not None

    @property
    def links(self) -> tuple[Terminal, ...]:
        """The links, each named by its scanning terminal: (1,) in scan-stare, (1, 2) in dual-scan.

        Link ``k``'s beam is detected by ``k.partner()``; the tuple is also the
        set of terminals that transmit and pay for resets.
        """
        return (
            (Terminal.ONE,) if self.scenario.mode == "scan-stare" else (Terminal.ONE, Terminal.TWO)
        )

    def parameters(self) -> dict[str, Any]:
        """Derived model parameters for the log metadata (SI)."""
        sc = self.scenario
        return {
            "mode": sc.mode,
            "sampling": self.sampling,
            "averaging": sc.snr_averaging,
            "transmit_power_W": self.transmit_power_W,
            "pitch_rad": sc.pitch,
            "coverage_factor": sc.coverage,
            "fou_rad": sc.fou,
            "pattern": sc.pattern,
            "kappa_rad": sc.kappa,
            "divergence_rad": sc.divergence,
            "vibration_std_rad": sc.vibration_std,
            "speed_rad_per_s": sc.speed,
            "epsilon": sc.epsilon,
            "field_duration_s": self.field_duration_s,
            "window_samples": sc.window_samples,
            "sample_rate_Hz": sc.sample_rate_Hz,
            "snr_threshold": sc.snr_threshold,
            "reset_energy_J": sc.reset_energy_J,
            "reset_duration_s": sc.reset_duration_s,
            "field_detection_probability": sc.field_detection_probability,
            "skip_radius_rad": self.skip.radius,
            "skip_miss_per_stretch": self.skip.miss_per_stretch,
            "skip_method": self.skip.method,
            "seed": self.seed,
        }


def _skip_bound_inputs(
    scenario: Scenario,
    vib: JitterGenerator,
    turb: TurbulenceModel,
    peak_snr: float,
    field_duration_s: float,
    *,
    miss_probability: float,
) -> SkipBoundInputs:
    """The skip bound's inputs from the scenario, the noise models and the peak SNR (SI)."""
    shape = scenario.turbulence_shape
    polyphase = isinstance(vib, PolyphaseJitter)
    jittered = polyphase and vib.std_rad > 0.0  # the FIR's correlations exist
    return SkipBoundInputs(
        peak_snr=peak_snr,
        snr_threshold=scenario.snr_threshold,
        omega=scenario.divergence,
        sigma=scenario.vibration_std,
        scintillation=turb.scintillating,
        window_samples=scenario.window_samples,
        sample_rate_Hz=scenario.sample_rate_Hz,
        gap_duration_s=field_duration_s,
        averaging=scenario.snr_averaging,
        miss_probability=miss_probability,
        vibration_gain=vib.operator_norm(),
        turbulence=None if shape is None else (shape[0], shape[1], turb.interval_samples),
        # the class moment bound needs the polyphase FIR's finite memory; the
        # multi-rate generator (low-frequency spectra) keeps the other bounds
        jitter_memory_samples=vib.taps_per_phase * vib.upsample if polyphase else None,
        jitter_split=jitter_splits(vib.taps, vib.taps_per_phase, vib.upsample) if polyphase else (),
        jitter_pairs=interval_pair_correlations(
            vib.taps, vib.taps_per_phase, vib.upsample, turb.interval_samples
        )
        if jittered and turb.scintillating and turb.interval_samples >= 2
        else (),
    )

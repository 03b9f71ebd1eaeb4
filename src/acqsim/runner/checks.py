"""Checks of legal but physically questionable scenarios, before anything runs.

:func:`scenario_warnings` returns one line per finding (the CLI prints each
as ``warning: ...`` on stderr and goes on); a run whose estimated memory
cannot fit at all is refused with :class:`acqsim.errors.InputError` (exit 2).

What is checked:

* ``epsilon = v T_stat / (tau d) > 1``: the scan moves farther than the
  maximum acquisition angle within one averaging window, and the closed form
  overestimates P_SNR. Table 2 of the seed paper gives the simulation
  consistency against epsilon (0.5: 99.63 %, 1: 97.64 %, 1.5: 92.6 %,
  2: 85.3 %, 2.5: 75.88 %, 3: 63.86 %); the warning quotes it, interpolated.
  Beyond the table (epsilon > 3) no consistency figure is quoted: the warning
  says the window's mean SNR is diluted about epsilon-fold instead.
* The transmit power (fixed, or eq. 7 at the scenario's omega, d, tau) above
  :data:`POWER_SANITY_W`, far above what an acquisition beam carries.
* A fixed ``scan.transmit_power_W`` below the eq.-7 power: the margin in dB,
  and what ``predict`` does then (the sharp threshold at that power,
  :func:`acqsim.theory.coverage_at_power`, P_SNR = min(2 tau_eff, 1)).
* ``T_stat`` shorter than :data:`COHERENCE_WINDOWS` turbulence coherence
  times (with scintillation): the window does not average the fades out and
  the simulated P_SNR falls below the closed form's.
* Memory: the engine evaluates detector samples in pieces of at most
  :data:`acqsim.engine.link.PIECE` window ends plus one averaging window of
  samples before them, in both sampling modes, so the peak does not grow with
  the field size or the number of trials but does with the window
  (T_stat f_s), plus the jitter generator (:func:`jitter_bytes`). The
  estimate (:func:`peak_bytes`, calibrated with tracemalloc) warns above :data:`WARN_BYTES` a worker or above half the
  physical memory for all workers, and refuses (exit 2) above the physical
  memory (:data:`HARD_LIMIT_BYTES` where that is unknown).
* The engine's inputs beyond the schema (:func:`check_engine_inputs`): the
  PSD file is read and the jitter model built, so that a bad file or a
  jitter band the polyphase filter cannot hold ends in one line.
* ``--sampling full`` evaluates every detector sample of every field: above
  :data:`FULL_WARN_SAMPLES` samples a field it warns of the time it takes.
* Work beyond reach (:func:`check_work`, :func:`work_estimate`): a field longer than
  :data:`MAX_FIELD_S`, or more than :data:`MAX_TRIAL_SAMPLES` expected detector samples a
  trial -- the expected fields (1 / P_S, at most the engine's cap) times a field's
  samples (windowed: the stretches within the skip radius) plus its fixed work (a
  multi-rate jitter band computes whole grid chunks at a field's start, or convolves
  directly where that is cheaper, counted as :data:`SAMPLES_PER_FFT_POINT` a point)
  -- is refused in one line, unless forced.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

from acqsim.errors import InputError
from acqsim.physics.vibration.psd import from_psd_file
from acqsim.scan.pattern import field_duration_estimate
from acqsim.scenario.model import design_transmit_power, scan_kwargs

if TYPE_CHECKING:
    from acqsim.scenario.model import Scenario

# The engine and the jitter generators (numba, scipy.signal) are imported by the checks of
# a simulation, not by those of the closed form (``acqsim predict`` starts without them).

__all__ = [
    "COHERENCE_WINDOWS",
    "FULL_WARN_SAMPLES",
    "HARD_LIMIT_BYTES",
    "MAX_FIELD_S",
    "MAX_TRIAL_SAMPLES",
    "POWER_SANITY_W",
    "SAMPLES_PER_FFT_POINT",
    "TABLE2_CONSISTENCY",
    "WARN_BYTES",
    "WorkEstimate",
    "check_engine_inputs",
    "check_work",
    "expected_consistency",
    "jitter_bytes",
    "peak_bytes",
    "physical_memory_bytes",
    "scenario_warnings",
    "work_estimate",
]

# Table 2 of the seed paper: epsilon -> simulation consistency (%).
TABLE2_CONSISTENCY: tuple[tuple[float, float], ...] = (
    (0.5, 99.63),
    (1.0, 97.64),
    (1.5, 92.6),
    (2.0, 85.3),
    (2.5, 75.88),
    (3.0, 63.86),
)

POWER_SANITY_W = 10.0
WARN_BYTES = 2 * 1024**3
HARD_LIMIT_BYTES = 16 * 1024**3
FULL_WARN_SAMPLES = 2_000_000_000
#: Expected detector samples a trial beyond which a run is refused (about 10 min of one core
#: at 60 ns a sample), unless forced.
MAX_TRIAL_SAMPLES = 1e10
#: A field longer than this (s, a year) is refused unless forced.
MAX_FIELD_S = 365.25 * 86_400.0
# Measured with tracemalloc (one trial, window 1e4 to 1e6 samples): about
# 80-110 bytes a sample of a piece; these round it up.
BYTES_PER_SAMPLE = 88
BYTES_PER_WINDOW_END = 32
BASE_BYTES = 400 * 1024**2  # interpreter, NumPy, SciPy, pandas, pyarrow (RSS)
NS_PER_SAMPLE = 60.0  # full sampling, measured on the Table-1 detector
#: Detector samples' worth of work of one FFT point of a field's first jitter window
#: (multi-rate bands; measured 63-76 ns a point for two-sample windows against 65 ns a
#: detector sample on one machine; tests/test_vibration.py counts the points).
SAMPLES_PER_FFT_POINT = 1.0


def expected_consistency(epsilon: float) -> float:
    """Simulation consistency (%) at ``epsilon``, interpolated in Table 2 of the seed paper.

    Linear between the table's rows, held at its ends (NaN for NaN).
    """
    if math.isnan(epsilon):
        return math.nan
    rows = TABLE2_CONSISTENCY
    if epsilon <= rows[0][0]:
        return rows[0][1]
    for (e0, c0), (e1, c1) in itertools.pairwise(rows):
        if epsilon <= e1:
            return c0 + (c1 - c0) * (epsilon - e0) / (e1 - e0)
    return rows[-1][1]


def _piece_layout(scenario: Scenario) -> tuple[int, int]:
    """(samples, window ends) held at once by one detector piece."""
    from acqsim.engine.link import PIECE

    n = scenario.window_samples
    if scenario.snr_averaging == "block":
        step = max(1, PIECE // n) * n
        return step + n, step // n
    return PIECE + n, PIECE


def jitter_bytes(scenario: Scenario) -> int:
    """Estimated peak memory (bytes) of the jitter generator for one detector piece.

    :func:`acqsim.physics.vibration.model.generator_bytes` (design and one window); 0 without
    jitter or when the PSD file or the band cannot be read (the engine's input
    check reports that).
    """
    from acqsim.physics.vibration.model import generator_bytes

    if scenario.vibration_std == 0.0:
        return 0
    try:
        psd = None if scenario.psd_file is None else from_psd_file(scenario.psd_file)
        samples, _ = _piece_layout(scenario)
        return generator_bytes(
            scenario.vibration_std,
            scenario.vibration_bandwidth_Hz,
            scenario.sample_rate_Hz,
            psd,
            samples,
        )
    except (OSError, ValueError, UnicodeDecodeError):
        return 0


def peak_bytes(scenario: Scenario, workers: int = 1) -> int:
    """Estimated peak memory (bytes) of a run: the largest detector piece, per worker.

    The same in ``windowed`` and ``full`` sampling (both evaluate pieces of at
    most :data:`acqsim.engine.link.PIECE` window ends); independent of the field
    size and of the number of trials (shards are written as they finish).
    Includes the jitter generator (:func:`jitter_bytes`).
    """
    samples, ends = _piece_layout(scenario)
    per_worker = BASE_BYTES + BYTES_PER_SAMPLE * samples + BYTES_PER_WINDOW_END * ends
    per_worker += jitter_bytes(scenario)
    return int(per_worker * max(1, workers))


def physical_memory_bytes() -> int | None:
    """The machine's physical memory (bytes), or None where it cannot be read."""
    try:
        pages = os.sysconf("SC_PHYS_PAGES")
        size = os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - non-POSIX
        return None
    if pages <= 0 or size <= 0:  # pragma: no cover
        return None
    return int(pages) * int(size)


def _gb(n: float) -> str:
    return f"{n / 1024**3:.1f} GiB"


def _epsilon_warning(scenario: Scenario) -> str | None:
    eps = scenario.epsilon
    if not eps > 1.0:
        return None
    dwell = scenario.values["scan"].get("dwell_s")
    if scenario.pattern == "step-stare" and dwell is not None and dwell >= scenario.snr_window_s:
        return None  # the beam stands still for a whole window at each point: no dilution
    table = ", ".join(f"{e:g}: {c:g} %" for e, c in TABLE2_CONSISTENCY[1:])
    last_eps, last_c = TABLE2_CONSISTENCY[-1]
    if eps > last_eps:
        return (
            f"{scenario.source}: epsilon = v T_stat/(tau d) = {eps:.3g}, beyond the seed paper's "
            f"Table 2 (which ends at epsilon {last_eps:g}: {last_c:g} %) "
            "(scan.speed_urad_per_s, detector.snr_window_s, scan.coverage_factor, "
            "scan.spiral_pitch_urad): one averaging window spans about "
            f"{eps:.3g} acquisition angles of scan, so its mean SNR is diluted roughly "
            f"{eps:.3g}-fold; the closed form's P_SNR does not apply and no consistency "
            "figure is known (expect far fewer detections than predicted)"
        )
    return (
        f"{scenario.source}: epsilon = v T_stat/(tau d) = {eps:.3g} > 1 "
        "(scan.speed_urad_per_s, detector.snr_window_s, scan.coverage_factor, "
        "scan.spiral_pitch_urad): the scan moves farther than the acquisition angle in one "
        "averaging window, so the closed form overestimates P_SNR; expected simulation "
        f"consistency about {expected_consistency(eps):.4g} % "
        f"(seed paper, Table 2: epsilon {table})"
    )


def _power_warning(scenario: Scenario) -> str | None:
    fixed = scenario.fixed_transmit_power_W is not None
    try:
        power = design_transmit_power(scenario)
    except (ArithmeticError, ValueError):
        power = math.inf
    if power <= POWER_SANITY_W:
        return None
    key = "scan.transmit_power_W" if fixed else "transmit power by eq. (7)"
    shown = f"{power:.3g} W" if math.isfinite(power) else "not finite"
    hint = (
        ""
        if fixed
        else " (check scan.divergence_urad, scan.spiral_pitch_urad, scan.coverage_factor, "
        "vibration.std_urad and the link budget)"
    )
    return (
        f"{scenario.source}: {key}: {shown}, above the {POWER_SANITY_W:g} W sanity bound "
        f"for an acquisition beam{hint}"
    )


#: T_stat shorter than this many turbulence coherence times draws a warning.
COHERENCE_WINDOWS = 10.0


def _coherence_warning(scenario: Scenario) -> str | None:
    if scenario.turbulence_shape is None:
        return None
    t_stat, t_c = scenario.snr_window_s, scenario.coherence_time_s
    if t_stat >= COHERENCE_WINDOWS * t_c:
        return None
    return (
        f"{scenario.source}: detector.snr_window_s = {t_stat:.3g} s is shorter than "
        f"{COHERENCE_WINDOWS:g} turbulence coherence times ({COHERENCE_WINDOWS:g} x "
        f"turbulence.coherence_time_ms = {COHERENCE_WINDOWS * t_c:.3g} s; ratio "
        f"{t_stat / t_c:.3g}): the window does not average the scintillation out, so a "
        "fade can outlast the pass and the simulated P_SNR fall below the closed form's"
    )


def _low_power_warning(scenario: Scenario) -> str | None:
    from acqsim.scenario.model import link_budget
    from acqsim.theory import coverage_at_power, p_snr

    fixed = scenario.fixed_transmit_power_W
    if fixed is None:
        return None
    d, tau, om, sig = scenario.pitch, scenario.coverage, scenario.divergence, scenario.vibration_std
    try:
        p7 = link_budget(scenario).transmit_power(om, sig, d, tau)
    except (ArithmeticError, ValueError):
        return None
    if not (math.isfinite(p7) and fixed < p7):
        return None
    margin = 10.0 * math.log10(fixed / p7)
    tau_eff = coverage_at_power(fixed, p7, tau, d, om**2 + 4.0 * sig**2)
    return (
        f"{scenario.source}: scan.transmit_power_W = {fixed:.4g} W is below the eq.-(7) "
        f"power {p7:.4g} W for this omega, d, tau (margin {margin:+.2f} dB): predict uses "
        f"the sharp threshold at this power, tau_eff = {tau_eff:.3g} and "
        f"P_SNR = min(2 tau_eff, 1) = {p_snr(tau_eff):.3g}, not 2 tau = {p_snr(tau):.3g}"
    )


def _memory_findings(scenario: Scenario, workers: int) -> str | None:
    workers = max(1, workers)
    per_worker = peak_bytes(scenario)
    total = per_worker * workers
    phys = physical_memory_bytes()
    limit = HARD_LIMIT_BYTES if phys is None else phys
    samples, _ = _piece_layout(scenario)
    what = (
        f"estimated peak memory {_gb(per_worker)} a worker, {_gb(total)} for {workers} "
        f"worker(s) (detector pieces of {samples:.3g} samples: one averaging window of "
        f"{scenario.window_samples:.3g} samples, detector.snr_window_s x "
        "detector.sample_rate_kHz, plus the window ends of a piece; jitter generator "
        f"{jitter_bytes(scenario) / 1024**2:.3g} MiB)"
    )
    if total > limit:
        source = "physical memory" if phys is not None else "hard limit"
        raise InputError(
            f"{scenario.source}: {what} exceeds the {source} of {_gb(limit)}; refusing to run "
            "(shorten detector.snr_window_s, lower detector.sample_rate_kHz or use fewer --workers)"
        )
    if per_worker > WARN_BYTES:
        return f"{scenario.source}: {what}: above {_gb(WARN_BYTES)} a worker"
    if phys is not None and total > phys // 2:
        return f"{scenario.source}: {what}: above half the physical memory ({_gb(phys)})"
    return None


@dataclass(frozen=True)
class WorkEstimate:
    """The expected work of a trial (see the module notes).

    Attributes
    ----------
    field_s : float
        Duration of a field (s): the exact spiral arc over the speed.
    fields : float
        Expected fields a trial (1 / P_S of the sharp threshold; dual-scan: 1 / P~_S,
        :func:`acqsim.theory.model_point`), at most the engine's field cap.
    samples_per_field : float
        Detector samples evaluated in a field, all links together.
    field_start_samples : float
        The fixed work of a field in detector samples' worth, all links: the
        multi-rate jitter's first window computes its bands' grid chunks whole, or a
        band convolves directly where that costs less for the field's length
        (:func:`acqsim.physics.vibration.model.field_start_points` FFT points, each
        :data:`SAMPLES_PER_FFT_POINT`); 0 for the polyphase generator and no jitter.
    samples_per_trial : float
        ``fields * (samples_per_field + field_start_samples)``: an upper estimate (the
        last field stops at the acquisition; measured 1.6-2.7x above the mean samples of
        Table-1 trials).
    """

    field_s: float
    fields: float
    samples_per_field: float
    samples_per_trial: float
    field_start_samples: float = 0.0


def _field_start_samples(scenario: Scenario, field_samples: int | None) -> float:
    """A link's fixed work a field of ``field_samples`` detector samples (None: unknown)
    in detector samples' worth (see :class:`WorkEstimate`)."""
    from acqsim.physics.vibration.model import field_start_points

    if scenario.vibration_std == 0.0 or field_samples is None:
        return 0.0
    try:
        psd = None if scenario.psd_file is None else from_psd_file(scenario.psd_file)
        points = field_start_points(
            scenario.vibration_std,
            scenario.vibration_bandwidth_Hz,
            scenario.sample_rate_Hz,
            psd,
            field_samples=field_samples,
        )
    except (OSError, ValueError, UnicodeDecodeError, ArithmeticError):
        return 0.0  # the engine's input check reports an unreadable PSD or a bad band
    return points * SAMPLES_PER_FFT_POINT


def work_estimate(
    scenario: Scenario, sampling: str = "windowed", skip_radius: float | None = None
) -> WorkEstimate:
    """The expected detector samples of a trial of ``scenario`` (see the module notes).

    ``skip_radius`` (rad) is the engine's for ``windowed`` sampling; default: computed
    (:class:`acqsim.engine.config.EngineConfig`, a few tenths of a second) only when the
    full-sampling bound is above :data:`MAX_TRIAL_SAMPLES`, else the full bound is returned.
    """
    from acqsim.engine.config import EngineConfig, field_sample_count
    from acqsim.theory import model_point

    try:
        kw = scan_kwargs(scenario)
        kw.pop("phase")
        field_s = field_duration_estimate(
            scenario.pattern,
            pitch=scenario.pitch,
            fou=scenario.fou,
            speed=scenario.speed,
            coverage=scenario.coverage,
            **kw,
        )
    except (ArithmeticError, ValueError):
        field_s = math.inf
    links = 2 if scenario.mode == "dual-scan" else 1
    try:
        pt = model_point(scenario)  # P_S of eq. (12); dual-scan: P~_S after eq. (30)
        p_field = float(pt.dual_p_s if links == 2 else pt.p_s)
    except (ArithmeticError, ValueError):
        p_field = math.nan
    cap = float(EngineConfig.max_fields)
    fields = min(1.0 / p_field, cap) if p_field > 0.0 else cap
    fs = scenario.sample_rate_Hz
    full = links * field_s * fs
    per_field = full
    needed = skip_radius is not None or fields * full > MAX_TRIAL_SAMPLES
    if sampling == "windowed" and math.isfinite(full) and needed:
        if skip_radius is None:
            skip_radius = EngineConfig.from_scenario(scenario, sampling="windowed").skip.radius
        r, d, v = skip_radius, scenario.pitch, scenario.speed
        stretches = 2.0 * r / d + 1.0
        near = math.pi * r * r / (d * v) + stretches * scenario.snr_window_s
        per_field = min(full, links * fs * near)
    samples = field_sample_count(field_s, fs) if math.isfinite(full) else None
    start = links * _field_start_samples(scenario, samples)
    return WorkEstimate(field_s, fields, per_field, fields * (per_field + start), start)


def check_work(scenario: Scenario, sampling: str, force: bool = False) -> None:
    """Refuse (:class:`InputError`, one line) a trial beyond reach, unless ``force``.

    Beyond reach: a field longer than :data:`MAX_FIELD_S`, or more than
    :data:`MAX_TRIAL_SAMPLES` expected detector samples a trial (:func:`work_estimate`).
    """
    if force:
        return
    w = work_estimate(scenario, sampling)
    keys = (
        "lower scan.fou_mrad, raise scan.speed_urad_per_s or scan.spiral_pitch_urad, "
        "lower detector.sample_rate_kHz"
    )
    if w.field_s > MAX_FIELD_S:
        raise InputError(
            f"{scenario.source}: a field lasts {w.field_s / 86_400:.3g} days (more than a year); "
            f"refusing to run ({keys}; or --force)"
        )
    if w.samples_per_trial > MAX_TRIAL_SAMPLES:
        minutes = w.samples_per_trial * NS_PER_SAMPLE * 1e-9 / 60.0
        raise InputError(
            f"{scenario.source}: expected work {w.samples_per_trial:.3g} detector samples a trial "
            f"({w.fields:.3g} fields of {w.samples_per_field:.3g} samples"
            + (
                f" and the jitter's fixed work of {w.field_start_samples:.3g} samples' worth"
                if w.field_start_samples > 0.0
                else ""
            )
            + f", {sampling} sampling; "
            f"about {minutes:.3g} min a trial) exceeds {MAX_TRIAL_SAMPLES:.0e}; refusing to run "
            f"({keys}; or --force)"
        )


def _full_sampling_warning(scenario: Scenario) -> str | None:
    samples = work_estimate(scenario, "full").samples_per_field  # every link's samples
    if not samples > FULL_WARN_SAMPLES:
        return None
    seconds = samples * NS_PER_SAMPLE * 1e-9
    return (
        f"{scenario.source}: --sampling full evaluates every detector sample: {samples:.3g} a "
        f"field (about {seconds / 60:.3g} min a field at {NS_PER_SAMPLE:g} ns a sample); "
        "memory stays bounded, the time does not (--sampling windowed gives the same result)"
    )


def scenario_warnings(
    scenario: Scenario, sampling: str | None, workers: int = 1, force: bool = False
) -> list[str]:
    """One-line findings on a legal but questionable scenario (without the ``warning:`` prefix).

    ``sampling`` is ``windowed`` or ``full`` for a simulation, None for the
    closed form alone (then only the physics is checked, not memory or time).

    Raises
    ------
    InputError
        If the run's estimated memory exceeds the physical memory (or the
        hard limit where that is unknown), or, unless ``force``, its expected
        work a trial or its field duration is beyond reach (:func:`work_estimate`).
    """
    found = [
        _epsilon_warning(scenario),
        _power_warning(scenario),
        _coherence_warning(scenario),
        _low_power_warning(scenario),
    ]
    if sampling is not None:
        found.append(_memory_findings(scenario, workers))
        check_work(scenario, sampling, force)
        if sampling == "full":
            found.append(_full_sampling_warning(scenario))
    return [w for w in found if w is not None]


def check_engine_inputs(scenario: Scenario) -> None:
    """Read the PSD file and build the jitter model, so that bad input ends in one line.

    The engine does the same in every worker; a bad ``vibration.psd_file``
    (missing, unreadable, a bad row) or a jitter band the polyphase filter
    cannot hold is found here, before a run directory is touched.

    Parameters
    ----------
    scenario : Scenario
        The mission to check.

    Raises
    ------
    InputError
        Naming the PSD file or the keys of the jitter band.
    """
    from acqsim.physics.vibration.model import VibrationModel

    psd = None
    path = scenario.psd_file
    if path is not None:
        where = f"(vibration.psd_file of {scenario.source})"
        try:
            psd = from_psd_file(path)
        except FileNotFoundError:
            raise InputError(f"{path}: no such file {where}") from None
        except IsADirectoryError:
            raise InputError(f"{path}: is a directory, not a PSD file {where}") from None
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a UTF-8 text file {where}") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot read ({exc.strerror or exc}) {where}") from None
        except (ValueError, csv.Error) as exc:
            text = str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}"
            raise InputError(f"{text} {where}") from None
    try:
        VibrationModel(
            scenario.vibration_std,
            scenario.vibration_bandwidth_Hz,
            scenario.sample_rate_Hz,
            psd=psd,
        )
    except ValueError as exc:
        raise InputError(
            f"{scenario.source}: vibration: the jitter model cannot be built "
            f"(vibration.bandwidth_Hz, detector.sample_rate_kHz, vibration.psd_file): {exc}"
        ) from None

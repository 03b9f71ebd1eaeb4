"""Scenario files: loading, the validated :class:`Scenario` with SI accessors, adapters.

A scenario is one TOML file describing a mission. Keys carry their unit in the
name (``divergence_urad``, ``distance_km``); :class:`Scenario` exposes the same
quantities in SI (rad, m, W, J, s) for the rest of the code, each accessor's
factor taken from its key's unit suffix (:class:`SIValue`,
:data:`acqsim.scenario.schema.UNIT_FACTORS`). The schema, validation and
overrides are in :mod:`acqsim.scenario.schema`; :func:`link_budget` and
:func:`design_transmit_power` turn a scenario into the plain numbers of
:mod:`acqsim.physics.channel`.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, overload

from acqsim.physics.channel import LinkBudget
from acqsim.physics.pointing import OffsetLaw
from acqsim.physics.turbulence import gamma_gamma_from_rytov
from acqsim.scan.pattern import ScanPath, make_path
from acqsim.scenario.schema import (
    PRESET_DIR,
    ScenarioError,
    apply_overrides,
    to_si,
    toml_value_error,
    validate,
)

__all__ = [
    "SIValue",
    "Scenario",
    "design_transmit_power",
    "link_budget",
    "load_scenario",
    "scan_kwargs",
    "scan_path",
    "scenario_from_dict",
]

# -------------------------------------------------------------- scenario ---


class SIValue:
    """A :class:`Scenario` accessor: one key's value in SI, by its unit suffix.

    The factor comes from the key's name (:func:`acqsim.scenario.schema.to_si`),
    so ``SIValue("link", "distance_km")`` reads ``link.distance_km`` in m.

    Parameters
    ----------
    section, key : str
        The key in :data:`acqsim.scenario.schema.SCHEMA`.
    doc : str
        What the quantity is, with its SI unit.
    default : float, optional
        The value (in the key's unit) when the key is absent; without one an
        absent key raises ``KeyError``.
    """

    def __init__(self, section: str, key: str, doc: str, default: float | None = None) -> None:
        self.section = section
        self.key = key
        self.default = default
        self.name = key
        self.__doc__ = f"{doc} (from ``{section}.{key}``)."

    def __set_name__(self, owner: type[Any], name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type[Any] | None = None) -> SIValue: ...

    @overload
    def __get__(self, obj: Scenario, owner: type[Any] | None = None) -> float: ...

    def __get__(self, obj: Scenario | None, owner: type[Any] | None = None) -> SIValue | float:
        if obj is None:
            return self
        body = obj.values[self.section]
        value = body[self.key] if self.default is None else body.get(self.key, self.default)
        si = to_si(self.key, value)
        # kept on the instance, which this (non-data) descriptor then no longer sees: the
        # engine reads these per field and per trial (a scenario's values are not changed
        # after it is built)
        obj.__dict__[self.name] = si
        return si


@dataclass(frozen=True)
class Scenario:
    """A validated mission, with SI accessors.

    ``values`` holds the scenario's own keys (units in the names); the
    properties give the SI quantities used by the model.
    """

    values: dict[str, dict[str, Any]]
    source: str = "<scenario>"

    # -- construction helpers
    def with_overrides(self, overrides: Mapping[str, Any] | list[str]) -> Scenario:
        """A new scenario with ``section.key`` overrides applied and validated."""
        return scenario_from_dict(apply_overrides(self.values, overrides), self.source)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {s: dict(v) for s, v in self.values.items()}

    def to_toml(self) -> str:
        """The scenario as TOML text (round-trips through :func:`load_scenario`)."""
        lines: list[str] = []
        for section, body in self.values.items():
            if not body:
                continue
            lines.append(f"[{section}]")
            for key, value in body.items():
                lines.append(f"{key} = {_toml_value(value)}")
            lines.append("")
        return "\n".join(lines)

    @property
    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON of the validated values."""
        text = json.dumps(self.values, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    # -- mission
    @property
    def name(self) -> str:
        return str(self.values["mission"]["name"])

    @property
    def mode(self) -> str:
        return str(self.values["mission"]["mode"])

    # -- link (SI)
    distance_m = SIValue("link", "distance_km", "Link distance R (m)")
    transmitter_loss = SIValue("link", "transmitter_loss", "Transmitter loss factor s_t (-)")
    receiver_loss = SIValue("link", "receiver_loss", "Receiver loss factor s_r (-)")
    aperture_m = SIValue("link", "receiver_aperture_cm", "Receiver aperture diameter D_r (m)")
    split_ratio = SIValue("link", "split_ratio", "Share of the beam split for acquisition s_s (-)")

    # -- detector (SI)
    responsivity = SIValue("detector", "responsivity_A_per_W", "Photoelectric response R_r (A/W)")
    local_oscillator_W = SIValue(
        "detector", "local_oscillator_mW", "Local oscillator power P_L (W)"
    )
    snr_threshold = SIValue(
        "detector", "snr_threshold_dB", "Average-SNR threshold Q-bar, linear (10 dB -> 10)"
    )
    snr_window_s = SIValue("detector", "snr_window_s", "Averaging time T_stat (s)")
    sample_rate_Hz = SIValue("detector", "sample_rate_kHz", "Detector sample rate f_s (Hz)")
    field_detection_probability = SIValue(
        "detector", "field_detection_probability", "Detection probability of a field P_V (-)"
    )

    @property
    def noise_psd(self) -> float:
        """N0 = sigma_n^2 in A^2 (seed paper, after eq. 1)."""
        return to_si("noise_current_nA", self.values["detector"]["noise_current_nA"]) ** 2

    @property
    def window_samples(self) -> int:
        """Detector samples per averaging window, round(T_stat * f_s) >= 1."""
        return max(1, round(self.snr_window_s * self.sample_rate_Hz))

    @property
    def snr_averaging(self) -> str:
        return str(self.values["detector"].get("snr_averaging", "sliding"))

    # -- turbulence
    turbulence_scale = SIValue("turbulence", "scale", "Gamma-Gamma scale gamma = E[h_c] (-)")
    coherence_time_s = SIValue("turbulence", "coherence_time_ms", "Turbulence coherence time (s)")

    @property
    def turbulence_shape(self) -> tuple[float, float] | None:
        """(alpha, beta) of the Gamma-Gamma law, or None without scintillation."""
        turb = self.values["turbulence"]
        if "alpha" in turb:
            return float(turb["alpha"]), float(turb["beta"])
        rytov = float(turb["rytov_variance"])
        if rytov == 0.0:
            return None
        a, b = gamma_gamma_from_rytov(rytov)
        return float(a), float(b)

    # -- vibration
    vibration_std = SIValue("vibration", "std_urad", "Platform jitter std per axis sigma (rad)")
    vibration_bandwidth_Hz = SIValue(
        "vibration", "bandwidth_Hz", "Flat jitter PSD bandwidth B (Hz)"
    )

    @property
    def psd_file(self) -> Path | None:
        preset = self.values["vibration"].get("preset")
        if preset:
            return PRESET_DIR / f"{preset}.csv"
        name = self.values["vibration"].get("psd_file")
        if not name:
            return None
        path = Path(name)
        if not path.is_absolute() and self.source not in ("<scenario>", "<dict>"):
            path = Path(self.source).parent / path
        return path

    # -- pointing
    @property
    def pointing_error(self) -> tuple[float, float, float, float]:
        """(s_x, s_y, b_x, b_y) of the initial offset (rad): per-axis std and bias."""
        p = self.values["pointing"]
        if "initial_error_std_mrad" in p:
            sx = sy = to_si("initial_error_std_mrad", p["initial_error_std_mrad"])
        else:
            sx = to_si("initial_error_std_x_mrad", p["initial_error_std_x_mrad"])
            sy = to_si("initial_error_std_y_mrad", p["initial_error_std_y_mrad"])
        bx = to_si("bias_x_mrad", p.get("bias_x_mrad", 0.0))
        by = to_si("bias_y_mrad", p.get("bias_y_mrad", 0.0))
        return sx, sy, bx, by

    @property
    def pointing_law(self) -> OffsetLaw:
        """The initial offset's law (:class:`acqsim.physics.pointing.OffsetLaw`)."""
        return OffsetLaw(*self.pointing_error)

    @property
    def kappa(self) -> float:
        """kappa (rad): the isotropic std, or the RMS per-axis std sqrt((s_x^2 + s_y^2)/2)."""
        return self.pointing_law.kappa

    @property
    def redraw_each_field(self) -> bool:
        return bool(self.values["pointing"].get("redraw_each_field", True))

    # -- scan
    divergence = SIValue("scan", "divergence_urad", "Beam divergence omega (rad)")
    pitch = SIValue("scan", "spiral_pitch_urad", "Spiral pitch d (rad)")
    coverage = SIValue("scan", "coverage_factor", "Coverage factor tau (-)")
    fou = SIValue("scan", "fou_mrad", "Field of uncertainty U (rad)")
    speed = SIValue("scan", "speed_urad_per_s", "Scan speed v (rad/s)")

    @property
    def pattern(self) -> str:
        """The scan pattern (``scan.pattern``, default ``archimedean``)."""
        return str(self.values["scan"].get("pattern", "archimedean"))

    @property
    def fou_y(self) -> float:
        """Half-size along y of the raster and Lissajous regions (rad; default U)."""
        v = self.values["scan"].get("fou_y_mrad")
        return self.fou if v is None else to_si("fou_y_mrad", v)

    @property
    def drift(self) -> tuple[float, float, float]:
        """(w_x, w_y, std) of the receiver's drift in the scan frame (rad/s)."""
        m = self.values.get("motion", {})
        return (
            to_si("drift_x_urad_per_s", m.get("drift_x_urad_per_s", 0.0)),
            to_si("drift_y_urad_per_s", m.get("drift_y_urad_per_s", 0.0)),
            to_si("drift_std_urad_per_s", m.get("drift_std_urad_per_s", 0.0)),
        )

    @property
    def point_ahead(self) -> str:
        """``motion.point_ahead``: ``compensated`` (the default) or ``uncompensated``.

        Only an orbit mission has a point-ahead; without ``[orbit]`` the value is
        ``compensated`` and means nothing (``uncompensated`` is refused there).
        """
        m = self.values.get("motion", {})
        return str(m.get("point_ahead", "compensated"))

    @property
    def time_limit_s(self) -> float | None:
        """Time after which an unacquired trial ends (s), or None."""
        v = self.values["mission"].get("time_limit_s")
        return None if v is None else float(v)

    @property
    def fixed_transmit_power_W(self) -> float | None:
        p = self.values["scan"].get("transmit_power_W")
        return None if p is None else float(p)

    # -- reset and run
    reset_energy_J = SIValue("reset", "energy_J", "Reset energy E_a (J)")
    reset_duration_s = SIValue("reset", "duration_s", "Reset duration t_a (s)", default=0.0)

    @property
    def trials(self) -> int:
        return int(self.values["run"]["trials"])

    @property
    def seed(self) -> int | None:
        s = self.values["run"].get("seed")
        return None if s is None else int(s)

    def resolve_seed(self, seed: int | None = None) -> int:
        """The master seed of a run: ``seed`` if given, else ``run.seed``, else 0.

        Parameters
        ----------
        seed : int, optional
            The seed asked for (``--seed``), or None.

        Returns
        -------
        int
            The seed every trial's random streams are keyed by.
        """
        if seed is not None:
            return int(seed)
        return self.seed if self.seed is not None else 0

    @property
    def epsilon(self) -> float:
        """Scan length in one averaging window over the maximum acquisition angle.

        epsilon = v T_stat / (tau d), the ratio of Table 2 of the seed paper.
        """
        return self.speed * self.snr_window_s / (self.coverage * self.pitch)


_TOML_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def _toml_string(text: str) -> str:
    """A TOML basic string: quote, backslash and control characters escaped."""
    out = []
    for c in text:
        if c in _TOML_ESCAPES:
            out.append(_TOML_ESCAPES[c])
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04X}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def scenario_from_dict(raw: Mapping[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a nested mapping (as read from TOML) into a :class:`Scenario`."""
    return Scenario(validate(raw, source), source)


def load_scenario(
    path: str | Path,
    overrides: Mapping[str, Any] | list[str] | None = None,
    **kw_overrides: Any,
) -> Scenario:
    """Load and validate a scenario TOML file.

    Parameters
    ----------
    path
        The TOML file.
    overrides
        ``["section.key=value", ...]`` or ``{"section.key": value}``.
    **kw_overrides
        Python-style overrides, ``scan__spiral_pitch_urad=32``.

    Raises
    ------
    ScenarioError
        With a one-line message naming the file, the key and the problem.
    """
    p = Path(path)
    source = str(p)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ScenarioError(source, None, "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(source, None, "is a directory, not a scenario file") from None
    except UnicodeDecodeError:
        raise ScenarioError(source, None, "not a UTF-8 text file") from None
    except OSError as exc:
        raise ScenarioError(source, None, f"cannot read ({exc.strerror})") from None
    except ValueError as exc:  # e.g. an embedded NUL in the path
        raise ScenarioError(source, None, f"cannot read ({exc})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, None, f"TOML syntax error: {exc}") from None
    except ValueError as exc:  # tomllib lets int() errors through (over 4300 digits)
        raise ScenarioError(source, None, f"TOML syntax error: {toml_value_error(exc)}") from None
    except RecursionError:
        raise ScenarioError(
            source, None, "TOML syntax error: arrays or tables nested too deeply"
        ) from None
    merged: dict[str, Any] = dict(raw)
    if overrides:
        merged = apply_overrides(merged, overrides)
    if kw_overrides:
        merged = apply_overrides(merged, kw_overrides)
    return Scenario(validate(merged, source), source)


# ------------------------------------------------- adapters to the physics ---


def link_budget(scenario: Scenario) -> LinkBudget:
    """The :class:`acqsim.physics.channel.LinkBudget` of a scenario (SI numbers, eqs. 3-7).

    Every field of :class:`~acqsim.physics.channel.LinkBudget` is named as the
    :class:`Scenario` accessor it is read from (``distance_m``, ``noise_psd``, ...).

    Parameters
    ----------
    scenario : Scenario
        The mission whose link, detector and turbulence sections are read.

    Returns
    -------
    LinkBudget
        Distance, losses, aperture, responsivity, noise, local oscillator,
        threshold and turbulence scale of the scenario.
    """
    return LinkBudget(**{f.name: getattr(scenario, f.name) for f in fields(LinkBudget)})


def design_transmit_power(scenario: Scenario) -> float:
    """The transmit power a scenario flies with (W): fixed, or eq. (7) at its (omega, d, tau).

    Parameters
    ----------
    scenario : Scenario
        The mission, at its own divergence, jitter, pitch and coverage factor.

    Returns
    -------
    float
        ``scan.transmit_power_W`` if the scenario fixes it, else
        :meth:`acqsim.physics.channel.LinkBudget.transmit_power` (eq. 7).
    """
    fixed = scenario.fixed_transmit_power_W
    if fixed is not None:
        return fixed
    return link_budget(scenario).transmit_power(
        scenario.divergence, scenario.vibration_std, scenario.pitch, scenario.coverage
    )


def scan_kwargs(scenario: Scenario) -> dict[str, Any]:
    """The pattern keys of ``scenario`` as :func:`acqsim.scan.pattern.make_path` takes them."""
    sc = scenario.values["scan"]
    return {
        "fou_y": scenario.fou_y,
        "dwell": sc.get("dwell_s"),
        "lattice": str(sc.get("lattice", "hexagonal")),
        "phase": to_si("lissajous_phase_deg", sc.get("lissajous_phase_deg", 90.0)),
    }


def scan_path(scenario: Scenario) -> ScanPath:
    """The scenario's scan path (:func:`acqsim.scan.pattern.make_path`, SI)."""
    return make_path(
        scenario.pattern,
        pitch=scenario.pitch,
        fou=scenario.fou,
        speed=scenario.speed,
        coverage=scenario.coverage,
        **scan_kwargs(scenario),
    )

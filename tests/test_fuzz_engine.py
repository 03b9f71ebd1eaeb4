"""Fuzzing the engine: valid scenarios drawn across the schema's ranges run cleanly.

Hypothesis draws *valid* scenarios -- both modes, both averaging modes, jitter from zero
to large over bands from 0.1 Hz to 1 kHz (and the shipped PSD preset), scintillation
from none to strong, isotropic, anisotropic and biased pointing, kept or redrawn errors,
tau up to 1, epsilon = v T_stat / (tau d) from 0.01 to 50, resets with and without
duration, a fixed transmit power from a fifth to five times eq. (7), every scan pattern,
a drifting receiver and a time limit -- sized so that a trial stays small (below), and
runs each through :func:`acqsim.runner.run.run`, two trials a scenario:

* no exception; no NaN or infinity in any numeric column of the trials, no infinity in
  the events and no NaN in their required columns;
* energies and times >= 0, cumulative energy non-decreasing in time along each trial's
  events, and the largest equal to the trial's total;
* ``windowed`` = ``full`` trial by trial where full sampling is affordable;
* the process's resident memory grows by at most 500 MB over the profile's runs;
* the profile ran at least its number of scenarios (draws refused by the sizing do
  not count).

Sizing, from the scenario's own estimate (:func:`acqsim.runner.checks.work_estimate`, the
one behind the refusal of unreachable work); a draw beyond it is drawn again:

* CI: fields of at most 3e4 detector samples (windowed, every link), and trials of at most
  30 fields: the time limit is set, or shortened, to 30 fields and resets. The estimate's
  field count is the closed form's, which fails where the fuzzing goes (epsilon > 1 dilutes
  the window's SNR down to nothing, jitter wider than the beam, a persistent error found at
  once or never, a receiver drifting away), and such trials ran to the engine's
  10,000-field cap; under the limit they end expired, which the checks cover as well.
  Where passes are found on a grid along the path and refined piece by piece (Lissajous,
  a drifting receiver) a field has at most 300 pitches of path and 200 smooth pieces.
* nightly: the expected detector samples of a trial below 3e6 and no field cap (the size
  at which the fuzzing found a raster trial running to the 10,000-field cap).

Full sampling is compared where it costs at most 3e5 samples a trial (nightly 1.5e6) over
the fields the windowed run took.

Profiles: 100 scenarios with a fixed seed (``derandomize``: the CI size) in the default
run, and 1000 at random (the nightly size) behind the ``fuzz`` marker
(``python -m pytest -m fuzz tests/test_fuzz_engine.py``; ``--hypothesis-seed=N`` repeats
one).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from acqsim.io.eventlog import read_events
from acqsim.io.events import COLUMNS, REQUIRED
from acqsim.runner.checks import work_estimate
from acqsim.runner.run import run
from acqsim.scan.pattern import PATTERNS
from acqsim.scenario.model import (
    Scenario,
    design_transmit_power,
    scan_path,
    scenario_from_dict,
)
from acqsim.scenario.schema import MAX_MAGNITUDE
from paths import MEDIUM

RAW: dict[str, Any] = tomllib.loads(MEDIUM.read_text(encoding="utf-8"))
RSS_GROWTH_LIMIT = 500 * 1024**2


@dataclass(frozen=True)
class Size:
    """How large a drawn scenario may be (:func:`work_estimate`'s detector samples)."""

    full_samples: float  # a trial's full sampling (its fields as run) compared up to this
    trial_samples: float = math.inf  # a trial's expected samples (windowed)
    field_samples: float = math.inf  # a field's samples (windowed, every link)
    field_cap: int | None = None  # the most fields a trial may run (by its time limit)
    # ... and the most samples: the time limit also stops a trial after this many samples'
    # worth (fields + their fixed work). The expected field count (1 / P_S of the closed
    # form) fails where eps spreads the window's SNR below the threshold: the nightly run
    # met a dual-scan Lissajous at eps = 50 estimated at 1.8 fields that ran toward the
    # engine's 10,000-field cap (0.3 s a field, ~50 min a trial)
    sample_cap: float = math.inf
    path_pitches: float = math.inf  # a field's path length over the pitch ...
    path_pieces: float = math.inf  # ... and its smooth pieces, when passes are found on a grid
    # full sampling compared only up to this many fields a trial: every field it runs
    # draws the jitter of its samples, with a fixed work a field under multi-rate jitter
    # (grid chunks, or a direct band's history of normals: ~1-10 ms), so a scenario of
    # many tiny fields is cheap windowed and long in full (the nightly run met one)
    full_fields: float = math.inf


CI_SIZE = Size(full_samples=3e5, field_samples=3e4, field_cap=30, path_pitches=300, path_pieces=200)
NIGHTLY_SIZE = Size(full_samples=1.5e6, trial_samples=3e6, full_fields=2000, sample_cap=3e7)


def _rss(field: str) -> int:
    """VmRSS or VmHWM of this process (bytes) from /proc, 0 where unavailable."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - non-Linux
        pass
    return 0


def _num(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats in [lo, hi] rounded to 6 decimals (no subnormal or 1e-200 draws)."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(lambda x: round(x, 6))


@st.composite
def scenarios(draw: st.DrawFn, low_bands: bool, size: Size) -> Scenario:
    raw = {s: dict(v) for s, v in RAW.items()}
    raw["mission"]["mode"] = draw(st.sampled_from(["scan-stare", "dual-scan"]))
    det = raw["detector"]
    det["snr_averaging"] = draw(st.sampled_from(["sliding", "block"]))
    det["sample_rate_kHz"] = draw(st.sampled_from([2.0, 5.0, 10.0, 20.0]))
    det["snr_window_s"] = draw(st.sampled_from([0.001, 0.01, 0.1, 0.5, 1.0]))
    det["field_detection_probability"] = draw(_num(0.3, 1.0))
    det["snr_threshold_dB"] = draw(_num(3.0, 16.0))
    # pointing: isotropic, anisotropic, biased; kept or redrawn
    pt: dict[str, Any] = {"redraw_each_field": draw(st.booleans())}
    kappa = draw(_num(0.02, 0.15))  # mrad
    shape = draw(st.sampled_from(["iso", "aniso", "bias"]))
    if shape == "iso":
        pt["initial_error_std_mrad"] = kappa
    else:
        ratio = draw(_num(0.25, 4.0))
        pt["initial_error_std_x_mrad"] = kappa
        pt["initial_error_std_y_mrad"] = kappa * ratio
        if shape == "bias":
            pt["bias_x_mrad"] = draw(_num(-1.0, 1.0)) * kappa
            pt["bias_y_mrad"] = draw(_num(-1.0, 1.0)) * kappa
    raw["pointing"] = pt
    # scan: the FOU a few sigma, tau up to 1, epsilon from 0.01 to 50
    sc = raw["scan"]
    sc["divergence_urad"] = draw(_num(8.0, 60.0))
    pitch = draw(_num(8.0, 60.0))
    sc["spiral_pitch_urad"] = pitch
    tau = draw(_num(0.1, 1.0))
    sc["coverage_factor"] = tau
    sc["fou_mrad"] = draw(_num(0.8, 3.0)) * kappa
    eps = math.exp(draw(st.floats(math.log(0.01), math.log(50.0))))
    sc["speed_urad_per_s"] = eps * tau * pitch / det["snr_window_s"]
    # the scan pattern, and its own keys
    pattern = draw(st.sampled_from(PATTERNS))
    sc["pattern"] = pattern
    if pattern == "step-stare":
        sc["dwell_s"] = det["snr_window_s"] * draw(_num(1.0, 5.0))
        sc["lattice"] = draw(st.sampled_from(["hexagonal", "square"]))
    if pattern in ("raster", "lissajous") and draw(st.booleans()):
        sc["fou_y_mrad"] = sc["fou_mrad"] * draw(_num(0.25, 1.0))
    # a drifting receiver (constant, or drawn per trial) and a time limit
    if draw(st.integers(0, 3)) == 0:
        raw["motion"] = {
            "drift_x_urad_per_s": draw(_num(-0.3, 0.3)) * sc["speed_urad_per_s"],
            "drift_y_urad_per_s": draw(_num(-0.3, 0.3)) * sc["speed_urad_per_s"],
            "drift_std_urad_per_s": draw(st.sampled_from([0.0, 0.1])) * sc["speed_urad_per_s"],
        }
    if draw(st.integers(0, 3)) == 0:
        raw["mission"]["time_limit_s"] = draw(_num(1.0, 1e4))
    # jitter: none to large, flat bands or the shipped preset
    vib: dict[str, Any] = {"std_urad": draw(st.sampled_from([0.0, 1.0, 5.0, 15.0, 40.0]))}
    bands = [0.1, 1.0, 10.0, 100.0] if low_bands else [1.0, 10.0, 100.0]
    top = det["sample_rate_kHz"] * 1000.0 / 8.0
    vib["bandwidth_Hz"] = min(draw(st.sampled_from([*bands, 1000.0])), top)
    if low_bands and draw(st.integers(0, 9)) == 0:
        vib["preset"] = "lowfreq-gauss-markov-1Hz"
        vib["bandwidth_Hz"] = min(100.0, top)
    raw["vibration"] = vib
    # turbulence: none to strong
    raw["turbulence"] = {
        "scale": draw(_num(0.2, 1.0)),
        "rytov_variance": draw(st.sampled_from([0.0, 0.05, 0.3, 1.0, 3.0])),
        "coherence_time_ms": draw(st.sampled_from([0.5, 5.0, 50.0])),
    }
    raw["reset"] = {
        "energy_J": draw(_num(0.0, 20.0)),
        "duration_s": draw(st.sampled_from([0.0, 0.5, 30.0])),
    }
    scenario = scenario_from_dict(raw, source="<fuzz>")
    if draw(st.booleans()):  # a fixed transmit power around eq. (7)
        power = design_transmit_power(scenario) * draw(_num(0.2, 5.0))
        # eq. (7) grows as exp(2 (tau d)^2 / omega^2): with tau d well outside the beam it
        # passes the schema's largest magnitude, and such a fixed power is not a valid key
        # (the nightly run drew 3.6e30 W); eq. (7)'s own power is kept then
        if power <= MAX_MAGNITUDE:
            raw["scan"]["transmit_power_W"] = power
            scenario = scenario_from_dict(raw, source="<fuzz>")
    return sized(scenario, raw, size)


def sized(scenario: Scenario, raw: dict[str, Any], size: Size) -> Scenario:
    """``scenario`` within ``size`` (a draw beyond it is refused: hypothesis draws again),
    its time limit set or shortened to ``size.field_cap`` fields and resets, and to the
    fields of ``size.sample_cap`` samples."""
    w = work_estimate(scenario, "windowed")
    assume(w.samples_per_trial < size.trial_samples and w.samples_per_field <= size.field_samples)
    if scenario.pattern == "lissajous" or any(scenario.drift):
        # passes found on a grid along the path and refined piece by piece (scan.relative)
        pieces = scan_path(scenario).smooth_pieces().size - 1
        pitches = scenario.speed * w.field_s / scenario.pitch
        assume(pieces <= size.path_pieces and pitches <= size.path_pitches)
    cap = math.inf if size.field_cap is None else size.field_cap
    per_field = w.samples_per_field + w.field_start_samples
    if per_field > 0 and math.isfinite(size.sample_cap):
        cap = min(cap, max(1.0, math.floor(size.sample_cap / per_field)))
    if math.isfinite(cap):
        limit = cap * (w.field_s + scenario.reset_duration_s)
        if scenario.time_limit_s is None or scenario.time_limit_s > limit:
            raw["mission"]["time_limit_s"] = float(f"{limit:.6g}")
            scenario = scenario_from_dict(raw, source="<fuzz>")
    return scenario


def _finite_columns(df: Any, what: str, nullable: frozenset[str] = frozenset()) -> None:
    """No infinity anywhere; no NaN either but in ``nullable`` columns (an event's own
    facts are null on the events they do not belong to)."""
    num = df.select_dtypes(include=[np.number])
    for c in num.columns:
        x = num[c].to_numpy(dtype=float)
        assert not np.any(np.isinf(x)), f"infinite values in {what}.{c}"
        if c not in nullable:
            assert not np.any(np.isnan(x)), f"NaN in {what}.{c}"


def _check(scenario: Scenario, size: Size, tmp: Path) -> None:
    out = tmp / f"run-{abs(hash(scenario.to_toml())) % 10**12}"
    res = run(scenario, trials=2, seed=7, out=out, overwrite=True)
    tr = res.trials
    _finite_columns(tr, "trials")
    assert (tr["energy_J"] >= 0).all() and (tr["time_s"] >= 0).all()
    ev = read_events(sorted(out.glob("*.parquet")))
    _finite_columns(ev, "events", frozenset(COLUMNS) - REQUIRED)
    assert (ev["t_s"] >= 0).all() and (ev["energy_J"] >= 0).all()
    for trial, rows in ev.groupby("trial", sort=True):
        # cumulative energy in time order (a pass is logged after its field's end)
        energy = rows.sort_values("t_s", kind="stable")["energy_J"].to_numpy()
        assert np.all(np.diff(energy) >= -1e-9 * max(1.0, energy[-1])), trial
        total = float(tr.loc[tr["trial"] == trial, "energy_J"].iloc[0])
        assert energy.max() == pytest.approx(total, rel=1e-12, abs=1e-15)
    # full sampling runs the same fields (if it agrees): its cost is known from the run
    full = work_estimate(scenario, "full")
    fields = int(tr["fields"].sum())
    if (
        fields * full.samples_per_field < len(tr) * size.full_samples
        and fields <= len(tr) * size.full_fields
    ):
        ref = run(scenario, trials=2, seed=7, sampling="full")
        cols = ["trial", "energy_J", "time_s", "fields", "resets", "winner"]
        assert ref.trials[cols].equals(tr[cols]), (tr[cols], ref.trials[cols])


CI = settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
NIGHTLY = settings(CI, max_examples=1000, derandomize=False)


def _reset_peak_rss() -> int:
    """This process's resident memory now, its peak reset to it (bytes; 0: unknown)."""
    try:  # Linux >= 4.0: "5" resets VmHWM to the current RSS
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:  # pragma: no cover
        pass
    return _rss("VmRSS")


def _fuzz(profile: settings, low_bands: bool, size: Size):  # type: ignore[no-untyped-def]
    def test(tmp_path_factory: pytest.TempPathFactory) -> None:
        rss_start = _reset_peak_rss()
        ran: list[int] = []

        @profile
        @given(scenario=scenarios(low_bands=low_bands, size=size))
        def fuzz(scenario: Scenario) -> None:
            _check(scenario, size, tmp_path_factory.mktemp("fuzz"))
            ran.append(1)

        fuzz()
        # the sizing refuses draws: the profile's count is of scenarios run to the end
        assert len(ran) >= profile.max_examples
        # the peak resident memory at most 500 MB above the memory at the profile's start
        hwm = _rss("VmHWM")
        if hwm and rss_start:
            assert hwm - rss_start <= RSS_GROWTH_LIMIT

    return test


test_valid_scenarios_run_cleanly = _fuzz(CI, low_bands=False, size=CI_SIZE)
test_valid_scenarios_run_cleanly_nightly = pytest.mark.fuzz(
    _fuzz(NIGHTLY, low_bands=True, size=NIGHTLY_SIZE)
)

"""acqsim.runner.checks: warnings for legal but questionable scenarios, and the memory refusal."""

from __future__ import annotations

import errno
import math
import tracemalloc
from pathlib import Path

import pytest

from acqsim.engine.config import EngineConfig
from acqsim.engine.link import PIECE
from acqsim.engine.mission import simulate_trial
from acqsim.errors import InputError
from acqsim.io.events import EventRecorder
from acqsim.runner import checks
from acqsim.scenario.model import load_scenario
from reliability_helpers import MEDIUM, fast_scenario


def scen(*overrides: str):  # type: ignore[no-untyped-def]
    return load_scenario(MEDIUM, overrides=list(overrides))


def test_table2_values_and_interpolation() -> None:
    for eps, cons in checks.TABLE2_CONSISTENCY:
        assert checks.expected_consistency(eps) == cons
    assert checks.TABLE2_CONSISTENCY[1:] == (
        (1.0, 97.64),
        (1.5, 92.6),
        (2.0, 85.3),
        (2.5, 75.88),
        (3.0, 63.86),
    )
    assert checks.expected_consistency(1.25) == pytest.approx((97.64 + 92.6) / 2)
    assert checks.expected_consistency(0.1) == 99.63
    assert checks.expected_consistency(7.0) == 63.86
    assert math.isnan(checks.expected_consistency(math.nan))


def test_table1_scenarios_raise_no_warning() -> None:
    for path in (MEDIUM, MEDIUM.with_name("geo_ground_weak.toml")):
        sc = load_scenario(path)
        assert sc.epsilon == pytest.approx(2 / 3)
        assert checks.scenario_warnings(sc, "windowed", workers=2) == []
        assert checks.scenario_warnings(sc, "full") == []
        assert checks.scenario_warnings(sc, None) == []


@pytest.mark.parametrize(
    ("speed", "quoted"),
    [(15.0, None), (22.5, "92.6 %"), (30.0, "85.3 %")],
)
def test_epsilon_warning(speed: float, quoted: str | None) -> None:
    sc = scen(f"scan.speed_urad_per_s={speed}")
    found = [w for w in checks.scenario_warnings(sc, None) if "epsilon" in w]
    if quoted is None:  # epsilon = 1 exactly: no warning
        assert sc.epsilon == pytest.approx(1.0)
        assert found == []
        return
    (w,) = found
    assert w.startswith(f"{MEDIUM}: epsilon = v T_stat/(tau d) = ")
    assert f"about {quoted}" in w
    assert "97.64 %" in w and "63.86 %" in w  # the table quoted
    assert "\n" not in w


@pytest.mark.parametrize("speed", [60.0, 1.5e6])
def test_epsilon_warning_beyond_table2(speed: float) -> None:
    # epsilon 4 and 1e5: no consistency figure is quoted for them (Table 2 ends at 3)
    sc = scen(f"scan.speed_urad_per_s={speed}")
    (w,) = [w for w in checks.scenario_warnings(sc, None) if "epsilon" in w]
    assert f"epsilon = v T_stat/(tau d) = {sc.epsilon:.3g}, beyond the seed paper's Table 2" in w
    assert "ends at epsilon 3: 63.86 %" in w and "no consistency figure" in w
    assert f"diluted roughly {sc.epsilon:.3g}-fold" in w
    assert "consistency about" not in w and "\n" not in w


def test_coherence_warning() -> None:
    # The fast scan: T_stat 6 us against a 10 ms coherence time.
    sc = scen("detector.snr_window_s=6e-6", "detector.sample_rate_kHz=1000")
    (w,) = [w for w in checks.scenario_warnings(sc, None) if "coherence" in w]
    assert "detector.snr_window_s = 6e-06 s is shorter than 10 turbulence coherence times" in w
    assert "ratio 0.0006" in w
    assert not [w for w in checks.scenario_warnings(scen(), None) if "coherence" in w]
    # 10 coherence times exactly: no warning; without scintillation: none either
    assert not [
        w
        for w in checks.scenario_warnings(scen("detector.snr_window_s=0.1"), None)
        if "coherence" in w
    ]
    quiet = scen("detector.snr_window_s=1e-3", "turbulence.rytov_variance=0")
    assert not [w for w in checks.scenario_warnings(quiet, None) if "coherence" in w]


def test_low_power_warning_and_predict() -> None:
    from acqsim.theory import coverage_at_power, predict

    base = scen()
    p7 = predict(base)["transmit_power_W"]
    low = scen(f"scan.transmit_power_W={p7 / 1.25}")
    (w,) = [w for w in checks.scenario_warnings(low, None) if "below the eq.-(7)" in w]
    assert "margin -0.97 dB" in w and "P_SNR = min(2 tau_eff, 1)" in w
    # predict follows what the warning says: the sharp threshold at 1/1.25 the power
    w2 = base.divergence**2 + 4 * base.vibration_std**2
    tau_eff = coverage_at_power(p7 / 1.25, p7, 0.5, base.pitch, w2)
    assert predict(low)["P_SNR"] == pytest.approx(2 * tau_eff, rel=1e-12)
    assert 0 < tau_eff < 0.5
    # at that tau_eff, eq. (7) gives back the fixed power (the construction, inverted)
    from acqsim.scenario.model import link_budget

    p_back = link_budget(base).transmit_power(
        base.divergence, base.vibration_std, base.pitch, tau_eff
    )
    assert p_back == pytest.approx(p7 / 1.25, rel=1e-12)
    # half the power: the mean SNR at the centre of the track (+1.9 dB) falls short
    dead = predict(scen(f"scan.transmit_power_W={p7 / 2}"))
    assert dead["P_SNR"] == 0.0 and dead["scan_stare"]["energy_J"] == float("inf")
    # above eq. (7): no warning, P_SNR = 2 tau as before
    high = scen(f"scan.transmit_power_W={p7 * 2}")
    assert not [w for w in checks.scenario_warnings(high, None) if "below the eq.-(7)" in w]
    assert predict(high)["P_SNR"] == 1.0


def test_power_warnings() -> None:
    (w,) = checks.scenario_warnings(scen("scan.transmit_power_W=11"), None)
    assert "scan.transmit_power_W: 11 W" in w and "10 W sanity bound" in w
    assert checks.scenario_warnings(scen("scan.transmit_power_W=10"), None) == []
    (w,) = checks.scenario_warnings(scen("scan.spiral_pitch_urad=300"), None)
    assert "eq. (7)" in w and "spiral_pitch_urad" in w
    (w,) = checks.scenario_warnings(scen("scan.spiral_pitch_urad=30000"), None)
    assert "not finite" in w or "e+" in w


def test_peak_bytes_layout() -> None:
    sliding = scen()
    samples = PIECE + sliding.window_samples
    want = (
        checks.BASE_BYTES
        + checks.BYTES_PER_SAMPLE * samples
        + checks.BYTES_PER_WINDOW_END * PIECE
        + checks.jitter_bytes(sliding)
    )
    assert checks.peak_bytes(sliding) == want
    assert checks.peak_bytes(sliding, workers=3) == 3 * want
    block = scen('detector.snr_averaging="block"')
    n = block.window_samples
    step = (PIECE // n) * n
    assert checks.peak_bytes(block) == (
        checks.BASE_BYTES
        + checks.BYTES_PER_SAMPLE * (step + n)
        + checks.BYTES_PER_WINDOW_END * (step // n)
        + checks.jitter_bytes(block)
    )


def test_memory_warning_and_refusal(monkeypatch: pytest.MonkeyPatch) -> None:
    # 3e7 samples a window (and epsilon 20, a warning of its own)
    big = scen("detector.sample_rate_kHz=1000", "detector.snr_window_s=30")
    assert checks.peak_bytes(big) > checks.WARN_BYTES
    monkeypatch.setattr(checks, "physical_memory_bytes", lambda: 64 << 30)
    (w,) = [w for w in checks.scenario_warnings(big, "windowed") if "memory" in w]
    assert "estimated peak memory" in w and "above 2.0 GiB a worker" in w
    assert "detector.snr_window_s" in w
    with pytest.raises(InputError, match=r"exceeds the physical memory of 64\.0 GiB; refusing"):
        checks.scenario_warnings(big, "windowed", workers=32)
    # unknown physical memory: the hard limit
    monkeypatch.setattr(checks, "physical_memory_bytes", lambda: None)
    with pytest.raises(InputError, match=r"hard limit of 16\.0 GiB"):
        checks.scenario_warnings(big, "full", workers=8)
    # all workers above half the machine
    monkeypatch.setattr(checks, "physical_memory_bytes", lambda: 2 << 30)
    (w,) = checks.scenario_warnings(scen(), "windowed", workers=3)
    assert "above half the physical memory" in w
    assert not [w for w in checks.scenario_warnings(big, None) if "memory" in w]  # closed form


def test_physical_memory_is_read() -> None:
    phys = checks.physical_memory_bytes()
    assert phys is None or phys > 1 << 20


def test_full_sampling_time_warning() -> None:
    wide = scen("scan.fou_mrad=5")  # about 2.6e9 samples a field
    assert checks.scenario_warnings(wide, "windowed") == []
    (w,) = checks.scenario_warnings(wide, "full")
    assert "--sampling full" in w and "min a field" in w


def test_peak_estimate_bounds_the_measured_piece_memory() -> None:
    """The estimate (without the interpreter's base) is above what tracemalloc measures
    for a trial in both sampling modes, and the measured peak does not grow with the field."""
    peaks = {}
    for label, sc, sampling in (
        ("windowed", fast_scenario(), "windowed"),
        ("full, small field", fast_scenario("scan.fou_mrad=0.1"), "full"),
        ("full, 9x the field", fast_scenario(), "full"),
    ):
        cfg = EngineConfig.from_scenario(sc, sampling=sampling, seed=1)
        tracemalloc.start()
        try:
            simulate_trial(cfg, 0, EventRecorder())
            peaks[label] = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert peaks[label] < checks.peak_bytes(sc) - checks.BASE_BYTES, (label, peaks)
    assert peaks["full, 9x the field"] < 1.5 * peaks["full, small field"], peaks


def test_psd_file_unreadable_for_another_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    psd = tmp_path / "j.csv"

    def refuse(path: object) -> object:
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(checks, "from_psd_file", refuse)
    sc = fast_scenario(f"vibration.psd_file={psd}")
    with pytest.raises(InputError, match=r"j\.csv: cannot read \(Permission denied\)"):
        checks.check_engine_inputs(sc)


@pytest.mark.parametrize(
    "overrides", [(), ("vibration.bandwidth_Hz=5",), ("vibration.bandwidth_Hz=0.01",)]
)
def test_jitter_estimate_bounds_the_generator(overrides: tuple[str, ...]) -> None:
    """The jitter estimate is above what tracemalloc measures for building the generator,
    its skip-bound gain and one detector piece of both axes; and it is small (the
    polyphase design at 0.01 Hz would need tens of GB: that path is not taken)."""
    from acqsim.physics.vibration.model import VibrationModel
    from acqsim.streams import BlockStream, stream_key

    sc = scen(*overrides)
    samples = PIECE + sc.window_samples
    tracemalloc.start()
    try:
        m = VibrationModel(sc.vibration_std, sc.vibration_bandwidth_Hz, sc.sample_rate_Hz)
        m.operator_norm()
        m.window(
            BlockStream(stream_key(1, 0)), BlockStream(stream_key(1, 1)), 10**9, 10**9 + samples
        )
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = checks.jitter_bytes(sc)
    assert peak < est < 200 * 1024**2, (peak, est)


@pytest.mark.parametrize(
    "overrides",
    [
        (),
        ("scan.fou_mrad=0.3", "pointing.initial_error_std_mrad=0.25"),
        ("mission.mode=dual-scan",),
        ("scan.fou_mrad=3",),
    ],
)
def test_work_estimate_bounds_the_measured_samples(overrides: tuple[str, ...]) -> None:
    """The expected work is above the measured samples a trial, by less than 3x.

    60 trials, seed 5; measured at the commit that added the estimate: estimate /
    measured = 2.66, 2.66, 2.55 and 1.63 for these four set-ups (the last field stops at
    the acquisition, and the pi R^2 / (d v) term counts the whole disc of the skip radius).
    """
    from acqsim.runner.run import run

    sc = scen(*overrides)
    cfg = EngineConfig.from_scenario(sc, sampling="windowed")
    w = checks.work_estimate(sc, "windowed", skip_radius=cfg.skip.radius)
    measured = run(sc, trials=60, seed=5)
    samples = float(measured.trials["samples"].mean())
    assert samples <= w.samples_per_trial <= 3.0 * samples
    assert w.fields == pytest.approx(float(measured.trials["fields"].mean()), rel=0.25)


def test_full_sampling_estimate_is_every_sample() -> None:
    sc = scen("scan.fou_mrad=0.1", "pointing.initial_error_std_mrad=0.08")
    w = checks.work_estimate(sc, "full")
    assert w.samples_per_field == pytest.approx(w.field_s * sc.sample_rate_Hz, rel=1e-12)


def test_work_beyond_reach_is_refused_unless_forced() -> None:
    year_long = scen("scan.fou_mrad=60", "scan.speed_urad_per_s=1")
    with pytest.raises(InputError, match=r"a field lasts .* days \(more than a year\).*--force"):
        checks.scenario_warnings(year_long, "windowed")
    checks.scenario_warnings(year_long, "windowed", force=True)  # forced: no refusal
    # every sample of a 10 mrad field: about 1e10 samples a field
    big = scen("scan.fou_mrad=10")
    with pytest.raises(
        InputError, match=r"expected work .* detector samples a trial.*exceeds 1e\+10"
    ):
        checks.scenario_warnings(big, "full")
    assert checks.work_estimate(big, "windowed").samples_per_trial < 1e7  # windowed: fine
    checks.scenario_warnings(big, "windowed")
    checks.scenario_warnings(scen(), None)  # the closed form alone is never refused


def test_work_estimate_counts_the_multirate_jitters_fixed_work_a_field(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Multi-rate jitter's fixed work a field: grid chunks, or direct convolution.

    Table 1 under the shipped 1 Hz Gauss-Markov PSD (five bands; the four of 1067-2048
    taps at L = 6 .. 1600 on the FFT grid, whose first window computes whole chunks, the
    last direct): counted in FFT points a field, and a refusal names it. Fields of a few samples under 0.1 Hz jitter: the band convolves directly (its
    128 taps for the few values a field needs), a few points' worth.
    """
    from acqsim.physics.vibration.model import field_start_points
    from acqsim.physics.vibration.psd import from_psd_file

    long_fields = scen("vibration.preset=lowfreq-gauss-markov-1Hz")
    w = checks.work_estimate(long_fields, "windowed")
    samples = int(math.floor(w.field_s * long_fields.sample_rate_Hz)) + 1
    points = field_start_points(
        long_fields.vibration_std,
        long_fields.vibration_bandwidth_Hz,
        long_fields.sample_rate_Hz,
        from_psd_file(long_fields.psd_file),
        field_samples=samples,
    )
    assert points > 50_000
    assert w.field_start_samples == points * checks.SAMPLES_PER_FFT_POINT
    assert w.samples_per_trial == w.fields * (w.samples_per_field + w.field_start_samples)
    # below the fixed work alone, which the windowed estimate keeps
    monkeypatch.setattr(checks, "MAX_TRIAL_SAMPLES", w.fields * w.field_start_samples / 2)
    with pytest.raises(InputError, match=r"jitter's fixed work of .* samples' worth"):
        checks.check_work(long_fields, "windowed")
    monkeypatch.undo()

    tiny = scen("vibration.bandwidth_Hz=0.1", "scan.fou_mrad=0.01", "scan.speed_urad_per_s=100000")
    t = checks.work_estimate(tiny, "windowed")
    assert t.samples_per_field < 10 and 0 < t.field_start_samples < 10
    assert checks.work_estimate(scen(), "windowed").field_start_samples == 0.0  # polyphase


def test_cli_refuses_work_beyond_reach_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from acqsim.cli import main

    args = ["run", str(MEDIUM), "--set", "scan.fou_mrad=60", "--set", "scan.speed_urad_per_s=1"]
    assert main([*args, "--trials", "2", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "more than a year" in err and "--force" in err

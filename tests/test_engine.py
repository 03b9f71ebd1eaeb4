"""The mission engine: event logs, bookkeeping, forced detections, windowed = full."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from acqsim.engine import kernel
from acqsim.engine.config import EngineConfig
from acqsim.engine.mission import simulate_trial
from acqsim.io.events import EventRecorder
from acqsim.scan import spiral
from acqsim.scenario.model import Scenario, link_budget, load_scenario
from paths import MEDIUM, WEAK

# A small mission (field of ~18 s, 1.8e5 samples) that `full` sampling can afford:
# Table 1 ten times faster: epsilon = v T_stat / (tau d) = 100 * 0.1 / 15 = 0.67,
# and the jitter bandwidth and turbulence coherence scaled with T_stat, so that an
# averaging window holds as many independent jitter and turbulence values.
SMALL = {
    "pointing.initial_error_std_mrad": 0.1,
    "scan.fou_mrad": 0.13,
    "scan.speed_urad_per_s": 100.0,
    "detector.snr_window_s": 0.1,
    "vibration.bandwidth_Hz": 1000.0,
    "turbulence.coherence_time_ms": 1.0,
}


def scenario(path: Path = MEDIUM, **over: Any) -> Scenario:
    return load_scenario(path, {k.replace("__", "."): v for k, v in over.items()})


def events_of(cfg: EngineConfig, trials: range) -> tuple[pd.DataFrame, list[Any]]:
    rec = EventRecorder()
    results = [simulate_trial(cfg, t, rec) for t in trials]
    return rec.table().to_pandas(), results


# ------------------------------------------------------------- event log ---


@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
def test_event_order_and_energy_bookkeeping(mode: str) -> None:
    """Order of events per terminal, and final energy = P_t t_transmit + n_resets E_a (per terminal)."""
    sc = scenario(
        MEDIUM,
        **{k.replace(".", "__"): v for k, v in SMALL.items()},
        mission__mode=mode,
        reset__energy_J=2.5,
        reset__duration_s=7.0,
    )
    cfg = EngineConfig.from_scenario(sc, seed=11)
    df, results = events_of(cfg, range(30))
    assert any(r.resets > 0 for r in results)  # the test covers resets
    for trial, ev in df.groupby("trial"):
        res = results[int(trial)]
        assert ev["event"].iloc[-1] == "acquired"
        total = 0.0
        for term in cfg.links:
            mine = ev[
                (ev["terminal"] == term)
                & ev["event"].isin(["field_start", "field_end", "reset_start", "reset_end"])
            ]
            seq = mine["event"].tolist()
            # field_start, field_end, (reset_start, reset_end, field_start, field_end)*
            assert seq[0] == "field_start" and seq[-1] == "field_end"
            for a, b in itertools.pairwise(seq):
                assert (a, b) in {
                    ("field_start", "field_end"),
                    ("field_end", "reset_start"),
                    ("reset_start", "reset_end"),
                    ("reset_end", "field_start"),
                }
            starts = mine[mine["event"] == "field_start"]["t_s"].to_numpy()
            ends = mine[mine["event"] == "field_end"]["t_s"].to_numpy()
            resets = mine[mine["event"] == "reset_start"]["t_s"].to_numpy()
            reset_ends = mine[mine["event"] == "reset_end"]["t_s"].to_numpy()
            assert np.allclose(reset_ends - resets, 7.0)
            transmit = float(np.sum(ends - starts))
            expected = cfg.transmit_power_W * transmit + 2.5 * len(resets)
            last = mine["terminal_energy_J"].iloc[-1]
            assert last == pytest.approx(expected, rel=1e-12)
            assert len(resets) == res.resets
            total += expected
            # a failed field lasts the whole spiral
            full_fields = ends[:-1] - starts[:-1]
            assert np.allclose(full_fields, cfg.field_duration_s)
        assert res.energy_J == pytest.approx(total, rel=1e-12)
        assert ev["energy_J"].iloc[-1] == pytest.approx(total, rel=1e-12)
        assert ev["t_s"].iloc[-1] == pytest.approx(res.time_s)


def test_dual_scan_race_stops_both() -> None:
    """In dual-scan the first acquisition ends the field of both terminals at the same instant."""
    sc = scenario(
        MEDIUM, **{k.replace(".", "__"): v for k, v in SMALL.items()}, mission__mode="dual-scan"
    )
    cfg = EngineConfig.from_scenario(sc, seed=5)
    df, results = events_of(cfg, range(20))
    winners = set()
    for trial, ev in df.groupby("trial"):
        last_field = ev["field"].max()
        ends = ev[(ev["event"] == "field_end") & (ev["field"] == last_field)]
        assert len(ends) == 2 and ends["t_s"].nunique() == 1
        acq = ev[ev["event"] == "acquired"]
        winners.add(int(acq["terminal"].iloc[0]))
        det = ev[
            (ev["event"] == "detect") & (ev["field"] == last_field) & ev["in_fov"].astype(bool)
        ]
        assert det["t_s"].min() == pytest.approx(acq["t_s"].iloc[0])
        assert results[int(trial)].winner == int(acq["terminal"].iloc[0])
    assert winners == {1, 2}  # both terminals win some races


def _first_crossing_bruteforce(sc: Scenario, rho: float, theta: float) -> float:
    """Independent evaluation: sample the noiseless SNR along the path, first window >= Q."""
    cfg = EngineConfig.from_scenario(sc)
    budget = link_budget(sc)
    fs = sc.sample_rate_Hz
    n_win = sc.window_samples
    # coarse search for the first time the beam is within 1.1 tau d
    t_coarse = np.arange(0.0, cfg.field_duration_s, 0.05)
    dist = spiral.distance(t_coarse, rho, theta, sc.pitch, sc.speed)
    t0 = t_coarse[np.argmax(dist < 1.1 * sc.coverage * sc.pitch)] - 2.0
    n = np.arange(int(t0 * fs), int((t0 + 30.0) * fs))
    x, y = spiral.position(n / fs, sc.pitch, sc.speed)
    phi = np.hypot(x - rho * math.cos(theta), y - rho * math.sin(theta))
    snr = budget.snr(cfg.transmit_power_W, budget.gain(phi, sc.divergence), sc.turbulence_scale)
    avg = np.convolve(snr, np.ones(n_win) / n_win, mode="full")[: snr.size]
    hit = np.flatnonzero(avg[n_win - 1 :] >= sc.snr_threshold)
    assert hit.size, "no crossing in the search range"
    return float(n[hit[0] + n_win - 1] / fs)


@pytest.mark.parametrize("cross_track_frac", [0.0, 0.3, 0.49])
def test_forced_detection_at_known_time(cross_track_frac: float) -> None:
    """Noiseless, receiver pinned: detection at the first sample whose 5-sample mean reaches Q."""
    sc = scenario(
        MEDIUM,
        vibration__std_urad=0.0,
        turbulence__rytov_variance=0.0,
        detector__snr_window_s=0.0005,
        detector__field_detection_probability=1.0,
    )
    theta = 1.234
    k = 20  # receiver near the arm of revolution 20, offset outward by a fraction of d
    rho = sc.pitch * (theta / (2 * math.pi) + k) + cross_track_frac * sc.pitch
    cfg = EngineConfig.from_scenario(sc, force_receiver=(rho, theta))
    df, results = events_of(cfg, range(1))
    expected = _first_crossing_bruteforce(sc, rho, theta)
    det = df[df["event"] == "detect"]
    assert len(det) == 1 and results[0].fields == 1
    assert det["t_s"].iloc[0] == pytest.approx(expected, abs=1.5 / sc.sample_rate_Hz)
    assert results[0].energy_J == pytest.approx(cfg.transmit_power_W * expected, rel=1e-6)


def test_receiver_beyond_reach_is_never_found_with_persistent_error() -> None:
    """redraw_each_field = false and a receiver outside U + reach: the trial ends unacquired."""
    sc = scenario(
        MEDIUM,
        pointing__redraw_each_field=False,
        vibration__std_urad=0.0,
        turbulence__rytov_variance=0.0,
    )
    cfg = EngineConfig.from_scenario(sc, force_receiver=(sc.fou * 1.5, 0.3))
    res = simulate_trial(cfg, 0)
    assert not res.acquired and res.fields == 1


# ------------------------------------------------------- windowed = full ---


def _compare(sc: Scenario, trials: int, seed: int) -> tuple[int, int, list[int]]:
    win = EngineConfig.from_scenario(sc, sampling="windowed", seed=seed)
    full = EngineConfig.from_scenario(sc, sampling="full", seed=seed)
    agree = 0
    bad: list[int] = []
    for t in range(trials):
        a = simulate_trial(win, t)
        b = simulate_trial(full, t)
        same = (
            a.acquisition_field == b.acquisition_field
            and a.winner == b.winner
            and abs(a.time_s - b.time_s) <= 1.0 / sc.sample_rate_Hz + 1e-9
            and a.fov_snr_ok == b.fov_snr_ok
        )
        agree += same
        if not same:
            bad.append(t)
    return agree, trials, bad


@pytest.mark.parametrize("trials", [150, pytest.param(500, marks=pytest.mark.slow)])
def test_windowed_equals_full_trial_by_trial(trials: int) -> None:
    """Same acquisition field and time (within one sample) in >= 99.9 % of the trials (150;
    the target's 500 under slow): every one of them at these counts.

    Weak turbulence, so that the skip radius (concentration bound, ~37 urad) is
    well inside the FOU and windowed sampling really skips.
    """
    sc = scenario(WEAK, **{k.replace(".", "__"): v for k, v in SMALL.items()})
    cfg = EngineConfig.from_scenario(sc)
    assert cfg.skip.radius < 0.5 * sc.fou  # skipping is exercised
    agree, n, bad = _compare(sc, trials, seed=2024)
    assert agree / n >= 0.999, f"trials that differ: {bad}"


@pytest.mark.parametrize("averaging", ["sliding", "block"])
@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
def test_skip_bound_stress_near_threshold(averaging: str, mode: str) -> None:
    """Near the threshold (epsilon = 1.33, P_SNR well below 1) no crossing found by
    `full` is missed by `windowed`: every detect event and every field's SNR outcome agree."""
    over = {k.replace(".", "__"): v for k, v in SMALL.items()}
    over.update(
        detector__snr_window_s=0.2,
        detector__snr_averaging=averaging,
        detector__field_detection_probability=1.0,
        mission__mode=mode,
    )
    sc = scenario(WEAK, **over)
    win = EngineConfig.from_scenario(sc, sampling="windowed", seed=77)
    full = EngineConfig.from_scenario(sc, sampling="full", seed=77)
    ew, _ = events_of(win, range(60))
    ef, _ = events_of(full, range(60))
    cols = ["trial", "field", "link", "event"]
    dw = ew[ew["event"] == "detect"][[*cols, "t_s"]].reset_index(drop=True)
    df = ef[ef["event"] == "detect"][[*cols, "t_s"]].reset_index(drop=True)
    assert len(df) > 20
    pd.testing.assert_frame_equal(dw, df, check_exact=False, atol=1.0 / sc.sample_rate_Hz)
    ok_w = ew[ew["event"] == "field_end"]["snr_ok"].to_numpy()
    ok_f = ef[ef["event"] == "field_end"]["snr_ok"].to_numpy()
    assert np.array_equal(ok_w, ok_f)
    assert 0.2 < ok_f.mean() < 0.98  # near the threshold: crossings are marginal
    assert (
        ew[ew["event"] == "field_end"]["samples"].sum()
        < ef[ef["event"] == "field_end"]["samples"].sum()
    )


# ------------------------------------------------ fast kernel = reference ---


def _stretches(cfg: EngineConfig, rng: np.random.Generator, count: int) -> list[tuple[int, int]]:
    last = cfg.field_samples - 1
    out = []
    for _ in range(count):
        e0 = int(rng.integers(0, last - 1))
        e1 = min(last, e0 + int(rng.integers(0, 3 * 128_000)))
        out.append((e0, e1))
    return out


@pytest.mark.parametrize(
    ("path", "over"),
    [
        (MEDIUM, {}),
        (MEDIUM, {"detector__snr_averaging": "block"}),
        (WEAK, {"turbulence__rytov_variance": 0.0}),  # constant h_c
        (MEDIUM, {k.replace(".", "__"): v for k, v in SMALL.items()}),
    ],
)
def test_fast_kernel_equals_reference_on_random_stretches(path: Path, over: dict[str, Any]) -> None:
    """numba path = NumPy reference: the same crossing and the same averages to 1e-12.

    Random stretches of random link-fields, and stretches around the receiver
    (the beam passes it, so windows near and above Q-bar occur). The fast path
    stops at the first crossing; up to it every average must agree with the
    reference to 1e-12 relative, or 1e-12 Q-bar absolute (a window mean is a
    difference of running sums, so a tiny mean after large ones carries the
    rounding of the large ones). The two paths sum the jitter FIR and the
    Hermite terms in different orders (a matrix product in NumPy, a loop in
    the kernel): single roundings, about 1e-16 relative per sample.
    """
    sc = scenario(path, **over)
    cfg = EngineConfig.from_scenario(sc, kernel="numba")
    rng = np.random.default_rng(5)
    crossings = 0
    worst = 0.0
    from acqsim.engine.link import LinkField

    for trial in range(6):
        lf = LinkField(cfg, trial, 0, 1)
        spans = _stretches(cfg, rng, 3) + list(lf.pieces[:3])
        for e0, e1 in spans:
            fast = lf.evaluate_fast(e0, e1)
            ref = lf.evaluate_reference(e0, e1)
            assert fast.crossing == ref.crossing
            k = fast.averages.size
            if ref.crossing is None:
                assert k == ref.averages.size
            else:
                crossings += 1
                assert fast.end(k - 1) == ref.crossing
            np.testing.assert_allclose(
                fast.averages, ref.averages[:k], rtol=1e-12, atol=1e-12 * cfg.scenario.snr_threshold
            )
            worst = max(
                worst, _relative_gap(fast.averages, ref.averages[:k], cfg.scenario.snr_threshold)
            )
            assert fast.samples <= ref.samples
    print(f"largest |fast - reference| / max(|reference|, Q-bar): {worst:.1e}")
    if path == MEDIUM and not over:
        assert crossings > 0  # the threshold test itself was exercised


def _relative_gap(a: np.ndarray, b: np.ndarray, q: float) -> float:
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), q)))


def test_kernel_switch_gives_identical_trials() -> None:
    """ACQSIM_KERNEL=numpy (reference) and numba (default): identical trial results."""
    sc = scenario(MEDIUM)
    fast = EngineConfig.from_scenario(sc, seed=9, kernel="numba")
    ref = EngineConfig.from_scenario(sc, seed=9, kernel="numpy")
    for t in range(3):
        a, b = simulate_trial(fast, t), simulate_trial(ref, t)
        assert (a.energy_J, a.time_s, a.fields, a.winner, a.fov_snr_ok) == (
            b.energy_J,
            b.time_s,
            b.fields,
            b.winner,
            b.fov_snr_ok,
        )
        assert a.samples <= b.samples


def test_one_sample_chunk_of_a_moving_receiver() -> None:
    """Regression (engine fuzzing: a fast spiral, a drifting receiver and a time limit ending a
    stretch one sample in): the receiver's track over a one-sample chunk is a one-element array,
    which the compiled kernel took for a constant and NumPy 2 refuses to make a float; the
    exponent is the offset's, and both kernels give the same trials."""
    beam, jitter = (np.array([1e-6]), np.array([2e-6])), (np.array([0.5e-6]), np.array([0.0]))
    coef = -2.0 / (8e-6) ** 2
    out = np.empty(1)
    kernel.offsets_exponent(beam, jitter, (np.array([3e-6]), np.array([-1e-6])), coef, out)
    assert out[0] == pytest.approx(((1.5e-6 - 3e-6) ** 2 + (2e-6 + 1e-6) ** 2) * coef, rel=1e-14)
    sc = scenario(
        MEDIUM,
        mission__time_limit_s=0.0290424,
        detector__snr_threshold_dB=3.0,
        detector__snr_window_s=0.001,
        detector__sample_rate_kHz=2.0,
        vibration__bandwidth_Hz=1.0,
        pointing__initial_error_std_mrad=0.023438,
        pointing__redraw_each_field=False,
        scan__divergence_urad=8.0,
        scan__spiral_pitch_urad=47.0,
        scan__coverage_factor=1.0,
        scan__fou_mrad=0.023438,
        scan__speed_urad_per_s=47000.0,
        motion__drift_y_urad_per_s=-2937.5,
    )
    fast = EngineConfig.from_scenario(sc, seed=7, kernel="numba")
    ref = EngineConfig.from_scenario(sc, seed=7, kernel="numpy")
    for t in range(2):
        a, b = simulate_trial(fast, t), simulate_trial(ref, t)
        assert (a.energy_J, a.time_s, a.fields, a.winner) == (
            b.energy_J,
            b.time_s,
            b.fields,
            b.winner,
        )


def test_kernel_env_switch(monkeypatch: pytest.MonkeyPatch) -> None:
    from acqsim.errors import InputError

    sc = scenario(WEAK)
    monkeypatch.setenv("ACQSIM_KERNEL", "numpy")
    assert EngineConfig.from_scenario(sc).kernel == "numpy"
    monkeypatch.setenv("ACQSIM_KERNEL", "cuda")
    with pytest.raises(InputError, match="ACQSIM_KERNEL"):
        EngineConfig.from_scenario(sc)
    monkeypatch.delenv("ACQSIM_KERNEL")
    assert EngineConfig.from_scenario(sc).kernel == "numba"


# ------------------------------------------------------ recorder and result ---


def test_misspelt_column_raises() -> None:
    from acqsim.engine.mission import Recorder

    cfg = EngineConfig.from_scenario(scenario(WEAK))
    rec = Recorder(cfg, 0, EventRecorder())
    rec.emit(1, "field_start", 0.0, rho_rad=1e-4)
    with pytest.raises(ValueError, match="rho_urad"):
        rec.emit(1, "field_start", 0.0, rho_urad=1e-4)
    with pytest.raises(ValueError, match="unknown event"):
        rec.emit(1, "field_begin", 0.0)


def test_recorder_owns_the_energy_account() -> None:
    from acqsim.engine.mission import Recorder

    cfg = EngineConfig.from_scenario(scenario(MEDIUM, mission__mode="dual-scan"))
    rec = Recorder(cfg, 0, None)
    rec.start_field(0, 0.0)
    assert rec.total_energy(2.0) == pytest.approx(2 * 2.0 * cfg.transmit_power_W)
    rec.end_field(3.0)
    rec.reset()
    expected = 3.0 * cfg.transmit_power_W + cfg.scenario.reset_energy_J
    assert rec.terminal_energies() == pytest.approx((expected, expected))
    assert rec.total_energy(10.0) == pytest.approx(2 * expected)  # not transmitting


def test_mission_process_value_is_the_trial_result() -> None:
    import simpy

    from acqsim.engine.mission import Recorder, TrialResult, _mission

    cfg = EngineConfig.from_scenario(scenario(WEAK), seed=4)
    env = simpy.Environment()
    proc = env.process(_mission(env, cfg, 1, Recorder(cfg, 1, None)))
    env.run()
    assert isinstance(proc.value, TrialResult)
    assert proc.value == simulate_trial(cfg, 1)


def test_low_frequency_jitter_configures_with_the_multirate_generator() -> None:
    # a 0.01 Hz band cannot be a polyphase FIR; the skip radius then uses only the
    # bounds that do not assume the FIR's finite memory, and a trial runs
    sc = load_scenario(MEDIUM, {"vibration.bandwidth_Hz": 0.01, "scan.fou_mrad": 0.15})
    cfg = EngineConfig.from_scenario(sc, seed=3)
    assert cfg.vibration.method == "multirate"
    assert math.isfinite(cfg.skip.radius) and cfg.skip.radius > 0.0
    assert "class" not in cfg.skip.method
    assert simulate_trial(cfg, 0).acquired


def _windowed_equals_full(sc: Scenario, trials: int) -> pd.DataFrame:
    """The per-trial outcomes of ``trials`` trials (seed 7), asserted the same windowed
    and in full."""
    from acqsim.runner.run import run

    cols = ["trial", "energy_J", "time_s", "fields", "resets", "winner"]
    a = run(sc, trials=trials, seed=7, sampling="windowed").trials[cols]
    b = run(sc, trials=trials, seed=7, sampling="full").trials[cols]
    assert a.equals(b), (a, b)
    return a


def test_fast_fine_scan_windowed_equals_full_regression() -> None:
    """Found by the engine fuzzing: at 4 urad a sample on an 8 urad pitch the 50-sample
    spiral nodes put the beam tens of urad off the spiral; both samplings then evaluated
    wrong positions and windowed (exact passes) disagreed with full. Nodes now follow the
    scan (scan.spiral.node_samples): windowed = full, trial by trial."""
    sc = load_scenario(
        MEDIUM,
        {
            "detector.snr_threshold_dB": 3.0,
            "detector.snr_window_s": 0.001,
            "detector.sample_rate_kHz": 2.0,
            "detector.field_detection_probability": 1.0,
            "turbulence.rytov_variance": 0.0,
            "turbulence.scale": 1.0,
            "vibration.std_urad": 0.0,
            "pointing.initial_error_std_mrad": 0.021484,
            "pointing.redraw_each_field": False,
            "scan.divergence_urad": 8.0,
            "scan.spiral_pitch_urad": 8.0,
            "scan.coverage_factor": 1.0,
            "scan.fou_mrad": 0.021484,
            "scan.speed_urad_per_s": 8000.0,
        },
    )
    # trial 1 met the wrong positions; trials 2 and 3 the hopeless stop (no pass within R)
    a = _windowed_equals_full(sc, 4)
    assert a["time_s"].iloc[1] == 0.003 and (a["winner"].iloc[2:] == 0).all()


def test_acquisition_time_is_the_crossings_own_regression() -> None:
    """Found by the nightly engine fuzzing: the acquisition time was the clock after the
    detector's chain of timeouts, whose rounding depends on the pieces evaluated, so
    windowed and full sampling ended a trial one ulp apart (0x1.e9e1b089a0275p-6 and
    ...274p-6 s, and the energy with it). It is now the crossing's own time, t0 + n / f_s:
    windowed = full bit for bit."""
    sc = load_scenario(
        MEDIUM,
        {
            "detector.snr_threshold_dB": 3.0,
            "detector.snr_window_s": 0.01,
            "detector.field_detection_probability": 1.0,
            "detector.snr_averaging": "block",
            "turbulence.rytov_variance": 0.0,
            "turbulence.scale": 1.0,
            "vibration.std_urad": 0.0,
            "pointing.initial_error_std_mrad": 0.03125,
            "pointing.redraw_each_field": False,
            "scan.pattern": "square-spiral",
            "scan.divergence_urad": 8.0,
            "scan.spiral_pitch_urad": 31.0,
            "scan.coverage_factor": 0.125,
            "scan.fou_mrad": 0.03125,
            "scan.speed_urad_per_s": 638.8794923962996,
            "reset.energy_J": 0.0,
        },
    )
    a = _windowed_equals_full(sc, 2)
    t = float(a["time_s"].iloc[1])  # acquired in its first field (t0 = 0) at sample 299
    assert a["fields"].iloc[1] == 1 and t == round(t * 1e4) / 1e4

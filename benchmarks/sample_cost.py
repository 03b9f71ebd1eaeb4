"""Cost per detector sample of the noise and the coherent-SNR step (Table 1 parameters).

Run ``python benchmarks/sample_cost.py``; prints JSON on stdout: the median over
repeats of the nanoseconds per generated detector sample for

* ``vibration_2axes``: :meth:`acqsim.physics.vibration.model.VibrationModel.window`
  (σ = 10 µrad, 100 Hz band, 10 kHz), both axes, random numbers included;
* ``turbulence``: :meth:`acqsim.physics.turbulence.TurbulenceModel.window`
  (α = 4.39, β = 2.56, γ = 0.5, coherence time 10 ms);
* ``snr_step``: ``snr = k exp(-2 φ²/ω²) h`` with ``φ² = (x - x0)² + (y - y0)²``
  followed by a trailing moving average over 10 000 samples (cumulative sum);
* ``total``: the three together.

Each repeat uses a fresh window of 2·10⁵ samples deep inside a field, so no
stream block is reused from the previous repeat.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
import scipy
from numpy.typing import NDArray

from acqsim.physics.turbulence import TurbulenceModel
from acqsim.physics.vibration.model import VibrationModel
from acqsim.scan import spiral
from acqsim.streams import BlockStream, stream_key

WINDOW = 200_000  # detector samples per window
AVERAGE = 10_000  # samples in the moving average (T_stat = 1 s at 10 kHz)
REPEATS = 61
FS = 10_000.0  # Hz
OMEGA = 25e-6  # rad, beam divergence
SPEED = 10e-6  # rad/s, scan speed (straight pass past the receiver)


def median_ns_per_sample(run: Callable[[int], object]) -> float:
    times = []
    for r in range(REPEATS):
        n0 = 10_000_000 + 3 * r * WINDOW  # mid-field, a fresh stretch each repeat
        t0 = time.perf_counter_ns()
        run(n0)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / WINDOW


def main() -> None:
    from acqsim.runner.shards import tune_allocator

    tuned = tune_allocator()  # as the engine's shards run (no fresh pages a window)
    vib = VibrationModel(10e-6, 100.0, FS)
    turb = TurbulenceModel(0.5, 4.39, 2.56, coherence_time_s=0.01, sample_rate_Hz=FS)
    sx, sy = BlockStream(stream_key(1, 0, 0, 0, 0)), BlockStream(stream_key(1, 0, 0, 0, 1))
    st = BlockStream(stream_key(1, 0, 0, 0, 2))

    t = np.arange(WINDOW) / FS
    beam_x = SPEED * (t - t[-1] / 2)  # nominal beam direction (rad)
    beam_y = np.full(WINDOW, 5e-6)
    x0, y0 = 0.0, 0.0  # receiver (line of sight)
    k = 10.0  # SNR at the beam centre (-)
    jx, jy = vib.window(sx, sy, 0, WINDOW)
    h = turb.window(st, 0, WINDOW)

    def snr_step(
        jx: NDArray[np.float64], jy: NDArray[np.float64], h: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        phi2 = (beam_x + jx - x0) ** 2 + (beam_y + jy - y0) ** 2
        snr = k * np.exp(phi2 * (-2.0 / OMEGA**2)) * h
        c = np.cumsum(snr)
        average: NDArray[np.float64] = (c[AVERAGE:] - c[:-AVERAGE]) * (1.0 / AVERAGE)
        return average

    def everything(n0: int) -> NDArray[np.float64]:
        ax, ay = vib.window(sx, sy, n0, n0 + WINDOW)
        return snr_step(ax, ay, turb.window(st, n0, n0 + WINDOW))

    # the engine's own stretch evaluation (positions + jitter + turbulence + SNR + window means)
    from pathlib import Path

    from acqsim.engine.config import EngineConfig
    from acqsim.engine.link import LinkField
    from acqsim.scenario.model import load_scenario

    root = Path(__file__).resolve().parents[1]
    cfg = EngineConfig.from_scenario(load_scenario(root / "scenarios" / "geo_ground_medium.toml"))
    link = LinkField(cfg, trial=0, fld=0, link=1)

    def engine_piece(n0: int) -> object:
        return link.evaluate(n0 + AVERAGE - 1, n0 + WINDOW - 1)

    def positions(n0: int) -> object:
        return spiral.sample_positions(n0, n0 + WINDOW, FS, cfg.scenario.pitch, cfg.scenario.speed)

    result = {
        "window_samples": WINDOW,
        "repeats": REPEATS,
        "ns_per_sample": {
            "vibration_2axes": round(
                median_ns_per_sample(lambda n0: vib.window(sx, sy, n0, n0 + WINDOW)), 2
            ),
            "turbulence": round(
                median_ns_per_sample(lambda n0: turb.window(st, n0, n0 + WINDOW)), 2
            ),
            "snr_step": round(median_ns_per_sample(lambda n0: snr_step(jx, jy, h)), 2),
            "total": round(median_ns_per_sample(everything), 2),
            "positions": round(median_ns_per_sample(positions), 2),
            "engine_evaluate": round(median_ns_per_sample(engine_piece), 2),
        },
        "vibration": {
            "upsample": vib.upsample,
            "low_rate_Hz": vib.low_rate_Hz,
            "taps": int(vib.taps.size),
            "taps_per_phase": vib.taps_per_phase,
        },
        "turbulence_interval_samples": turb.interval_samples,
        "allocator_tuned": tuned,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

"""Fig. 8 of the seed paper: dual-scan energy and P_SNR against scan speed.

Dual-scan, omega = 25 urad, tau = 1/2, U/kappa = 1.3, medium turbulence,
T_stat = 1 s; spiral pitches d = 30, 50, 70 urad; speeds chosen on a grid of
epsilon = v T_stat / (tau d). The paper quotes P_SNR = 0.992 at d = 30,
v = 10 urad/s; 99.2 % consistency at v = 16.9 and 23.2 urad/s (d = 50, 70);
96 % at v = 17.7, 29.0 and 41.5 urad/s (d = 30, 50, 70), i.e. epsilon about
0.67 and 1.18. Consistency here is P_SNR simulated / theoretical (2 tau = 1);
the speed where it crosses a level is interpolated linearly between points.

    python analysis/fig8.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

import math

import _common as c
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

PITCHES_FULL = (30.0, 50.0, 70.0)
PITCHES_QUICK = (30.0, 50.0)
EPS_FULL = (0.33, 0.5, 0.67, 0.85, 1.0, 1.2, 1.5, 2.0, 2.5)
EPS_QUICK = (0.67, 1.5)
PAPER_992 = {30.0: 10.0, 50.0: 16.9, 70.0: 23.2}
PAPER_96 = {30.0: 17.7, 50.0: 29.0, 70.0: 41.5}


def speed(eps: float, d: float, tau: float = 0.5, t_stat: float = 1.0) -> float:
    return round(eps * tau * d / t_stat, 4)


def overrides(d: float, v: float) -> dict[str, object]:
    return {"mission.mode": "dual-scan", "scan.spiral_pitch_urad": d, "scan.speed_urad_per_s": v}


def crossing(x: np.ndarray, y: np.ndarray, level: float) -> float:
    """First x where y (decreasing in x) falls to ``level``, linear between points."""
    for i in range(len(x) - 1):
        if y[i] >= level >= y[i + 1] and y[i] != y[i + 1]:
            return float(x[i] + (level - y[i]) * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))
    return math.nan


def main() -> None:
    args = c.parser(__doc__, full_trials=300).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    pitches = PITCHES_QUICK if args.quick else PITCHES_FULL
    eps = EPS_QUICK if args.quick else EPS_FULL
    points = [
        c.Point(
            f"d{d:g}-eps{e:g}",
            overrides(d, speed(e, d)),
            "medium",
            {"pitch_urad": d, "speed_urad_per_s": speed(e, d), "epsilon_grid": e},
        )
        for d in pitches
        for e in eps
    ]
    c.header("Fig. 8", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))
    c.write_csv(df, out / "fig8.csv")

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), layout="constrained")
    for i, d in enumerate(pitches):
        color = f"C{i}"
        sub = df[df["pitch_urad"] == d].sort_values("speed_urad_per_s")
        vmax = float(sub["speed_urad_per_s"].max())
        grid = np.linspace(0.8 * float(sub["speed_urad_per_s"].min()), vmax * 1.05, 80)
        axes[0].plot(
            grid,
            [c.theory(c.base().with_overrides(overrides(d, float(v))))["energy_J"] for v in grid],
            "-",
            color=color,
            lw=1.3,
            label=f"theory d={d:g} µrad",
        )
        c.errorbar(axes[0], sub["speed_urad_per_s"], sub, color=color, label=f"MC d={d:g} µrad")
        c.errorbar(
            axes[1],
            sub["speed_urad_per_s"],
            sub,
            "p_snr",
            color=color,
            fmt="o-",
            label=f"MC d={d:g} µrad",
        )
    axes[1].axhline(0.992, color="k", ls="--", lw=1, label="0.992")
    axes[1].axhline(0.96, color="0.4", ls=":", lw=1, label="0.96")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("dual-scan multi-field energy (J)")
    axes[1].set_ylabel("P_SNR (Wilson 95 % CI)")
    for ax, tag in zip(axes, "ab", strict=True):
        ax.set_xlabel("scan speed v (µrad/s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"({tag})")
    fig.suptitle(
        f"Fig. 8 — dual-scan against scan speed, τ = 1/2, U/κ = 1.3, T_stat = 1 s, "
        f"{trials} trials a point"
    )
    c.save(fig, out / "fig8.png")

    rows = []
    for d in pitches:
        sub = df[df["pitch_urad"] == d].sort_values("speed_urad_per_s")
        x = sub["speed_urad_per_s"].to_numpy(dtype=float)
        y = sub["consistency_p_snr"].to_numpy(dtype=float)
        v992, v96 = crossing(x, y, 0.992), crossing(x, y, 0.96)
        rows.append(
            {
                "pitch_urad": d,
                "v_at_99.2": v992,
                "eps_at_99.2": v992 / (0.5 * d),
                "v_at_96": v96,
                "eps_at_96": v96 / (0.5 * d),
            }
        )
        c.claim(
            f"d={d:g}: speed at 99.2 % P_SNR consistency",
            f"{PAPER_992[d]:g} µrad/s (ε={PAPER_992[d] / (0.5 * d):.2f})",
            f"{v992:.1f} µrad/s (ε={v992 / (0.5 * d):.2f})",
        )
        c.claim(
            f"d={d:g}: speed at 96 % P_SNR consistency",
            f"{PAPER_96[d]:g} µrad/s (ε={PAPER_96[d] / (0.5 * d):.2f})",
            f"{v96:.1f} µrad/s (ε={v96 / (0.5 * d):.2f})",
        )
    c.write_csv(pd.DataFrame(rows), out / "fig8-crossings.csv")
    at = df[(df["pitch_urad"] == 30.0) & np.isclose(df["speed_urad_per_s"], 10.05, atol=0.1)]
    if len(at):
        r = at.iloc[0]
        c.claim(
            "P_SNR at d=30, v≈10 (ε=0.67)",
            "0.992",
            f"{r['p_snr_sim']:.4f} [{r['p_snr_ci_low']:.4f}, {r['p_snr_ci_high']:.4f}] "
            f"at v={r['speed_urad_per_s']:g}",
        )


if __name__ == "__main__":
    main()

"""Fig. 7 of the seed paper: dual-scan energy and P_SNR against platform vibration.

Dual-scan, omega = 25 urad, d = 30 urad, tau = 1/2, U/kappa = 1.3, medium
turbulence; scan speeds v = 10, 20, 40, 80 urad/s with averaging times
T_stat = 1, 0.5, 0.25, 0.125 s (the same scan length v T_stat); vibration
sigma swept. (a) energy, log scale; (b) P_SNR, the probability that the
averaged SNR reaches the threshold (theory: 2 tau = 1).

    python analysis/fig7.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

import _common as c
import matplotlib.pyplot as plt
import numpy as np

SPEEDS_FULL = ((10.0, 1.0), (20.0, 0.5), (40.0, 0.25), (80.0, 0.125))
SPEEDS_QUICK = ((10.0, 1.0), (40.0, 0.25))
SIGMAS_FULL = (2.0, 5.0, 10.0, 15.0, 20.0)
SIGMAS_QUICK = (5.0, 15.0)


def overrides(v: float, t_stat: float, sigma: float) -> dict[str, object]:
    return {
        "mission.mode": "dual-scan",
        "scan.speed_urad_per_s": v,
        "detector.snr_window_s": t_stat,
        "vibration.std_urad": sigma,
    }


def main() -> None:
    args = c.parser(__doc__, full_trials=200).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    speeds = SPEEDS_QUICK if args.quick else SPEEDS_FULL
    sigmas = SIGMAS_QUICK if args.quick else SIGMAS_FULL
    points = [
        c.Point(
            f"v{v:g}-T{t:g}-sigma{s:g}",
            overrides(v, t, s),
            "medium",
            {"speed_urad_per_s": v, "t_stat_s": t, "sigma_urad": s},
        )
        for v, t in speeds
        for s in sigmas
    ]
    c.header("Fig. 7", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))
    c.write_csv(df, out / "fig7.csv")

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), layout="constrained")
    grid = np.linspace(0.0, max(sigmas) * 1.05, 80)
    for i, (v, t) in enumerate(speeds):
        color = f"C{i}"
        sub = df[df["speed_urad_per_s"] == v].sort_values("sigma_urad")
        label = f"v={v:g} µrad/s, T_stat={t:g} s"
        axes[0].plot(
            grid,
            [c.theory(c.base().with_overrides(overrides(v, t, s)))["energy_J"] for s in grid],
            "-",
            color=color,
            lw=1.3,
            label=f"theory {label}",
        )
        c.errorbar(axes[0], sub["sigma_urad"], sub, color=color, label=f"MC {label}")
        c.errorbar(
            axes[1],
            sub["sigma_urad"] + 0.15 * i,
            sub,
            "p_snr",
            color=color,
            label=f"MC {label}",
            fmt="o-",
        )
    axes[1].axhline(1.0, color="k", ls="--", lw=1, label="theory 2τ = 1")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("dual-scan multi-field energy (J)")
    axes[1].set_ylabel("P_SNR (Wilson 95 % CI)")
    for ax, tag in zip(axes, "ab", strict=True):
        ax.set_xlabel("platform vibration σ (µrad)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"({tag})")
    fig.suptitle(
        f"Fig. 7 — dual-scan against vibration, d = 30 µrad, τ = 1/2, U/κ = 1.3, "
        f"{trials} trials a point"
    )
    c.save(fig, out / "fig7.png")

    for v, t in speeds:
        sub = df[df["speed_urad_per_s"] == v].sort_values("sigma_urad")
        c.claim(
            f"v={v:g}, T_stat={t:g}: P_SNR over σ={sub['sigma_urad'].min():g}..."
            f"{sub['sigma_urad'].max():g}",
            "falls with σ and with shorter T_stat",
            " ".join(f"{x:.3f}" for x in sub["p_snr_sim"]),
        )
    cons = df.groupby("speed_urad_per_s")["consistency_energy"].mean()
    c.claim(
        "mean energy consistency by speed",
        "highest at v = 10",
        ", ".join(f"v={v:g}: {x:.1%}" for v, x in cons.items()),
    )


if __name__ == "__main__":
    main()

"""Table 2 of the seed paper: simulation consistency against epsilon = v T_stat/(tau d).

Dual-scan (as Fig. 8), omega = 25 urad, d = 30 urad, tau = 1/2, U/kappa = 1.3,
medium turbulence, T_stat = 1 s, v = epsilon tau d / T_stat; for both
averagings of the detector: ``sliding`` (trailing moving average checked at
every sample) and ``block`` (consecutive windows from the field's start).
The paper: 99.63, 97.64, 92.6, 85.3, 75.88, 63.86 % at epsilon = 0.5 ... 3.
Consistency: P_SNR simulated / theoretical (2 tau = 1), and 1 - |E - E_M|/E_M.

    python analysis/table2.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

import _common as c
import matplotlib.pyplot as plt

EPS_FULL = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
EPS_QUICK = (0.5, 2.0)
PAPER = dict(zip(EPS_FULL, (99.63, 97.64, 92.6, 85.3, 75.88, 63.86), strict=True))
AVERAGING = ("sliding", "block")


def overrides(eps: float, averaging: str) -> dict[str, object]:
    return {
        "mission.mode": "dual-scan",
        "scan.speed_urad_per_s": round(eps * 0.5 * 30.0, 4),
        "detector.snr_averaging": averaging,
    }


def main() -> None:
    args = c.parser(__doc__, full_trials=300).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    eps = EPS_QUICK if args.quick else EPS_FULL
    points = [
        c.Point(
            f"eps{e:g}-{a}",
            overrides(e, a),
            "medium",
            {"epsilon_target": e, "averaging": a, "paper_consistency_pct": PAPER[e]},
        )
        for e in eps
        for a in AVERAGING
    ]
    c.header("Table 2", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))
    c.write_csv(df, out / "table2.csv")

    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    ax.plot(eps, [PAPER[e] for e in eps], "ks--", label="paper (Table 2)")
    for i, a in enumerate(AVERAGING):
        sub = df[df["averaging"] == a].sort_values("epsilon_target")
        y = 100 * sub["consistency_p_snr"].to_numpy(dtype=float)
        lo = 100 * sub["p_snr_ci_low"].to_numpy(dtype=float)
        hi = 100 * sub["p_snr_ci_high"].to_numpy(dtype=float)
        ax.errorbar(
            sub["epsilon_target"] + 0.03 * i,
            y,
            yerr=[y - lo, hi - y],
            fmt="o-",
            color=f"C{i}",
            capsize=3,
            label=f"ours, P_SNR sim/theory, {a}",
        )
        ax.plot(
            sub["epsilon_target"],
            100 * sub["consistency_energy"],
            "x:",
            color=f"C{i}",
            label=f"ours, 1-|E-E_M|/E_M, {a}",
        )
    ax.set_ylim(0, 105)  # the energy consistency goes below zero at large ε (see the CSV)
    ax.set_xlabel("ε = v T_stat / (τ d)")
    ax.set_ylabel("simulation consistency (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(
        f"Table 2 — consistency against ε, dual-scan, d = 30 µrad, {trials} trials a point"
    )
    c.save(fig, out / "table2.png")

    print(f"  {'ε':>4} | paper % | P_SNR sliding | P_SNR block | energy sliding | energy block")
    for e in eps:
        r = {a: df[(df["epsilon_target"] == e) & (df["averaging"] == a)].iloc[0] for a in AVERAGING}
        print(
            f"  {e:4g} | {PAPER[e]:7.2f} | {100 * r['sliding']['consistency_p_snr']:13.2f} | "
            f"{100 * r['block']['consistency_p_snr']:11.2f} | "
            f"{100 * r['sliding']['consistency_energy']:14.2f} | "
            f"{100 * r['block']['consistency_energy']:12.2f}"
        )


if __name__ == "__main__":
    main()

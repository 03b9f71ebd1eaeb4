"""Fig. 5 of the seed paper: energy against the coverage factor tau for several P_V.

(a) scan-stare multi-field energy against tau for field detection
probabilities P_V, with d = d_opt(tau) (eq. 21), omega = 25 urad,
U/kappa = 1.3, medium turbulence; (b) box plot of the ratio of dual-scan to
scan-stare energy (batch means of 10 trials, pooled over P_V) against tau.

    python analysis/fig5.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

import _common as c
import matplotlib.pyplot as plt
import numpy as np

from acqsim.analysis.reading import load_run
from acqsim.runner.shards import trial_table
from acqsim.theory import pitch_opt

MODES = ("scan-stare", "dual-scan")
TAUS_FULL = (0.2, 0.3, 0.4, 0.5)
TAUS_QUICK = (0.3, 0.5)
PVS_FULL = (0.8, 0.95, 0.99)
PVS_QUICK = (0.95,)
BATCH = 10


def overrides(tau: float, p_v: float, mode: str) -> dict[str, object]:
    sigma = c.base().vibration_std
    d = pitch_opt(25e-6, sigma, tau) * 1e6
    return {
        "scan.coverage_factor": tau,
        "scan.spiral_pitch_urad": round(d, 3),
        "detector.field_detection_probability": p_v,
        "mission.mode": mode,
    }


def main() -> None:
    args = c.parser(__doc__, full_trials=200).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    taus = TAUS_QUICK if args.quick else TAUS_FULL
    pvs = PVS_QUICK if args.quick else PVS_FULL
    points = [
        c.Point(
            f"tau{t:g}-pv{p:g}-{m}",
            overrides(t, p, m),
            "medium",
            {"tau": t, "p_v": p, "pitch_urad": overrides(t, p, m)["scan.spiral_pitch_urad"]},
        )
        for t in taus
        for p in pvs
        for m in MODES
    ]
    c.header("Fig. 5", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))

    # batch-mean ratios dual / stare (trial k of both modes share the seed, not the randomness)
    boxes: dict[float, list[float]] = {t: [] for t in taus}
    for t in taus:
        for p in pvs:
            e = {}
            for m in MODES:
                tr = trial_table(load_run(out / "runs" / f"tau{t:g}-pv{p:g}-{m}").events)
                e[m] = tr["energy_J"].to_numpy(dtype=float)
            nb = max(1, min(len(e["scan-stare"]), len(e["dual-scan"])) // BATCH)
            size = min(len(e["scan-stare"]), len(e["dual-scan"])) // nb
            for b in range(nb):
                sl = slice(b * size, (b + 1) * size)
                boxes[t].append(float(e["dual-scan"][sl].mean() / e["scan-stare"][sl].mean()))
    df["ratio_batches"] = [";".join(f"{r:.4g}" for r in boxes[t]) for t in df["tau"]]
    c.write_csv(df, out / "fig5.csv")

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), layout="constrained")
    ax = axes[0]
    grid = np.linspace(0.15, 0.5, 60)
    for i, p in enumerate(pvs):
        color = f"C{i}"
        th = [
            c.theory(c.base().with_overrides(overrides(t, p, "scan-stare")))["energy_J"]
            for t in grid
        ]
        ax.plot(grid, th, "-", color=color, lw=1.3, label=f"theory P_V={p:g}")
        sub = df[(df["mode"] == "scan-stare") & (df["p_v"] == p)].sort_values("tau")
        c.errorbar(ax, sub["tau"], sub, color=color, label=f"MC P_V={p:g}")
    ax.set_xlabel("coverage factor τ (d = d_opt(τ))")
    ax.set_ylabel("scan-stare multi-field energy (J)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("(a) scan-stare")
    ax = axes[1]
    ax.boxplot([boxes[t] for t in taus], positions=list(range(len(taus))), widths=0.5)
    for i, p in enumerate(pvs):
        th = [
            c.theory(c.base().with_overrides(overrides(t, p, "dual-scan")))["energy_J"]
            / c.theory(c.base().with_overrides(overrides(t, p, "scan-stare")))["energy_J"]
            for t in taus
        ]
        ax.plot(
            range(len(taus)),
            th,
            "_",
            ms=22,
            mew=2,
            color=f"C{i}",
            label=f"theory Ẽ_M/E_M, P_V={p:g}",
        )
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xticks(range(len(taus)), [f"{t:g}" for t in taus])
    ax.set_xlabel("coverage factor τ")
    ax.set_ylabel(f"dual-scan / scan-stare energy (batch means of {BATCH})")
    ax.legend(fontsize=8)
    ax.set_title("(b) ratio of the two modes")
    fig.suptitle(
        f"Fig. 5 — energy against τ, ω = 25 µrad, U/κ = 1.3, medium turbulence, "
        f"{trials} trials a point"
    )
    c.save(fig, out / "fig5.png")

    allr = np.concatenate([np.asarray(v) for v in boxes.values()])
    stare = df[df["mode"] == "scan-stare"]
    mono = all(
        bool(np.all(np.diff(stare[stare["p_v"] == p].sort_values("tau")["energy_pred_J"]) < 0))
        for p in pvs
    )
    c.claim("energy decreases with τ (theory)", "yes", "yes" if mono else "no")
    sim_mono = [
        bool(np.all(np.diff(stare[stare["p_v"] == p].sort_values("tau")["energy_mean_J"]) < 0))
        for p in pvs
    ]
    c.claim(
        "energy decreases with τ (simulated means)",
        "yes",
        f"{sum(sim_mono)} of {len(pvs)} P_V curves monotone",
    )
    c.claim(
        "median dual/stare energy ratio",
        "below one",
        f"{np.median(allr):.3f} over {allr.size} batch ratios",
    )
    at = df[df["tau"] == 0.5].pivot_table(index="p_v", columns="mode", values="energy_mean_J")
    c.claim(
        "larger P_V lowers the energy (τ = 0.5, scan-stare, sim)",
        "yes",
        ", ".join(f"P_V={p:g}: {at.loc[p, 'scan-stare']:.1f} J" for p in at.index),
    )


if __name__ == "__main__":
    main()

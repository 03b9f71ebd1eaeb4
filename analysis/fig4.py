"""Fig. 4 of the seed paper: multi-field acquisition energy against the spiral pitch.

(a) scan-stare, (b) dual-scan; curves for combinations of turbulence (weak,
medium), beam divergence omega and coverage factor tau, U/kappa = 1.3; the
optimum pitch d_opt = sqrt(omega^2 + 4 sigma^2)/(2 tau) (eq. 21) is marked.
Theory: eqs. (19) and (34); simulation: acqsim.runner.run.run at each point.

    python analysis/fig4.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

import math

import _common as c
import matplotlib.pyplot as plt
import numpy as np

from acqsim.theory import pitch_opt

MODES = ("scan-stare", "dual-scan")
# (turbulence, omega urad, tau)
COMBOS_FULL = [
    ("medium", 25.0, 0.5),
    ("weak", 25.0, 0.5),
    ("medium", 40.0, 0.5),
    ("medium", 25.0, 0.3),
]
COMBOS_QUICK = [("medium", 25.0, 0.5)]
FACTORS_FULL = (0.5, 0.7, 1.0, 1.4, 2.0)  # pitch / d_opt
FACTORS_QUICK = (0.7, 1.4)


def overrides(omega: float, tau: float, pitch: float, mode: str) -> dict[str, object]:
    return {
        "scan.divergence_urad": omega,
        "scan.coverage_factor": tau,
        "scan.spiral_pitch_urad": round(pitch, 3),
        "mission.mode": mode,
    }


def main() -> None:
    args = c.parser(__doc__, full_trials=200).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    combos = COMBOS_QUICK if args.quick else COMBOS_FULL
    factors = FACTORS_QUICK if args.quick else FACTORS_FULL
    sigma = c.base().vibration_std
    points = []
    for turb, om, tau in combos:
        d0 = pitch_opt(om * 1e-6, sigma, tau) * 1e6
        for f in factors:
            for mode in MODES:
                name = f"{turb}-w{om:g}-tau{tau:g}-d{f:g}dopt-{mode}"
                points.append(
                    c.Point(
                        name,
                        overrides(om, tau, f * d0, mode),
                        turb,
                        {
                            "omega_urad": om,
                            "tau": tau,
                            "pitch_urad": round(f * d0, 3),
                            "pitch_over_dopt": f,
                            "d_opt_urad": d0,
                        },
                    )
                )
    c.header("Fig. 4", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))
    c.write_csv(df, out / "fig4.csv")

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), layout="constrained", sharey=True)
    for ax, mode in zip(axes, MODES, strict=True):
        for i, (turb, om, tau) in enumerate(combos):
            color = f"C{i}"
            sub = df[
                (df["mode"] == mode)
                & (df["turbulence"] == turb)
                & (df["omega_urad"] == om)
                & (df["tau"] == tau)
            ].sort_values("pitch_urad")
            d0 = float(sub["d_opt_urad"].iloc[0])
            grid = np.linspace(0.4 * d0, 2.1 * d0, 120)
            e = [
                c.theory(c.base(turb).with_overrides(overrides(om, tau, g, mode)))["energy_J"]
                for g in grid
            ]
            label = f"{turb}, ω={om:g} µrad, τ={tau:g}"
            ax.plot(grid, e, "-", color=color, lw=1.3, label=f"theory {label}")
            c.errorbar(ax, sub["pitch_urad"], sub, color=color, label=f"MC {label}")
            ax.axvline(d0, color=color, ls=":", lw=1)
        ax.set_xlabel("spiral pitch d (µrad)")
        ax.set_title(f"({'a' if mode == 'scan-stare' else 'b'}) {mode}; dotted: d_opt (eq. 21)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("multi-field acquisition energy (J)")
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"Fig. 4 — energy against spiral pitch, U/κ = 1.3, {trials} trials a point (95 % CI, CLT)"
    )
    c.save(fig, out / "fig4.png")

    print("  the paper quotes no numbers for Fig. 4; its claims, with ours:")
    for turb, om, tau in combos:
        for mode in MODES:
            sub = df[
                (df["mode"] == mode)
                & (df["turbulence"] == turb)
                & (df["omega_urad"] == om)
                & (df["tau"] == tau)
            ]
            best = sub.loc[sub["energy_mean_J"].idxmin()]
            at = sub[np.isclose(sub["pitch_over_dopt"], 1.0)]
            rel = float(at["energy_rel_error"].iloc[0]) if len(at) else math.nan
            c.claim(
                f"{turb} ω={om:g} τ={tau:g} {mode}: simulated minimum at d/d_opt",
                "1 (d_opt)",
                f"{best['pitch_over_dopt']:g} "
                f"(d_opt = {best['d_opt_urad']:.1f} µrad; sim/theory at d_opt "
                f"{'n/a' if not math.isfinite(rel) else f'{rel:+.1%}'})",
            )
    stare = df[df["mode"] == "scan-stare"].set_index(
        ["turbulence", "omega_urad", "tau", "pitch_over_dopt"]
    )
    dual = df[df["mode"] == "dual-scan"].set_index(stare.index.names)
    ratio = (dual["energy_mean_J"] / stare["energy_mean_J"]).dropna()
    th = (dual["energy_pred_J"] / stare["energy_pred_J"]).dropna()
    c.claim(
        "dual-scan / scan-stare energy",
        "nearly identical",
        f"simulated median {ratio.median():.3f}, theory {th.median():.4f}",
    )
    within = (df["energy_pred_J"] >= df["energy_ci_low_J"]) & (
        df["energy_pred_J"] <= df["energy_ci_high_J"]
    )
    c.claim(
        "theory inside the simulated 95 % CI",
        "consistent",
        f"{int(within.sum())} of {len(df)} points",
    )


if __name__ == "__main__":
    main()

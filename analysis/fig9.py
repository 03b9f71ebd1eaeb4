"""Fig. 9 of the seed paper: energy and time against the beam divergence.

Both modes, medium turbulence, U/kappa = 1.3, d = 30 urad, tau = 1/2,
v = 10 urad/s. Beaconless divergences 10-50 urad against a beacon 10-30 times
wider (here omega = 100-300 urad: 10-30 times the 10 urad lower limit; the
paper does not give the beacon range in numbers). The paper: average energy
107 J (beaconless) against 1881 J (beacon), the beaconless "only 6 %"; the
minimum at the smallest divergence; dual-scan time about half of scan-stare.
Averages are over omega uniform in each range, from the closed form (and the
simulated points' mean).

    python analysis/fig9.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

import _common as c
import matplotlib.pyplot as plt
import numpy as np

MODES = ("scan-stare", "dual-scan")
BEACONLESS = (10.0, 50.0)
BEACON = (100.0, 300.0)
OMEGAS_FULL = (10.0, 20.0, 30.0, 40.0, 50.0, 100.0, 200.0, 300.0)
OMEGAS_QUICK = (10.0, 40.0)


def overrides(omega: float, mode: str) -> dict[str, object]:
    return {"scan.divergence_urad": omega, "mission.mode": mode}


def theory_mean(lo: float, hi: float, mode: str, what: str = "energy_J") -> float:
    grid = np.linspace(lo, hi, 201)
    return float(
        np.mean([c.theory(c.base().with_overrides(overrides(w, mode)))[what] for w in grid])
    )


def main() -> None:
    args = c.parser(__doc__, full_trials=200).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    omegas = OMEGAS_QUICK if args.quick else OMEGAS_FULL
    points = [
        c.Point(f"w{w:g}-{m}", overrides(w, m), "medium", {"omega_urad": w})
        for w in omegas
        for m in MODES
    ]
    c.header("Fig. 9", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))
    c.write_csv(df, out / "fig9.csv")

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 5), layout="constrained")
    grid = np.geomspace(8.0, 330.0, 120)
    for a in (ax, ax2):
        a.axvspan(*BEACONLESS, color="orange", alpha=0.15, label="beaconless 10–50 µrad")
        a.axvspan(*BEACON, color="red", alpha=0.12, label="beacon 100–300 µrad")
    for i, m in enumerate(MODES):
        color = f"C{i}"
        th = [c.theory(c.base().with_overrides(overrides(w, m))) for w in grid]
        ax.plot(grid, [t["energy_J"] for t in th], "-", color=color, lw=1.4, label=f"theory {m}")
        ax2.plot(
            grid, [t["time_s"] / 3600 for t in th], "-", color=color, lw=1.4, label=f"theory {m}"
        )
        sub = df[df["mode"] == m].sort_values("omega_urad")
        x = sub["omega_urad"] * (1 + 0.03 * i)
        c.errorbar(ax, x, sub, color=color, label=f"MC {m}")
        c.errorbar(ax2, x, sub, "time", scale=3600.0, color=color, label=f"MC {m}")
    ax.set_yscale("log")
    ax.set_ylabel("multi-field acquisition energy (J)")
    ax2.set_ylabel("acquisition time (h)")
    ax2.set_ylim(0, None)
    for a, tag in ((ax, "(a) energy"), (ax2, "(b) time")):
        a.set_xscale("log")
        a.set_xlabel("beam divergence ω (µrad)")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7, loc="upper left")
        a.set_title(tag)
    fig.suptitle(
        f"Fig. 9 — against divergence, d = 30 µrad, τ = 1/2, U/κ = 1.3, v = 10 µrad/s, "
        f"{trials} trials a point (95 % CI, CLT)"
    )
    c.save(fig, out / "fig9.png")

    for m in MODES:
        bl, bc = theory_mean(*BEACONLESS, m), theory_mean(*BEACON, m)
        c.claim(
            f"{m}: mean energy beaconless / beacon (theory)",
            "107 J / 1881 J = 6 %",
            f"{bl:.1f} J / {bc:.0f} J = {bl / bc:.1%}",
        )
        sub = df[df["mode"] == m]
        sb = sub[(sub["omega_urad"] >= BEACONLESS[0]) & (sub["omega_urad"] <= BEACONLESS[1])]
        sc = sub[(sub["omega_urad"] >= BEACON[0]) & (sub["omega_urad"] <= BEACON[1])]
        if len(sb) and len(sc):
            c.claim(
                f"{m}: mean of the simulated points",
                "107 J / 1881 J",
                f"{sb['energy_mean_J'].mean():.1f} J / {sc['energy_mean_J'].mean():.0f} J "
                f"= {sb['energy_mean_J'].mean() / sc['energy_mean_J'].mean():.1%}",
            )
        best = sub.loc[sub["energy_mean_J"].idxmin(), "omega_urad"]
        c.claim(f"{m}: simulated minimum at ω", "ω_limit (smallest)", f"{best:g} µrad")
    t_ratio = (
        df[df["mode"] == "dual-scan"]["time_mean_s"].to_numpy()
        / df[df["mode"] == "scan-stare"]["time_mean_s"].to_numpy()
    )
    th_ratio = (
        c.theory(c.base().with_overrides(overrides(25.0, "dual-scan")))["time_s"]
        / c.theory(c.base().with_overrides(overrides(25.0, "scan-stare")))["time_s"]
    )
    c.claim(
        "dual-scan time / scan-stare time",
        "about 1/2",
        f"theory {th_ratio:.3f}, simulated median {np.median(t_ratio):.3f}",
    )
    e_ratio = (
        df[df["mode"] == "dual-scan"]["energy_mean_J"].to_numpy()
        / df[df["mode"] == "scan-stare"]["energy_mean_J"].to_numpy()
    )
    c.claim(
        "dual-scan / scan-stare energy",
        "curves almost overlap",
        f"simulated median {np.median(e_ratio):.3f}",
    )


if __name__ == "__main__":
    main()

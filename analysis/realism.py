"""Jitter spectrum and pointing-error shape: how far the Table-1 results move on real platforms.

Three studies (analysis/REALISM.md quotes their numbers):

(a) Table 1 (medium turbulence, scan-stare, sigma = 10 urad a axis) with a flat
    jitter band from 0.01 Hz to 1000 Hz: simulated P_SNR and energy against
    the closed form (which does not depend on the band).
(b) Fig. 7 re-run (dual-scan, v = 10 urad/s, T_stat = 1 s) with the
    low-frequency preset ``lowfreq-gauss-markov-1Hz`` (a Lorentzian with a
    1 Hz corner) beside the flat 100 Hz band, sigma = 5, 10, 20 urad.
(c) Closed form only (exact integration, acqsim.physics.pointing): E_M and E~_M
    against the axis ratio s_x / s_y and against the bias at a fixed total
    second moment E|offset|^2 = 2 kappa^2 (kappa = 1 mrad), at U = 1.3 mrad and
    at the numeric optimum U. (The simulated fields-inside-U fraction matches
    P_U in tests/test_pointing.py.)

    python analysis/realism.py --out OUTDIR [--trials N] [--quick] [--workers N]
"""

from __future__ import annotations

import math

import _common as c
import matplotlib.pyplot as plt
import pandas as pd

from acqsim import theory

BANDS_FULL = (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0)
BANDS_QUICK = (0.1, 100.0)
SIGMAS_FULL = (5.0, 10.0, 20.0)
SIGMAS_QUICK = (10.0,)
PRESET = "lowfreq-gauss-markov-1Hz"
KAPPA_MRAD = 1.0


def band_points(bands: tuple[float, ...]) -> list[c.Point]:
    return [
        c.Point(f"band-{b:g}Hz", {"vibration.bandwidth_Hz": b}, "medium", {"bandwidth_Hz": b})
        for b in bands
    ]


def fig7_points(sigmas: tuple[float, ...]) -> list[c.Point]:
    pts = []
    for s in sigmas:
        common = {"mission.mode": "dual-scan", "vibration.std_urad": s}
        pts.append(
            c.Point(
                f"fig7-flat-s{s:g}", common, "medium", {"spectrum": "flat 100 Hz", "sigma_urad": s}
            )
        )
        pts.append(
            c.Point(
                f"fig7-lowfreq-s{s:g}",
                {**common, "vibration.preset": PRESET},
                "medium",
                {"spectrum": PRESET, "sigma_urad": s},
            )
        )
        pts.append(
            c.Point(
                f"fig7-flat0.01-s{s:g}",
                {**common, "vibration.bandwidth_Hz": 0.01},
                "medium",
                {"spectrum": "flat 0.01 Hz", "sigma_urad": s},
            )
        )
    return pts


def _law_overrides(sx: float, sy: float, bx: float) -> dict[str, object]:
    return {
        "pointing.initial_error_std_x_mrad": sx,
        "pointing.initial_error_std_y_mrad": sy,
        "pointing.bias_x_mrad": bx,
    }


def shape_table() -> pd.DataFrame:
    """(c): closed-form energies against the axis ratio and the bias, total E|offset|^2 fixed."""
    base = c.base()
    rows = []
    k = KAPPA_MRAD
    for ratio in (1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0):
        sx = k * math.sqrt(2 * ratio**2 / (1 + ratio**2))
        sy = k * math.sqrt(2 / (1 + ratio**2))
        rows.append(("ratio", ratio, 0.0, sx, sy, 0.0))
    for frac in (0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9):
        s = k * math.sqrt(1 - frac)
        rows.append(("bias", 1.0, frac, s, s, k * math.sqrt(2 * frac)))
    out = []
    for kind, ratio, frac, sx, sy, bx in rows:
        # the Rayleigh case (ratio 1, no bias) through the x/y keys: a hair off isotropy keeps
        # the integration path; its energies equal the closed form to < 1e-12 (tests)
        sc = base.with_overrides(_law_overrides(sx, sy * (1 + 1e-15), bx))
        pt = theory.model_point(sc)
        opt = theory.optimum(sc)
        out.append(
            {
                "study": kind,
                "axis_ratio": ratio,
                "bias_fraction": frac,
                "std_x_mrad": sx,
                "std_y_mrad": sy,
                "bias_x_mrad": bx,
                "P_U": pt.p_u,
                "stare_energy_J": pt.stare_energy_J,
                "dual_energy_J": pt.dual_energy_J,
                "stare_time_h": pt.stare_time_s / 3600,
                "stare_fou_opt_mrad": opt["scan_stare"]["fou_rad"] * 1e3,
                "stare_energy_opt_J": opt["scan_stare"]["energy_J"],
                "dual_fou_opt_mrad": opt["dual_scan"]["fou_rad"] * 1e3,
                "dual_energy_opt_J": opt["dual_scan"]["energy_J"],
            }
        )
    return pd.DataFrame(out)


def main() -> None:
    args = c.parser(__doc__, full_trials=40).parse_args()
    out = c.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = c.trials_of(args)
    bands = BANDS_QUICK if args.quick else BANDS_FULL
    sigmas = SIGMAS_QUICK if args.quick else SIGMAS_FULL
    points = band_points(bands) + fig7_points(sigmas)
    c.header("Realism study", trials, len(points), args.quick)
    df = c.simulate(points, out, trials, args.seed, c.workers_of(args))
    c.write_csv(df, out / "realism_sim.csv")
    shapes = shape_table()
    c.write_csv(shapes, out / "realism_shape.csv")

    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5), layout="constrained")
    # (a) bandwidth
    a = df[df["point"].str.startswith("band-")].sort_values("bandwidth_Hz")
    th = c.theory(c.base())
    ax = axes[0, 0]
    c.errorbar(ax, a["bandwidth_Hz"], a, "p_snr", label="simulated P_SNR (Wilson 95 %)")
    ax.axhline(th["p_snr"], color="k", ls="--", lw=1, label="closed form 2τ = 1")
    ax.set_xscale("log")
    ax.set_xlabel("jitter bandwidth B (Hz), flat, σ = 10 µrad")
    ax.set_ylabel("P_SNR")
    ax.set_title("(a) P_SNR against jitter bandwidth, Table 1 scan-stare")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    c.errorbar(ax, a["bandwidth_Hz"], a, "energy", label="simulated energy (95 % CI)")
    ax.axhline(th["energy_J"], color="k", ls="--", lw=1, label="closed form E_M")
    ax.set_xscale("log")
    ax.set_xlabel("jitter bandwidth B (Hz)")
    ax.set_ylabel("scan-stare energy (J)")
    ax.set_title("(a) energy against jitter bandwidth")
    ax.legend(fontsize=8)
    # (b) Fig. 7 with a low-frequency spectrum
    ax = axes[1, 0]
    for i, spec in enumerate(("flat 100 Hz", PRESET, "flat 0.01 Hz")):
        sub = df[df["spectrum"] == spec].sort_values("sigma_urad")
        c.errorbar(
            ax, sub["sigma_urad"] + 0.3 * i, sub, "p_snr", color=f"C{i}", fmt="o-", label=spec
        )
    ax.axhline(1.0, color="k", ls="--", lw=1, label="closed form 2τ = 1")
    ax.set_xlabel("platform vibration σ (µrad)")
    ax.set_ylabel("dual-scan P_SNR (Wilson 95 %)")
    ax.set_title("(b) Fig. 7 re-run: P_SNR, flat 100 Hz vs low-frequency jitter")
    ax.legend(fontsize=8)
    # (c) pointing-error shape
    ax = axes[1, 1]
    r = shapes[shapes["study"] == "ratio"]
    b = shapes[shapes["study"] == "bias"]
    ax.plot(r["axis_ratio"], r["stare_energy_J"], "o-", label="E_M vs σx/σy (U = 1.3 mrad)")
    ax.plot(r["axis_ratio"], r["stare_energy_opt_J"], "s--", label="E_M vs σx/σy at U_opt")
    ax.plot(
        1 + b["bias_fraction"] * 7,
        b["stare_energy_J"],
        "^-",
        label="E_M vs bias share |b|²/E|x|² (x = 1 + 7 share)",
    )
    ax.set_xlabel("σx/σy (bias curve: 1 + 7 x bias share)")
    ax.set_ylabel("scan-stare energy (J), E|offset|² = 2 mrad² fixed")
    ax.set_title("(c) closed form, exact integration")
    ax.legend(fontsize=8)
    fig.suptitle(f"Jitter spectrum and pointing-error shape ({trials} trials a simulated point)")
    c.save(fig, out / "realism.png")

    for _, row in a.iterrows():
        c.claim(
            f"B = {row['bandwidth_Hz']:g} Hz: P_SNR",
            "2τ = 1 (independent of B)",
            f"{row['p_snr_sim']:.3f} [{row['p_snr_ci_low']:.3f}, {row['p_snr_ci_high']:.3f}]; energy "
            f"{row['energy_mean_J']:.1f} [{row['energy_ci_low_J']:.1f}, {row['energy_ci_high_J']:.1f}] J",
        )
    for _, row in df[df["point"].str.startswith("fig7-")].iterrows():
        c.claim(
            f"{row['spectrum']}, σ = {row['sigma_urad']:g}: P_SNR",
            "falls with σ",
            f"{row['p_snr_sim']:.3f} [{row['p_snr_ci_low']:.3f}, {row['p_snr_ci_high']:.3f}]; energy "
            f"{row['energy_mean_J']:.1f} [{row['energy_ci_low_J']:.1f}, {row['energy_ci_high_J']:.1f}] J",
        )
    print(shapes.to_string(index=False, float_format=lambda x: f"{x:.4g}"))


if __name__ == "__main__":
    main()

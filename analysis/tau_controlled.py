"""Fig. 5's tau < 1/2 question with controlled, paired intervals.

Table 1 medium, P_V = 0.95 (the scenario's), U = 1.3 kappa, d = d_opt(tau)
(eq. 21, so P_t is the same for every tau), scan-stare and dual-scan. Every
point runs the same trials with the same master seed (common random numbers);
each point's mean energy is the control-variate estimate of
docs/estimators.md and each tau is compared with tau = 1/2 by the paired,
controlled difference (``acqsim.analysis.cv.runs.paired_runs``).

    python analysis/tau_controlled.py --out OUTDIR [--trials N] [--quick]
"""

from __future__ import annotations

from pathlib import Path

import _common as c
import pandas as pd

from acqsim.analysis.cv.runs import paired_runs, run_cv_fields, run_model
from acqsim.runner.run import run
from acqsim.theory import model_point, pitch_opt

TAUS_FULL = (0.5, 0.45, 0.4, 0.35, 0.3)
TAUS_QUICK = (0.5, 0.4)
MODES = ("scan-stare", "dual-scan")
SEED = 5


def main() -> None:
    ap = c.parser(__doc__, full_trials=1000, quick_trials=8)
    args = ap.parse_args()
    trials = c.trials_of(args)
    taus = TAUS_QUICK if args.quick else TAUS_FULL
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for mode in MODES:
        ref = None
        for tau in taus:
            sc = c.base().with_overrides(
                {
                    "scan.coverage_factor": tau,
                    "scan.spiral_pitch_urad": round(pitch_opt(25e-6, 10e-6, tau) * 1e6, 3),
                    "mission.mode": mode,
                }
            )
            res = run(
                sc,
                trials=trials,
                seed=SEED,
                out=str(out / f"runs/{mode}-tau{tau}"),
                workers=c.workers_of(args),
                quiet=True,
            )
            p_t = res.config.transmit_power_W
            model = run_model(sc, SEED, p_t)
            cv = run_cv_fields(model, res.trials)["energy_J"]
            point = model_point(sc)
            closed = point.stare_energy_J if mode == "scan-stare" else point.dual_energy_J
            row = {
                "mode": mode,
                "tau": tau,
                "pitch_urad": sc.pitch * 1e6,
                "trials": trials,
                "closed_form_J": closed,
                "plain_mean_J": float(res.trials.energy_J.mean()),
                "cv_mean_J": cv["cv_mean"],
                "cv_lo_J": cv["cv_ci95"][0],
                "cv_hi_J": cv["cv_ci95"][1],
                "variance_reduction": cv["variance_reduction"],
                "p_snr_sim": res.p_snr,
            }
            if ref is None:
                ref = (model, res.trials)
                row.update(diff_J=0.0, diff_lo_J=0.0, diff_hi_J=0.0)
            else:
                d = paired_runs(model, res.trials, ref[0], ref[1])["energy_J"]
                row.update(
                    diff_J=d["cv_mean"], diff_lo_J=d["cv_ci95"][0], diff_hi_J=d["cv_ci95"][1]
                )
            rows.append(row)
            print(
                f"{mode:10s} tau={tau:4.2f} d={row['pitch_urad']:6.2f} urad  "
                f"E_M={closed:7.2f}  sim(cv)={row['cv_mean_J']:7.2f} "
                f"[{row['cv_lo_J']:.2f}, {row['cv_hi_J']:.2f}]  "
                f"vs tau=1/2: {row['diff_J']:+.2f} [{row['diff_lo_J']:+.2f}, {row['diff_hi_J']:+.2f}] J  "
                f"P_SNR {row['p_snr_sim']:.4f}",
                flush=True,
            )
    c.write_csv(pd.DataFrame(rows), out / "tau_controlled.csv")


if __name__ == "__main__":
    main()

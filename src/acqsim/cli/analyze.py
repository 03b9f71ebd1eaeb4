"""The ``acqsim analyze``, ``acqsim sweep`` and ``acqsim timeline`` subcommands."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from acqsim.cli.format import dump_json, fmt, table
from acqsim.cli.options import (
    RUN_OPTION_FLAGS,
    WORKERS_HELP,
    add_run_options,
    add_scenario_args,
    as_flags,
    positive_int,
    scenario_of,
)
from acqsim.errors import InputError

if TYPE_CHECKING:
    from acqsim.analysis.compare import SweepAnalysis
    from acqsim.runner.run import RunResult

# The analysis and runner modules (pandas, SciPy, the engine) are imported by the command
# that needs them, so that ``acqsim --help`` and ``acqsim predict`` start fast.

__all__ = ["cmd_analyze", "cmd_sweep", "cmd_timeline", "register"]

SWEEP_FLAGS = {"trials": "--trials", "out": "--out", "grid": "--param", **RUN_OPTION_FLAGS}


def register(sub: Any) -> None:
    """Add ``analyze``, ``sweep`` and ``timeline`` to the subcommands ``sub``."""
    p = sub.add_parser("analyze", help="simulation against the closed forms, from a run's logs")
    p.add_argument("run_dir", help="run directory (manifest + shards) or sweep directory")
    p.add_argument("--json", action="store_true", help="print JSON (SI units)")
    p.add_argument("--html", metavar="REPORT", help="write a self-contained HTML report")
    p.add_argument(
        "--plots",
        metavar="DIR",
        help="write the figures (PNG) and, for a sweep, analysis.csv here "
        "(default for a sweep: its _analysis folder)",
    )
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable or foreign shards")
    p.add_argument(
        "--base",
        type=int,
        default=0,
        help="sweep: the point every other point is compared with, trial by trial (default 0)",
    )
    p.set_defaults(handler=cmd_analyze)

    p = sub.add_parser("sweep", help="run a scenario over a grid of parameter values")
    add_scenario_args(p)
    p.add_argument("--param", action="append", metavar="SECTION.KEY", help="swept key (repeatable)")
    p.add_argument(
        "--values",
        action="append",
        metavar="LIST|START:STOP:STEP",
        help="values of the preceding --param: a,b,c or start:stop:step (stop included)",
    )
    p.add_argument("--trials", type=positive_int("--trials"), required=True)
    p.add_argument("--out", required=True, help="sweep directory (one run directory a point)")
    add_run_options(p, dask=None, workers=f"{WORKERS_HELP}, per point", quiet="no progress output")
    p.set_defaults(handler=cmd_sweep)

    p = sub.add_parser("timeline", help="figure of one trial's acquisition sequence")
    p.add_argument("run_dir", help="run directory")
    p.add_argument("--trial", type=int, required=True, help="trial number")
    p.add_argument("--out", help="PNG file (default: timeline-trial-K.png)")
    p.set_defaults(handler=cmd_timeline)


# ---------------------------------------------------------------- analyze ---


def _skipped_note(skipped: list[tuple[Path, str]]) -> None:
    if skipped:
        print(f"skipped {len(skipped)} bad shard(s):", file=sys.stderr)
        for _, reason in skipped:
            print(f"  {reason}", file=sys.stderr)


def _plot_dir(path: str) -> Path:
    d = Path(path)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--plots {d}: cannot create ({exc.strerror or exc})") from None
    return d


def cmd_analyze(args: argparse.Namespace) -> int:
    """``acqsim analyze``: a run or sweep directory against the closed forms."""
    from acqsim.analysis import compare, figures, report

    with as_flags(base="--base"):
        result = compare.analyze_path(args.run_dir, skip_bad=args.skip_bad, base=args.base)
    if isinstance(result, compare.SweepAnalysis):
        return print_sweep(result, args)
    written: list[Path] = []
    if args.plots:
        d = _plot_dir(args.plots)
        written.append(figures.save_figure(figures.report_figure(result), d / "analysis.png"))
    if args.html:
        with as_flags(path="--html"):
            written.append(report.write_html(result, args.html, fmt))
    s = result.summary
    if args.json:
        print(dump_json(result.to_dict()))
    else:
        title = (
            f"acqsim analyze: {result.scenario_name} ({result.mode}), {s['trials']} trials "
            f"from {s['shards']} shard(s) in {result.path}"
        )
        print(table(title, report.summary_rows(result, fmt)))
        print("intervals: 95 %, mean +- 1.96 s/sqrt(n) (central limit theorem); P_SNR: Wilson")
        if not s["complete"]:
            print(
                f"INCOMPLETE: the shards hold {s['trials']} of the {s['trials_expected']} "
                "trials the manifest lists"
            )
        for w in written:
            print(f"wrote {w}")
    _skipped_note(result.skipped)
    return 0


def print_sweep(sa: SweepAnalysis, args: argparse.Namespace) -> int:
    """Print (and write the figure, CSV and HTML of) a sweep analysis.

    Parameters
    ----------
    sa : SweepAnalysis
        One row a grid point.
    args : argparse.Namespace
        ``json``, ``plots`` and ``html`` as ``acqsim analyze`` has them.

    Returns
    -------
    int
        The exit status, 0.
    """
    from acqsim.analysis import figures, reading, report

    d = _plot_dir(str(args.plots or sa.path / reading.SWEEP_REPORT_DIR))
    written = [figures.save_figure(figures.sweep_figure(sa), d / "sweep-analysis.png")]
    csv = d / "analysis.csv"
    try:
        report.write_csv(sa.table, csv)
    except OSError as exc:
        raise InputError(f"{csv}: cannot write ({exc.strerror or exc})") from None
    written.append(csv)
    if args.html:
        with as_flags(path="--html"):
            written.append(report.write_html(sa, args.html, fmt))
    t = sa.table
    if args.json:
        records = t.to_dict(orient="records")
        print(
            dump_json(
                {
                    "path": str(sa.path),
                    "keys": sa.keys,
                    "points": records,
                    "skipped": [{"file": str(p), "reason": r} for p, r in sa.skipped],
                }
            )
        )
    else:
        keys = sa.keys
        rows: list[tuple[str, ...]] = [
            (
                "",
                "n",
                "E sim ± 95 % (J)",
                "E_M (J)",
                "rel. err",
                "P_SNR sim",
                "P_SNR th",
                "E_M at sim P_SNR",
                "KS D",
                "E controlled (J)",
                f"E - E[point {getattr(args, 'base', 0)}], paired, controlled (J)",
            )
        ]
        for _, r in t.iterrows():
            n = int(r["trials"]) if math.isfinite(float(r["trials"])) else 0
            trials = f"{n}" + ("" if bool(r.get("complete", False)) else "*")
            if n:
                half = (r["energy_ci_high_J"] - r["energy_ci_low_J"]) / 2
                cells = (
                    f"{fmt(r['energy_mean_J'])} ± {fmt(half, 2)}",
                    fmt(r["energy_pred_J"]),
                    f"{r['energy_rel_error']:+.1%}",
                    fmt(r["p_snr_sim"]),
                    fmt(r["p_snr_pred"]),
                    fmt(r["energy_pred_sim_psnr_J"]),
                    fmt(r["ks_stat"], 3),
                    _interval(r, "energy_cv_mean_J", "energy_cv_ci_low_J", "energy_cv_ci_high_J"),
                    _interval(
                        r,
                        "energy_diff_base_cv_J",
                        "energy_diff_base_cv_ci_low_J",
                        "energy_diff_base_cv_ci_high_J",
                    ),
                )
            else:
                cells = ("not run",) + ("-",) * 8
            label = ", ".join(fmt(r[k]) for k in keys)
            rows.append((label, trials, *cells))
        names = ", ".join(k.split(".")[-1] for k in keys)
        title = f"acqsim analyze: sweep {sa.path} ({len(t)} points; rows: {names})"
        print(table(title, rows))
        print("intervals: 95 %, mean +- 1.96 s/sqrt(n) (central limit theorem); * incomplete")
        for w in written:
            print(f"wrote {w}")
    _skipped_note(sa.skipped)
    return 0


def _interval(r: Any, mean: str, lo: str, hi: str) -> str:
    """``m ± h`` of a table row's mean and 95 % bounds, ``-`` if there are none."""
    m = float(r.get(mean, math.nan))
    if not math.isfinite(m):
        return "-"
    half = (float(r[hi]) - float(r[lo])) / 2
    return f"{fmt(m)} ± {fmt(half, 2)}"


# ------------------------------------------------------------------ sweep ---


def cmd_sweep(args: argparse.Namespace) -> int:
    """``acqsim sweep``: run every grid point, then print the sweep's analysis."""
    from acqsim.analysis import compare, sweeps
    from acqsim.runner.checks import check_engine_inputs, check_work
    from acqsim.runner.manifest import manifest_path

    params = args.param or []
    values = args.values or []
    if not params:
        raise InputError("--param: give at least one --param SECTION.KEY --values ...")
    if len(params) != len(values):
        raise InputError(
            f"--param/--values: {len(params)} --param but {len(values)} --values "
            "(give one --values after each --param)"
        )
    base = scenario_of(args)
    with as_flags(text="--values", **SWEEP_FLAGS):
        grid = [(k.strip(), sweeps.expand_values(v)) for k, v in zip(params, values, strict=True)]
        points = sweeps.sweep_points(base, grid)  # validate every point before running
    for p in points:
        check_engine_inputs(p.scenario)  # a bad PSD file or jitter band: one line, exit 2
        check_work(p.scenario, "windowed", force=args.force)  # a point beyond reach
    out_dir = Path(args.out)
    held = manifest_path(out_dir)
    if held is not None:
        raise InputError(f"--out {out_dir}: holds a run ({held.name}), not a sweep")
    quiet = args.quiet or args.json

    def progress(p: sweeps.SweepPoint, result: RunResult) -> None:
        if not quiet:
            print(
                f"[{p.index + 1}/{len(points)}] {p.dir}: {len(result.trials)} trials "
                f"({result.shards_run} shard(s) run, {result.shards_reused} reused, "
                f"{result.wall_s:.1f} s)",
                file=sys.stderr,
                flush=True,
            )

    try:
        with as_flags(**SWEEP_FLAGS):
            sweeps.sweep(
                base,
                grid,
                trials=args.trials,
                out=args.out,
                seed=args.seed,
                workers=args.workers,
                quiet=quiet,
                on_point=progress,
            )
    except PermissionError as exc:
        raise InputError(f"--out {args.out}: cannot write ({exc.strerror})") from None
    ns = argparse.Namespace(json=args.json, plots=None, html=None, skip_bad=False)
    return print_sweep(compare.analyze_sweep(args.out), ns)


# --------------------------------------------------------------- timeline ---


def cmd_timeline(args: argparse.Namespace) -> int:
    """``acqsim timeline``: the figure of one trial's events."""
    from acqsim.analysis import figures, timeline

    with as_flags(trial="--trial"):
        events, params = timeline.load_trial(args.run_dir, args.trial)
    out = Path(args.out) if args.out else Path(f"timeline-trial-{args.trial}.png")
    figures.save_figure(timeline.timeline_figure(events, params), out)
    print(f"wrote {out}")
    return 0

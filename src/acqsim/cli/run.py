"""The ``acqsim run`` subcommand."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from acqsim.cli.format import dump_json, fmt, print_warnings, table
from acqsim.cli.options import (
    RUN_OPTION_FLAGS,
    add_run_options,
    add_scenario_args,
    as_flags,
    positive_int,
    scenario_of,
    workers_of,
)
from acqsim.errors import InputError

if TYPE_CHECKING:
    from acqsim.analysis import precision as prec
    from acqsim.runner.run import RunResult
    from acqsim.scenario.model import Scenario

# The runner and the analysis (pandas, SciPy, the engine) are imported by the command
# itself, so that ``acqsim --help`` does not load them.

__all__ = ["cmd_run", "print_run", "register", "simulate"]

RUN_FLAGS = {
    "trials": "--trials",
    "shard_size": "--shard-size",
    "out": "--out",
    **RUN_OPTION_FLAGS,
}


def register(sub: Any) -> None:
    """Add ``run`` to the subcommands ``sub``."""
    p = sub.add_parser("run", help="simulate trials and compare with the prediction")
    add_scenario_args(p)
    p.add_argument("--trials", type=positive_int("--trials"), help="trials (default: run.trials)")
    p.add_argument(
        "--out", help="run directory (default: runs/<scenario>-<hash>-s<seed>-n<trials>)"
    )
    add_run_options(p, dask="shards")
    p.add_argument("--sampling", choices=("windowed", "full"), default="windowed")
    p.add_argument(
        "--shard-size", type=positive_int("--shard-size"), default=None, help="trials per shard"
    )
    p.add_argument(
        "--precision",
        metavar="PCT",
        help="run until the controlled 95 %% half-width of the mean energy is at most PCT "
        "(e.g. 1%%) of the mean; --trials is then the cap (default 20000)",
    )
    p.add_argument(
        "--pilot",
        type=positive_int("--pilot"),
        default=None,
        help="with --precision: trials before the first check (default 200)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace a different run in --out")
    p.set_defaults(handler=cmd_run)


def default_out(scenario: Scenario, seed: int, trials: int, sampling: str) -> Path:
    """``runs/<scenario>-<hash>-s<seed>-n<trials>-<sampling>``: the run directory by default."""
    stem = Path(scenario.source).stem if scenario.source else "scenario"
    return Path("runs") / f"{stem}-{scenario.content_hash[:8]}-s{seed}-n{trials}-{sampling}"


def os_error(out: Path, exc: OSError) -> InputError:
    """One line for an :class:`OSError` met while running into ``out``.

    Parameters
    ----------
    out : Path
        The run directory (``--out``).
    exc : OSError
        The error; a file outside ``out`` is named as such.

    Returns
    -------
    InputError
        ``--out DIR: cannot write (...)`` or ``FILE: cannot access (...)``.
    """
    text = str(exc).strip()
    reason = exc.strerror or (text.splitlines()[0][:200] if text else type(exc).__name__)
    name = exc.filename
    if name is not None:
        target = Path(os.fsdecode(name))
        inside = target.resolve().is_relative_to(out.resolve())
        if not inside:
            return InputError(f"{target}: cannot access ({reason}) while running into --out {out}")
        reason = f"{reason}: {target.name}"
    if isinstance(exc, PermissionError):
        return InputError(f"--out {out}: cannot write ({reason})")
    return InputError(f"--out {out}: write failed ({reason})")


def _cv_rows(e: dict[str, Any], t: dict[str, Any]) -> list[tuple[str, ...]]:
    """Controlled-estimate rows of the run table (control variates), if there are any."""
    rows: list[tuple[str, ...]] = []
    for label, q, scale in (
        ("energy (J), controlled", e, 1.0),
        ("time (h), controlled", t, 3600.0),
    ):
        m = q.get("cv_mean", math.nan)
        if not math.isfinite(m):
            continue
        lo, hi = q["cv_ci95"]
        rel = (m - q["predicted"]) / q["predicted"] if q["predicted"] else math.nan
        rows.append(
            (
                label,
                f"{fmt(m / scale)} ± {fmt((hi - lo) / 2 / scale, 2)}",
                fmt(q["predicted"] / scale),
                f"{rel:+.2%}" if math.isfinite(rel) else "-",
                f"r = {q['cv_correlation']:.4f}, variance / {q['variance_reduction']:.3g}",
            )
        )
    return rows


def cmd_run(args: argparse.Namespace) -> int:
    """``acqsim run``: simulate, then print the simulated means beside the closed form."""
    from acqsim.analysis.compare import run_summary

    scenario = scenario_of(args)
    result, stopped = simulate(scenario, args)
    summary = run_summary(result)
    if stopped is not None:
        summary["precision"] = stopped.achieved
        summary["precision_run"] = stopped.to_dict()
    if args.json:
        print(dump_json(summary))
    else:
        print_run(scenario, summary, result, stopped)
    return 0


def import_summary() -> None:
    """Import what the run's summary needs beyond the run: the control variates' means
    take SciPy's quadrature, whose import (about 0.4 s) otherwise came after the last
    shard; done while the worker processes start (:func:`acqsim.runner.run.run`'s
    ``on_wait``)."""
    import scipy.integrate  # noqa: F401

    import acqsim.analysis.cv.runs  # noqa: F401


def simulate(
    scenario: Scenario, args: argparse.Namespace
) -> tuple[RunResult, prec.PrecisionRun | None]:
    """The run ``acqsim run`` asks for: ``--trials`` trials, or to ``--precision``.

    Parameters
    ----------
    scenario : Scenario
        The mission (``--set`` applied).
    args : argparse.Namespace
        The parsed flags of ``acqsim run``.

    Returns
    -------
    RunResult, PrecisionRun or None
        The run, and the precision run it is the end of (None without ``--precision``).

    Raises
    ------
    InputError
        One line naming the flag (library errors, an unwritable ``--out``).
    """
    from acqsim.analysis import precision as prec
    from acqsim.runner.checks import check_engine_inputs, scenario_warnings
    from acqsim.runner.run import DEFAULT_SHARD, RunOptions, run

    target = None if args.precision is None else prec.parse_precision(args.precision)
    if args.pilot is not None and target is None:
        raise InputError("--pilot: only with --precision")
    trials = args.trials or (scenario.trials if target is None else prec.DEFAULT_CAP)
    seed = scenario.resolve_seed(args.seed)
    out = Path(args.out) if args.out else default_out(scenario, seed, trials, args.sampling)
    check_engine_inputs(scenario)
    workers = 1 if args.dask else workers_of(args)
    print_warnings(scenario_warnings(scenario, args.sampling, workers=workers, force=args.force))
    options = RunOptions(
        workers=args.workers,
        sampling=args.sampling,
        shard_size=args.shard_size or DEFAULT_SHARD,
        dask=args.dask,
        overwrite=args.overwrite,
        quiet=args.quiet or args.json,
        on_wait=import_summary,
    )
    try:
        with as_flags(**RUN_FLAGS, pilot="--pilot", target="--precision"):
            if target is None:
                return run(scenario, trials, seed, out, **options.keywords()), None
            pilot = prec.DEFAULT_PILOT if args.pilot is None else args.pilot
            stopped = prec.run_to_precision(
                scenario, target, trials, pilot=pilot, seed=seed, out=out, options=options
            )
            return stopped.result, stopped
    except OSError as exc:
        raise os_error(out, exc) from None


def print_run(
    scenario: Scenario,
    summary: dict[str, Any],
    result: RunResult,
    stopped: prec.PrecisionRun | None,
) -> None:
    """The table of ``acqsim run``: simulated means (95 % intervals) beside the closed forms.

    Parameters
    ----------
    scenario : Scenario
        The mission (its name titles the table).
    summary : dict
        :func:`acqsim.analysis.compare.run_summary` of the run.
    result : RunResult
        The run (shards run and reused).
    stopped : PrecisionRun or None
        The precision run, whose outcome is printed below the table.
    """
    from acqsim.analysis.report import acquisition_rows
    from acqsim.cli.predict import point_ahead_rows

    e, t = summary["energy_J"], summary["time_s"]

    def ci(m: float, s: float, scale: float = 1.0) -> str:
        if not math.isfinite(s):
            return f"{fmt(m / scale)}"
        return f"{fmt(m / scale)} ± {fmt(1.96 * s / scale, 2)}"

    def rel(a: float, b: float) -> str:
        return f"{(a - b) / b:+.2%}" if math.isfinite(b) and b else "-"

    rows = [
        ("", "simulated (95 % CI)", "closed form", "difference", "closed form, simulated P_SNR"),
        (
            "energy (J)",
            ci(e["mean"], e["sem"]),
            fmt(e["predicted"]),
            rel(e["mean"], e["predicted"]),
            fmt(e["predicted_with_simulated_P_SNR"]),
        ),
        (
            "time (h)",
            ci(t["mean"], t["sem"], 3600.0),
            fmt(t["predicted"] / 3600),
            rel(t["mean"], t["predicted"]),
            fmt(t["predicted_with_simulated_P_SNR"] / 3600),
        ),
        *_cv_rows(e, t),
        (
            "P_SNR",
            fmt(summary["P_SNR"]["simulated"]),
            fmt(summary["P_SNR"]["predicted"]),
            rel(summary["P_SNR"]["simulated"], summary["P_SNR"]["predicted"]),
            "",
        ),
        ("fields per trial", fmt(summary["fields_per_trial"]), "", "", ""),
        ("detector samples per trial", fmt(summary["samples_per_trial"]), "", "", ""),
        *acquisition_rows(summary["acquisition"], fmt),
        *[(*row, "", "", "") for row in point_ahead_rows(summary.get("point_ahead"))],
    ]
    title = (
        f"acqsim run: {scenario.name} ({summary['mode']}, {summary['sampling']}), "
        f"{summary['trials']} trials in {summary['wall_s']:.1f} s -> {summary['out']}"
    )
    print(table(title, rows))
    if stopped is not None:
        cap = stopped.schedule[-1]
        state = "reached" if stopped.reached else f"NOT reached within the cap of {cap} trials"
        print(
            f"precision: controlled 95 % half-width {stopped.achieved:.3%} of the mean energy "
            f"at {summary['trials']} trials (target {stopped.target:.3%}, {state}; "
            f"checks at {', '.join(str(c['trials']) for c in stopped.checks)})"
        )
    if result.shards_reused:
        print(f"resumed: {result.shards_reused} shard(s) reused, {result.shards_run} run")

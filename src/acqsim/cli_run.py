"""The ``acqsim run`` subcommand (and the hook other subcommands register through)."""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
from pathlib import Path
from typing import Any

from acqsim.errors import InputError

__all__ = ["register", "run_summary"]


def _positive_int(name: str) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer (got {text!r})") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1 (got {value})")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer (got {text!r})") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer (got {value})")
    return value


def register(sub: Any) -> None:
    """Add ``run`` (and, when present, analysis subcommands) to the CLI."""
    from acqsim.cli import _add_scenario_args

    p = sub.add_parser("run", help="simulate trials and compare with the prediction")
    _add_scenario_args(p)
    p.add_argument("--trials", type=_positive_int("--trials"), help="trials (default: run.trials)")
    p.add_argument("--seed", type=_seed, help="master seed (default: run.seed)")
    p.add_argument(
        "--out", help="run directory (default: runs/<scenario>-<hash>-s<seed>-n<trials>)"
    )
    p.add_argument(
        "--workers",
        type=_positive_int("--workers"),
        help="local worker processes (default: all cores; 1: in this process)",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run the shards on a Dask scheduler (e.g. tcp://host:8786; --workers is then "
        "ignored and --out must be a directory the Dask workers share)",
    )
    p.add_argument("--sampling", choices=("windowed", "full"), default="windowed")
    p.add_argument(
        "--shard-size", type=_positive_int("--shard-size"), default=None, help="trials per shard"
    )
    p.add_argument("--overwrite", action="store_true", help="replace a different run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=cmd_run)
    try:
        from acqsim import cli_analysis
    except ImportError:
        return
    cli_analysis.register(sub)


def run_summary(result: Any) -> dict[str, Any]:
    """The ``acqsim run --json`` object for a :class:`acqsim.runner.RunResult`."""
    from acqsim.analysis import mean_interval
    from acqsim.theory import model_point

    cfg = result.config
    tr = result.trials
    scen = cfg.scenario
    pt = model_point(scen)
    stare = cfg.mode == "scan-stare"
    e_pred = pt.stare_energy_J if stare else pt.dual_energy_J
    t_pred = pt.stare_time_s if stare else pt.dual_time_s
    p_snr = result.p_snr
    corrected: dict[str, Any] = {"energy_J": math.nan, "time_s": math.nan}
    if math.isfinite(p_snr) and p_snr > 0:
        ptc = model_point(scen, p_snr_value=p_snr, transmit_power=cfg.transmit_power_W)
        corrected = {
            "energy_J": ptc.stare_energy_J if stare else ptc.dual_energy_J,
            "time_s": ptc.stare_time_s if stare else ptc.dual_time_s,
        }
    e_mean, e_sem, _, _ = mean_interval(tr["energy_J"])
    t_mean, t_sem, _, _ = mean_interval(tr["time_s"])
    return {
        "trials": int(len(tr)),
        "mode": cfg.mode,
        "sampling": cfg.sampling,
        "out": None if result.out is None else str(result.out),
        "energy_J": {
            "mean": e_mean,
            "sem": e_sem,
            "predicted": e_pred,
            "predicted_with_simulated_P_SNR": corrected["energy_J"],
        },
        "time_s": {
            "mean": t_mean,
            "sem": t_sem,
            "predicted": t_pred,
            "predicted_with_simulated_P_SNR": corrected["time_s"],
        },
        "fields_per_trial": float(tr["fields"].mean()),
        "acquired_fraction": float((tr["winner"] > 0).mean()),
        "P_SNR": {"simulated": p_snr, "predicted": pt.p_snr},
        "samples_per_trial": float(tr["samples"].mean()),
        "skip_radius_urad": cfg.skip.radius * 1e6,
        "wall_s": result.wall_s,
        "trials_per_s": len(tr) / result.wall_s if result.wall_s > 0 else math.nan,
    }


def _default_out(scenario: Any, seed: int, trials: int, sampling: str) -> Path:
    stem = Path(scenario.source).stem if scenario.source else "scenario"
    return Path("runs") / f"{stem}-{scenario.content_hash[:8]}-s{seed}-n{trials}-{sampling}"


def check_engine_inputs(scenario: Any) -> None:
    """Read the PSD file and build the jitter model, so that bad input ends in one line.

    The engine does the same in every worker; a bad ``vibration.psd_file``
    (missing, unreadable, a bad row) or a jitter band the polyphase filter
    cannot hold raises :class:`InputError` naming the file or key here,
    before the run directory is touched.
    """
    from acqsim.vibration import VibrationModel, from_psd_file

    psd = None
    path = scenario.psd_file
    if path is not None:
        where = f"(vibration.psd_file of {scenario.source})"
        try:
            psd = from_psd_file(path)
        except FileNotFoundError:
            raise InputError(f"{path}: no such file {where}") from None
        except IsADirectoryError:
            raise InputError(f"{path}: is a directory, not a PSD file {where}") from None
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a UTF-8 text file {where}") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot read ({exc.strerror or exc}) {where}") from None
        except (ValueError, csv.Error) as exc:
            text = str(exc) if str(exc).startswith(str(path)) else f"{path}: {exc}"
            raise InputError(f"{text} {where}") from None
    try:
        VibrationModel(
            scenario.vibration_std,
            scenario.vibration_bandwidth_Hz,
            scenario.sample_rate_Hz,
            psd=psd,
        )
    except ValueError as exc:
        raise InputError(
            f"{scenario.source}: vibration: the jitter model cannot be built "
            f"(vibration.bandwidth_Hz, detector.sample_rate_kHz, vibration.psd_file): {exc}"
        ) from None


def _os_error(out: Path, exc: OSError) -> InputError:
    """One line for an OSError met while running into ``out``."""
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


def print_warnings(lines: list[str]) -> None:
    """Each finding of :func:`acqsim.checks.scenario_warnings` as one ``warning:`` line."""
    from acqsim.cli import _one_line

    for line in lines:
        print(f"warning: {_one_line(line)}", file=sys.stderr)


def cmd_run(args: argparse.Namespace) -> int:
    from acqsim.checks import scenario_warnings
    from acqsim.cli import _fmt, _scenario, _table, dump_json
    from acqsim.runner import DEFAULT_SHARD, run

    scenario = _scenario(args)
    trials = args.trials or scenario.trials
    seed = args.seed if args.seed is not None else (scenario.seed or 0)
    out = Path(args.out) if args.out else _default_out(scenario, seed, trials, args.sampling)
    check_engine_inputs(scenario)
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    print_warnings(scenario_warnings(scenario, args.sampling, workers=1 if args.dask else workers))
    try:
        result = run(
            scenario,
            trials=trials,
            seed=seed,
            out=out,
            workers=args.workers,
            sampling=args.sampling,
            shard_size=args.shard_size or DEFAULT_SHARD,
            dask=args.dask,
            overwrite=args.overwrite,
            quiet=args.quiet or args.json,
        )
    except OSError as exc:
        raise _os_error(out, exc) from None
    summary = run_summary(result)
    if args.json:
        print(dump_json(summary))
        return 0
    e, t = summary["energy_J"], summary["time_s"]

    def ci(m: float, s: float, scale: float = 1.0) -> str:
        if not math.isfinite(s):
            return f"{_fmt(m / scale)}"
        return f"{_fmt(m / scale)} ± {_fmt(1.96 * s / scale, 2)}"

    def rel(a: float, b: float) -> str:
        return f"{(a - b) / b:+.2%}" if math.isfinite(b) and b else "-"

    rows = [
        ("", "simulated (95 % CI)", "closed form", "difference", "closed form, simulated P_SNR"),
        (
            "energy (J)",
            ci(e["mean"], e["sem"]),
            _fmt(e["predicted"]),
            rel(e["mean"], e["predicted"]),
            _fmt(e["predicted_with_simulated_P_SNR"]),
        ),
        (
            "time (h)",
            ci(t["mean"], t["sem"], 3600.0),
            _fmt(t["predicted"] / 3600),
            rel(t["mean"], t["predicted"]),
            _fmt(t["predicted_with_simulated_P_SNR"] / 3600),
        ),
        (
            "P_SNR",
            _fmt(summary["P_SNR"]["simulated"]),
            _fmt(summary["P_SNR"]["predicted"]),
            rel(summary["P_SNR"]["simulated"], summary["P_SNR"]["predicted"]),
            "",
        ),
        ("fields per trial", _fmt(summary["fields_per_trial"]), "", "", ""),
        ("detector samples per trial", _fmt(summary["samples_per_trial"]), "", "", ""),
    ]
    title = (
        f"acqsim run: {scenario.name} ({summary['mode']}, {summary['sampling']}), "
        f"{summary['trials']} trials in {summary['wall_s']:.1f} s -> {summary['out']}"
    )
    print(_table(title, rows))
    if result.shards_reused:
        print(f"resumed: {result.shards_reused} shard(s) reused, {result.shards_run} run")
    return 0

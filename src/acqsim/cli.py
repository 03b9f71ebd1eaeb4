"""Command line: ``acqsim predict | optimize | run | analyze | sweep | timeline``.

Thin: parse, call one library function, print. Input errors end in one line on
stderr naming what is wrong, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from acqsim import __version__
from acqsim.errors import InputError
from acqsim.scenario import Scenario, ScenarioError, load_scenario

__all__ = ["main"]


class UsageError(Exception):
    """A bad command-line flag or value (exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "item"):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _clean(obj: Any) -> Any:
    """Replace non-finite floats by None so the JSON is standard."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def dump_json(obj: Any) -> str:
    return json.dumps(_clean(obj), indent=2, default=_json_default)


def _scenario(args: argparse.Namespace) -> Scenario:
    return load_scenario(args.scenario, overrides=list(args.set or []))


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            return str(x)
        return f"{x:.{digits}g}"
    return str(x)


def _table(title: str, rows: Sequence[tuple[str, ...]]) -> str:
    """A plain-text table; a first row whose first cell is empty is the header."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    width = max(len(r) for r in rows)
    header: tuple[str, ...] = ("quantity",) + ("",) * (width - 1)
    if rows and rows[0][0] == "":
        header, rows = ("quantity", *rows[0][1:]), rows[1:]
    for i, name in enumerate(header):
        table.add_column(name, justify="left" if i == 0 else "right")
    for r in rows:
        table.add_row(*r)
    console = Console(width=110, record=True, force_terminal=False)
    with console.capture() as cap:
        console.print(table)
    return cap.get()


# ---------------------------------------------------------------- predict ---


def _closed_form(fn: Callable[[Scenario], dict[str, Any]], scenario: Scenario) -> dict[str, Any]:
    """Evaluate the closed form; arithmetic overflow is a property of the input."""
    try:
        return fn(scenario)
    except (ArithmeticError, ValueError) as exc:
        raise InputError(
            f"{scenario.source}: the scenario's values are outside what the closed form can "
            f"evaluate ({type(exc).__name__}: {exc})"
        ) from None


def _warn(scenario: Scenario) -> None:
    """Print the scenario's physics warnings (:mod:`acqsim.checks`), one line each."""
    from acqsim.checks import scenario_warnings

    for line in scenario_warnings(scenario, None):
        print(f"warning: {_one_line(line)}", file=sys.stderr)


def cmd_predict(args: argparse.Namespace) -> int:
    from acqsim.theory import predict

    scenario = _scenario(args)
    out = _closed_form(predict, scenario)
    _warn(scenario)
    if args.json:
        print(dump_json(out))
        return 0
    opt = out["optimum"]
    rows = [
        ("", "closed form"),
        ("transmit power P_t (eq. 7)", _fmt(out["transmit_power_W"] * 1e3) + " mW"),
        ("P_U (eq. 9)", _fmt(out["P_U"])),
        ("P_SNR = 2 tau (eq. 11)", _fmt(out["P_SNR"])),
        ("P_R = P_V P_SNR", _fmt(out["P_R"])),
        ("P_S (eq. 12)", _fmt(out["P_S"])),
        ("scan-stare energy E_M (eq. 19)", _fmt(out["scan_stare"]["energy_J"]) + " J"),
        ("scan-stare time T_M", _fmt(out["scan_stare"]["time_s"] / 3600) + " h"),
        ("dual-scan energy E~_M (eq. 34)", _fmt(out["dual_scan"]["energy_J"]) + " J"),
        ("dual-scan time T~_M", _fmt(out["dual_scan"]["time_s"] / 3600) + " h"),
        ("dual-scan P~_S", _fmt(out["dual_scan"]["P_S"])),
        ("epsilon = v T_stat/(tau d)", _fmt(out["epsilon"])),
        ("optimum pitch d_opt (eq. 21)", _fmt(opt["spiral_pitch_urad"]) + " urad"),
        (
            "E^_a (eq. 25)",
            _fmt(opt["Ea_hat"]) + ("" if opt["Ea_hat_in_fit_range"] else "  (outside fit range)"),
        ),
    ]
    for key, label in (("scan_stare", "scan-stare"), ("dual_scan", "dual-scan")):
        o = opt[key]
        rows.append(
            (
                f"{label} eta_opt exact / fit",
                f"{_fmt(o['eta'])} / {_fmt(o['eta_fit'])}",
            )
        )
        rows.append((f"{label} U_opt", _fmt(o["fou_mrad"]) + " mrad"))
        rows.append((f"{label} energy at optimum", _fmt(o["energy_J"]) + " J"))
    print(_table(f"acqsim predict: {scenario.name} ({scenario.mode})", rows))
    return 0


def cmd_optimize(args: argparse.Namespace) -> int:
    from acqsim.theory import optimize_numeric

    scenario = _scenario(args)
    out = _closed_form(optimize_numeric, scenario)
    if args.json:
        print(dump_json(out))
        return 0
    a = out["analytic"]
    rows: list[tuple[str, ...]] = [("", "analytic (paper)", "numeric (scipy)", "difference")]
    for key, label in (("scan_stare", "scan-stare"), ("dual_scan", "dual-scan")):
        n = out["numeric"][key]
        rows += [
            (
                f"{label} d (urad)",
                _fmt(a["spiral_pitch_urad"]),
                _fmt(n["spiral_pitch_urad"]),
                f"{n['pitch_rel_diff']:+.2e} rel",
            ),
            (f"{label} tau", "0.5", _fmt(n["coverage_factor"]), f"{n['coverage_diff']:+.2e}"),
            (
                f"{label} U (mrad)",
                _fmt(a[key]["fou_mrad"]),
                _fmt(n["fou_mrad"]),
                f"{n['fou_rel_diff']:+.2e} rel",
            ),
            (
                f"{label} energy (J)",
                _fmt(a[key]["energy_J"], 6),
                _fmt(n["energy_J"], 6),
                f"{n['energy_rel_diff']:+.2e} rel",
            ),
        ]
    print(_table(f"acqsim optimize: {scenario.name}", rows))
    return 0


# ------------------------------------------------------------------ parser ---

Handler = Callable[[argparse.Namespace], int]


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument(
        "--set",
        action="append",
        metavar="SECTION.KEY=VALUE",
        help="override a scenario value (repeatable)",
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="acqsim", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--version", action="version", version=f"acqsim {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, required=True)

    p = sub.add_parser("predict", help="closed-form predictions and optima for a scenario")
    _add_scenario_args(p)
    p.set_defaults(handler=cmd_predict)

    p = sub.add_parser("optimize", help="numeric optimum of E_M and E~_M beside the paper's")
    _add_scenario_args(p)
    p.set_defaults(handler=cmd_optimize)

    for extra in _EXTENSIONS:
        extra(sub)
    return parser


# Subcommands defined in other modules register here (run, analyze, ...).
_EXTENSIONS: list[Callable[[Any], None]] = []


def _register_extensions() -> None:
    try:
        from acqsim import cli_run
    except ImportError:  # pragma: no cover - during development
        return
    _EXTENSIONS.append(cli_run.register)


def _one_line(text: str) -> str:
    """``text`` on one line: line breaks and control characters (e.g. from a
    quoted CSV cell or a file name) shown escaped, ``\\n``, ``\\x00``."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``acqsim`` console script."""
    if not _EXTENSIONS:
        _register_extensions()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        handler: Handler = args.handler
        return handler(args)
    except (ScenarioError, UsageError, InputError) as exc:
        print(f"error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # pragma: no cover
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

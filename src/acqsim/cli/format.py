"""Output of the command line: numbers, tables, JSON, one-line errors and warnings."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Sequence
from typing import Any

from acqsim.errors import one_line

__all__ = [
    "dump_json",
    "fmt",
    "print_warnings",
    "table",
]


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
    """``obj`` as indented standard JSON (NaN and infinities become ``null``).

    Parameters
    ----------
    obj : Any
        Nested dicts, lists and numbers (NumPy scalars included).

    Returns
    -------
    str
        The JSON text.

    Raises
    ------
    TypeError
        If a value is not serialisable.
    """
    return json.dumps(_clean(obj), indent=2, default=_json_default)


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, ``-`` for None.

    Parameters
    ----------
    x : Any
        A number, bool, None or anything with ``str``.
    digits : int
        Significant digits of a float.

    Returns
    -------
    str
        The text of the cell.
    """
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


def table(title: str, rows: Sequence[tuple[str, ...]]) -> str:
    """A plain-text table; a first row whose first cell is empty is the header.

    Parameters
    ----------
    title : str
        The title above the table.
    rows : sequence of tuple of str
        The cells, row by row.

    Returns
    -------
    str
        The table as printed (110 columns wide, no colour).
    """
    from rich.console import Console  # loaded by the commands that print a table
    from rich.table import Table

    out = Table(title=title)
    width = max(len(r) for r in rows)
    header: tuple[str, ...] = ("quantity",) + ("",) * (width - 1)
    if rows and rows[0][0] == "":
        header, rows = ("quantity", *rows[0][1:]), rows[1:]
    for i, name in enumerate(header):
        out.add_column(name, justify="left" if i == 0 else "right")
    for r in rows:
        out.add_row(*r)
    console = Console(width=110, record=True, force_terminal=False)
    with console.capture() as cap:
        console.print(out)
    return cap.get()


def print_warnings(lines: Iterable[str]) -> None:
    """Print each finding (:func:`acqsim.runner.checks.scenario_warnings`) as one ``warning:`` line.

    Parameters
    ----------
    lines : iterable of str
        The findings, printed on standard error.
    """
    for line in lines:
        print(f"warning: {one_line(line)}", file=sys.stderr)

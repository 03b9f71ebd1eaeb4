"""Sweeps: one run a point of a grid of scenario overrides, described in ``_sweep.json``.

:func:`sweep` runs :func:`acqsim.runner.run.run` at every point of the Cartesian
product of the grid into ``out/point=K/`` (hive style, so the sweep directory
reads as one Parquet dataset with the column ``point``);
:func:`acqsim.analysis.compare.analyze_sweep` gives one row a point.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acqsim.analysis.reading import LEGACY_SWEEP_FILE, SWEEP_FILE, sweep_file
from acqsim.atomic import write_text
from acqsim.errors import ParameterError
from acqsim.runner.run import RunResult, run
from acqsim.scenario.model import Scenario

__all__ = [
    "SweepPoint",
    "expand_values",
    "point_dir_name",
    "sweep",
    "sweep_points",
    "value_label",
]


def expand_values(text: str) -> list[Any]:
    """``a,b,c`` (TOML scalars; bare words are strings) or ``start:stop:step`` (inclusive).

    Parameters
    ----------
    text : str
        The values as given to ``--values``.

    Returns
    -------
    list
        The values (int, float, bool or str).

    Raises
    ------
    ParameterError
        Naming ``text`` if it cannot be read.
    """
    text = text.strip()
    if not text:
        raise ParameterError("text", "empty list")
    if ":" in text and "," not in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ParameterError("text", "expected start:stop:step", text)
        try:
            start, stop, step = (float(p) for p in parts)
        except ValueError:
            raise ParameterError("text", "start, stop and step must be numbers", text) from None
        if not all(math.isfinite(v) for v in (start, stop, step)) or step == 0:
            raise ParameterError("text", "step must be non-zero and all values finite", text)
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count < 1:
            raise ParameterError("text", "no value between start and stop with this step", text)
        if count > 10_000:
            raise ParameterError("text", f"{count} values (at most 10000)", text)
        ints = all(re.fullmatch(r"[+-]?\d+", p.strip()) for p in parts)
        values: list[Any] = []
        for i in range(count):
            v = start + i * step
            values.append(round(v) if ints else float(round(v, 12)))
        return values
    out: list[Any] = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise ParameterError("text", "empty item", text)
        try:
            out.append(tomllib.loads(f"v = {item}")["v"])
        except (tomllib.TOMLDecodeError, ValueError, RecursionError):
            out.append(item)
    return out


def value_label(value: Any) -> str:
    """A grid value as a short label of safe characters (``30``, ``0.4``, ``dual-scan``)."""
    if isinstance(value, float):
        text = f"{value:.6g}"
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", text)


def point_dir_name(index: int) -> str:
    """``point=3``: a hive-style folder, so a sweep directory reads as one Parquet dataset.

    ``pandas.read_parquet(sweep_dir)`` gives every event of every point with
    the point's index as the column ``point``; ``_sweep.json`` maps it to
    the point's overrides.
    """
    return f"point={index}"


@dataclass(frozen=True)
class SweepPoint:
    """One grid point: its index, overrides, run directory (relative) and scenario."""

    index: int
    overrides: dict[str, Any]
    dir: str
    scenario: Scenario


def sweep_points(base: Scenario, grid: Sequence[tuple[str, Sequence[Any]]]) -> list[SweepPoint]:
    """The Cartesian product of the grid, each point a validated scenario.

    Parameters
    ----------
    base : Scenario
        The scenario the overrides apply to.
    grid : sequence of (str, sequence)
        ``[(section.key, values), ...]``.

    Returns
    -------
    list of SweepPoint
        One a combination, in the order of :func:`itertools.product`.

    Raises
    ------
    ScenarioError
        For a bad key or value, before anything runs.
    ParameterError
        Naming ``grid`` if a key is given twice.
    """
    keys = [k for k, _ in grid]
    if len(set(keys)) != len(keys):
        raise ParameterError("grid", "the same key is given twice")
    points = []
    for i, combo in enumerate(itertools.product(*[list(v) for _, v in grid])):
        ov = dict(zip(keys, combo, strict=True))
        scen = base.with_overrides(ov)
        points.append(SweepPoint(i, ov, point_dir_name(i), scen))
    return points


def sweep(
    base: Scenario,
    grid: Sequence[tuple[str, Sequence[Any]]],
    *,
    trials: int,
    out: str | Path,
    seed: int | None = None,
    workers: int | None = 1,
    quiet: bool = True,
    on_point: Callable[[SweepPoint, RunResult], None] | None = None,
) -> dict[str, Any]:
    """Run :func:`acqsim.runner.run.run` at every grid point into ``out/point=K/``.

    Parameters
    ----------
    base : Scenario
        The scenario the overrides apply to.
    grid : sequence of (str, sequence)
        ``[(section.key, values), ...]``; points are the Cartesian product.
    trials : int
        Trials a point.
    out : str or Path
        The sweep directory; ``out/_sweep.json`` describes the grid and is
        written before the first point runs.
    seed : int, optional
        Master seed of every point (:meth:`Scenario.resolve_seed`).
    workers : int or None
        Worker processes a point.
    quiet : bool
        No progress bar.
    on_point : callable, optional
        Called with (point, run result) after each point.

    Returns
    -------
    dict
        The sweep description. Running again resumes (the runner reuses
        complete shards); a sweep of an earlier version keeps its folders.

    Raises
    ------
    ParameterError
        Naming ``trials`` or ``out``.
    """
    if trials < 1:
        raise ParameterError("trials", f"must be >= 1 (got {trials})")
    seed = base.resolve_seed(seed)
    points = sweep_points(base, grid)
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise ParameterError("out", "exists and is not a directory", root)
    desc = {
        "kind": "acqsim-sweep",
        "version": 1,
        "scenario_source": base.source,
        "scenario_hash": base.content_hash,
        "scenario": base.values,
        "params": [{"key": k, "values": list(v)} for k, v in grid],
        "trials": int(trials),
        "seed": int(seed),
        "points": [{"index": p.index, "dir": p.dir, "overrides": p.overrides} for p in points],
    }
    file = sweep_file(root)
    if file is not None:
        try:
            old = json.loads(file.read_text())
        except (OSError, ValueError):
            old = None
        same = isinstance(old, dict) and all(
            old.get(k) == desc[k] for k in ("scenario_hash", "params", "trials", "seed")
        )
        if not same:
            raise ParameterError(
                "out",
                "holds another sweep (scenario, grid, trials or seed differ); choose another --out",
                root,
            )
        old_dirs = [str(p.get("dir")) for p in old.get("points", [])]
        if len(old_dirs) == len(points):  # an earlier version's folder names
            points = [dataclasses.replace(p, dir=d) for p, d in zip(points, old_dirs, strict=True)]
            desc["points"] = [
                {"index": p.index, "dir": p.dir, "overrides": p.overrides} for p in points
            ]
    try:
        root.mkdir(parents=True, exist_ok=True)
        write_text(root / SWEEP_FILE, json.dumps(desc, indent=2, sort_keys=True))
        (root / LEGACY_SWEEP_FILE).unlink(missing_ok=True)
    except OSError as exc:
        raise ParameterError("out", f"cannot write ({exc.strerror or exc})", root) from None
    for p in points:
        result = run(
            p.scenario, trials=trials, seed=seed, out=root / p.dir, workers=workers, quiet=quiet
        )
        if on_point is not None:
            on_point(p, result)
    return desc

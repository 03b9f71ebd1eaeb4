"""Event logs: one flat record per event, buffered, written as Parquet.

The row (:data:`COLUMNS`) is both what the engine records and the Parquet
schema. A shard file holds the events of a contiguous range of trials, with
the scenario, seed, package version and derived model parameters in the
file's key-value metadata, so an analysis can re-derive its predictions.

Events (``event`` column), per trial in time order:

``field_start``  a scanning terminal starts a field (rho, theta: its pointing
                 error toward the partner; in_fov: the partner's detector FOV draw)
``pass``         the beam of ``link`` passes the receiver within the skip radius
                 (t_s: closest approach, cross_track_rad)
``window``       one evaluated stretch of detector samples (window_snr: its
                 largest averaged SNR, snr_ok: it reached Q-bar, samples)
``detect``       the averaged SNR first reached Q-bar in this field (in_fov says
                 whether the line of sight was in the detector's field of view)
``field_end``    a field ends (snr_ok: the SNR test of this link passed anywhere
                 in the field, samples: detector samples evaluated in the field)
``reset_start``, ``reset_end``  the reset manoeuvre (costs E_a, lasts t_a)
``acquired``     the trial ends: ``terminal`` is the detecting terminal that won

``energy_J`` is the cumulative energy of the whole trial (both terminals in
dual-scan) at the event; ``terminal_energy_J`` that of ``terminal``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from acqsim import __version__

__all__ = [
    "COLUMNS",
    "EVENTS",
    "SCHEMA",
    "SCHEMA_VERSION",
    "EventRecorder",
    "LogError",
    "read_events",
    "read_metadata",
    "write_shard",
]

SCHEMA_VERSION = 1

EVENTS = (
    "field_start",
    "pass",
    "window",
    "detect",
    "field_end",
    "reset_start",
    "reset_end",
    "acquired",
)

SCHEMA = pa.schema(
    [
        pa.field("trial", pa.int64(), nullable=False),
        pa.field("mode", pa.string(), nullable=False),
        pa.field("terminal", pa.int8(), nullable=False),
        pa.field("link", pa.int8()),
        pa.field("field", pa.int32(), nullable=False),
        pa.field("event", pa.string(), nullable=False),
        pa.field("t_s", pa.float64(), nullable=False),
        pa.field("power_W", pa.float64(), nullable=False),
        pa.field("energy_J", pa.float64(), nullable=False),
        pa.field("terminal_energy_J", pa.float64(), nullable=False),
        pa.field("rho_rad", pa.float64()),
        pa.field("theta_rad", pa.float64()),
        pa.field("cross_track_rad", pa.float64()),
        pa.field("window_snr", pa.float64()),
        pa.field("in_fov", pa.bool_()),
        pa.field("snr_ok", pa.bool_()),
        pa.field("samples", pa.int64()),
    ]
)
COLUMNS = tuple(SCHEMA.names)
_REQUIRED = {f.name for f in SCHEMA if not f.nullable}

META_KEY = b"acqsim"


class LogError(ValueError):
    """A log file is unreadable, foreign, or of another schema version (one line)."""


class EventRecorder:
    """Collects event rows in column lists (cheap appends), then builds a table.

    Processes call :meth:`emit`; they never open files.
    """

    def __init__(self) -> None:
        self._cols: dict[str, list[Any]] = {c: [] for c in COLUMNS}
        self.rows = 0

    def emit(self, **row: Any) -> None:
        """Record one event; missing optional fields are null."""
        for c in COLUMNS:
            self._cols[c].append(row.get(c))
        self.rows += 1

    def extend(self, other: EventRecorder) -> None:
        for c in COLUMNS:
            self._cols[c].extend(other._cols[c])
        self.rows += other.rows

    def table(self) -> pa.Table:
        arrays = [pa.array(self._cols[f.name], type=f.type) for f in SCHEMA]
        return pa.Table.from_arrays(arrays, schema=SCHEMA)

    def clear(self) -> None:
        for c in COLUMNS:
            self._cols[c].clear()
        self.rows = 0


@dataclass(frozen=True)
class ShardInfo:
    """What a shard's metadata says about it."""

    schema_version: int
    package_version: str
    seed: int
    trial_start: int
    trial_stop: int
    scenario_toml: str
    parameters: dict[str, Any]


def write_shard(
    path: str | Path,
    table: pa.Table,
    *,
    seed: int,
    trial_start: int,
    trial_stop: int,
    scenario_toml: str,
    parameters: Mapping[str, Any],
) -> Path:
    """Write one shard atomically: to ``<name>.tmp`` then rename.

    A crash leaves at most a ``.tmp`` file, never a shard that looks complete.
    """
    path = Path(path)
    meta = {
        "schema_version": SCHEMA_VERSION,
        "package_version": __version__,
        "seed": int(seed),
        "trial_start": int(trial_start),
        "trial_stop": int(trial_stop),
        "scenario_toml": scenario_toml,
        "parameters": dict(parameters),
    }
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, default=_jsonable)})
    tmp = path.with_name(path.name + ".tmp")
    try:
        # page checksums: damage inside a data page is an error on reading, not new numbers
        pq.write_table(table, tmp, compression="zstd", write_page_checksum=True)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def read_metadata(path: str | Path) -> ShardInfo:
    """The acqsim metadata of a shard; :class:`LogError` if it is not one of ours."""
    path = Path(path)
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogError(f"{path}: not a readable Parquet file ({_short(exc)})") from None
    raw = (schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise LogError(f"{path}: a Parquet file without acqsim metadata (not an acqsim log)")
    try:
        meta = json.loads(raw)
        version = int(meta["schema_version"])
    except (ValueError, KeyError, TypeError):
        raise LogError(f"{path}: corrupt acqsim metadata") from None
    if version != SCHEMA_VERSION:
        raise LogError(
            f"{path}: event-log schema version {version}, this acqsim reads {SCHEMA_VERSION}"
        )
    missing = _REQUIRED - set(schema.names)
    if missing:
        raise LogError(f"{path}: missing columns {', '.join(sorted(missing))}")
    try:
        return ShardInfo(
            schema_version=version,
            package_version=str(meta.get("package_version", "?")),
            seed=int(meta["seed"]),
            trial_start=int(meta["trial_start"]),
            trial_stop=int(meta["trial_stop"]),
            scenario_toml=str(meta["scenario_toml"]),
            parameters=dict(meta.get("parameters", {})),
        )
    except (ValueError, KeyError, TypeError, AttributeError):
        raise LogError(f"{path}: corrupt acqsim metadata") from None


def _short(exc: BaseException) -> str:
    return str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__


def read_events(paths: str | Path | Iterable[str | Path]) -> pd.DataFrame:
    """Read one or more shards into one pandas DataFrame (sorted by trial, then as logged)."""
    if isinstance(paths, str | Path):
        paths = [paths]
    frames = []
    for p in paths:
        read_metadata(p)
        try:
            table = pq.read_table(p, page_checksum_verification=True)
        except (OSError, pa.ArrowException) as exc:
            raise LogError(f"{p}: not a readable Parquet file ({_short(exc)})") from None
        frames.append(table.to_pandas())
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in COLUMNS})
    df = pd.concat(frames, ignore_index=True)
    ordered: pd.DataFrame = df.sort_values("trial", kind="stable").reset_index(drop=True)
    return ordered

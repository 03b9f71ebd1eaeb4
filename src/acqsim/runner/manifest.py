"""The run directory: its manifest, its lock, and the shards a resumed run reuses.

A run directory is a Parquet dataset: one shard per contiguous range of
trials (``shard-<first>-<stop>.parquet``) beside ``_manifest.json`` (the run's
description and each finished shard's SHA-256 and size), a lock file
``.acqsim.lock`` and, during a write, hidden ``.<name>.tmp`` files; Arrow,
pandas, DuckDB and Polars skip the names that start with ``_`` or ``.``, so
``pandas.read_parquet(run_dir)`` reads every event. Directories of earlier
versions (``manifest.json``) are still read and resumed.

Shard boundaries depend only on the trial count and the shard size, and every
trial's randomness is keyed by (seed, trial, ...), so a trial's result does
not depend on which worker ran it, in which shard, or with which other
trials. Shards are written atomically (:mod:`acqsim.atomic`); running again
into the same directory with the same manifest resumes, running only the
missing shards (a shard whose digest differs from the manifest runs again).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd

from acqsim.atomic import temp_path, write_text
from acqsim.errors import ParameterError
from acqsim.io.eventlog import LogError, file_digest, read_events, read_metadata
from acqsim.runner.shards import shard_name, summaries_from_events, typed_trials
from acqsim.scenario.model import Scenario
from acqsim.version import __version__

__all__ = [
    "LEGACY_MANIFEST",
    "LOCK",
    "MANIFEST",
    "MANIFEST_INTERVAL_S",
    "ManifestWriter",
    "digest_entry",
    "dir_lock",
    "existing_shard",
    "manifest_path",
    "prepare_dir",
    "reused_shards",
    "run_manifest",
    "write_manifest",
]

MANIFEST = "_manifest.json"
LEGACY_MANIFEST = "manifest.json"  # run directories written before the dataset layout
LOCK = ".acqsim.lock"

#: Shortest interval between two rewrites of the manifest during a run (s).
MANIFEST_INTERVAL_S = 1.0

#: The manifest entries that must agree for a directory to be resumed.
_COMPARED = ("scenario_hash", "seed", "trials", "shard_size", "sampling")


def manifest_path(run_dir: str | Path) -> Path | None:
    """The manifest of a run directory (``_manifest.json``, else ``manifest.json``), or None.

    Parameters
    ----------
    run_dir : str or Path
        A run directory.

    Returns
    -------
    Path or None
        The manifest file that exists, preferring the current name.
    """
    root = Path(run_dir)
    for name in (MANIFEST, LEGACY_MANIFEST):
        if (root / name).is_file():
            return root / name
    return None


def run_manifest(
    scenario: Scenario, seed: int, trials: int, shard: int, sampling: str
) -> dict[str, Any]:
    """The description of a run its manifest holds (without the shard digests).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    seed : int
        Master seed.
    trials : int
        Trials of the whole run.
    shard : int
        Trials per shard.
    sampling : str
        ``windowed`` or ``full``.

    Returns
    -------
    dict
        The scenario (hash and values), seed, trials, shard size, sampling and
        package version.
    """
    return {
        "scenario_hash": scenario.content_hash,
        "scenario": scenario.values,
        "seed": seed,
        "trials": trials,
        "shard_size": shard,
        "sampling": sampling,
        "package_version": __version__,
    }


def _remove_shards(out: Path) -> None:
    for f in out.glob("shard-*.parquet*"):
        f.unlink()


def prepare_dir(out: Path, manifest: dict[str, Any], overwrite: bool) -> dict[str, Any]:
    """Make ``out`` hold this run's manifest; returns the shard digests it already lists.

    Parameters
    ----------
    out : Path
        The run directory (created if missing).
    manifest : dict
        This run's description (:func:`run_manifest`).
    overwrite : bool
        Replace a different run, or shards without a manifest.

    Returns
    -------
    dict
        Shard name to digest entry (``sha256``, ``bytes``) of the manifest found,
        if it describes the same run; empty otherwise.

    Raises
    ------
    ParameterError
        Naming ``out``: not a directory, or another run without ``overwrite``.
    """
    if out.exists() and not out.is_dir():
        raise ParameterError("out", "exists and is not a directory", out)
    out.mkdir(parents=True, exist_ok=True)
    path = manifest_path(out)
    digests: dict[str, Any] = {}
    if path is not None:
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = None
        same = isinstance(old, dict) and all(old.get(k) == manifest[k] for k in _COMPARED)
        if not same:
            if not overwrite:
                raise ParameterError(
                    "out",
                    "holds a different run (scenario, seed, trials, shard size or "
                    "sampling differ); use --overwrite to replace it",
                    out,
                )
            _remove_shards(out)
        elif overwrite:
            _remove_shards(out)
        elif isinstance(old, dict) and isinstance(old.get("shards"), dict):
            digests = dict(old["shards"])
    elif any(out.glob("shard-*.parquet")):
        if not overwrite:
            raise ParameterError("out", "holds shards but no manifest; use --overwrite", out)
        _remove_shards(out)
    # our own leftovers of an interrupted run (other *.tmp files are not ours)
    for name in (MANIFEST, LEGACY_MANIFEST):
        temp_path(out / name).unlink(missing_ok=True)
        (out / (name + ".tmp")).unlink(
            missing_ok=True
        )  # the temporary name before the dataset layout
    for tmp in [*out.glob(".shard-*.parquet.tmp"), *out.glob("shard-*.parquet.tmp")]:
        tmp.unlink()
    write_manifest(out, manifest, digests)
    (out / LEGACY_MANIFEST).unlink(missing_ok=True)
    return digests


def write_manifest(out: Path, manifest: dict[str, Any], digests: dict[str, Any]) -> None:
    """Write ``out/_manifest.json`` atomically: ``manifest`` and the shard ``digests``."""
    body = dict(manifest)
    body["shards"] = {k: digests[k] for k in sorted(digests)}
    write_text(out / MANIFEST, json.dumps(body, indent=2, sort_keys=True))


def digest_entry(path: Path) -> dict[str, Any]:
    """The manifest entry of a shard file: its SHA-256 and size (bytes)."""
    sha, size = file_digest(path)
    return {"sha256": sha, "bytes": size}


def existing_shard(
    path: Path,
    seed: int,
    start: int,
    stop: int,
    fou: float,
    scenario_toml: str | None = None,
    sampling: str | None = None,
    digest: Any = None,
) -> pd.DataFrame | None:
    """The per-trial rows of a complete shard of this run, or None if it must be (re)run.

    A shard counts only if its metadata names the same seed, trial range,
    scenario and sampling mode as the run, and its SHA-256 and size are those
    the manifest lists for it (``digest``), where it lists them.
    """
    if not path.exists():
        return None
    if isinstance(digest, dict) and digest != digest_entry(path):
        return None
    try:
        info = read_metadata(path)
        if (info.seed, info.trial_start, info.trial_stop) != (seed, start, stop):
            return None
        if scenario_toml is not None and info.scenario_toml != scenario_toml:
            return None
        if sampling is not None and info.parameters.get("sampling") != sampling:
            return None
        events = read_events(path)
    except LogError:
        return None
    return summaries_from_events(events, fou)


class ManifestWriter:
    """The manifest of a run directory during a run: the shard digests as shards finish.

    Each rewrite is an fsync'd rename of a growing file, so the manifest is
    rewritten at most once every :data:`MANIFEST_INTERVAL_S` (and at the end,
    :meth:`flush`); a shard not yet listed is still recognised on resume by
    its metadata.
    """

    def __init__(self, out: Path, manifest: dict[str, Any], listed: dict[str, Any]) -> None:
        """The writer of ``out``'s ``manifest``, whose file on disk lists ``listed``."""
        self.out = out
        self.manifest = manifest
        self.digests: dict[str, Any] = {}
        self.listed = dict(listed)  # what the manifest on disk lists
        self.last_write = time.monotonic()

    def add(self, name: str) -> None:
        """Record the finished shard ``name``; rewrite the manifest if it is time."""
        self.digests[name] = digest_entry(self.out / name)
        if time.monotonic() - self.last_write >= MANIFEST_INTERVAL_S:
            self._write()

    def flush(self) -> None:
        """Rewrite the manifest now if it lists other shards than those recorded."""
        if self.digests != self.listed:
            self._write()
        self.last_write = time.monotonic()

    def _write(self) -> None:
        write_manifest(self.out, self.manifest, self.digests)
        self.listed, self.last_write = dict(self.digests), time.monotonic()


def reused_shards(
    out: Path,
    manifest: dict[str, Any],
    ranges: list[tuple[int, int]],
    *,
    scenario_toml: str,
    fou: float,
    overwrite: bool,
) -> tuple[dict[tuple[int, int], pd.DataFrame], ManifestWriter]:
    """Prepare ``out`` for a run and read the complete shards an earlier call left.

    Parameters
    ----------
    out : Path
        The run directory.
    manifest : dict
        This run's description (:func:`run_manifest`).
    ranges : list of (int, int)
        The run's shard ranges.
    scenario_toml : str
        The scenario as a shard's metadata holds it.
    fou : float
        Field of uncertainty (rad), for the per-trial rows.
    overwrite : bool
        Replace a different run in ``out``.

    Returns
    -------
    dict, ManifestWriter
        The per-trial table of each reused range, and the writer of the
        manifest, which lists them (written now if that changed what it lists).
    """
    listed = prepare_dir(out, manifest, overwrite)
    seed, sampling = int(manifest["seed"]), str(manifest["sampling"])
    writer = ManifestWriter(out, manifest, listed)
    done: dict[tuple[int, int], pd.DataFrame] = {}
    for a, b in ranges:
        name = shard_name(a, b)
        digest = listed.get(name)
        key = _reused_key(out / name, seed, a, b, fou, scenario_toml, sampling, digest)
        hit = _REUSED.get(key) if key is not None else None
        if hit is not None:  # the same file, unchanged since this process verified it
            done[(a, b)] = hit[0].copy()
            writer.digests[name] = hit[1]
            continue
        rows = existing_shard(
            out / name,
            seed,
            a,
            b,
            fou,
            scenario_toml=scenario_toml,
            sampling=sampling,
            digest=digest,
        )
        if rows is not None:
            table = typed_trials(rows)
            entry = digest_entry(out / name)
            done[(a, b)] = table
            writer.digests[name] = entry
            if key is not None:
                if len(_REUSED) >= _REUSED_MAX:
                    _REUSED.clear()
                _REUSED[key] = (table.copy(), entry)
    writer.flush()
    return done, writer


# Shards this process has verified and read, by file identity (path, inode, modification
# time in ns, size) and everything the verification compared: a run resumed again and
# again in one process (``run_to_precision`` calls ``run`` at every scheduled size, each
# call reusing every shard so far) reads and hashes each unchanged shard once, not once a
# call. A file rewritten, replaced or touched has another identity and is verified anew.
_REUSED: dict[tuple[Any, ...], tuple[pd.DataFrame, Any]] = {}
_REUSED_MAX = 50_000


def remember_shard(
    path: Path,
    seed: int,
    start: int,
    stop: int,
    fou: float,
    scenario_toml: str,
    sampling: str,
    entry: Any,
    table: pd.DataFrame,
) -> None:
    """Record a shard this process has just had written (its rows as the worker returned
    them, its manifest ``entry``) as verified: the next :func:`reused_shards` of the run
    in this process takes it without reading it back (``run_to_precision`` runs the
    same run again at every check). The key is the file's identity as written, so a
    file changed since is verified anew."""
    key = _reused_key(path, seed, start, stop, fou, scenario_toml, sampling, entry)
    if key is None:
        return
    if len(_REUSED) >= _REUSED_MAX:
        _REUSED.clear()
    _REUSED[key] = (table.copy(), entry)


def _reused_key(
    path: Path,
    seed: int,
    start: int,
    stop: int,
    fou: float,
    scenario_toml: str | None,
    sampling: str | None,
    digest: Any,
) -> tuple[Any, ...] | None:
    """The cache key of a shard's verification, or None if the file cannot be stat'ed."""
    try:
        st = path.stat()
    except OSError:
        return None
    listed = None if digest is None else json.dumps(digest, sort_keys=True, default=str)
    return (
        str(path.resolve()), st.st_ino, st.st_mtime_ns, st.st_size,
        seed, start, stop, fou, scenario_toml, sampling, listed,
    )  # fmt: skip


@contextlib.contextmanager
def dir_lock(out: Path | None) -> Iterator[None]:
    """Hold an exclusive lock on a run directory for the whole run.

    Two runs writing into one directory would race on its shards; the second
    one ends with a clear error instead.
    """
    if out is None:
        yield
        return
    if out.exists() and not out.is_dir():
        raise ParameterError("out", "exists and is not a directory", out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / LOCK, "a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError("out", "another acqsim run is writing into it", out) from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

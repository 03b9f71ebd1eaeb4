"""Reading run and sweep directories: shards checked against their metadata and manifest.

A run directory holds ``shard-*.parquet`` files and ``_manifest.json``
(``manifest.json`` before the dataset layout); a sweep directory holds
``_sweep.json`` (``sweep.json`` before) and one run directory a grid point
(``point=K/``, hive style). :func:`load_run` reads the events of every good
shard and says what their metadata says (scenario, seed, model parameters).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa

from acqsim.errors import InputError
from acqsim.io.eventlog import LogError, ShardInfo, file_digest, read_events, read_metadata
from acqsim.runner.manifest import MANIFEST, manifest_path
from acqsim.scenario.model import Scenario, scenario_from_dict
from acqsim.scenario.schema import ScenarioError

__all__ = [
    "LEGACY_SWEEP_FILE",
    "SWEEP_FILE",
    "SWEEP_REPORT_DIR",
    "RunLog",
    "load_run",
    "load_sweep",
    "read_manifest",
    "scenario_of_log",
    "sweep_file",
]

SWEEP_FILE = "_sweep.json"
# where ``acqsim analyze SWEEP`` writes its figure and CSV by default (skipped by dataset readers)
SWEEP_REPORT_DIR = "_analysis"
LEGACY_SWEEP_FILE = "sweep.json"  # sweep directories written before the dataset layout


@dataclass
class RunLog:
    """The readable shards of one run directory, with what their metadata says."""

    path: Path
    scenario: Scenario
    scenario_toml: str
    parameters: dict[str, Any]
    seed: int
    events: pd.DataFrame
    shards: list[Path]
    skipped: list[tuple[Path, str]] = field(default_factory=list)
    trials_expected: int | None = None

    @property
    def mode(self) -> str:
        return str(self.parameters.get("mode", self.scenario.mode))

    @property
    def trials_found(self) -> int:
        return int(self.events["trial"].nunique()) if not self.events.empty else 0

    @property
    def complete(self) -> bool:
        return self.trials_expected is None or self.trials_found >= self.trials_expected


def read_manifest(path: str | Path) -> dict[str, Any] | None:
    """The manifest of run directory ``path`` (``_manifest.json`` or ``manifest.json``), or None.

    Raises
    ------
    InputError
        If the manifest exists but is not a JSON object.
    """
    file = manifest_path(path)
    if file is None:
        return None
    try:
        data = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{file}: not a readable run manifest ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{file}: not a run manifest (expected a JSON object)")
    return data


def scenario_of_log(text: str, where: Path) -> Scenario:
    try:
        return scenario_from_dict(tomllib.loads(text), str(where))
    except (tomllib.TOMLDecodeError, ScenarioError) as exc:
        raise LogError(f"{where}: the scenario in its metadata is invalid ({exc})") from None


def _read_shard(path: Path) -> tuple[ShardInfo, pd.DataFrame]:
    """Metadata and events of one shard; :class:`LogError` naming it if it is bad."""
    info = read_metadata(path)
    try:
        df = read_events(path)
    except pa.ArrowException as exc:  # a damaged data page behind a sound footer
        first = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise LogError(f"{path}: not a readable Parquet file ({first})") from None
    if len(df):
        lo, hi = int(df["trial"].min()), int(df["trial"].max())
        if lo < info.trial_start or hi >= info.trial_stop:
            raise LogError(
                f"{path}: holds trials {lo}-{hi}, outside its metadata range "
                f"[{info.trial_start}, {info.trial_stop})"
            )
    return info, df


def load_run(path: str | Path, *, skip_bad: bool = False) -> RunLog:
    """Read a run directory: every ``*.parquet`` in it is expected to be a shard.

    A shard that is unreadable, foreign (no acqsim metadata, or of another run
    than the manifest describes), of another schema version, or whose SHA-256
    or size differs from what the manifest records for it raises
    :class:`InputError` naming the file, unless ``skip_bad`` (then it is listed
    in :attr:`RunLog.skipped`). Temporary files (``.*.tmp``) are ignored.

    Parameters
    ----------
    path : str or Path
        The run directory.
    skip_bad : bool
        Skip (and list) bad shards instead of raising.

    Returns
    -------
    RunLog
        The events of the good shards and what their metadata says.

    Raises
    ------
    InputError
        For a missing directory, no shards, a bad manifest or (without
        ``skip_bad``) a bad shard.
    """
    root = Path(path)
    if not root.exists():
        raise InputError(f"{root}: no such run directory")
    if not root.is_dir():
        raise InputError(f"{root}: not a directory")
    manifest = read_manifest(root)
    listed = manifest.get("shards") if manifest is not None else None
    digests: dict[str, Any] = listed if isinstance(listed, dict) else {}
    # files named like a runner shard first, so that a copy under another name is the one named
    files = sorted(
        (p for p in root.glob("*.parquet") if p.is_file()),
        key=lambda p: (not p.name.startswith("shard-") or " " in p.name, p.name),
    )
    if not files:
        raise InputError(f"{root}: no shards (*.parquet) in this directory")
    ref_hash = None if manifest is None else manifest.get("scenario_hash")
    ref_seed = None if manifest is None else manifest.get("seed")
    good: list[tuple[Path, ShardInfo, pd.DataFrame, Scenario]] = []
    skipped: list[tuple[Path, str]] = []
    for f in files:
        try:
            info, df = _read_shard(f)
            scen = scenario_of_log(info.scenario_toml, f)
            if ref_hash is None and good:
                ref_hash, ref_seed = good[0][3].content_hash, good[0][1].seed
            if ref_hash is not None and (scen.content_hash != ref_hash or info.seed != ref_seed):
                src = _manifest_name(root) if manifest is not None else good[0][0].name
                raise LogError(f"{f}: a shard of another run (scenario or seed differ from {src})")
            for g, other, _, _ in good:
                if info.trial_start < other.trial_stop and other.trial_start < info.trial_stop:
                    raise LogError(
                        f"{f}: trials {info.trial_start}-{info.trial_stop - 1} are also in "
                        f"{g.name} (a copied or duplicated shard)"
                    )
            if (
                not df.empty
                and not df["trial"].between(info.trial_start, info.trial_stop - 1).all()
            ):
                raise LogError(f"{f}: rows outside the shard's trial range")
            # last: a damaged file is named by what is wrong with it where that shows
            _verify_digest(f, digests.get(f.name))
        except LogError as exc:
            if not skip_bad:
                raise InputError(str(exc)) from None
            skipped.append((f, str(exc)))
            continue
        good.append((f, info, df, scen))
    if not good:
        raise InputError(f"{root}: no readable shards ({len(skipped)} skipped as bad)")
    frames = [df for _, _, df, _ in good]
    events = pd.concat(frames, ignore_index=True)
    events = events.sort_values("trial", kind="stable").reset_index(drop=True)
    expected: int | None
    from acqsim.analysis.precision import precision_trials

    stopped = precision_trials(root)  # a run to precision is complete where it stopped
    if stopped is not None:
        expected = stopped
    elif manifest is not None and isinstance(manifest.get("trials"), int):
        expected = int(manifest["trials"])
    else:
        expected = max(info.trial_stop for _, info, _, _ in good)
    _, info0, _, scen0 = good[0]
    return RunLog(
        path=root,
        scenario=scen0,
        scenario_toml=info0.scenario_toml,
        parameters=dict(info0.parameters),
        seed=info0.seed,
        events=events,
        shards=[f for f, _, _, _ in good],
        skipped=skipped,
        trials_expected=expected,
    )


def _manifest_name(root: Path) -> str:
    file = manifest_path(root)
    return MANIFEST if file is None else file.name


def _verify_digest(path: Path, entry: Any) -> None:
    """Compare a shard with the size and SHA-256 its manifest records (if it records them)."""
    if not isinstance(entry, dict):
        return
    try:
        sha, size = file_digest(path)
    except OSError as exc:
        raise LogError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if size != entry.get("bytes"):
        raise LogError(
            f"{path}: {size} bytes, the manifest records {entry.get('bytes')} "
            "(a damaged or changed shard)"
        )
    if sha != entry.get("sha256"):
        raise LogError(f"{path}: SHA-256 differs from the manifest's (a damaged or changed shard)")


def sweep_file(path: str | Path) -> Path | None:
    """The sweep description in ``path`` (``_sweep.json``, else ``sweep.json``), or None."""
    root = Path(path)
    for name in (SWEEP_FILE, LEGACY_SWEEP_FILE):
        if (root / name).is_file():
            return root / name
    return None


def load_sweep(path: str | Path) -> dict[str, Any]:
    """The description of the sweep in directory ``path``.

    Parameters
    ----------
    path : str or Path
        A sweep directory (``_sweep.json``, or ``sweep.json`` of earlier versions).

    Returns
    -------
    dict
        The grid, trials, seed and the point directories.

    Raises
    ------
    InputError
        If the description is missing, unreadable or not an acqsim sweep.
    """
    file = sweep_file(path) or Path(path) / SWEEP_FILE
    try:
        desc = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{file}: not a readable sweep description ({exc})") from None
    if not isinstance(desc, dict) or desc.get("kind") != "acqsim-sweep" or "points" not in desc:
        raise InputError(f"{file}: not an acqsim sweep description")
    return desc

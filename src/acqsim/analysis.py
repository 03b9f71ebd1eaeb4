"""Simulation against the closed forms, from the event logs alone.

An analysis reads a run directory (``manifest.json`` + ``shard-*.parquet``)
or a sweep directory (``sweep.json`` + one run directory a grid point),
re-derives the scenario and the model parameters from the shards' metadata,
and compares per-trial energy, time and fields with the seed paper's closed
forms (:mod:`acqsim.theory`):

* mean energy and time with a 95 % interval from the central limit theorem
  (mean +- 1.96 s / sqrt(n)), relative error against E_M (eq. 19) or
  E~_M (eq. 34);
* P_SNR simulated (the fraction of ``field_end`` rows with the receiver inside
  the FOU, rho <= U, whose SNR test passed; Wilson score interval) against
  P_SNR = 2 tau (eq. 11), and the closed form evaluated with the simulated
  P_SNR at the logged transmit power;
* the empirical distribution of the trial energy against the theoretical CDF
  (scan-stare: eq. 17 with e_M = n (E_U + E_a) + e_S; dual-scan: eq. 29),
  with the Kolmogorov-Smirnov statistic;
* the paper's *consistency*: P_SNR simulated / theoretical and
  1 - |E_sim - E_M| / E_M.

A sweep (:func:`sweep`) runs :func:`acqsim.runner.run` over a grid of
scenario overrides, one run directory a point, and records the grid in
``sweep.json``; :func:`analyze_path` on it gives one row a point.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import pyarrow as pa
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from acqsim.errors import InputError
from acqsim.eventlog import LogError, ShardInfo, read_events, read_metadata
from acqsim.runner import MANIFEST, trial_table
from acqsim.scenario import Scenario, ScenarioError, scenario_from_dict
from acqsim.theory import ModelPoint, model_point

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "SWEEP_FILE",
    "RunAnalysis",
    "RunLog",
    "SweepAnalysis",
    "analyze_log",
    "analyze_path",
    "analyze_sweep",
    "energy_cdf",
    "expand_values",
    "load_run",
    "load_sweep",
    "mean_interval",
    "report_figure",
    "summary_row",
    "sweep",
    "sweep_figure",
    "wilson_interval",
    "write_html",
]

SWEEP_FILE = "sweep.json"
Z95 = 1.959963984540054  # two-sided 95 % normal quantile


# ------------------------------------------------------------ statistics ---


def mean_interval(values: ArrayLike) -> tuple[float, float, float, float]:
    """(mean, standard error, low, high): the 95 % interval of the mean by the CLT.

    mean +- 1.96 s / sqrt(n) with s the sample standard deviation (ddof 1);
    the interval is NaN for fewer than two values.
    """
    x = np.asarray(values, dtype=float)
    n = x.size
    if n == 0:
        return math.nan, math.nan, math.nan, math.nan
    mean = float(x.mean())
    if n < 2:
        return mean, math.nan, math.nan, math.nan
    sem = float(x.std(ddof=1) / math.sqrt(n))
    return mean, sem, mean - Z95 * sem, mean + Z95 * sem


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a binomial proportion (NaN for n = 0)."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    z2 = Z95 * Z95
    den = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / den
    lo = 0.0 if successes <= 0 else max(0.0, centre - half)
    hi = 1.0 if successes >= n else min(1.0, centre + half)
    return lo, hi


def energy_cdf(energy: ArrayLike, point: ModelPoint, mode: str) -> NDArray[np.float64]:
    """The closed-form CDF of the multi-field acquisition energy (J).

    Scan-stare, eq. (17) with the renewal structure e_M = n (E_U + E_a) + e_S,
    e_S in [0, E_U] (the CDF is flat during a reset):
    ``F = 1 - (1 - P_S)^n {1 - P_R [1 - exp(-e_S / C)]}``, C = 2 pi kappa^2 P_t/(v d).

    Dual-scan, eq. (29) with E~_U = 2 E_U, E~_a = 2 E_a, P~_t = 2 P_t:
    ``F = 1 - (1 - P_S)^{2n} {1 - P_R [1 - exp(-e~_S / (2 C))]}^2``.
    """
    e = np.asarray(energy, dtype=float)
    factor = 1.0 if mode == "scan-stare" else 2.0
    e_u = factor * point.e_fou_J
    cycle = e_u + factor * point.reset_energy_J
    scale = factor * point.energy_scale_J
    pos = np.maximum(e, 0.0)
    n = np.floor(pos / cycle)
    e_s = np.clip(pos - n * cycle, 0.0, e_u)
    inner = 1.0 - point.p_r * -np.expm1(-e_s / scale)
    if mode == "scan-stare":
        survive = (1.0 - point.p_s) ** n * inner
    else:
        survive = (1.0 - point.p_s) ** (2.0 * n) * inner * inner
    out: NDArray[np.float64] = np.where(e < 0.0, 0.0, 1.0 - survive)
    return out


def fields_pmf(k: ArrayLike, point: ModelPoint, mode: str) -> NDArray[np.float64]:
    """P(the trial ends in field k), k >= 1: geometric with P_S (P~_S in dual-scan)."""
    p = point.p_s if mode == "scan-stare" else point.dual_p_s
    kk = np.asarray(k, dtype=float)
    out: NDArray[np.float64] = (1.0 - p) ** (kk - 1.0) * p
    return out


# ------------------------------------------------------------ run logs ---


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


def _read_manifest(path: Path) -> dict[str, Any] | None:
    file = path / MANIFEST
    if not file.exists():
        return None
    try:
        data = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{file}: not a readable run manifest ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{file}: not a run manifest (expected a JSON object)")
    return data


def _scenario_of(text: str, where: Path) -> Scenario:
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
    than ``manifest.json`` describes) or of another schema version raises
    :class:`InputError` naming the file, unless ``skip_bad`` (then it is listed
    in :attr:`RunLog.skipped`). Temporary files (``*.tmp``) are ignored.
    """
    root = Path(path)
    if not root.exists():
        raise InputError(f"{root}: no such run directory")
    if not root.is_dir():
        raise InputError(f"{root}: not a directory")
    manifest = _read_manifest(root)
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
            scen = _scenario_of(info.scenario_toml, f)
            if ref_hash is None and good:
                ref_hash, ref_seed = good[0][3].content_hash, good[0][1].seed
            if ref_hash is not None and (scen.content_hash != ref_hash or info.seed != ref_seed):
                src = "manifest.json" if manifest is not None else good[0][0].name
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
    if manifest is not None and isinstance(manifest.get("trials"), int):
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


# ------------------------------------------------------------- analysis ---


@dataclass
class RunAnalysis:
    """Simulation against theory for one run (SI units)."""

    path: Path
    mode: str
    scenario_name: str
    trials: pd.DataFrame  # one row a trial: energy_J, time_s, fields, resets, winner, ...
    summary: dict[str, Any]
    point: ModelPoint
    point_sim: ModelPoint | None
    skipped: list[tuple[Path, str]]
    scenario: Scenario

    def to_dict(self) -> dict[str, Any]:
        out = dict(self.summary)
        out["path"] = str(self.path)
        out["skipped"] = [{"file": str(p), "reason": r} for p, r in self.skipped]
        return out


def _fov(log: RunLog) -> float:
    return float(log.parameters.get("fou_rad", log.scenario.fou))


def analyze_log(log: RunLog) -> RunAnalysis:
    """Compare the trials of ``log`` with the closed forms re-derived from its metadata."""
    ev = log.events
    tr = trial_table(ev)
    mode = log.mode
    stare = mode == "scan-stare"
    scen = log.scenario
    p_t = float(log.parameters.get("transmit_power_W", math.nan))
    pt = model_point(scen) if not math.isfinite(p_t) else model_point(scen, transmit_power=p_t)
    ends = ev[(ev["event"] == "field_end") & (ev["rho_rad"] <= _fov(log))]
    n_fov = len(ends)
    k_ok = int(ends["snr_ok"].fillna(False).astype(bool).sum())
    p_sim = k_ok / n_fov if n_fov else math.nan
    p_lo, p_hi = wilson_interval(k_ok, n_fov)
    pt_sim = None
    if math.isfinite(p_sim) and p_sim > 0:
        pt_sim = model_point(scen, p_snr_value=min(p_sim, 1.0), transmit_power=pt.transmit_power_W)

    def energy_of(p: ModelPoint | None) -> float:
        if p is None:
            return math.nan
        return p.stare_energy_J if stare else p.dual_energy_J

    def time_of(p: ModelPoint | None) -> float:
        if p is None:
            return math.nan
        return p.stare_time_s if stare else p.dual_time_s

    energies = tr["energy_J"].to_numpy(dtype=float)
    e_mean, e_sem, e_lo, e_hi = mean_interval(energies)
    t_mean, t_sem, t_lo, t_hi = mean_interval(tr["time_s"].to_numpy(dtype=float))
    e_pred, t_pred = energy_of(pt), time_of(pt)
    ks = ks_p = ks_sim = ks_sim_p = math.nan
    if len(energies):
        res = stats.kstest(energies, lambda x: energy_cdf(x, pt, mode))
        ks, ks_p = float(res.statistic), float(res.pvalue)
        if pt_sim is not None:
            p2 = pt_sim
            res = stats.kstest(energies, lambda x: energy_cdf(x, p2, mode))
            ks_sim, ks_sim_p = float(res.statistic), float(res.pvalue)
    acquired = tr["winner"] > 0
    summary: dict[str, Any] = {
        "scenario": scen.name,
        "mode": mode,
        "averaging": log.parameters.get("averaging", scen.snr_averaging),
        "seed": log.seed,
        "trials": len(tr),
        "trials_expected": log.trials_expected,
        "complete": log.complete,
        "shards": len(log.shards),
        "shards_skipped": len(log.skipped),
        "transmit_power_W": pt.transmit_power_W,
        "epsilon": scen.epsilon,
        "energy_J": {
            "mean": e_mean,
            "sem": e_sem,
            "ci95": [e_lo, e_hi],
            "interval": "CLT normal approximation, mean +- 1.96 s/sqrt(n)",
            "predicted": e_pred,
            "rel_error": (e_mean - e_pred) / e_pred if e_pred else math.nan,
            "predicted_with_simulated_P_SNR": energy_of(pt_sim),
        },
        "time_s": {
            "mean": t_mean,
            "sem": t_sem,
            "ci95": [t_lo, t_hi],
            "predicted": t_pred,
            "rel_error": (t_mean - t_pred) / t_pred if t_pred else math.nan,
            "predicted_with_simulated_P_SNR": time_of(pt_sim),
        },
        "fields_mean": float(tr["fields"].mean()) if len(tr) else math.nan,
        "fields_predicted": 1.0 / (pt.p_s if stare else pt.dual_p_s),
        "resets_mean": float(tr["resets"].mean()) if len(tr) else math.nan,
        "acquired_fraction": float(acquired.mean()) if len(tr) else math.nan,
        "P_SNR": {
            "simulated": p_sim,
            "ci95": [p_lo, p_hi],
            "interval": "Wilson score",
            "fields_in_fou": n_fov,
            "fields_snr_ok": k_ok,
            "predicted": pt.p_snr,
        },
        "KS": {
            "statistic": ks,
            "pvalue": ks_p,
            "statistic_simulated_P_SNR": ks_sim,
            "pvalue_simulated_P_SNR": ks_sim_p,
            "cdf": "eq. 17 (scan-stare) / eq. 29 (dual-scan)",
        },
        "consistency": {
            "P_SNR": p_sim / pt.p_snr if pt.p_snr else math.nan,
            "energy": 1.0 - abs(e_mean - e_pred) / e_pred if e_pred else math.nan,
        },
    }
    return RunAnalysis(
        path=log.path,
        mode=mode,
        scenario_name=scen.name,
        trials=tr,
        summary=summary,
        point=pt,
        point_sim=pt_sim,
        skipped=list(log.skipped),
        scenario=scen,
    )


# ---------------------------------------------------------------- sweeps ---


def expand_values(text: str) -> list[Any]:
    """``a,b,c`` (TOML scalars; bare words are strings) or ``start:stop:step`` (inclusive).

    Raises :class:`InputError` naming the text if it cannot be read.
    """
    text = text.strip()
    if not text:
        raise InputError("--values: empty list")
    if ":" in text and "," not in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError(f"--values {text}: expected start:stop:step")
        try:
            start, stop, step = (float(p) for p in parts)
        except ValueError:
            raise InputError(f"--values {text}: start, stop and step must be numbers") from None
        if not all(math.isfinite(v) for v in (start, stop, step)) or step == 0:
            raise InputError(f"--values {text}: step must be non-zero and all values finite")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count < 1:
            raise InputError(f"--values {text}: no value between start and stop with this step")
        if count > 10_000:
            raise InputError(f"--values {text}: {count} values (at most 10000)")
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
            raise InputError(f"--values {text}: empty item")
        try:
            out.append(tomllib.loads(f"v = {item}")["v"])
        except (tomllib.TOMLDecodeError, ValueError, RecursionError):
            out.append(item)
    return out


def _value_label(value: Any) -> str:
    if isinstance(value, float):
        text = f"{value:.6g}"
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", text)


def point_dir_name(index: int, overrides: Mapping[str, Any]) -> str:
    """``point-003-spiral_pitch_urad=30,coverage_factor=0.4``."""
    parts = [f"{k.split('.')[-1]}={_value_label(v)}" for k, v in overrides.items()]
    return f"point-{index:03d}-" + ",".join(parts)


@dataclass(frozen=True)
class SweepPoint:
    index: int
    overrides: dict[str, Any]
    dir: str
    scenario: Scenario


def sweep_points(base: Scenario, grid: Sequence[tuple[str, Sequence[Any]]]) -> list[SweepPoint]:
    """The Cartesian product of the grid, each point a validated scenario.

    A bad key or value raises :class:`ScenarioError` before anything runs.
    """
    keys = [k for k, _ in grid]
    if len(set(keys)) != len(keys):
        raise InputError("--param: the same key is given twice")
    points = []
    for i, combo in enumerate(itertools.product(*[list(v) for _, v in grid])):
        ov = dict(zip(keys, combo, strict=True))
        scen = base.with_overrides(ov)
        points.append(SweepPoint(i, ov, point_dir_name(i, ov), scen))
    return points


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def sweep(
    base: Scenario,
    grid: Sequence[tuple[str, Sequence[Any]]],
    *,
    trials: int,
    out: str | Path,
    seed: int | None = None,
    workers: int | None = 1,
    quiet: bool = True,
    on_point: Callable[[SweepPoint, Any], None] | None = None,
) -> dict[str, Any]:
    """Run :func:`acqsim.runner.run` at every grid point into ``out/point-NNN-.../``.

    ``grid`` is ``[(section.key, values), ...]``; points are the Cartesian
    product. ``out/sweep.json`` describes the grid and is written before the
    first point runs; running again resumes (the runner reuses complete
    shards). Returns the sweep description.
    """
    from acqsim.runner import run

    if trials < 1:
        raise InputError(f"--trials: must be >= 1 (got {trials})")
    seed = seed if seed is not None else (base.seed if base.seed is not None else 0)
    points = sweep_points(base, grid)
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise InputError(f"--out {root}: exists and is not a directory")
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
    file = root / SWEEP_FILE
    if file.exists():
        try:
            old = json.loads(file.read_text())
        except (OSError, ValueError):
            old = None
        same = isinstance(old, dict) and all(
            old.get(k) == desc[k] for k in ("scenario_hash", "params", "trials", "seed")
        )
        if not same:
            raise InputError(
                f"--out {root}: holds another sweep (scenario, grid, trials or seed differ); "
                "choose another --out"
            )
    try:
        root.mkdir(parents=True, exist_ok=True)
        _write_atomic(file, json.dumps(desc, indent=2, sort_keys=True))
    except OSError as exc:
        raise InputError(f"--out {root}: cannot write ({exc.strerror or exc})") from None
    for p in points:
        result = run(
            p.scenario, trials=trials, seed=seed, out=root / p.dir, workers=workers, quiet=quiet
        )
        if on_point is not None:
            on_point(p, result)
    return desc


def load_sweep(path: str | Path) -> dict[str, Any]:
    """The description in ``path/sweep.json`` (:class:`InputError` if unreadable)."""
    file = Path(path) / SWEEP_FILE
    try:
        desc = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{file}: not a readable sweep description ({exc})") from None
    if not isinstance(desc, dict) or desc.get("kind") != "acqsim-sweep" or "points" not in desc:
        raise InputError(f"{file}: not an acqsim sweep description")
    return desc


def summary_row(a: RunAnalysis) -> dict[str, Any]:
    s = a.summary
    e, t, p = s["energy_J"], s["time_s"], s["P_SNR"]
    return {
        "mode": s["mode"],
        "trials": s["trials"],
        "trials_expected": s["trials_expected"],
        "complete": s["complete"],
        "energy_mean_J": e["mean"],
        "energy_ci_low_J": e["ci95"][0],
        "energy_ci_high_J": e["ci95"][1],
        "energy_pred_J": e["predicted"],
        "energy_rel_error": e["rel_error"],
        "energy_pred_sim_psnr_J": e["predicted_with_simulated_P_SNR"],
        "time_mean_s": t["mean"],
        "time_ci_low_s": t["ci95"][0],
        "time_ci_high_s": t["ci95"][1],
        "time_pred_s": t["predicted"],
        "time_pred_sim_psnr_s": t["predicted_with_simulated_P_SNR"],
        "fields_mean": s["fields_mean"],
        "resets_mean": s["resets_mean"],
        "p_snr_sim": p["simulated"],
        "p_snr_ci_low": p["ci95"][0],
        "p_snr_ci_high": p["ci95"][1],
        "p_snr_pred": p["predicted"],
        "ks_stat": s["KS"]["statistic"],
        "ks_pvalue": s["KS"]["pvalue"],
        "consistency_p_snr": s["consistency"]["P_SNR"],
        "consistency_energy": s["consistency"]["energy"],
        "epsilon": s["epsilon"],
        "shards_skipped": s["shards_skipped"],
    }


@dataclass
class SweepAnalysis:
    """One row a sweep point (tidy), and what the sweep description says."""

    path: Path
    description: dict[str, Any]
    table: pd.DataFrame
    skipped: list[tuple[Path, str]]
    points: list[RunAnalysis | None]

    @property
    def keys(self) -> list[str]:
        return [str(p["key"]) for p in self.description["params"]]


def analyze_sweep(path: str | Path, *, skip_bad: bool = False) -> SweepAnalysis:
    """Analyse every point of a sweep directory; points not run yet give a row of NaN."""
    root = Path(path)
    desc = load_sweep(root)
    keys = [str(p["key"]) for p in desc["params"]]
    rows: list[dict[str, Any]] = []
    skipped: list[tuple[Path, str]] = []
    analyses: list[RunAnalysis | None] = []
    for pt in desc["points"]:
        row: dict[str, Any] = {"point": int(pt["index"]), "dir": str(pt["dir"])}
        for k in keys:
            row[k] = pt["overrides"].get(k)
        pdir = root / str(pt["dir"])
        if not pdir.is_dir() or not any(pdir.glob("*.parquet")):
            row.update({"trials": 0, "trials_expected": desc.get("trials"), "complete": False})
            analyses.append(None)
        else:
            a = analyze_log(load_run(pdir, skip_bad=skip_bad))
            skipped.extend(a.skipped)
            row.update(summary_row(a))
            analyses.append(a)
        rows.append(row)
    table = pd.DataFrame(rows)
    return SweepAnalysis(root, desc, table, skipped, analyses)


def analyze_path(path: str | Path, *, skip_bad: bool = False) -> RunAnalysis | SweepAnalysis:
    """A run directory gives a :class:`RunAnalysis`, a sweep directory a :class:`SweepAnalysis`."""
    root = Path(path)
    if (root / SWEEP_FILE).is_file():
        return analyze_sweep(root, skip_bad=skip_bad)
    return analyze_log(load_run(root, skip_bad=skip_bad))


# ---------------------------------------------------------------- figures ---


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def report_figure(a: RunAnalysis) -> Figure:
    """Three panels: energy ECDF against the closed-form CDF, fields per trial
    against the geometric law, and mean energy / time with 95 % intervals."""
    plt = _pyplot()
    s = a.summary
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), layout="constrained")
    ax = axes[0]
    e = np.sort(a.trials["energy_J"].to_numpy(dtype=float))
    n = e.size
    if n:
        ax.step(
            e,
            np.arange(1, n + 1) / n,
            where="post",
            color="k",
            lw=1.4,
            label=f"simulated ({n} trials)",
        )
        grid = np.linspace(0.0, max(float(e.max()) * 1.05, 1e-12), 600)
        ax.plot(
            grid,
            energy_cdf(grid, a.point, a.mode),
            color="C0",
            lw=1.6,
            label=f"closed form (eq. {'17' if a.mode == 'scan-stare' else '29'}), "
            f"KS D={s['KS']['statistic']:.3f}",
        )
        if a.point_sim is not None and a.point_sim.p_snr != a.point.p_snr:
            ax.plot(
                grid,
                energy_cdf(grid, a.point_sim, a.mode),
                color="C1",
                lw=1.2,
                ls="--",
                label=f"closed form, simulated P_SNR={a.point_sim.p_snr:.3f}",
            )
    ax.set_xlabel("acquisition energy (J)")
    ax.set_ylabel("P(E <= e)")
    ax.set_title("energy distribution")
    ax.set_ylim(0, 1.02)
    ax.legend(loc="lower right", fontsize=8)

    ax = axes[1]
    f = a.trials["fields"].to_numpy(dtype=int)
    if f.size:
        kmax = int(f.max())
        ks = np.arange(1, kmax + 1)
        counts = np.array([(f == k).sum() for k in ks]) / f.size
        ax.bar(ks, counts, color="0.6", label="simulated")
        ax.plot(
            ks,
            fields_pmf(ks, a.point, a.mode),
            "o-",
            color="C0",
            label="geometric, P_S" + ("" if a.mode == "scan-stare" else "~"),
        )
    ax.set_xlabel("fields per trial")
    ax.set_ylabel("fraction of trials")
    ax.set_title(f"fields: mean {s['fields_mean']:.3g}, predicted {s['fields_predicted']:.3g}")
    ax.legend(fontsize=8)

    ax = axes[2]
    labels = ["energy (J)", "time (h)"]
    sims = [s["energy_J"], s["time_s"]]
    scale = [1.0, 3600.0]
    for i, (q, sc) in enumerate(zip(sims, scale, strict=True)):
        m = q["mean"] / sc
        lo, hi = (q["ci95"][0] / sc, q["ci95"][1] / sc)
        err = None if not math.isfinite(lo) else [[m - lo], [hi - m]]
        ref = q["predicted"] / sc
        ax.errorbar(
            [i - 0.1],
            [m / ref],
            yerr=None if err is None else np.array(err) / ref,
            fmt="o",
            color="k",
            capsize=5,
            label="simulated (95 % CI, CLT)" if i == 0 else None,
        )
        alt = q["predicted_with_simulated_P_SNR"] / sc
        if math.isfinite(alt):
            ax.plot(
                [i + 0.1],
                [alt / ref],
                "s",
                color="C1",
                label="closed form, simulated P_SNR" if i == 0 else None,
            )
    ax.axhline(1.0, color="C0", lw=1.4, label="closed form")
    ax.set_xticks([0, 1], labels)
    ax.set_xlim(-0.6, 1.6)
    ax.set_ylabel("relative to the closed form")
    ps = s["P_SNR"]
    ax.set_title(
        f"P_SNR {ps['simulated']:.4g} (theory {ps['predicted']:.3g}); "
        f"consistency {s['consistency']['energy']:.1%}"
    )
    ax.legend(fontsize=8)
    fig.suptitle(
        f"{a.scenario_name} — {a.mode}, {s['trials']} trials"
        + ("" if s["complete"] else f" (INCOMPLETE: {s['trials_expected']} expected)")
    )
    return fig  # type: ignore[no-any-return]


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def _series(sa: SweepAnalysis) -> Iterator[tuple[str, pd.DataFrame]]:
    keys = sa.keys
    rest = keys[1:]
    if not rest:
        yield "", sa.table
        return
    for combo, df in sa.table.groupby(rest, sort=False, dropna=False):
        combo = combo if isinstance(combo, tuple) else (combo,)
        label = ", ".join(
            f"{k.split('.')[-1]}={_value_label(v)}" for k, v in zip(rest, combo, strict=True)
        )
        yield label, df


def _theory_curve(
    sa: SweepAnalysis, df: pd.DataFrame
) -> tuple[list[float], dict[str, list[float]]]:
    """Dense closed-form curves along the first key (numeric) for one series."""
    key = sa.keys[0]
    xs = [float(v) for v in df[key]]
    base = scenario_from_dict(sa.description["scenario"], str(sa.path / SWEEP_FILE))
    first = df.iloc[0]
    fixed = {k: (v.item() if hasattr(v, "item") else v) for k, v in first[sa.keys[1:]].items()}
    lo, hi = min(xs), max(xs)
    dense = list(np.linspace(lo, hi, 80)) if hi > lo else [lo]
    out: dict[str, list[float]] = {"energy": [], "time": [], "p_snr": []}
    grid: list[float] = []
    for x in dense:
        try:
            scen = base.with_overrides({key: float(x), **{str(k): v for k, v in fixed.items()}})
        except ScenarioError:
            continue
        mp = model_point(scen)
        stare = scen.mode == "scan-stare"
        grid.append(float(x))
        out["energy"].append(mp.stare_energy_J if stare else mp.dual_energy_J)
        out["time"].append(mp.stare_time_s if stare else mp.dual_time_s)
        out["p_snr"].append(mp.p_snr)
    return grid, out


def _dodge(series: int, xs: Sequence[Any], numeric: bool) -> float:
    """A small x offset per series so that error bars do not overlap."""
    if numeric:
        vals = sorted({float(v) for v in xs})
        step = min((b - a for a, b in itertools.pairwise(vals)), default=1.0)
    else:
        step = 1.0
    return 0.03 * step * series


def sweep_figure(sa: SweepAnalysis) -> Figure:
    """Simulated (95 % intervals) against predicted along the first sweep key:
    energy, time and P_SNR, one curve a combination of the other keys."""
    plt = _pyplot()
    key = sa.keys[0]
    table = sa.table
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), layout="constrained")
    specs = [
        (
            "energy",
            "energy_mean_J",
            "energy_ci_low_J",
            "energy_ci_high_J",
            "energy_pred_J",
            1.0,
            "acquisition energy (J)",
        ),
        (
            "time",
            "time_mean_s",
            "time_ci_low_s",
            "time_ci_high_s",
            "time_pred_s",
            3600.0,
            "acquisition time (h)",
        ),
        ("p_snr", "p_snr_sim", "p_snr_ci_low", "p_snr_ci_high", "p_snr_pred", 1.0, "P_SNR"),
    ]
    xs_all = list(table[key])
    numeric = _numeric(xs_all)
    cats = {v: i for i, v in enumerate(dict.fromkeys(map(str, xs_all)))}
    for si, (label, df) in enumerate(_series(sa)):
        color = f"C{si % 10}"
        x = (
            df[key].astype(float).to_numpy()
            if numeric
            else np.array([cats[str(v)] for v in df[key]], dtype=float)
        )
        x_err = x + _dodge(si, xs_all, numeric)
        dense: tuple[list[float], dict[str, list[float]]] | None = None
        if numeric and len(df) > 1:
            dense = _theory_curve(sa, df)
        for ax, (name, m, lo, hi, pred, sc, ylabel) in zip(axes, specs, strict=True):
            if m not in df:
                continue
            mean = df[m].to_numpy(dtype=float) / sc
            err = np.vstack(
                [mean - df[lo].to_numpy(dtype=float) / sc, df[hi].to_numpy(dtype=float) / sc - mean]
            )
            err = np.clip(np.where(np.isfinite(err), err, 0.0), 0.0, None)
            sim_label = "simulated (95 % CI)" + (f" {label}" if label else "")
            ax.errorbar(
                x_err, mean, yerr=err, fmt="o", color=color, capsize=3, ms=4, label=sim_label
            )
            th_label = "closed form" + (f" {label}" if label else "")
            if dense is not None and dense[0]:
                ax.plot(
                    dense[0],
                    np.array(dense[1][name]) / sc,
                    "-",
                    color=color,
                    lw=1.2,
                    label=th_label,
                )
            else:
                ax.plot(
                    x,
                    df[pred].to_numpy(dtype=float) / sc,
                    "_",
                    color=color,
                    ms=14,
                    mew=2,
                    label=th_label,
                )
            ax.set_ylabel(ylabel)
    for ax in axes:
        ax.set_xlabel(key)
        if not numeric:
            ax.set_xticks(list(cats.values()), list(cats))
    axes[0].legend(fontsize=7)
    trials = sa.description.get("trials")
    fig.suptitle(f"sweep {sa.path.name}: simulated against closed form, {trials} trials a point")
    return fig  # type: ignore[no-any-return]


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Save a PNG atomically (temporary name, then rename) and close the figure."""
    plt = _pyplot()
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    try:
        fig.savefig(tmp, format="png", dpi=dpi)
        os.replace(tmp, p)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"{p}: cannot write ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return p


def _png_data(fig: Figure) -> str:
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _html_table(rows: Sequence[tuple[str, ...]]) -> str:
    head, body = rows[0], rows[1:]
    head = ("quantity", *head[1:]) if head and head[0] == "" else head
    th = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    trs = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{trs}</tbody></table>"


def summary_rows(a: RunAnalysis, fmt: Callable[[Any], str]) -> list[tuple[str, ...]]:
    """The rows of the run comparison table (header first)."""
    s = a.summary
    e, t, p = s["energy_J"], s["time_s"], s["P_SNR"]

    def ci(q: dict[str, Any], sc: float = 1.0) -> str:
        lo, hi = q["ci95"]
        if not math.isfinite(lo):
            return fmt(q["mean"] / sc)
        return f"{fmt(q['mean'] / sc)} [{fmt(lo / sc)}, {fmt(hi / sc)}]"

    def rel(x: float) -> str:
        return f"{x:+.2%}" if math.isfinite(x) else "-"

    return [
        ("", "simulated (95 % CI)", "closed form", "rel. error", "closed form, sim. P_SNR"),
        (
            "energy (J)",
            ci(e),
            fmt(e["predicted"]),
            rel(e["rel_error"]),
            fmt(e["predicted_with_simulated_P_SNR"]),
        ),
        (
            "time (h)",
            ci(t, 3600.0),
            fmt(t["predicted"] / 3600),
            rel(t["rel_error"]),
            fmt(t["predicted_with_simulated_P_SNR"] / 3600),
        ),
        (
            "P_SNR (Wilson CI)",
            f"{fmt(p['simulated'])} [{fmt(p['ci95'][0])}, {fmt(p['ci95'][1])}]",
            fmt(p["predicted"]),
            rel(p["simulated"] / p["predicted"] - 1 if p["predicted"] else math.nan),
            "",
        ),
        (
            "fields per trial",
            fmt(s["fields_mean"]),
            fmt(s["fields_predicted"]),
            rel(s["fields_mean"] / s["fields_predicted"] - 1),
            "",
        ),
        ("resets per trial", fmt(s["resets_mean"]), fmt(s["fields_predicted"] - 1), "", ""),
        (
            "KS statistic (energy CDF)",
            fmt(s["KS"]["statistic"]),
            f"p = {fmt(s['KS']['pvalue'])}",
            "",
            fmt(s["KS"]["statistic_simulated_P_SNR"]),
        ),
        ("P_SNR consistency (sim/th)", f"{s['consistency']['P_SNR']:.2%}", "", "", ""),
        ("energy consist. 1-|E-E_M|/E_M", f"{s['consistency']['energy']:.2%}", "", "", ""),
    ]


def write_html(
    result: RunAnalysis | SweepAnalysis, path: str | Path, fmt: Callable[[Any], str] = str
) -> Path:
    """A self-contained HTML report (tables, embedded PNG figures), written atomically."""
    out = Path(path)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        "<title>acqsim analysis</title><style>body{font-family:sans-serif;margin:2em}"
        "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #bbb;"
        "padding:3px 7px;text-align:right}td:first-child{text-align:left}</style></head><body>",
    ]
    if isinstance(result, RunAnalysis):
        s = result.summary
        parts.append(f"<h1>{html.escape(result.scenario_name)} ({html.escape(result.mode)})</h1>")
        parts.append(
            f"<p>{html.escape(str(result.path))}: {s['trials']} trials"
            f"{'' if s['complete'] else ' — INCOMPLETE, ' + str(s['trials_expected']) + ' expected'}"
            f", seed {s['seed']}, averaging {html.escape(str(s['averaging']))}. "
            "Intervals: mean ± 1.96 s/√n (central limit theorem); "
            "P_SNR: Wilson score.</p>"
        )
        if result.skipped:
            parts.append(f"<p>{len(result.skipped)} bad shard(s) skipped.</p>")
        parts.append(_html_table(summary_rows(result, fmt)))
        parts.append(f"<p><img src='data:image/png;base64,{_png_data(report_figure(result))}'></p>")
        parts.append("<h2>Trials</h2>")
        parts.append(
            result.trials.head(500).to_html(index=False, float_format=lambda x: f"{x:.6g}")
        )
    else:
        parts.append(f"<h1>Sweep {html.escape(str(result.path))}</h1>")
        parts.append(
            f"<p>{len(result.table)} points, {result.description.get('trials')} trials a "
            "point. Intervals: CLT (energy, time), Wilson (P_SNR).</p>"
        )
        if result.skipped:
            parts.append(f"<p>{len(result.skipped)} bad shard(s) skipped.</p>")
        parts.append(f"<p><img src='data:image/png;base64,{_png_data(sweep_figure(result))}'></p>")
        parts.append(result.table.to_html(index=False, float_format=lambda x: f"{x:.5g}"))
    parts.append("</body></html>")
    try:
        _write_atomic(out, "\n".join(parts))
    except OSError as exc:
        raise InputError(f"--html {out}: cannot write ({exc.strerror or exc})") from None
    return out

"""The acquisition sequence of one trial as a figure (matplotlib, Agg).

Four panels on one time axis:

1. a Gantt strip per terminal: the fields it scans (or, in scan-stare, the
   partner staring), the resets, the detector's evaluated stretches, and the
   acquisition instant with the terminal that won;
2. the passes of each beam by its receiver (``pass`` events, cross-track
   distance) against the maximum acquisition angle tau d;
3. the window SNR (``window`` events: the largest averaged SNR of an
   evaluated stretch) against the threshold Q-bar;
4. the cumulative energy of the trial and of each scanning terminal.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from acqsim.errors import InputError
from acqsim.eventlog import LogError, read_metadata

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["load_trial", "timeline_figure"]

_LINK_COLOR = {1: "C0", 2: "C1"}


def load_trial(run_dir: str | Path, trial: int) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The events of ``trial`` and the shard's model parameters.

    Reads only the shard whose metadata range holds the trial. An unknown
    trial raises :class:`InputError` naming it and the trials present.
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise InputError(f"{root}: no such run directory")
    files = sorted(p for p in root.glob("*.parquet") if p.is_file())
    if not files:
        raise InputError(f"{root}: no shards (*.parquet) in this directory")
    ranges: list[tuple[int, int]] = []
    for f in files:
        try:
            info = read_metadata(f)
        except LogError as exc:
            raise InputError(str(exc)) from None
        ranges.append((info.trial_start, info.trial_stop))
        if info.trial_start <= trial < info.trial_stop:
            try:
                table = pq.read_table(f, filters=[("trial", "=", int(trial))])
            except (OSError, pa.ArrowException) as exc:
                raise InputError(f"{f}: not a readable Parquet file ({exc})") from None
            events = table.to_pandas()
            if events.empty:
                break
            params = dict(info.parameters)
            params.setdefault("scenario_toml", info.scenario_toml)
            return events.reset_index(drop=True), params
    held = _describe_ranges(ranges)
    raise InputError(f"--trial {trial}: no such trial in {root} (it holds trials {held})")


def _describe_ranges(ranges: list[tuple[int, int]]) -> str:
    merged: list[list[int]] = []
    for a, b in sorted(ranges):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return ", ".join(f"{a}-{b - 1}" if b - 1 > a else f"{a}" for a, b in merged) or "none"


def _time_unit(t_max: float) -> tuple[float, str]:
    if t_max > 7200.0:
        return 3600.0, "h"
    if t_max > 120.0:
        return 60.0, "min"
    return 1.0, "s"


def timeline_figure(events: pd.DataFrame, parameters: dict[str, Any]) -> Figure:
    """The figure of one trial's events (rows of :data:`acqsim.eventlog.COLUMNS`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if events.empty:
        raise InputError("no events for this trial")
    ev = events.reset_index(drop=True)
    ev = ev.iloc[np.argsort(ev["t_s"].to_numpy(dtype=float), kind="stable")]
    trial = int(ev["trial"].iloc[0])
    mode = str(ev["mode"].iloc[0])
    links = (1,) if mode == "scan-stare" else (1, 2)
    t_end = float(ev["t_s"].max())
    sc, unit = _time_unit(max(t_end, 1e-9))
    q_bar = float(parameters.get("snr_threshold", math.nan))
    tau_d = float(parameters.get("coverage_factor", math.nan)) * float(
        parameters.get("pitch_rad", math.nan)
    )
    acq = ev[ev["event"] == "acquired"]
    t_acq = float(acq["t_s"].iloc[0]) if len(acq) else math.nan
    winner = int(acq["terminal"].iloc[0]) if len(acq) else 0
    win_link = int(acq["link"].iloc[0]) if len(acq) and pd.notna(acq["link"].iloc[0]) else 0

    fig, axes = plt.subplots(
        4,
        1,
        figsize=(12, 9),
        sharex=True,
        layout="constrained",
        gridspec_kw={"height_ratios": [1.1, 1.0, 1.3, 1.0]},
    )
    # 1. Gantt strip
    ax = axes[0]
    rows = {1: 1.0, 2: 0.0}
    starts = ev[ev["event"] == "field_start"]
    ends = ev[ev["event"] == "field_end"]
    for _, r in starts.iterrows():
        link = int(r["link"])
        fld = int(r["field"])
        e = ends[(ends["link"] == link) & (ends["field"] == fld)]
        t1 = float(e["t_s"].iloc[0]) if len(e) else t_end
        ok = bool(e["snr_ok"].iloc[0]) if len(e) and pd.notna(e["snr_ok"].iloc[0]) else False
        t0 = float(r["t_s"])
        shade = 0.35 if fld % 2 == 0 else 0.6
        ax.broken_barh(
            [(t0 / sc, (t1 - t0) / sc)],
            (rows[link] - 0.35, 0.7),
            facecolors=_LINK_COLOR[link],
            alpha=shade,
            edgecolor="k",
            lw=0.5,
        )
        inside = float(r["rho_rad"]) <= float(parameters.get("fou_rad", math.inf))
        tag = f"F{fld}" + ("" if inside else " (rx outside U)")
        if not (bool(r["in_fov"]) if pd.notna(r["in_fov"]) else True):
            tag += " no FOV"
        if ok:
            tag += " SNR ok"
        ax.text(
            (t0 + 0.5 * (t1 - t0)) / sc,
            rows[link],
            tag,
            ha="center",
            va="center",
            fontsize=7,
            clip_on=True,
        )
    if mode == "scan-stare":
        ax.broken_barh(
            [(0.0, t_end / sc)], (rows[2] - 0.25, 0.5), facecolors="0.85", edgecolor="0.5", lw=0.5
        )
        ax.text(
            0.01,
            rows[2] + 0.3,
            "T2 stares (detector of link 1)",
            transform=ax.get_yaxis_transform(),
            fontsize=7,
            va="bottom",
        )
    resets = ev[ev["event"] == "reset_start"]
    reset_ends = ev[ev["event"] == "reset_end"]
    for _, r in resets.iterrows():
        term = int(r["terminal"])
        t0 = float(r["t_s"])
        re_ = reset_ends[(reset_ends["terminal"] == term) & (reset_ends["field"] == r["field"])]
        t1 = float(re_["t_s"].iloc[0]) if len(re_) else t0
        if t1 > t0:
            ax.broken_barh([(t0 / sc, (t1 - t0) / sc)], (rows[term] - 0.4, 0.8), facecolors="C3")
        ax.plot(
            [t0 / sc],
            [rows[term] + 0.42],
            "v",
            color="C3",
            ms=6,
            label="reset" if term == 1 and r.name == resets.index[0] else None,
        )
    windows = ev[ev["event"] == "window"]
    for link in links:
        w = windows[windows["link"] == link]
        det = 3 - link
        ax.plot(
            w["t_s"] / sc,
            np.full(len(w), rows[det] - 0.42),
            "|",
            color=_LINK_COLOR[link],
            ms=6,
            label=f"stretch evaluated by T{det}" if len(w) else None,
        )
    if math.isfinite(t_acq):
        ax.plot(
            [t_acq / sc],
            [rows[winner]],
            "*",
            color="gold",
            mec="k",
            ms=16,
            zorder=5,
            label=f"T{winner} detects T{win_link}'s beam",
        )
    ax.set_yticks([rows[2], rows[1]], ["T2", "T1"])
    ax.set_ylim(-0.7, 1.7)
    ax.legend(loc="upper left", fontsize=7, ncols=4)
    ax.set_title(
        "fields scanned by each terminal (tags: its beam toward the partner), resets, detector stretches",
        fontsize=9,
        loc="left",
    )

    # 2. passes
    ax = axes[1]
    passes = ev[ev["event"] == "pass"]
    for link in links:
        p = passes[passes["link"] == link]
        ax.plot(
            p["t_s"] / sc,
            p["cross_track_rad"] * 1e6,
            "o",
            ms=4,
            color=_LINK_COLOR[link],
            label=f"beam of T{link} passes T{3 - link}",
        )
    if math.isfinite(tau_d):
        ax.axhline(tau_d * 1e6, color="k", ls="--", lw=1, label=f"tau d = {tau_d * 1e6:.3g} urad")
    ax.set_ylabel("cross-track (urad)")
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("passes of the beam by the receiver", fontsize=9, loc="left")

    # 3. window SNR
    ax = axes[2]
    floor = (q_bar if math.isfinite(q_bar) else 1.0) * 1e-6
    for link in links:
        w = windows[windows["link"] == link]
        y = np.maximum(w["window_snr"].to_numpy(dtype=float), floor)
        reached = w["snr_ok"].fillna(False).to_numpy(dtype=bool)
        ax.plot(
            w["t_s"][~reached] / sc,
            y[~reached],
            "o",
            ms=4,
            color=_LINK_COLOR[link],
            alpha=0.7,
            label=f"link {link}: max averaged SNR of a stretch",
        )
        if reached.any():
            ax.plot(
                w["t_s"][reached] / sc,
                y[reached],
                "D",
                ms=6,
                color=_LINK_COLOR[link],
                mec="k",
                label=f"link {link}: reached Q",
            )
    detects = ev[ev["event"] == "detect"]
    for _, r in detects.iterrows():
        fov = bool(r["in_fov"]) if pd.notna(r["in_fov"]) else True
        ax.axvline(
            float(r["t_s"]) / sc, color=_LINK_COLOR[int(r["link"])], lw=0.8, ls="-" if fov else ":"
        )
    if math.isfinite(q_bar):
        ax.axhline(q_bar, color="k", ls="--", lw=1, label=f"Q = {q_bar:.3g}")
    ax.set_yscale("log")
    ax.set_ylim(floor * 0.5, (q_bar if math.isfinite(q_bar) else 1.0) * 10)
    ax.set_ylabel("window SNR")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("averaged SNR over T_stat against the threshold", fontsize=9, loc="left")

    # 4. energy
    ax = axes[3]
    ax.plot(ev["t_s"] / sc, ev["energy_J"], "-", color="k", lw=1.5, label="trial (all terminals)")
    for link in links:
        own = ev[ev["terminal"] == link]
        if len(own) and len(links) > 1:
            ax.plot(
                own["t_s"] / sc,
                own["terminal_energy_J"],
                "--",
                color=_LINK_COLOR[link],
                lw=1,
                label=f"T{link}",
            )
    ax.set_ylabel("energy (J)")
    ax.set_xlabel(f"time ({unit})")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("cumulative energy", fontsize=9, loc="left")

    for a in axes:
        if math.isfinite(t_acq):
            a.axvline(t_acq / sc, color="gold", lw=1.5, ls="-", alpha=0.8, zorder=0)
        a.grid(alpha=0.3)
    fields = int(ev["field"].max()) + 1
    e_final = float(ev["energy_J"].max())
    outcome = (
        f"acquired at {t_acq / sc:.4g} {unit}: T{winner} detected T{win_link}'s beam"
        + (f" (T{win_link}'s scan won)" if len(links) > 1 else "")
        if math.isfinite(t_acq)
        else "not acquired"
    )
    fig.suptitle(
        f"trial {trial} ({mode}): {fields} field(s), {fields - 1} reset(s), "
        f"{e_final:.4g} J — {outcome}",
        fontsize=11,
    )
    return fig

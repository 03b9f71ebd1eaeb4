"""Control variates of a run: companions and controls from a run's trials and log.

Builds a run's :class:`acqsim.analysis.cv.companion.CompanionModel`, the
``cv_*`` fields of its per-trial table, the check that a log's
``field_start`` draws are the regenerated ones, and paired runs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from acqsim.analysis.cv.companion import CompanionModel, companion_controls
from acqsim.analysis.cv.estimator import (
    continuations,
    continued_law,
    cv_fields,
    paired_difference,
)
from acqsim.physics.pointing import pointing_draw
from acqsim.scenario.model import Scenario
from acqsim.streams import fov_draw

__all__ = [
    "logged_draw_mismatches",
    "paired_runs",
    "run_cv_fields",
    "run_model",
]


def run_model(
    scenario: Scenario, seed: int, transmit_power_W: float, mode: str | None = None
) -> CompanionModel:
    """The companion of a run (``mode`` defaults to the scenario's)."""
    return CompanionModel.from_scenario(scenario, seed, transmit_power_W, mode)


def run_cv_fields(model: CompanionModel, trials: Any) -> dict[str, dict[str, Any]]:
    """``cv_*`` fields of ``energy_J`` and ``time_s`` for a per-trial table (``trial``,
    ``energy_J``, ``time_s``, ``fields`` columns), and a ``companion`` entry with the exact
    means (and their measured accuracy where they are sampled over the pointing law)."""
    idx = np.asarray(trials["trial"], dtype=np.int64)
    values = {k: np.asarray(trials[k], dtype=float) for k in ("energy_J", "time_s")}
    out = cv_fields(model, idx, values, fields=np.asarray(trials["fields"], dtype=float))
    if model.available and model.sampled and "companion" in out:
        out["companion"].setdefault("means_accuracy", model.means_accuracy)
    return out


def logged_draw_mismatches(model: CompanionModel, events: Any) -> int:
    """``field_start`` rows of a log whose (rho, theta, in_fov) are not the regenerated draws.

    Non-zero means the log was not written by an engine drawing through
    :mod:`acqsim.streams` with this seed (e.g. another version): the companion
    would not be the trials' and its estimate must not be used.
    """
    rows = events[events["event"] == "field_start"]
    bad = 0
    for trial, fld, link, rho, theta, fov in zip(
        rows["trial"],
        rows["field"],
        rows["link"],
        rows["rho_rad"],
        rows["theta_rad"],
        rows["in_fov"],
        strict=True,
    ):
        pf = int(fld) if model.redraw else 0
        r, t = pointing_draw(model.seed, int(trial), pf, int(link), *model.pointing)
        f = fov_draw(model.seed, int(trial), int(fld), int(link), model.p_v)
        bad += (r, t, f) != (float(rho), float(theta), bool(fov))
    return bad


def paired_runs(
    model_a: CompanionModel, trials_a: Any, model_b: CompanionModel, trials_b: Any
) -> dict[str, Any]:
    """Paired differences a - b of mean energy and time on the trials both runs hold.

    Runs with the same master seed share every trial's pointing and
    field-of-view draws (common random numbers; T1's link of a dual-scan trial
    is the scan-stare trial's), so the per-trial differences have far less
    variance than either run; both runs' companions are controls, and the interval is
    the calibrated one with both runs' mismatches
    (:func:`acqsim.analysis.cv.estimator.calibrated_cv_estimate`).
    """
    ia = np.asarray(trials_a["trial"], dtype=np.int64)
    ib = np.asarray(trials_b["trial"], dtype=np.int64)
    common = np.intersect1d(ia, ib)
    out: dict[str, Any] = {"trials": int(common.size), "common_seed": model_a.seed == model_b.seed}
    pos_a = {int(t): i for i, t in enumerate(ia)}
    pos_b = {int(t): i for i, t in enumerate(ib)}
    sel_a = np.array([pos_a[int(t)] for t in common], dtype=np.int64)
    sel_b = np.array([pos_b[int(t)] for t in common], dtype=np.int64)
    usable = model_a.available and model_b.available and common.size > 6
    if usable:
        comp_a = companion_controls(model_a, common)
        comp_b = companion_controls(model_b, common)
        ca, cb = comp_a.matrix, comp_b.matrix
        fa = np.asarray(trials_a["fields"], dtype=float)[sel_a]
        fb = np.asarray(trials_b["fields"], dtype=float)[sel_b]
        cont_a = continuations(model_a, fa, comp_a) if model_a.continuable else None
        cont_b = continuations(model_b, fb, comp_b) if model_b.continuable else None
    for key in ("energy_J", "time_s"):
        ya = np.asarray(trials_a[key], dtype=float)[sel_a]
        yb = np.asarray(trials_b[key], dtype=float)[sel_b]
        if usable:
            law_a, fix_a = continued_law(model_a, key, fa, comp_a, continuation=cont_a)
            law_b, fix_b = continued_law(model_b, key, fb, comp_b, -1.0, cont_b)
            laws = [law_a, law_b]
            fix = None
            if fix_a is not None or fix_b is not None:  # a's correction less b's
                fix = (0.0 if fix_a is None else fix_a) - (0.0 if fix_b is None else fix_b)
            out[key] = paired_difference(
                ya, ca, model_a.means, yb, cb, model_b.means, laws=laws, correction=fix
            )
        else:
            z = np.zeros((ya.size, 0))
            out[key] = paired_difference(ya, z, [], yb, z, [])
    return out

"""The design space of :mod:`acqsim.analysis.design.optimize`: parameters, start, candidates, seeds.

A :class:`Param` is one searched scenario key with its bounds and first
grid step; :func:`design_space` builds them around the paper's optimum
(:func:`analytic_start`). A :class:`Candidate` is one design point with the
per-trial energy and time of the batches simulated for it; batch ``b`` of
every candidate has the seed :func:`batch_seed` gives (common random
numbers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from acqsim.errors import ParameterError
from acqsim.scenario.model import Scenario
from acqsim.scenario.schema import SCHEMA
from acqsim.theory import optimum

__all__ = [
    "DEFAULT_PARAMS",
    "Candidate",
    "Param",
    "analytic_start",
    "batch_seed",
    "canonical",
    "design_dir_name",
    "design_space",
]

DEFAULT_PARAMS = ("scan.spiral_pitch_urad", "scan.coverage_factor", "scan.fou_mrad")
# keys whose values are positive scales (searched in log); coverage is searched linearly
_LINEAR = {"scan.coverage_factor"}
_LOWEST_COVERAGE = 0.05
_KINDS = {"sel": 0, "val": 1, "cmp": 2}

# ---------------------------------------------------------- design space ---


@dataclass(frozen=True)
class Param:
    """One design parameter: scenario key (units as in the key), start, bounds, step.

    The search works in ``z = log(value)`` (``log``) or ``z = value``; ``step``
    is the first round's grid step in z.
    """

    key: str
    start: float
    lo: float
    hi: float
    log: bool
    step: float

    def to_z(self, value: float) -> float:
        """The search coordinate of ``value`` (scenario-key units)."""
        return math.log(value) if self.log else value

    def from_z(self, z: float) -> float:
        """The value (scenario-key units) at search coordinate ``z``."""
        return math.exp(z) if self.log else z

    @property
    def z_lo(self) -> float:
        """The lower bound in the search coordinate."""
        return self.to_z(self.lo)

    @property
    def z_hi(self) -> float:
        """The upper bound in the search coordinate."""
        return self.to_z(self.hi)


def _coverage_max() -> float:
    """The largest coverage factor the schema accepts (1/2 today; 1 if opened)."""
    check = SCHEMA["scan"]["coverage_factor"].check
    return 1.0 if check is None or check(1.0) is None else 0.5


def analytic_start(scenario: Scenario) -> dict[str, float]:
    """The paper's optimum in scenario-key units for the scenario's mode.

    d_opt (eq. 21), tau = 1/2 and U_opt (eq. 26 scan-stare, eq. 45 dual-scan);
    where U_opt is infinite (P_V = 1) the scenario's U. Other keys: their
    scenario values.
    """
    opt = optimum(scenario)
    key = "scan_stare" if scenario.mode == "scan-stare" else "dual_scan"
    u = opt[key]["fou_rad"] * 1e3
    start = {
        "scan.spiral_pitch_urad": float(opt["spiral_pitch_rad"]) * 1e6,
        "scan.coverage_factor": 0.5,
        "scan.fou_mrad": float(u) if math.isfinite(u) else scenario.fou * 1e3,
    }
    return start


def design_space(scenario: Scenario, keys: Sequence[str]) -> list[Param]:
    """The parameters searched, started at the analytic optimum.

    Bounds: tau in [0.05, tau_max] (tau_max the schema's limit), every other
    key a factor 4 either side of its start. First step: 0.1 in tau, a factor
    e^0.2 (about 22 %) in the others.

    Raises
    ------
    ParameterError
        If a key is not a float scenario key (or is given twice).
    """
    if not keys:
        raise ParameterError("params", "no key given")
    if len(set(keys)) != len(keys):
        raise ParameterError("params", "the same key is given twice")
    start = analytic_start(scenario)
    out = []
    for key in keys:
        section, _, name = key.partition(".")
        spec = SCHEMA.get(section, {}).get(name)
        if spec is None or spec.kind != "float" or section in ("run",):
            raise ParameterError("params", "not a numeric scenario key (section.key)", key)
        if key in start:
            s = start[key]
        else:
            value = scenario.values.get(section, {}).get(name)
            if value is None:
                raise ParameterError("params", "the scenario has no value to start from", key)
            s = float(value)
        if key in _LINEAR:
            hi = _coverage_max()
            out.append(Param(key, min(s, hi), _LOWEST_COVERAGE, hi, False, 0.1))
            continue
        if s <= 0:
            raise ParameterError("params", f"must be positive to be searched (got {s:g})", key)
        out.append(Param(key, s, s / 4.0, s * 4.0, True, 0.2))
    return out


def canonical(value: float) -> float:
    """``value`` rounded to 6 significant digits: the key of a design point."""
    return float(f"{value:.6g}")


# ------------------------------------------------------------ candidates ---


@dataclass
class Candidate:
    """A design point and its simulated batches (per-trial energy and time)."""

    index: int
    params: dict[str, float]
    dir: str
    selection: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = field(
        default_factory=dict
    )
    validation: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = field(
        default_factory=dict
    )

    def trials(self, kind: str, batches: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Energy and time of batches 0 .. ``batches``-1 of ``kind``, concatenated."""
        store = self.selection if kind == "sel" else self.validation
        e = [store[b][0] for b in range(batches)]
        t = [store[b][1] for b in range(batches)]
        return np.concatenate(e), np.concatenate(t)

    def batch_trials(
        self, kind: str, batches: Sequence[int]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Energy and time of the given batches of ``kind``, concatenated."""
        store = self.selection if kind == "sel" else self.validation
        return (
            np.concatenate([store[b][0] for b in batches]),
            np.concatenate([store[b][1] for b in batches]),
        )

    def batches(self, kind: str = "sel") -> int:
        """The number of leading batches 0, 1, ... present."""
        store = self.selection if kind == "sel" else self.validation
        n = 0
        while n in store:
            n += 1
        return n


def batch_seed(seed: int, kind: str, batch: int) -> int:
    """The master seed of batch ``batch`` of ``kind``, shared by all candidates.

    ``kind``: ``sel`` (search), ``val`` (validation), ``cmp``
    (:func:`compare_designs`). ``SeedSequence([seed, kind code, batch])``
    reduced to 63 bits: distinct, independent seeds for each kind and batch.
    """
    words = np.random.SeedSequence([seed, _KINDS[kind], batch]).generate_state(2, np.uint32)
    return int(words[0]) << 31 | int(words[1]) >> 1


def design_dir_name(index: int) -> str:
    """``design=3``: hive-style folders (``design=K/kind=sel/batch=B/`` holds a
    runner directory), so an optimisation directory reads as one Parquet
    dataset with the columns ``design``, ``kind`` and ``batch``
    (``_result.json`` maps the design index to its parameters)."""
    return f"design={index}"

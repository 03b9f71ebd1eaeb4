"""acqsim: energy and time of beaconless optical link acquisition, simulated and predicted.

The closed-form model follows Yang & Li, *Energy Consumption of GEO-to-ground
Beaconless Link Acquisition Against Random Vibration with Coherent Detection*
("the seed paper"); equation numbers in docstrings are the paper's.

The names below are imported on first use (``acqsim.run``, ``from acqsim
import load_scenario``), so that ``import acqsim.<module>`` loads only what
that module needs: the console script starts the worker pool's fork server
before the heavy imports (:mod:`acqsim.launcher`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from acqsim.runner.run import run
    from acqsim.scenario.model import Scenario, load_scenario
    from acqsim.scenario.schema import ScenarioError
    from acqsim.theory import predict
    from acqsim.version import __version__

__all__ = ["Scenario", "ScenarioError", "__version__", "load_scenario", "predict", "run"]

_HOME = {
    "run": "acqsim.runner.run",
    "Scenario": "acqsim.scenario.model",
    "ScenarioError": "acqsim.scenario.schema",
    "load_scenario": "acqsim.scenario.model",
    "predict": "acqsim.theory",
    "__version__": "acqsim.version",  # package metadata: read on first use
}


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        try:  # a submodule, as ``import acqsim`` once made ``acqsim.runner`` available
            return importlib.import_module(f"acqsim.{name}")
        except ModuleNotFoundError:
            raise AttributeError(f"module 'acqsim' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

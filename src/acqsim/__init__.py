"""acqsim: energy and time of beaconless optical link acquisition, simulated and predicted.

The closed-form model follows Yang & Li, *Energy Consumption of GEO-to-ground
Beaconless Link Acquisition Against Random Vibration with Coherent Detection*
("the seed paper"); equation numbers in docstrings are the paper's.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("acqsim")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

from acqsim.scenario import Scenario, ScenarioError, load_scenario
from acqsim.theory import predict


def run(*args: object, **kwargs: object) -> object:
    """Simulate a scenario; see :func:`acqsim.runner.run`."""
    from acqsim.runner import run as _run

    return _run(*args, **kwargs)  # type: ignore[arg-type]


__all__ = ["Scenario", "ScenarioError", "__version__", "load_scenario", "predict", "run"]

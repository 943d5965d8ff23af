"""coland: coordinated landing of several thrust-vectoring aircraft on JSBSim.

Packages: ``coland.harness`` (simulation side: scenarios, FDM wrapper, fleet, telemetry, metrics,
CLI) and ``coland.controllers`` (control side: pure numpy, never imports jsbsim/pandas/matplotlib).
``coland.aircraft`` holds the JSBSim aircraft data.
"""

__version__ = "0.1.0"

from .harness.run import RunResult, run_scenario  # noqa: E402
from .harness.scenario import AgentIC, Obstacle, Scenario, ScenarioError, load_scenario  # noqa: E402

__all__ = ["AgentIC", "Obstacle", "RunResult", "Scenario", "ScenarioError", "load_scenario",
           "run_scenario", "__version__"]

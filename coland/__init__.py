"""coland: coordinated landing of several thrust-vectoring aircraft on JSBSim.

Packages, imports running downward only (``docs/architecture.md``; checked by import-linter):
``cli`` → ``tuning`` → ``api`` → ``plots`` → ``analysis`` → ``records`` → ``harness`` →
``controllers``; ``aircraft`` holds the JSBSim data. The names below are the Python API; they
are imported on first use, so ``import coland.controllers`` loads neither jsbsim, pandas nor
matplotlib.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_API = {
    "RunResult": "coland.api", "run_scenario": "coland.api", "write_run": "coland.api",
    "simulate": "coland.api", "Flight": "coland.api",
    "Simulator": "coland.harness.simulator",
    "AgentIC": "coland.harness.scenario", "Obstacle": "coland.harness.scenario",
    "Scenario": "coland.harness.scenario", "ScenarioError": "coland.harness.scenario",
    "load_scenario": "coland.harness.scenario",
}

__all__ = [*sorted(_API), "__version__"]


def __getattr__(name: str) -> Any:
    """The Python API, imported on first use (PEP 562)."""
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'coland' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)

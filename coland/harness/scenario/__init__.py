"""Scenarios: the schema (:mod:`.schema`, composed of the components' configs), its validation
(:mod:`.validate`) and TOML loading with the shipped, versioned scenarios (:mod:`.load`)."""

from coland.harness.scenario.load import (
    load_scenario,
    read_source,
    resolve_shipped,
    scenario_from_dict,
    shipped_names,
    shipped_scenarios,
    shipped_version,
)
from coland.harness.scenario.schema import (
    AgentIC,
    ControllerConfig,
    Limits,
    Obstacle,
    Scenario,
    ScenarioError,
)

__all__ = ["AgentIC", "ControllerConfig", "Limits", "Obstacle", "Scenario", "ScenarioError",
           "load_scenario", "read_source", "resolve_shipped", "scenario_from_dict",
           "shipped_names", "shipped_scenarios", "shipped_version"]

"""The types of the metrics (:func:`coland.analysis.metrics.compute_metrics`): plain JSON
dictionaries (``metrics.json`` is exactly one), typed so that a reader and a type checker know
every key. Definitions and units are in :mod:`coland.analysis.metrics`."""

from __future__ import annotations

from typing import NotRequired, TypedDict


class AgentMetrics(TypedDict):
    """One agent's metrics (``metrics["agents"][agent_id]``)."""

    touchdown_time_s: float | None
    touchdown_x_m: float | None
    touchdown_y_m: float | None
    touchdown_sink_rate_mps: float | None
    J1: float | None
    J2: float | None
    max_abs_elevator_deg: float | None
    max_abs_tvc_deg: float | None
    max_load_factor_g: float | None
    min_load_factor_g: float | None
    termination: str
    duration_s: float | None
    max_alpha_dev_deg: float | None
    overshoot_pct: float | None
    rise_time_s: float | None
    steady_state_error: float | None
    min_obstacle_clearance_m: float | None
    tvc_moment_share: float | None
    J1_moment: float | None
    J2_moment: float | None


class SeparationEvent(TypedDict):
    """The first tick at which a pair came closer than the threshold."""

    agents: list[str]
    time_s: float
    distance_m: float


class Verdict(TypedDict):
    """Whether the fleet landed safely, and every reason it did not
    (:mod:`coland.analysis.verdict`)."""

    passed: bool
    failures: list[str]


class FleetMetrics(TypedDict):
    """The fleet's metrics (``metrics["fleet"]``)."""

    touchdown_spread_s: float | None
    min_separation_m: float | None
    landed_all: bool
    J1_total: float | None
    J2_total: float | None
    separation_events: list[SeparationEvent]
    consensus_error_rms_m: float | None
    min_obstacle_clearance_m: float | None
    obstacle_cleared_all: bool | None
    tvc_moment_share: float | None
    J1_moment_total: float | None
    J2_moment_total: float | None
    verdict: Verdict


class LinkMetrics(TypedDict):
    """What one link carried (measured feedback; :class:`coland.controllers.links.LinkStats`):
    messages put on it and delivered, their mean latency, and the mean age of the message the
    receiver held [s]."""

    sent: int
    delivered: int
    delivered_fraction: float
    mean_latency_s: float
    mean_age_s: float


class Metrics(TypedDict):
    """Per-agent and fleet metrics of one flight; ``links`` (measured feedback only): per link,
    keyed ``"A1->A2"`` (sender -> receiver)."""

    agents: dict[str, AgentMetrics]
    fleet: FleetMetrics
    links: NotRequired[dict[str, LinkMetrics]]

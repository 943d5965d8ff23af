"""The coordination layer's configuration (``[coordination]``): which law, who leads, over which
graph, the reference's bounds and the measured feedback's fields, and what makes a
configuration unflyable (:meth:`CoordinationConfig.errors`). The laws themselves are
:mod:`coland.controllers.coordination`; their derivations and the measurements behind each
default are in that module's note.
"""


from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coland.controllers.config import choice, documented, ranged
from coland.controllers.graph import SHAPES, adjacency, cut_off, fitted_gain, geometric_errors
from coland.controllers.links import LinksConfig

MODES = ("none", "consensus", "leader_follower")
FEEDBACKS = ("reference", "measured")


DEFAULT_JERK_MPS3 = 1.0
"""The reference-feedback jerk bound when ``max_jerk_mps3`` is omitted [m/s³] (module note)."""


@dataclass(frozen=True)
class CoordinationConfig:
    """The coordination layer (``[coordination]``): which law, who leads, over which graph.

    ``mode``: ``consensus`` (eq. 11 over the graph; the default, the paper's scenario 1),
    ``leader_follower`` (eq. 12; the paper's scenario 2), ``none`` (every agent guides itself
    along its own glide; no coordination). Whatever the mode, every agent flares and avoids the
    obstacle. ``leader``: an agent id (default the first agent). ``graph``: who
    hears whom (:mod:`coland.controllers.graph`), ``custom`` with ``adjacency`` (n × n,
    a_ij ≥ 0: agent i hears agent j; the leader's row is ignored). Every follower must have a
    path to the leader. ``gamma_lead_s``: how far the flight-path reference leads the
    reference's vertical speed (γ_ref = asin((ḣ_ref + τ ḧ_ref)/V); 0 = no lead).
    """

    mode: str = choice("consensus", MODES, doc="coordination law")
    leader: str = documented("", doc="id of the leading agent ('' = the first agent)")
    graph: str = choice("complete", SHAPES, doc="communication graph")
    radius_m: float = ranged(0.0, 0.0, 1e6,
                             doc="graph = 'geometric': agent i hears j when their initial (x, "
                                 "lane offset, altitude) are at most radius_m apart [m]")
    consensus_time_s: float = ranged(0.0, 0.0, 1000.0,
                                     doc="time constant the consensus gain is fitted to over "
                                         "the graph [s] (0 = k_consensus_ps as given; "
                                         "controllers/graph.py fitted_gain)")
    adjacency: tuple[tuple[float, ...], ...] = documented(
        (), doc="n × n matrix a_ij >= 0 (agent i hears j) for graph = 'custom'")
    k_consensus_ps: float = ranged(0.1, 0.0, 10.0, doc="consensus gain k of eq. 11 [1/s]")
    lambda1_ps2: float = ranged(4.0, 0.0, 100.0, doc="leader-follower λ1 of eq. 12 [1/s²]")
    lambda2_ps: float = ranged(4.0, 0.0, 100.0, doc="leader-follower λ2 of eq. 12 [1/s]")
    k_obstacle: float = ranged(6e6, 0.0, 1e12, doc="obstacle repulsion gain k_o [m³/s²]")
    obstacle_radius_m: float = ranged(1000.0, 0.0, 1e5, lo_open=True,
                                      doc="range ρ_a of the obstacle's repulsion [m]")
    max_sink_mps: float = ranged(3.0, 0.0, 50.0, lo_open=True, doc="reference sink bound [m/s]")
    max_climb_mps: float = ranged(3.0, 0.0, 50.0, lo_open=True,
                                  doc="reference climb bound [m/s]")
    max_accel_mps2: float = ranged(1.0, 0.0, 50.0, lo_open=True,
                                   doc="reference vertical acceleration bound [m/s²]")
    flare_height_m: float = ranged(25.0, 0.0, 500.0, lo_open=True,
                                   doc="wheel height where the flare begins [m]")
    touchdown_sink_mps: float = ranged(0.3, 0.0, 10.0, lo_open=True,
                                       doc="sink the flare aims for at touchdown [m/s]")
    gear_height_m: float = ranged(0.32, 0.0, 10.0, doc="CG height above the wheels [m]")
    # tuned2's path lead (controllers/fuzzy/config.py); versions before 3 pin 1.0
    gamma_lead_s: float = ranged(1.0114311863445065, 0.0, 10.0,
                                 doc="path-reference lead τ [s]")
    max_jerk_mps3: float | None = ranged(
        None, 0.0, 1000.0,
        doc="reference vertical jerk bound J: the reference's acceleration slews at most J·dt "
            "per tick, so the path reference γ_ref is continuous [m/s³] (0 = off: the "
            "acceleration may jump to ±max_accel_mps2 in one tick; omitted: 1 m/s³ under "
            "reference feedback, off under measured feedback, whose law has no jerk-aware "
            "feed-forward yet)")
    feedback: str = choice("reference", FEEDBACKS,
                           doc="what the laws act on: 'reference' (the references agree, the "
                               "paper's figures) or 'measured' (each agent on its measured state "
                               "and what it hears over the links: controllers/measured.py)")
    links: LinksConfig | None = documented(
        None, doc="measured feedback: the links (controllers/links.py); omitted: ideal links "
                  "(every controller tick, no delay, no loss)")
    timeout_s: float = ranged(2.0, 0.0, 60.0, lo_open=True,
                              doc="measured feedback: a neighbour not heard for this long is "
                                  "left out of the laws; an agent not heard of, lost [s]")
    k_along_ps: float = ranged(0.03, 0.0, 10.0,
                               doc="measured feedback: along-track gain, airspeed per metre of "
                                   "along-track disagreement [1/s]; 0: no along-track timing")
    speed_min_mps: float = ranged(42.0, 5.0, 200.0,
                                  doc="measured feedback: lowest airspeed command [m/s]")
    speed_max_mps: float = ranged(50.0, 5.0, 200.0,
                                  doc="measured feedback: highest airspeed command [m/s]")

    def along_slot_errors(self, slots: Sequence[float], prefix: str = "agents") -> list[str]:
        """An along-track slot is flown by measured leader–follower only."""
        if self.feedback == "measured" and self.mode == "leader_follower":
            return []
        for i, s in enumerate(slots):
            if s != 0.0:
                return [f"{prefix}[{i}].along_slot_m: has no effect (only leader_follower with "
                        "feedback = 'measured' flies along-track slots)"]
        return []

    def leader_index(self, agent_ids: Sequence[str]) -> int:
        """Index of the leader among ``agent_ids`` (the first agent when ``leader`` is '')."""
        return list(agent_ids).index(self.leader) if self.leader else 0

    def adjacency_matrix(self, agent_ids: Sequence[str],
                         positions: Sequence[Sequence[float]] | None = None) -> np.ndarray:
        """The n × n "hears" matrix of this graph for these agents (``positions``: each
        agent's initial (x, lane offset, altitude), for ``geometric``)."""
        return adjacency(self.graph, len(agent_ids), self.leader_index(agent_ids),
                         self.adjacency, positions, self.radius_m or None)

    def gain(self, A: np.ndarray, leader: int, dt_s: float) -> float:
        """The consensus gain k flown: ``k_consensus_ps``, or fitted to the graph when
        ``consensus_time_s`` > 0 (:func:`coland.controllers.graph.fitted_gain`)."""
        if self.consensus_time_s > 0.0 and self.mode == "consensus":
            return fitted_gain(A, leader, self.consensus_time_s, dt_s, max_gain=10.0)
        return self.k_consensus_ps

    @property
    def jerk_mps3(self) -> float:
        """The jerk bound flown [m/s³] (0 = off): ``max_jerk_mps3``, or when it is omitted
        :data:`DEFAULT_JERK_MPS3` under reference feedback and off under measured feedback
        (measured.py's law only slews its acceleration: with the bound, a dead-reckoned
        consensus landed 1.34 s apart against 0.008 s without it, and 20 agents on a chain
        34 s apart)."""
        if self.max_jerk_mps3 is not None:
            return self.max_jerk_mps3
        return DEFAULT_JERK_MPS3 if self.feedback == "reference" else 0.0

    def errors(self, agent_ids: Sequence[str], prefix: str = "coordination.",
               positions: Sequence[Sequence[float]] | None = None) -> list[str]:
        """What makes this configuration unflyable for these agents (one message per field)."""
        ids = list(agent_ids)
        n = len(ids)
        if self.leader and self.leader not in ids:
            return [f"{prefix}leader: {self.leader!r} is not an agent id "
                    f"(agents: {', '.join(ids)})"]
        if self.mode == "none":
            if self.feedback == "measured":
                return [f"{prefix}feedback: 'measured' needs a coordination law (mode is "
                        "'none')"]
            return []
        if self.feedback == "reference":
            for name in MEASURED_ONLY:
                if getattr(self, name) != _DEFAULTS[name]:
                    return [f"{prefix}{name}: has no effect with feedback = 'reference' (only "
                            "measured feedback uses it)"]
        if self.feedback == "reference" and self.links is not None:
            return [f"{prefix}links: given, but feedback is 'reference' (links carry the "
                    "measured states: set feedback = 'measured')"]
        if self.speed_min_mps >= self.speed_max_mps:
            return [f"{prefix}speed_min_mps: must be below speed_max_mps "
                    f"({self.speed_min_mps} >= {self.speed_max_mps})"]
        if self.graph == "geometric" and self.radius_m <= 0.0:
            return [f"{prefix}radius_m: must be > 0 for graph = 'geometric'"]
        if self.graph != "geometric" and self.radius_m > 0.0:
            return [f"{prefix}radius_m: given, but graph is not 'geometric'"]
        if self.consensus_time_s > 0.0 and self.mode != "consensus":
            return [f"{prefix}consensus_time_s: has no effect in mode {self.mode!r} (only "
                    "consensus has a consensus gain)"]
        if self.consensus_time_s > 0.0 and self.feedback == "measured":
            return [f"{prefix}consensus_time_s: fits the gain of reference feedback's first-order "
                    "law; measured feedback feeds the neighbours' rates forward and flies "
                    "k_consensus_ps as given (controllers/measured.py)"]
        if self.graph == "geometric":
            msgs = geometric_errors(positions, self.radius_m, ids, self.leader_index(ids),
                                    prefix)
            if msgs:
                return msgs
        if self.graph == "custom":
            if len(self.adjacency) != n or any(len(row) != n for row in self.adjacency):
                return [f"{prefix}adjacency: expected a {n} × {n} matrix for {n} agents"]
            for i, row in enumerate(self.adjacency):
                for j, v in enumerate(row):
                    if not math.isfinite(v) or v < 0:
                        return [f"{prefix}adjacency[{i}][{j}]: must be a finite number >= 0 "
                                f"(got {v})"]
        elif self.adjacency:
            return [f"{prefix}adjacency: given, but graph is not 'custom'"]
        if self.mode != "consensus":
            return []
        L = self.leader_index(ids)
        lost = cut_off(self.adjacency_matrix(ids, positions), L)
        if lost:
            return [f"{prefix}graph: not connected: {', '.join(ids[i] for i in lost)} cannot "
                    f"hear the leader {ids[L]} through the graph"]
        return []


MEASURED_ONLY = ("timeout_s", "k_along_ps", "speed_min_mps", "speed_max_mps")
"""Fields only measured feedback flies (set in reference feedback: an error)."""
_DEFAULTS = {f: getattr(CoordinationConfig(), f) for f in MEASURED_ONLY}

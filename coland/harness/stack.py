"""Build the reference layer and controller stack a scenario asks for.

The longitudinal controller is chosen by ``controller.longitudinal``: ``pid`` (the baseline
elevator-only glide-slope autopilot) or ``fuzzy`` (the paper's fuzzy elevator/TVC allocator);
the autothrottle and the lateral hold always fly.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from coland.controllers.autothrottle import Autothrottle
from coland.controllers.coordination import (
    CONSENSUS,
    LEADER_FOLLOWER,
    CoordinationParams,
    Coordinator,
)
from coland.controllers.fuzzy.allocator import FuzzyAllocator
from coland.controllers.glide import GlideSlope
from coland.controllers.lateral import LateralHold
from coland.controllers.pid import PidLongitudinal
from coland.harness.scenario import Scenario, adjacency_matrix, params_vector
from coland.harness.simulator import Stack


def build_stack(sc: Scenario) -> Stack:
    """The reference layer and controllers for ``sc`` (fresh objects, reset by the fleet)."""
    cfg = sc.controller
    if cfg.longitudinal == "pid":
        longitudinal = PidLongitudinal(**dataclasses.asdict(cfg.pid))
    elif cfg.longitudinal == "fuzzy":
        fz = cfg.fuzzy
        longitudinal = FuzzyAllocator(np.array(params_vector(fz.params)), fz.k_h_degpm,
                                      fz.gamma_cmd_limit_deg, fz.backend, fz.k_q_s)
    else:  # pragma: no cover - the scenario loader admits only known names
        raise ValueError(f"unknown longitudinal controller {cfg.longitudinal!r}")
    return Stack(
        reference=_reference(sc),
        controllers=[longitudinal, Autothrottle(**dataclasses.asdict(cfg.autothrottle)),
                     LateralHold(**dataclasses.asdict(cfg.lateral))],
    )


def _reference(sc: Scenario) -> GlideSlope | Coordinator:
    """The reference layer: each agent's own glide, or the coordination layer."""
    c = sc.coordination
    if c.mode == "none":
        return GlideSlope(sc.glide.gamma_deg, sc.glide.speed_mps)
    ids = sc.agent_ids
    params = CoordinationParams(
        mode=CONSENSUS if c.mode == "consensus" else LEADER_FOLLOWER,
        leader=ids.index(c.leader) if c.leader else 0,
        adjacency=np.array(adjacency_matrix(sc)),
        offsets_m=np.array([a.offset_m for a in sc.agents]),
        k_consensus_ps=c.k_consensus_ps, lambda1_ps2=c.lambda1_ps2, lambda2_ps=c.lambda2_ps,
        k_obstacle=c.k_obstacle, obstacle_radius_m=c.obstacle_radius_m,
        gamma_deg=sc.glide.gamma_deg, speed_mps=sc.glide.speed_mps,
        max_sink_mps=c.max_sink_mps, max_climb_mps=c.max_climb_mps,
        max_accel_mps2=c.max_accel_mps2, flare_height_m=c.flare_height_m,
        touchdown_sink_mps=c.touchdown_sink_mps, gear_height_m=c.gear_height_m,
        gamma_lead_s=c.gamma_lead_s)
    ob = sc.obstacle
    obstacle = None if ob is None else (ob.x_m, ob.top_m, ob.length_m)
    return Coordinator(params, sc.dt_s * sc.controller.rate_divisor, obstacle)

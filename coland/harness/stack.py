"""Build the reference layer and controller stack a scenario asks for.

The longitudinal controller is chosen by ``controller.longitudinal``: ``pid`` (the baseline
elevator-only glide-slope autopilot) or ``fuzzy`` (the paper's fuzzy elevator/TVC allocator);
the autothrottle and the lateral hold always fly.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..controllers.autothrottle import Autothrottle
from ..controllers.fuzzy.allocator import FuzzyAllocator
from ..controllers.glide import GlideSlope
from ..controllers.lateral import LateralHold
from ..controllers.pid import PidLongitudinal
from .fleet import Stack
from .scenario import Scenario, params_vector


def build_stack(sc: Scenario) -> Stack:
    """The reference layer and controllers for ``sc`` (fresh objects, reset by the fleet)."""
    cfg = sc.controller
    if cfg.longitudinal == "pid":
        longitudinal = PidLongitudinal(**dataclasses.asdict(cfg.pid))
    elif cfg.longitudinal == "fuzzy":
        fz = cfg.fuzzy
        longitudinal = FuzzyAllocator(np.array(params_vector(fz.params)), fz.k_h_degpm,
                                      fz.gamma_cmd_limit_deg, fz.backend)
    else:  # pragma: no cover - the scenario loader admits only known names
        raise ValueError(f"unknown longitudinal controller {cfg.longitudinal!r}")
    return Stack(
        reference=GlideSlope(sc.glide.gamma_deg, sc.glide.speed_mps),
        controllers=[longitudinal, Autothrottle(**dataclasses.asdict(cfg.autothrottle)),
                     LateralHold(**dataclasses.asdict(cfg.lateral))],
    )

"""Build the reference layer and controller stack a scenario asks for.

The longitudinal controller is chosen by ``controller.longitudinal`` (``pid`` = the baseline
elevator-only glide-slope autopilot); the autothrottle and the lateral hold always fly.
"""

from __future__ import annotations

import dataclasses

from ..controllers.autothrottle import Autothrottle
from ..controllers.glide import GlideSlope
from ..controllers.lateral import LateralHold
from ..controllers.pid import PidLongitudinal
from .fleet import Stack
from .scenario import Scenario


def build_stack(sc: Scenario) -> Stack:
    """The reference layer and controllers for ``sc`` (fresh objects, reset by the fleet)."""
    cfg = sc.controller
    if cfg.longitudinal == "pid":
        longitudinal = PidLongitudinal(**dataclasses.asdict(cfg.pid))
    else:  # pragma: no cover - the scenario loader admits only known names
        raise ValueError(f"unknown longitudinal controller {cfg.longitudinal!r}")
    return Stack(
        reference=GlideSlope(sc.glide.gamma_deg, sc.glide.speed_mps),
        controllers=[longitudinal, Autothrottle(**dataclasses.asdict(cfg.autothrottle)),
                     LateralHold(**dataclasses.asdict(cfg.lateral))],
    )

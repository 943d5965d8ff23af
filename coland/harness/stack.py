"""Build the reference layer and the controller stack a scenario asks for.

The longitudinal controller is chosen by ``controller.longitudinal``: ``fuzzy`` (the paper's
fuzzy elevator/TVC allocator), ``pid`` (the elevator-only baseline), a user's controller named
``"package.module:ClassName"`` (built with ``[controller.custom]`` as keyword arguments), or an
instance passed from Python. The autothrottle and the lateral hold always fly after it, and
between them the energy manager (the speed brake) when ``controller.energy.mode`` is not
``off``. Each component is built from its own config (``from_config``); nothing is copied
field by field.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coland.controllers.autothrottle import Autothrottle
from coland.controllers.base import Controller
from coland.controllers.coordination import Coordinator
from coland.controllers.energy import EnergyManager
from coland.controllers.lateral import LateralHold
from coland.controllers.pid import PidLongitudinal
from coland.controllers.trim_schedule import TrimSchedule
from coland.harness.scenario import Scenario, ScenarioError


class Reference:
    """What the reference layer looks like: ``reset(X0, schedule)``, then
    ``reference(X, t) -> R`` (layout ``signals.REF``) once per controller tick."""

    def reset(self, X0: np.ndarray, schedule: TrimSchedule) -> None:  # pragma: no cover
        """Anchor on the initial snapshot; keep the agents' trim schedule."""

    def reference(self, X: np.ndarray, t_s: float) -> np.ndarray:  # pragma: no cover
        """Reference matrix (layout ``signals.REF``)."""
        raise NotImplementedError


@dataclass
class Stack:
    """A reference layer and the controllers that share the command matrix, in order."""

    reference: Reference
    controllers: Sequence[Controller]


def build_stack(sc: Scenario, longitudinal: Controller | None = None) -> Stack:
    """The reference layer and controllers for ``sc`` (fresh objects, reset by the simulator).

    ``longitudinal``: a controller instance to fly instead of the one the scenario names.

    Raises:
        ScenarioError: a user's controller cannot be imported or built (one line).
    """
    cfg = sc.controller
    if longitudinal is None:
        longitudinal = _longitudinal(sc)
    check_controller(longitudinal, "the longitudinal controller")
    controllers: list[Controller] = [longitudinal, Autothrottle.from_config(cfg.autothrottle)]
    if cfg.energy.mode != "off":  # the speed brake, on the throttle just computed
        controllers.append(EnergyManager.from_config(cfg.energy))
    controllers.append(LateralHold.from_config(cfg.lateral))
    return Stack(reference=build_reference(sc), controllers=controllers)


def _longitudinal(sc: Scenario) -> Controller:
    cfg = sc.controller
    if cfg.longitudinal == "pid":
        return PidLongitudinal.from_config(cfg.pid)
    if cfg.longitudinal == "fuzzy":
        return cfg.fuzzy.build()
    return load_controller(cfg.longitudinal, cfg.custom, f"scenario {sc.name!r}: controller")


def load_controller(target: str, kwargs: dict[str, Any], where: str = "controller") -> Controller:
    """Import ``"package.module:ClassName"`` (from ``sys.path``) and build it with ``kwargs``.

    Raises:
        ScenarioError: the module or class is missing, the arguments do not fit, or the object
            is not a controller (``reset(trim)`` and ``step(X, R, U, dt_s)``).
    """
    module_name, _, class_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - a user's module may raise anything on import
        raise ScenarioError(f"{where}.longitudinal: cannot import module {module_name!r}: "
                            f"{type(exc).__name__}: {exc}") from None
    cls = getattr(module, class_name, None)
    if cls is None or not callable(cls):
        raise ScenarioError(f"{where}.longitudinal: module {module_name!r} has no class "
                            f"{class_name!r}")
    try:
        obj = cls(**kwargs)
    except Exception as exc:  # noqa: BLE001 - a user's constructor may raise anything
        raise ScenarioError(f"{where}.custom: {target}({_kwargs(kwargs)}) failed: "
                            f"{type(exc).__name__}: {exc}") from None
    check_controller(obj, f"{where}.longitudinal: {target}")
    return obj


def check_controller(obj: Any, what: str) -> None:
    """ScenarioError unless ``obj`` has the controller protocol's ``reset`` and ``step``."""
    missing = [m for m in ("reset", "step") if not callable(getattr(obj, m, None))]
    if missing:
        names = " or ".join(f"{m}()" for m in missing)
        raise ScenarioError(f"{what} is not a controller: it has no {names} "
                            "(see coland.controllers.base.Controller)")


def _kwargs(kwargs: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in kwargs.items())


def build_reference(sc: Scenario) -> Coordinator:
    """The reference layer: the coordination layer (in mode ``none`` every agent guides itself
    along its own glide; the flare and the obstacle's avoidance always fly)."""
    c = sc.coordination
    ob = sc.obstacle
    obstacle = None if ob is None else (ob.x_m, ob.top_m, ob.length_m, ob.clearance_margin_m)
    return Coordinator(c, sc.glide, sc.agent_ids, [a.offset_m for a in sc.agents],
                       sc.dt_s * sc.controller.rate_divisor, obstacle, seed=sc.seed,
                       along_slots_m=[a.along_slot_m for a in sc.agents],
                       positions=sc.agent_positions)

"""Actuator faults: a scenario's ``[[faults]]`` entries and what the harness does when one strikes.

A fault names an agent, an actuator (``elevator``, ``tvc``, ``throttle``), a kind and when it
strikes: at a time (the tick ``round(at_time_s · rate_hz)``) or at the first FDM tick whose
state has the agent's CG height above the runway below ``below_height_m`` (checked at every FDM
tick). It acts from that tick's FDM step on. The simulator reports the tick each fault struck
(``Outcome.fault_ticks``, ``None`` if it never did: its agent ended first or never got that low),
and the manifest records it.

What JSBSim does, per kind (its ``FGActuator`` malfunctions, on ``fcs/elevator-servo`` and
``fcs/tvc-servo``; run-time coefficient and thruster properties for effectiveness):

* ``stuck``: ``fcs/<servo>/malfunction/fail_stuck`` = 1 holds the servo's output where it is
  (``FGActuator::Run``: Output = PreviousOutput). **Stuck at a given angle** (``angle_deg``):
  JSBSim can only stick a servo where it stands, so from the strike the harness holds the
  servo's command at that angle (the surface runs there through its lag and rate limit, as a
  runaway to a jam point would) and sets ``fail_stuck`` at the first tick the position is within
  :data:`JAM_TOL_RAD` of it; from then on the command is the controller's again and does nothing.
* ``zero``: ``fail_zero`` = 1: the servo's input is replaced by 0, the surface goes to 0 rad
  through the lag and rate limit.
* ``hardover``: ``fail_hardover`` = 1: JSBSim replaces the input by the servo's stop on the side
  of the *live* input's sign (Input < 0 ? min : max, re-evaluated every tick), so a controller
  could flip it. The harness pins the side: from the strike it holds the command at the chosen
  stop (``direction``: ``command`` = the side of the command in force at the strike, 0 counting
  as positive as in JSBSim; ``positive``; ``negative``). ±20° on both surfaces.
* ``loss_of_effectiveness`` (``loss_fraction`` f): the actuator keeps moving but does (1 − f) of
  its work. Elevator: ``aero/coef/Cmde`` and ``aero/coef/CLde`` (its only terms in the aircraft
  file) × (1 − f). Nozzle: its pitching moment is −l T sin δ with l the thruster's moment arm
  aft of the CG, so the thruster's acting point ``propulsion/engine/x-position`` is moved to
  x_cg + (1 − f)(x − x_cg): the moment per degree scales by (1 − f) (measured: 0.6000 for
  f = 0.4), thrust and its direction are unchanged. Throttle: JSBSim's direct thruster gives
  thrust = cos(reverser angle) · thrust, so ``propulsion/engine/reverser-angle-rad`` =
  acos(1 − f) scales the thrust by (1 − f).

**Fault detection** (an FDI with a latency): ``detect_after_s`` (default 0.1 s; our choice,
from a measurement: a +-20 deg hard-over moves the elevator 29 deg in 0.25 s, and with moment
allocation and the speed brake out a nose-up hard-over at 300 m is caught with α within 2.3 deg
of trim at 0.1 s, 5.6 deg at 0.2 s, and diverges in α before a 0.5 s detection; a surface
monitor comparing command and position can be this fast) after a ``stuck``, ``zero`` or
``hardover`` fault
struck, the simulator calls ``actuator_failed(i, actuator, position_rad)`` on every controller
that has it, with the surface's position read then (a surface position sensor; for the throttle
the setting); a loss of effectiveness is not reported. The fuzzy allocator in moment allocation
then flies pitch on the nozzle alone (``controllers/fuzzy/moment.py``).

The **throttle** has no ``<actuator>`` in ``aerosonde_tvc.xml`` (JSBSim's FCS copies
``fcs/throttle-cmd-norm`` to ``fcs/throttle-pos-norm``), so it has no malfunction properties: its
``stuck``, ``zero`` and ``hardover`` faults hold the command the harness writes (stuck: the
command in force at the strike or ``throttle_norm``; zero: 0; hard-over: 1, or 0 for
``negative``), rewritten after every controller write. A throttle ``<actuator>`` in the aircraft
file would let JSBSim do this itself.

Every property a fault writes is remembered with its value before the first write
(:meth:`coland.harness.fdm.Aircraft.write_sticky`) and restored at the next reset, so a reused
fleet flies the next scenario exactly as a fresh one (tested).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from coland.controllers import signals as sig
from coland.controllers.config import choice, ranged

DETECTED_KINDS = ("stuck", "zero", "hardover")  # the kinds the fault detection reports
DETECT_AFTER_S = 0.1  # the fault detection's default latency (module note)

if TYPE_CHECKING:  # the FDM wrapper; imported for types only (this module loads no jsbsim)
    from coland.harness.fdm import Aircraft

ACTUATORS = ("elevator", "tvc", "throttle")
KINDS = ("stuck", "zero", "hardover", "loss_of_effectiveness")
DIRECTIONS = ("command", "positive", "negative")
SURFACE_LIMIT_DEG = 20.0  # the servos' stops (aircraft file: clipto ±0.349 rad)
JAM_TOL_RAD = 1e-4  # stuck at an angle: the servo sticks once within this of the angle (0.006°)

#: actuator → (servo name in the aircraft file or None, command column, position property)
_ACT = {"elevator": ("fcs/elevator-servo", sig.ELEVATOR, "fcs/elevator-pos-rad"),
        "tvc": ("fcs/tvc-servo", sig.TVC, "fcs/tvc-pos-rad"),
        "throttle": (None, sig.THROTTLE, "fcs/throttle-pos-norm[0]")}
#: actuator → its column of the command matrix (``controllers.signals.CMD``)
COMMAND_COLUMN = {name: col for name, (_, col, _) in _ACT.items()}
#: actuator → the FDM property of its position (what the fault detection reports)
POSITION_PROPERTY = {name: pos for name, (_, _, pos) in _ACT.items()}


@dataclass(frozen=True)
class FaultConfig:
    """One actuator fault: which agent, which actuator, what kind, when it strikes."""

    agent: str = field(metadata={"doc": "the agent it strikes (an agent id)"})
    actuator: str = field(metadata={"choices": ACTUATORS,
                                    "doc": "elevator, tvc (the nozzle) or throttle"})
    kind: str = field(metadata={"choices": KINDS,
                                "doc": "stuck (where it is, or at angle_deg / throttle_norm), "
                                       "zero, hardover (to a stop), loss_of_effectiveness "
                                       "(loss_fraction)"})
    at_time_s: float | None = ranged(None, 0.0, 1e5, doc="strikes at this time [s]")
    below_height_m: float | None = ranged(None, 0.0, 20000.0, lo_open=True,
                                          doc="strikes at the first FDM tick with the CG "
                                              "height above the runway below this [m]")
    angle_deg: float | None = ranged(None, -SURFACE_LIMIT_DEG, SURFACE_LIMIT_DEG,
                                     doc="stuck elevator or tvc: the angle it jams at (positive "
                                         "= nose down); omitted: where it is [deg]")
    throttle_norm: float | None = ranged(None, 0.0, 1.0,
                                         doc="stuck throttle: the setting it jams at; omitted: "
                                             "the command in force")
    direction: str = choice("command", DIRECTIONS,
                            doc="hardover: the stop it runs to (command = on the side of the "
                                "command in force at the strike)")
    loss_fraction: float | None = ranged(None, 0.0, 1.0,
                                         doc="loss_of_effectiveness: the fraction of its effect "
                                             "lost (1 = none left)")
    detect_after_s: float = ranged(DETECT_AFTER_S, 0.0, 1e5,
                                   doc="the fault detection's latency: this long after the "
                                       "strike the controllers are told the actuator is gone "
                                       "(stuck, zero, hardover; their actuator_failed hook) [s]")

    def errors(self, prefix: str, agent_ids: Sequence[str]) -> list[str]:
        """What is inconsistent in this fault (one message naming the field)."""
        if self.agent not in agent_ids:
            return [f"{prefix}agent: {self.agent!r} is not an agent id "
                    f"(agents: {', '.join(agent_ids)})"]
        if (self.at_time_s is None) == (self.below_height_m is None):
            return [f"{prefix}at_time_s: give exactly one of at_time_s and below_height_m"]
        surface = self.actuator != "throttle"
        stuck = self.kind == "stuck"
        unused = [("angle_deg", not (stuck and surface), "a stuck elevator or tvc"),
                  ("throttle_norm", not (stuck and not surface), "a stuck throttle"),
                  ("loss_fraction", self.kind != "loss_of_effectiveness",
                   "kind loss_of_effectiveness")]
        for name, ignored, where in unused:
            if ignored and getattr(self, name) is not None:
                return [f"{prefix}{name}: only {where} uses it (this is a {self.kind} "
                        f"{self.actuator}); remove it"]
        if self.direction != "command" and self.kind != "hardover":
            return [f"{prefix}direction: only kind hardover uses it; remove it"]
        if self.kind not in DETECTED_KINDS and self.detect_after_s != DETECT_AFTER_S:
            return [f"{prefix}detect_after_s: a {self.kind} fault is not reported by the fault "
                    "detection; remove it"]
        if self.kind == "loss_of_effectiveness" and self.loss_fraction is None:
            return [f"{prefix}loss_fraction: required for kind loss_of_effectiveness"]
        return []

    def strike_tick(self, rate_hz: int) -> int | None:
        """The tick a timed fault strikes at (None for a height fault)."""
        return None if self.at_time_s is None else round(self.at_time_s * rate_hz)


class Struck:
    """A fault that has struck one agent, and what the harness keeps doing for it.

    ``hold()`` rewrites a held command after every controller write; ``tick()`` (only while
    ``jamming``) watches a surface on its way to a given angle and sticks it there.
    """

    def __init__(self, ac: Aircraft, cfg: FaultConfig, command: float) -> None:
        """Strike ``cfg`` on ``ac`` now; ``command`` is the actuator's command in force (rad, or
        the throttle setting), from the harness's command matrix."""
        self.cfg = cfg
        self._ac = ac
        servo, col, pos = _ACT[cfg.actuator]
        self._cmd_node = ac.command_node(col)
        self._scale = 1.0 if servo is None else 1.0 / math.radians(SURFACE_LIMIT_DEG)
        self._held: float | None = None  # the command value written after every write
        self.jamming = False
        self._target = 0.0
        self._pos = pos
        kind = cfg.kind
        if kind == "loss_of_effectiveness":
            self._weaken(cfg.loss_fraction or 0.0)
        elif servo is None:  # the throttle: the command is all there is (module note)
            if kind == "stuck":
                self._held = command if cfg.throttle_norm is None else cfg.throttle_norm
            elif kind == "zero":
                self._held = 0.0
            else:
                self._held = 0.0 if self._side(command) < 0 else 1.0
        elif kind == "stuck" and cfg.angle_deg is not None:
            self._target = math.radians(cfg.angle_deg)
            self._held = self._target * self._scale
            self.jamming = True
            self.tick()
        elif kind == "stuck":
            ac.write_sticky(f"{servo}/malfunction/fail_stuck", 1.0)
        elif kind == "zero":
            ac.write_sticky(f"{servo}/malfunction/fail_zero", 1.0)
        else:  # hardover: JSBSim picks the stop by the input's sign; hold that sign
            self._held = float(self._side(command))
            ac.write_sticky(f"{servo}/malfunction/fail_hardover", 1.0)
        self.hold()

    def _side(self, command: float) -> int:
        d = self.cfg.direction
        if d == "command":
            return -1 if command < 0.0 else 1
        return 1 if d == "positive" else -1

    def _weaken(self, f: float) -> None:
        ac, keep = self._ac, 1.0 - f
        if self.cfg.actuator == "elevator":
            for name in ("aero/coef/Cmde", "aero/coef/CLde"):
                ac.write_sticky(name, ac.fdm[name] * keep)
        elif self.cfg.actuator == "tvc":
            x, x_cg = ac.fdm["propulsion/engine/x-position"], ac.fdm["inertia/cg-x-in"]
            ac.write_sticky("propulsion/engine/x-position", x_cg + keep * (x - x_cg))
        else:
            ac.write_sticky("propulsion/engine/reverser-angle-rad", math.acos(keep))

    def hold(self) -> None:
        """Rewrite the held command (after the controllers' write)."""
        if self._held is not None:
            self._cmd_node.set_double_value(self._held)

    def tick(self) -> None:
        """Stuck at an angle: stick the servo once it is within :data:`JAM_TOL_RAD` of it."""
        if abs(self._ac.fdm[self._pos] - self._target) <= JAM_TOL_RAD:
            servo = _ACT[self.cfg.actuator][0]
            self._ac.write_sticky(f"{servo}/malfunction/fail_stuck", 1.0)
            self._held = None
            self.jamming = False

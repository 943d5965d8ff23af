"""The scenario schema: frozen dataclasses composed of the components' own configurations.

A scenario says which aircraft fly, from where, for how long, under which controllers and
coordination and what counts as a crash. Every field has its unit in its name. The controllers,
the glide reference and the coordination layer own their configs (``PidConfig`` in
``controllers/pid.py``, ``FuzzyConfig`` in ``controllers/fuzzy/config.py``,
``CoordinationConfig`` in ``controllers/coordination.py``, …); this module composes them and adds
what belongs to the simulation: agents, obstacle, limits, rates.

Interpretations where the paper is silent (see README, "Design notes"):

* Table 4 puts all agents at x = y = 0; flying them to a common altitude would put them at one
  point, so each agent has a lateral ``lane_offset_m`` (parallel approach lanes).
* ``altitude_m`` is the height of the CG above the runway (``ground_elevation_m``).
* The obstacle of Table 5 (x = 10 333 m, top 50 m) is a wall ``length_m`` long along track,
  centred on ``x_m``; the harness checks it (JSBSim's ground is flat).
"""

from __future__ import annotations

import dataclasses
import keyword
import re
from dataclasses import dataclass, field
from typing import Any

from coland.controllers.autothrottle import AutothrottleConfig
from coland.controllers.config import documented, ranged, required
from coland.controllers.coordination import CoordinationConfig
from coland.controllers.energy import EnergyConfig
from coland.controllers.fuzzy.config import FuzzyConfig
from coland.controllers.glide import GlideConfig
from coland.controllers.lateral import LateralConfig
from coland.controllers.pid import PidConfig
from coland.harness.atmosphere import AtmosphereConfig
from coland.harness.faults import FaultConfig
from coland.harness.scenario.aero import aero_scale_errors
from coland.harness.scenario.dispersion_table import Distribution
from coland.harness.scenario.dispersion_table import errors as dispersion_errors
from coland.harness.scenario.validate import validate
from coland.harness.sensors import SensorBias, SensorsConfig, agent_bias_errors


class ScenarioError(ValueError):
    """A scenario file or object is invalid; the message names the file and the field."""


@dataclass(frozen=True)
class AgentIC:
    """Initial condition of one agent (the paper's Table 4), wings level, on its approach lane."""

    id: str = field(metadata={"doc": "agent id (unique; names the agent in telemetry)"})
    altitude_m: float = required(0.0, 20000.0, lo_open=True, doc="CG height above the runway [m]")
    speed_mps: float = ranged(46.0, 5.0, 200.0, doc="true airspeed [m/s]")
    alpha_deg: float = ranged(8.2, -20.0, 30.0, doc="angle of attack [deg]")
    beta_deg: float = ranged(0.0, -30.0, 30.0, doc="sideslip [deg]")
    theta_deg: float = ranged(5.2, -60.0, 60.0, doc="pitch angle [deg]")
    phi_deg: float = ranged(0.0, -60.0, 60.0, doc="roll angle [deg]")
    psi_deg: float = ranged(0.0, -180.0, 360.0, doc="heading [deg]")
    p_degps: float = ranged(0.0, -360.0, 360.0, doc="roll rate [deg/s]")
    q_degps: float = ranged(0.0, -360.0, 360.0, doc="pitch rate [deg/s]")
    r_degps: float = ranged(0.0, -360.0, 360.0, doc="yaw rate [deg/s]")
    x_m: float = ranged(0.0, -1e6, 1e6, doc="along-track start position [m]")
    lane_offset_m: float = ranged(0.0, -1e4, 1e4, doc="cross-track lane position [m]")
    offset_m: float = ranged(0.0, -1000.0, 1000.0,
                             doc="leader–follower: height of its slot above the leader [m]")
    along_slot_m: float = ranged(0.0, -1e4, 1e4,
                                 doc="leader–follower, measured feedback: distance of its slot "
                                     "behind the leader along track [m]")
    sensor_bias: SensorBias | None = documented(
        None, doc="this aircraft's own sensor biases, per [sensors] signal in its unit, added to "
                  "the table's (e.g. { h_m = 0.3 }; needs [sensors]; harness/sensors.py)")

    @property
    def gamma_deg(self) -> float:
        """Flight-path angle of the IC (wings level, no sideslip): θ − α."""
        return self.theta_deg - self.alpha_deg


@dataclass(frozen=True)
class Obstacle:
    """A ground obstacle (Table 5): a wall of height ``top_m`` centred on ``x_m`` along track."""

    x_m: float = required(-1e6, 1e6, doc="along-track centre [m]")
    top_m: float = required(0.0, 5000.0, lo_open=True, doc="height of its top [m]")
    length_m: float = ranged(20.0, 0.0, 10000.0, doc="along-track length [m]")
    clearance_margin_m: float = ranged(10.0, 0.0, 1000.0, doc="clearance required above it [m]")


BUILTIN_LONGITUDINAL = ("pid", "fuzzy")
_CUSTOM = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class ControllerConfig:
    """Which longitudinal controller flies, at which rate, with which gains.

    ``longitudinal``: ``fuzzy`` (the paper's allocator with the shipped tuned vector: the
    default), ``pid`` (the elevator-only baseline),
    or a user's controller as ``"package.module:ClassName"`` (found on ``sys.path``; built with
    ``custom`` as keyword arguments; see ``docs/architecture.md``). The autothrottle and the
    lateral hold always fly.
    """

    longitudinal: str = documented("fuzzy", doc="fuzzy, pid, or 'package.module:ClassName'")
    rate_divisor: int = ranged(3, 1, 1000, doc="controllers run every rate_divisor FDM ticks")
    pid: PidConfig = documented(default_factory=PidConfig, doc="the baseline's gains")
    fuzzy: FuzzyConfig = documented(default_factory=FuzzyConfig, doc="the fuzzy allocator")
    autothrottle: AutothrottleConfig = documented(default_factory=AutothrottleConfig,
                                                  doc="airspeed hold")
    lateral: LateralConfig = documented(default_factory=LateralConfig, doc="lateral hold")
    energy: EnergyConfig = documented(default_factory=EnergyConfig,
                                      doc="the speed brake and its energy manager")
    custom: dict[str, Any] = documented(default_factory=dict,
                                        doc="keyword arguments of a user's controller")

    @property
    def is_custom(self) -> bool:
        """Whether a user's controller (``module:Class``) flies."""
        return self.longitudinal not in BUILTIN_LONGITUDINAL

    def errors(self, prefix: str = "controller.") -> list[str]:
        """What is inconsistent in this config."""
        if self.longitudinal not in BUILTIN_LONGITUDINAL and \
                not _CUSTOM.match(self.longitudinal):
            return [f"{prefix}longitudinal: must be one of {', '.join(BUILTIN_LONGITUDINAL)} or "
                    f"'package.module:ClassName' (got {self.longitudinal!r})"]
        if self.custom and not self.is_custom:
            return [f"{prefix}custom: given, but longitudinal is {self.longitudinal!r}, not a "
                    "user's controller"]
        return self.fuzzy.errors(prefix + "fuzzy.") + self.energy.errors(prefix + "energy.")


@dataclass(frozen=True)
class Limits:
    """Termination: envelope (divergence), crash at contact, loss of separation threshold."""

    min_alpha_deg: float = ranged(-10.0, -90.0, 0.0, doc="divergence below this α [deg]")
    max_alpha_deg: float = ranged(20.0, 0.0, 90.0, lo_open=True,
                                  doc="divergence above this α [deg]")
    min_speed_mps: float = ranged(20.0, 0.0, 500.0, doc="divergence below this airspeed [m/s]")
    max_speed_mps: float = ranged(90.0, 0.0, 500.0, lo_open=True,
                                  doc="divergence above this airspeed [m/s]")
    max_abs_theta_deg: float = ranged(45.0, 0.0, 90.0, lo_open=True, doc="divergence bound [deg]")
    max_abs_phi_deg: float = ranged(60.0, 0.0, 180.0, lo_open=True, doc="divergence bound [deg]")
    max_sink_rate_mps: float = ranged(3.0, 0.0, 50.0, lo_open=True,
                                      doc="a touchdown faster than this is a crash [m/s]")
    separation_threshold_m: float = ranged(20.0, 0.0, 10000.0,
                                           doc="closer than this is a loss of separation [m]")


_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario. Build from a file with ``load_scenario`` or in code."""

    name: str = field(metadata={"doc": "scenario name (names the run folder)"})
    agents: tuple[AgentIC, ...] = field(metadata={"doc": "one [[agents]] table per aircraft"})
    description: str = documented("", doc="one line for titles and manifests")
    aircraft: str = documented("aerosonde_tvc", doc="aircraft under coland/aircraft/")
    seed: int = ranged(0, 0, 2**32 - 1,
                       doc="seed of every random stream (agent i's JSBSim seed derives from it "
                           "and i: harness/atmosphere.py agent_seed)")
    duration_s: float = ranged(400.0, 0.0, 1e5, lo_open=True, doc="simulated time limit [s]")
    rate_hz: int = ranged(120, 1, 10000, doc="FDM rate [Hz]")
    log_divisor: int = ranged(6, 1, 100000, doc="a telemetry row every log_divisor ticks")
    ground_elevation_m: float = ranged(0.0, -500.0, 9000.0, doc="runway elevation [m]")
    obstacle: Obstacle | None = documented(None, doc="optional ground obstacle")
    glide: GlideConfig = documented(default_factory=GlideConfig, doc="the descent reference")
    coordination: CoordinationConfig = documented(default_factory=CoordinationConfig,
                                                  doc="the coordination layer")
    controller: ControllerConfig = documented(default_factory=ControllerConfig,
                                              doc="the controllers")
    limits: Limits = documented(default_factory=Limits, doc="termination limits")
    atmosphere: AtmosphereConfig = documented(default_factory=AtmosphereConfig,
                                              doc="wind, turbulence and gusts (JSBSim's "
                                                  "models); omitted: still air")
    faults: tuple[FaultConfig, ...] = documented(default_factory=tuple,
                                                 doc="actuator faults, one [[faults]] table "
                                                     "each")
    sensors: SensorsConfig | None = documented(None, doc="what the controllers and the "
                                               "coordination measure (harness/sensors.py); "
                                               "omitted: perfect sensors")
    aero_scale: dict[str, float] = documented(
        default_factory=dict, doc="factors on the aircraft's aero/coef/<name> coefficients for "
                                  "the whole run (e.g. { Cmalpha = 1.08 }); empty: as loaded")
    dispersion: dict[str, Distribution] = documented(
        default_factory=dict, doc="Monte Carlo dispersions: dotted name = { dist = ... } "
                                  "(harness/scenario/dispersion_table.py); the scenario as "
                                  "written is the nominal sample")

    def __post_init__(self) -> None:
        for name in ("agents", "faults"):  # friendly: lists built in code
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))
        errors = self.errors()
        if errors:
            raise ScenarioError(f"scenario {self.name!r}: " + "; ".join(errors))

    def errors(self) -> list[str]:
        """Every problem of this scenario (empty when it is valid)."""
        errors = validate(self, "")
        if errors:  # cross-field checks assume well-typed fields
            return errors
        if self.name and not _SAFE_NAME.match(self.name):
            errors.append(f"name: must be usable as a folder name (letters, digits, . _ + -), "
                          f"got {self.name!r}")
        if not self.agents:
            errors.append("agents: at least one agent is required")
        seen: set[str] = set()
        for i, a in enumerate(self.agents):
            if a.id in seen:
                errors.append(f"agents[{i}].id: duplicate id {a.id!r}")
            seen.add(a.id)
        if self.limits.max_speed_mps <= self.limits.min_speed_mps:
            errors.append("limits.max_speed_mps: must exceed limits.min_speed_mps")
        if self.rate_hz % self.controller.rate_divisor:
            errors.append(f"controller.rate_divisor: {self.controller.rate_divisor} does not "
                          f"divide rate_hz {self.rate_hz}")
        if self.rate_hz % self.log_divisor:
            errors.append(f"log_divisor: {self.log_divisor} does not divide rate_hz "
                          f"{self.rate_hz}")
        errors += self.controller.errors()
        c = self.coordination
        if c.mode == "none" and (c.graph != "complete" or c.adjacency) or (
                c.mode == "leader_follower" and c.feedback == "reference"
                and (c.graph != "complete" or c.adjacency)):
            errors.append(f"coordination.graph: {c.graph!r} has no effect in mode {c.mode!r} "
                          "(only consensus, and leader_follower with feedback = 'measured', "
                          "use the graph)")
        errors += c.along_slot_errors([a.along_slot_m for a in self.agents])
        if c.links is not None and self.agents:
            link_errors = c.links.errors(self.agent_ids, "coordination.links.",
                                         self.rate_hz / self.controller.rate_divisor)
            errors += link_errors or _timeout_errors(c, self.agent_ids)
        if c.feedback == "measured" and not (
                c.speed_min_mps <= self.glide.speed_mps <= c.speed_max_mps):
            errors.append(f"coordination.speed_min_mps: the band {c.speed_min_mps}.."
                          f"{c.speed_max_mps} m/s must contain the glide speed "
                          f"{self.glide.speed_mps} m/s")
        if self.agents:
            errors += self.coordination.errors(self.agent_ids, positions=self.agent_positions)
        errors += self.atmosphere.errors(self.agent_ids)
        for i, f in enumerate(self.faults):
            errors += f.errors(f"faults[{i}].", self.agent_ids)
        if self.sensors is not None:
            errors += self.sensors.errors(self.rate_hz, self.controller.rate_divisor)
        errors += agent_bias_errors(self.sensors, self.agents)
        errors += aero_scale_errors(self.aircraft, self.aero_scale)
        return errors or dispersion_errors(self)

    @property
    def dt_s(self) -> float:
        """Base time step [s] = 1 / rate_hz."""
        return 1.0 / self.rate_hz

    @property
    def n_ticks(self) -> int:
        """Number of base ticks in ``duration_s`` (rounded to the nearest tick)."""
        return round(self.duration_s * self.rate_hz)

    @property
    def agent_positions(self) -> list[tuple[float, float, float]]:
        """Every agent's initial (x, lane offset, altitude) [m] (a geometric graph's nodes)."""
        return [(a.x_m, a.lane_offset_m, a.altitude_m) for a in self.agents]

    @property
    def agent_ids(self) -> tuple[str, ...]:
        """Agent ids in scenario order."""
        return tuple(a.id for a in self.agents)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the TOML structure) of the fully resolved scenario: every field of every
        component, defaults included (for manifests; ``scenario_from_dict`` reads it back)."""
        return _to_dict(self)


def toml_key(field_name: str) -> str:
    """The TOML key of a dataclass field: its name, but without the trailing ``_`` of a name
    that would otherwise be a Python keyword (the field ``from_`` is the key ``from``)."""
    if field_name.endswith("_") and keyword.iskeyword(field_name[:-1]):
        return field_name[:-1]
    return field_name


def _timeout_errors(c: CoordinationConfig, ids: tuple[str, ...]) -> list[str]:
    """A timeout no longer than a link's broadcast period plus its delay drops every neighbour
    between two messages."""
    assert c.links is not None
    links = ([("every link", c.links.default)] if not c.links.edge else
             [(f"{s}->{r}", c.links.params(s, r)) for s in ids for r in ids if s != r])
    pair, worst = max(((name, 1.0 / p.rate_hz + p.latency_s + p.jitter_s) for name, p in links),
                      key=lambda link: link[1])
    if c.timeout_s <= worst:
        return [f"coordination.timeout_s: {c.timeout_s} s is not longer than a link's broadcast "
                f"period plus its delay ({worst:.3g} s on {pair}): every neighbour would be "
                "dropped between two messages"]
    return []


def _to_dict(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is not None:
                out[toml_key(f.name)] = _to_dict(v)
        return out
    if isinstance(obj, tuple):
        return [_to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _to_dict(v) for k, v in obj.items()}
    return obj

"""Scenario files: TOML loaded into frozen dataclasses that reject unknown keys and bad values.

A scenario says which aircraft fly, from where, for how long, under which controller and what
counts as a crash. Every field has its unit in its name. ``load_scenario(path)`` is the one loader;
errors are :class:`ScenarioError` naming the file and the field (``agents[1].altitude_m``).

Interpretations where the paper is silent (see README, "Design notes"):

* Table 4 puts all agents at x = y = 0; flying them to a common altitude would put them at one
  point, so each agent has a lateral ``lane_offset_m`` (parallel approach lanes).
* ``altitude_m`` is the height of the CG above the runway (``ground.elevation_m``).
* The obstacle of Table 5 (x = 10 333 m, top 50 m) is a wall ``length_m`` long along track,
  centred on ``x_m``; the harness checks it (JSBSim's ground is flat).
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from coland.controllers.fuzzy.spec import DEFAULT, VARIABLES

SHIPPED = ("scenario1", "scenario2")


class ScenarioError(ValueError):
    """A scenario file or object is invalid; the message names the file and the field."""


def _rng(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
         hi_open: bool = False, doc: str = "") -> dict[str, Any]:
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc}


def _f(default: Any, **rng: Any) -> Any:
    return field(default=default, metadata=_rng(**rng))


@dataclass(frozen=True)
class AgentIC:
    """Initial condition of one agent (the paper's Table 4), wings level, on its approach lane."""

    id: str
    altitude_m: float = field(metadata=_rng(0.0, 20000.0, lo_open=True))
    speed_mps: float = _f(46.0, lo=5.0, hi=200.0)
    alpha_deg: float = _f(8.2, lo=-20.0, hi=30.0)
    beta_deg: float = _f(0.0, lo=-30.0, hi=30.0)
    theta_deg: float = _f(5.2, lo=-60.0, hi=60.0)
    phi_deg: float = _f(0.0, lo=-60.0, hi=60.0)
    psi_deg: float = _f(0.0, lo=-180.0, hi=360.0)
    p_degps: float = _f(0.0, lo=-360.0, hi=360.0)
    q_degps: float = _f(0.0, lo=-360.0, hi=360.0)
    r_degps: float = _f(0.0, lo=-360.0, hi=360.0)
    x_m: float = _f(0.0, lo=-1e6, hi=1e6)
    lane_offset_m: float = _f(0.0, lo=-1e4, hi=1e4)
    offset_m: float = _f(0.0, lo=-1000.0, hi=1000.0)  # leader-follower: height above the leader

    @property
    def gamma_deg(self) -> float:
        """Flight-path angle of the IC (wings level, no sideslip): θ − α."""
        return self.theta_deg - self.alpha_deg


@dataclass(frozen=True)
class Obstacle:
    """A ground obstacle (Table 5): a wall of height ``top_m`` centred on ``x_m`` along track."""

    x_m: float = field(metadata=_rng(-1e6, 1e6))
    top_m: float = field(metadata=_rng(0.0, 5000.0, lo_open=True))
    length_m: float = _f(20.0, lo=0.0, hi=10000.0)
    clearance_margin_m: float = _f(10.0, lo=0.0, hi=1000.0)


@dataclass(frozen=True)
class Glide:
    """The descent reference of the baseline: a straight glide slope from each agent's IC."""

    gamma_deg: float = _f(-3.0, lo=-15.0, hi=0.0, hi_open=True)
    speed_mps: float = _f(46.0, lo=5.0, hi=200.0)


@dataclass(frozen=True)
class PidGains:
    """Baseline longitudinal autopilot: altitude error → γ command → elevator (PID + pitch damping).

    γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit_deg);
    Δδe = −[k_gamma (γ_cmd − γ) + ki_gamma ∫(γ_cmd − γ) dt − k_q q]   (δe > 0 is nose down).
    """

    k_h_degpm: float = _f(0.15, lo=0.0, hi=10.0)
    gamma_cmd_limit_deg: float = _f(4.0, lo=0.0, hi=30.0, lo_open=True)
    k_gamma: float = _f(2.0, lo=0.0, hi=100.0)
    ki_gamma_ps: float = _f(1.0, lo=0.0, hi=100.0)
    k_q_s: float = _f(0.5, lo=0.0, hi=100.0)


@dataclass(frozen=True)
class AutothrottleGains:
    """Airspeed hold on the throttle: Δthrottle = kp (V_ref − V) + ki ∫(V_ref − V) dt."""

    kp_per_mps: float = _f(0.05, lo=0.0, hi=10.0)
    ki_per_m: float = _f(0.02, lo=0.0, hi=10.0)


@dataclass(frozen=True)
class LateralGains:
    """Wings level / heading / lane hold on aileron and rudder (all angles in rad inside)."""

    k_phi: float = _f(1.0, lo=0.0, hi=100.0)
    k_p_s: float = _f(0.2, lo=0.0, hi=100.0)
    k_psi: float = _f(1.0, lo=0.0, hi=100.0)
    k_y_radpm: float = _f(0.002, lo=0.0, hi=1.0)
    k_r_s: float = _f(0.1, lo=0.0, hi=100.0)
    phi_cmd_limit_deg: float = _f(15.0, lo=0.0, hi=60.0)


def _fuzzy_params_class() -> type:
    """Frozen dataclass of the 10 fuzzy decision variables, bounds and defaults from
    ``controllers.fuzzy.spec.VARIABLES`` (the one place they are defined)."""
    return dataclasses.make_dataclass(
        "FuzzyParams",
        [(v.name, float, field(default=float(d), metadata=_rng(v.lower, v.upper, doc=v.doc)))
         for v, d in zip(VARIABLES, DEFAULT, strict=True)],
        frozen=True)


FuzzyParams = _fuzzy_params_class()
FuzzyParams.__doc__ = "The 10 fuzzy-set parameters (spec.VARIABLES), each within its bounds."
FuzzyParams.__module__ = __name__


def params_vector(p: Any) -> list[float]:
    """The decision vector (spec order) of a :data:`FuzzyParams`."""
    return [getattr(p, v.name) for v in VARIABLES]


def params_from_vector(x: Any) -> Any:
    """A :data:`FuzzyParams` from a decision vector (spec order); ScenarioError when out of
    bounds or not finite."""
    vals = [float(v) for v in x]
    if len(vals) != len(VARIABLES):
        raise ScenarioError(f"expected {len(VARIABLES)} fuzzy parameters, got {len(vals)}")
    p = FuzzyParams(**{v.name: val for v, val in zip(VARIABLES, vals, strict=True)})
    errors = _validate(p, "controller.fuzzy.params.")
    if errors:
        raise ScenarioError("; ".join(errors))
    return p


@dataclass(frozen=True)
class FuzzyConfig:
    """The fuzzy control allocator: outer altitude loop (as the baseline's) and the FIS sets.

    γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit_deg); the FIS inputs are the
    deviations from it (``controllers/fuzzy/spec.py``). ``k_q_s``: the pitch-rate damper under
    the allocator (δe += k_q q; the paper's FIS see no pitch rate). ``backend``: ``fast`` (compiled,
    default) or ``skfuzzy`` (the reference implementation, ~10⁴× slower).
    """

    k_h_degpm: float = _f(0.3, lo=0.0, hi=10.0)
    gamma_cmd_limit_deg: float = _f(4.0, lo=0.0, hi=30.0, lo_open=True)
    backend: str = field(default="fast", metadata={"choices": ("fast", "skfuzzy")})
    k_q_s: float = _f(0.5, lo=0.0, hi=100.0)
    params: FuzzyParams = field(default_factory=FuzzyParams)  # type: ignore[valid-type]


LONGITUDINAL = ("pid", "fuzzy")


@dataclass(frozen=True)
class ControllerConfig:
    """Which longitudinal controller flies, at which rate, with which gains."""

    longitudinal: str = field(default="pid", metadata={"choices": LONGITUDINAL})
    rate_divisor: int = _f(3, lo=1, hi=1000)
    pid: PidGains = field(default_factory=PidGains)
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)
    autothrottle: AutothrottleGains = field(default_factory=AutothrottleGains)
    lateral: LateralGains = field(default_factory=LateralGains)


GRAPHS = ("complete", "star", "chain", "ring", "custom")
MODES = ("none", "consensus", "leader_follower")


@dataclass(frozen=True)
class CoordinationConfig:
    """The coordination layer (``controllers/coordination.py``): which law, who leads, graph.

    ``mode``: ``none`` (each agent holds its own glide), ``consensus`` (eq. 11 over the graph),
    ``leader_follower`` (eq. 12, with the obstacle's repulsion on the leader). ``leader``: an
    agent id (default the first agent). ``graph``: who hears whom — ``complete`` (every
    follower hears every other agent), ``star`` (followers hear the leader), ``chain`` (each
    follower hears the agent before it, the leader first), ``ring`` (each follower hears its
    two neighbours in a ring through the leader), or ``custom`` with ``adjacency`` (n × n,
    a_ij ≥ 0: agent i hears agent j; the leader's row is ignored). Every follower must have a
    path to the leader. ``gamma_lead_s``: how far the flight-path reference leads the
    reference's vertical speed (γ_ref = asin((ḣ_ref + τ ḧ_ref)/V); 0 = no lead).
    """

    mode: str = field(default="none", metadata={"choices": MODES})
    leader: str = ""
    graph: str = field(default="complete", metadata={"choices": GRAPHS})
    adjacency: tuple[tuple[float, ...], ...] = ()
    k_consensus_ps: float = _f(0.1, lo=0.0, hi=10.0)
    lambda1_ps2: float = _f(4.0, lo=0.0, hi=100.0)
    lambda2_ps: float = _f(4.0, lo=0.0, hi=100.0)
    k_obstacle: float = _f(6e6, lo=0.0, hi=1e12)
    obstacle_radius_m: float = _f(1000.0, lo=0.0, hi=1e5, lo_open=True)
    max_sink_mps: float = _f(3.0, lo=0.0, hi=50.0, lo_open=True)
    max_climb_mps: float = _f(3.0, lo=0.0, hi=50.0, lo_open=True)
    max_accel_mps2: float = _f(1.0, lo=0.0, hi=50.0, lo_open=True)
    flare_height_m: float = _f(25.0, lo=0.0, hi=500.0, lo_open=True)
    touchdown_sink_mps: float = _f(0.3, lo=0.0, hi=10.0, lo_open=True)
    gear_height_m: float = _f(0.32, lo=0.0, hi=10.0)
    gamma_lead_s: float = _f(1.0, lo=0.0, hi=10.0)


@dataclass(frozen=True)
class Limits:
    """Termination: envelope (divergence), crash at contact, loss of separation threshold."""

    min_alpha_deg: float = _f(-10.0, lo=-90.0, hi=0.0)
    max_alpha_deg: float = _f(20.0, lo=0.0, hi=90.0, lo_open=True)
    min_speed_mps: float = _f(20.0, lo=0.0, hi=500.0)
    max_speed_mps: float = _f(90.0, lo=0.0, hi=500.0, lo_open=True)
    max_abs_theta_deg: float = _f(45.0, lo=0.0, hi=90.0, lo_open=True)
    max_abs_phi_deg: float = _f(60.0, lo=0.0, hi=180.0, lo_open=True)
    max_sink_rate_mps: float = _f(3.0, lo=0.0, hi=50.0, lo_open=True)
    separation_threshold_m: float = _f(20.0, lo=0.0, hi=10000.0)


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario. Build from a file with :func:`load_scenario` or in code."""

    name: str
    agents: tuple[AgentIC, ...]
    description: str = ""
    aircraft: str = "aerosonde_tvc"
    seed: int = _f(0, lo=0, hi=2**32 - 1)
    duration_s: float = _f(400.0, lo=0.0, hi=1e5, lo_open=True)
    rate_hz: int = _f(120, lo=1, hi=10000)
    log_divisor: int = _f(6, lo=1, hi=100000)
    ground_elevation_m: float = _f(0.0, lo=-500.0, hi=9000.0)
    obstacle: Obstacle | None = None
    glide: Glide = field(default_factory=Glide)
    coordination: CoordinationConfig = field(default_factory=CoordinationConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    limits: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        if isinstance(self.agents, list):  # friendly: a list of agents built in code
            object.__setattr__(self, "agents", tuple(self.agents))
        errors = _validate(self, "")
        if errors:
            raise ScenarioError(f"scenario {self.name!r}: " + "; ".join(errors))

    @property
    def dt_s(self) -> float:
        """Base time step [s] = 1 / rate_hz."""
        return 1.0 / self.rate_hz

    @property
    def n_ticks(self) -> int:
        """Number of base ticks in ``duration_s`` (rounded to the nearest tick)."""
        return round(self.duration_s * self.rate_hz)

    @property
    def agent_ids(self) -> tuple[str, ...]:
        """Agent ids in scenario order."""
        return tuple(a.id for a in self.agents)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the TOML structure) of the resolved scenario, for manifests."""
        return _to_dict(self)


# --------------------------------------------------------------------------- validation


def _type_error(value: Any, tp: Any, name: str) -> str | None:
    """Why ``value`` is not of the annotated type ``tp`` (objects built in code), or None."""
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        (tp,) = [a for a in args if a is not type(None)]
        origin = typing.get_origin(tp)
    if origin is tuple:
        (item,) = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if not isinstance(value, tuple):
            return f"{name}: expected a tuple of {_type_name(item)}, got {type(value).__name__}"
        for i, v in enumerate(value):
            bad = _type_error(v, item, f"{name}[{i}]")
            if bad:
                return bad
        return None
    ok = {float: lambda v: isinstance(v, int | float) and not isinstance(v, bool),
          int: lambda v: isinstance(v, int) and not isinstance(v, bool)}.get(
              tp, lambda v: isinstance(v, tp))
    if not ok(value):
        return f"{name}: expected {_type_name(tp)}, got {type(value).__name__} {value!r}"
    return None


_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")


def _validate(obj: Any, prefix: str) -> list[str]:
    errors: list[str] = []
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        bad_type = _type_error(value, hints[f.name], name)
        if bad_type:
            errors.append(bad_type)
            continue
        errors += _check_value(value, f, name)
    if isinstance(obj, Scenario) and isinstance(obj.name, str) and obj.name and \
            not _SAFE_NAME.match(obj.name):
        errors.append(f"name: must be usable as a folder name (letters, digits, . _ + -), "
                      f"got {obj.name!r}")
    if isinstance(obj, Scenario):
        if not obj.agents:
            errors.append("agents: at least one agent is required")
        seen: set[str] = set()
        for i, a in enumerate(obj.agents):
            if a.id in seen:
                errors.append(f"agents[{i}].id: duplicate id {a.id!r}")
            seen.add(a.id)
        if obj.limits.max_speed_mps <= obj.limits.min_speed_mps:
            errors.append("limits.max_speed_mps: must exceed limits.min_speed_mps")
        if obj.controller.rate_divisor > 0 and obj.rate_hz % obj.controller.rate_divisor:
            errors.append(f"controller.rate_divisor: {obj.controller.rate_divisor} does not "
                          f"divide rate_hz {obj.rate_hz}")
        if obj.log_divisor > 0 and obj.rate_hz % obj.log_divisor:
            errors.append(f"log_divisor: {obj.log_divisor} does not divide rate_hz {obj.rate_hz}")
        if isinstance(obj.coordination, CoordinationConfig) and obj.agents and \
                all(isinstance(a, AgentIC) for a in obj.agents):
            errors += _coordination_errors(obj)
    return errors


def adjacency_matrix(sc: Scenario) -> list[list[float]]:
    """The n × n "hears" matrix of the scenario's graph (leader's row all zero)."""
    c = sc.coordination
    ids = sc.agent_ids
    n = len(ids)
    L = ids.index(c.leader) if c.leader else 0
    A = [[0.0] * n for _ in range(n)]
    order = [L] + [i for i in range(n) if i != L]
    for i in range(n):
        if i == L:
            continue
        if c.graph == "complete":
            A[i] = [0.0 if j == i else 1.0 for j in range(n)]
        elif c.graph == "star":
            A[i][L] = 1.0
        elif c.graph == "chain":
            A[i][order[order.index(i) - 1]] = 1.0
        elif c.graph == "ring":
            k = order.index(i)
            A[i][order[k - 1]] = 1.0
            A[i][order[(k + 1) % n]] = 1.0
        else:
            A[i] = [float(v) for v in c.adjacency[i]]
    return A


def _coordination_errors(sc: Scenario) -> list[str]:
    c = sc.coordination
    ids = sc.agent_ids
    n = len(ids)
    if c.leader and c.leader not in ids:
        return [f"coordination.leader: {c.leader!r} is not an agent id "
                f"(agents: {', '.join(ids)})"]
    if c.mode == "none":
        return []
    if c.graph == "custom":
        if len(c.adjacency) != n or any(len(row) != n for row in c.adjacency):
            return [f"coordination.adjacency: expected a {n} × {n} matrix for {n} agents"]
        for i, row in enumerate(c.adjacency):
            for j, v in enumerate(row):
                if not math.isfinite(v) or v < 0:
                    return [f"coordination.adjacency[{i}][{j}]: must be a finite number >= 0 "
                            f"(got {v})"]
    elif c.adjacency:
        return ["coordination.adjacency: given, but graph is not 'custom'"]
    if c.mode != "consensus":
        return []
    A = adjacency_matrix(sc)
    L = ids.index(c.leader) if c.leader else 0
    reach = {L}
    changed = True
    while changed:  # agents whose information reaches the leader (i hears j, j in reach)
        changed = False
        for i in range(n):
            if i not in reach and any(A[i][j] > 0 for j in reach):
                reach.add(i)
                changed = True
    cut_off = [ids[i] for i in range(n) if i not in reach]
    if cut_off:
        return [f"coordination.graph: not connected: {', '.join(cut_off)} cannot hear the "
                f"leader {ids[L]} through the graph"]
    return []


def _check_value(value: Any, f: dataclasses.Field, name: str) -> list[str]:
    if dataclasses.is_dataclass(value):
        return _validate(value, name + ".")
    if isinstance(value, tuple):
        out: list[str] = []
        for i, v in enumerate(value):
            out += _validate(v, f"{name}[{i}].") if dataclasses.is_dataclass(v) else []
        return out
    if isinstance(value, str):
        choices = f.metadata.get("choices")
        if choices and value not in choices:
            return [f"{name}: must be one of {', '.join(choices)} (got {value!r})"]
        if not value and f.name in ("id", "name", "aircraft"):
            return [f"{name}: must not be empty"]
        return []
    if isinstance(value, bool) or not isinstance(value, int | float):
        return []
    if isinstance(value, float) and not math.isfinite(value):
        return [f"{name}: must be a finite number (got {value})"]
    m = f.metadata
    lo, hi = m.get("lo"), m.get("hi")
    if lo is not None and (value < lo or (m.get("lo_open") and value == lo)):
        op = ">" if m.get("lo_open") else ">="
        return [f"{name}: must be {op} {lo} (got {value})"]
    if hi is not None and (value > hi or (m.get("hi_open") and value == hi)):
        op = "<" if m.get("hi_open") else "<="
        return [f"{name}: must be {op} {hi} (got {value})"]
    return []


# --------------------------------------------------------------------------- building from dicts


class _BuildError(Exception):
    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(f"{field_name}: {message}")


def _type_name(t: Any) -> str:
    return getattr(t, "__name__", str(t))


def _convert(value: Any, tp: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(value, args[0], name)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise _BuildError(name, f"expected a table, got {type(value).__name__}")
        return _build(tp, value, name + ".")
    if origin is tuple:
        (item,) = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if not isinstance(value, list):
            raise _BuildError(name, f"expected an array of tables, got {type(value).__name__}")
        return tuple(_convert(v, item, f"{name}[{i}]") for i, v in enumerate(value))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _BuildError(name, f"expected a number, got {type(value).__name__} {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _BuildError(name, f"expected an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise _BuildError(name, f"expected a string, got {type(value).__name__} {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise _BuildError(name, f"expected true or false, got {value!r}")
        return value
    raise _BuildError(name, f"unsupported type {_type_name(tp)}")  # pragma: no cover


def _build(cls: type, data: dict[str, Any], prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise _BuildError(f"{prefix}{unknown[0]}",
                          f"unknown key (expected one of: {', '.join(fields)})")
    kwargs: dict[str, Any] = {}
    for fname, f in fields.items():
        if fname in data:
            kwargs[fname] = _convert(data[fname], hints[fname], prefix + fname)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise _BuildError(prefix + fname, "required key is missing")
    if cls is Scenario:
        # Scenario.__post_init__ validates the whole tree; report with field names here instead.
        obj = object.__new__(cls)
        for fname, f in fields.items():
            if fname in kwargs:
                val = kwargs[fname]
            elif f.default is not dataclasses.MISSING:
                val = f.default
            else:
                val = f.default_factory()
            object.__setattr__(obj, fname, val)
        errors = _validate(obj, "")
        if errors:
            raise _BuildError(errors[0].split(":", 1)[0], errors[0].split(":", 1)[1].strip())
        return obj
    return cls(**kwargs)


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Build and validate a :class:`Scenario` from a TOML-shaped dict; errors name ``source``."""
    try:
        return _build(Scenario, data, "")
    except _BuildError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a TOML file, or a shipped one by name (``scenario1``, ``scenario2``)."""
    text, source = _read_source(path_or_name)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    return scenario_from_dict(data, source)


def _read_source(path_or_name: str | Path) -> tuple[str, str]:
    p = Path(path_or_name)
    if str(path_or_name) in SHIPPED:
        res = resources.files("coland.scenarios").joinpath(f"{path_or_name}.toml")
        return res.read_text(encoding="utf-8"), f"{path_or_name} (shipped)"
    if not p.exists():
        hint = f"; shipped scenarios: {', '.join(SHIPPED)}"
        raise ScenarioError(f"{p}: no such scenario file{hint}")
    if p.is_dir():
        raise ScenarioError(f"{p}: is a folder, expected a .toml scenario file")
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot be read: {exc}") from None


def _to_dict(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is not None:
                out[f.name] = _to_dict(v)
        return out
    if isinstance(obj, tuple):
        return [_to_dict(v) for v in obj]
    return obj

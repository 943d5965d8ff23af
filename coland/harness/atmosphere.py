"""The air the agents fly through: steady wind with a shear profile, JSBSim's turbulence, gusts.

A scenario's ``[atmosphere]`` table (:class:`AtmosphereConfig`); absent, the air is still and the
harness writes nothing (a run flies byte-identically to one made before this module existed).
Everything below is JSBSim's own model except the shear profile, which JSBSim does not have.

**Steady wind and shear.** ``[atmosphere.wind]`` gives a speed at a reference height and the
direction it blows *from* (degrees clockwise from north; the runway, x, points north, so 0° is a
headwind). The speed at height h (the agent's CG height above the runway, clipped to
[0, ``top_m``]) follows one of

* ``log`` (the default), MIL-F-8785C §3.7.3.3 / MIL-HDBK-1797:
  V(h) = V_ref · ln(h / z0) / ln(h_ref / z0) for h > z0, 0 below, with the surface roughness
  z0 = ``roughness_m`` (0.15 ft = 0.04572 m for approach and landing, "Category C");
* ``power``: V(h) = V_ref · (h / h_ref)^p, p = ``power_exponent`` (1/7: neutral air over open
  ground);
* ``uniform``: V(h) = V_ref.

Above ``top_m`` (default 1000 ft, the top of MIL-F-8785C's low-altitude model) the wind is the
one at ``top_m``. The harness writes the wind JSBSim flies in (``atmosphere/wind-north-fps``,
``atmosphere/wind-east-fps``) from each agent's height at every *controller* tick (40 Hz; the
agent moves ≈ 6 cm in height between two writes on a 3° glide, so the profile is sampled finely
enough), and puts the wind at the start height into the initial condition (below). A uniform
wind is written once, into the initial condition.

**The initial condition in wind.** An agent's IC speed, α and β are air-relative. JSBSim 1.3.3's
IC wind setters (``ic/vw-mag-fps``, ``ic/vw-dir-deg``, the direction the wind blows *towards*)
keep the ground velocity and change the airspeed, and ``ic/vt-fps``/``ic/alpha-deg`` written
after them do not restore it (measured: writing a 10 m/s tailwind, then ``vt`` = 46 m/s, gave an
airspeed of 26 m/s). So the harness writes the ground-relative IC (ground speed, α and β of the
ground velocity = air velocity + wind), then the wind: JSBSim's state after ``run_ic`` is then
the air-relative IC exactly (46.000000 m/s, α 8.200000° in a 10 m/s wind from any direction;
:func:`coland.harness.fdm.write_ic`).

**Turbulence** (``[atmosphere.turbulence]``): JSBSim's ``atmosphere/turb-type`` 3, ``milspec``
(MIL-F-8785C / MIL-HDBK-1797 Dryden forms as first-order filters), or 4, ``tustin`` (the same
spectra, Tustin-discretised), driven by ``atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps``
(W20) and ``atmosphere/turbulence/milspec/severity`` (the probability-of-exceedance index of
MIL-F-8785C Fig. 7: 1 = 2·10⁻¹, 2 = 10⁻¹, 3 = 10⁻², 4 = 10⁻³, 5 = 10⁻⁴, 6 = 10⁻⁵, 7 = 10⁻⁶).
Presets: light 15 kt / 3, moderate 30 kt / 4, severe 45 kt / 6 (MIL-F-8785C: light, moderate and
severe are the 10⁻², 10⁻³ and 10⁻⁵ curves). Below 1000 ft JSBSim takes σ_w = 0.1 W20 and
σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4 (h in ft, **above sea level**: JSBSim passes the
altitude ASL, so a runway elevation raises the turbulence's height), from 1000 to 2000 ft it
blends to the severity table, above 2000 ft the table alone; severity 0 turns it off. Measured
on a standalone FDM frozen at 200 m and 46 m/s (± one standard error, from the series'
autocorrelation; ``tests/harness/test_atmosphere.py``): Milspec σ_w = 0.763 ± 0.010 / 2.289 ±
0.031 m/s for light / severe over 6000 s (0.1 W20 = 0.772 / 2.315), 1.542 ± 0.029 moderate over
3000 s (1.543), σ_u = 1.83 ± 0.07 (formula 1.76); Tustin moderate σ_w = 1.524 ± 0.023. Agents
flown by the harness (12 × 90 s from 260 m) see σ_w = 0.779 ± 0.022, 2.333 ± 0.068 (Milspec light,
severe) and 1.553 ± 0.050 (Tustin moderate).

**Seeds.** JSBSim draws the turbulence from its FDM's generator, seeded by
``simulation/randomseed``; every agent gets its own seed (:func:`agent_seed`), so agents fly
independent turbulence. JSBSim does *not* re-seed on ``reset_to_initial_conditions`` (the stream
continues: measured), so the harness writes the seed before every reset; a reused FDM then draws
the same numbers as a fresh one. The turbulence is switched on after ``run_ic``, on fresh and
reused FDMs alike, and back off (JSBSim's defaults restored) before the next reset: ``run_ic``
runs the wind model once with a zero time step, which draws from the stream and, for Tustin,
puts NaN into the filter for good (tan(0) in its coefficients; measured). JSBSim's
``FGWinds::InitModel`` clears the filter states at the reset.

**Gusts** (``[[atmosphere.gusts]]``): JSBSim's (1 − cos) gust, ``atmosphere/cosine-gust/*``:
a ramp (1 − cos(π t / startup))/2 to ``magnitude_mps`` along the direction (x, y, z) in the
chosen frame (``local`` = north, east, down; JSBSim normalises the direction), held for
``steady_s``, then the mirror ramp down over ``end_s``. It starts at a time or when the agent's
along-track position reaches ``at_x_m`` (checked at every FDM tick), on one agent or on every
agent. JSBSim has one gust generator per FDM: a gust that starts while another is still running
on that agent replaces it (two timed gusts that would overlap on one agent are an error).

**Downburst**: not supported. JSBSim 1.3.3 binds only ``atmosphere/updownburst/number-of-cells``;
``FGWinds::UpDownBurst`` computes a distance and discards it and ``FGWinds::Run`` never calls it
(measured: three cells, total wind 0 over 10 s). ``downburst = true`` is an error saying so.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from coland.controllers.config import choice, documented, ranged, required

if TYPE_CHECKING:  # the FDM wrapper; imported for types only (this module loads no jsbsim)
    from coland.harness.fdm import Aircraft

FT = 0.3048  # m per ft
KT = 1852.0 / 3600.0  # m/s per kt

#: turbulence presets: (wind at 20 ft [kt], probability-of-exceedance index) (MIL-F-8785C)
PRESETS: dict[str, tuple[float, int]] = {"light": (15.0, 3), "moderate": (30.0, 4),
                                         "severe": (45.0, 6)}
#: ``atmosphere/turb-type`` of each model (JSBSim's FGWinds::tType)
TURB_TYPE = {"milspec": 3, "tustin": 4}
#: ``atmosphere/cosine-gust/frame`` of each frame (JSBSim's FGWinds::eGustFrame)
GUST_FRAME = {"body": 1, "wind": 2, "local": 3}
_SEED_MASK = 0x7FFFFFFF  # JSBSim's seed is a C int: 2**31 and above wrap (measured: -2**31)


def agent_seed(seed: int, index: int) -> int:
    """The JSBSim seed (``simulation/randomseed``) of agent ``index`` in a scenario seeded
    ``seed``: the first 32-bit word of numpy's ``SeedSequence(seed, spawn_key=(index,))`` (the
    ``index``-th child of ``SeedSequence(seed).spawn``), masked to 31 bits because JSBSim stores
    the seed in a C int. Distinct agents get unrelated streams; the same seed, the same streams."""
    word = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(1, np.uint32)[0]
    return int(word) & _SEED_MASK


def downburst_supported() -> bool:
    """Whether JSBSim models a downburst: no version does yet (see the module note)."""
    return False


@dataclass(frozen=True)
class WindConfig:
    """Steady wind with a shear profile near the ground (the harness writes it from each agent's
    height at every controller tick; JSBSim has no profile of its own)."""

    speed_mps: float = ranged(0.0, 0.0, 50.0,
                              doc="wind speed at reference_height_m [m/s]; 0: no steady wind")
    from_deg: float = ranged(0.0, 0.0, 360.0, hi_open=True,
                             doc="direction it blows from, clockwise from north; the runway (x) "
                                 "points north, so 0 is a headwind, 90 a crosswind from the "
                                 "right [deg]")
    profile: str = choice("log", ("log", "power", "uniform"),
                          doc="shear: log = MIL-F-8785C V·ln(h/z0)/ln(h_ref/z0); power = "
                              "V·(h/h_ref)^p; uniform = V at every height")
    reference_height_m: float = ranged(6.096, 0.1, 1000.0,
                                       doc="height at which speed_mps blows (20 ft, "
                                           "MIL-F-8785C's W20) [m]")
    roughness_m: float = ranged(0.04572, 1e-4, 1.0,
                                doc="log profile: surface roughness z0 (MIL-F-8785C: 0.15 ft "
                                    "for approach and landing, 2 ft otherwise) [m]")
    power_exponent: float = ranged(1.0 / 7.0, 0.0, 1.0,
                                   doc="power profile: exponent p (1/7: neutral air, open "
                                       "ground)")
    top_m: float = ranged(304.8, 1.0, 20000.0,
                          doc="the profile holds up to this height, above it the wind at "
                              "top_m (1000 ft: MIL-F-8785C's low-altitude model) [m]")

    def speed_at(self, h_m: np.ndarray | float) -> np.ndarray:
        """Wind speed [m/s] at CG heights ``h_m`` above the runway (the documented profile)."""
        h = np.clip(np.asarray(h_m, dtype=float), 0.0, self.top_m)
        v, href = self.speed_mps, self.reference_height_m
        if self.profile == "uniform" or v == 0.0:
            return np.full_like(h, v)
        if self.profile == "power":
            return v * (h / href) ** self.power_exponent
        z0 = self.roughness_m
        return v * np.log(np.maximum(h, z0) / z0) / math.log(href / z0)

    def ned_at(self, h_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(north, east) components [m/s] of the wind at ``h_m`` (it blows *towards*
        ``from_deg`` + 180°)."""
        v = self.speed_at(h_m)
        to = math.radians(self.from_deg)
        return -v * math.cos(to), -v * math.sin(to)

    def errors(self, prefix: str) -> list[str]:
        """What is inconsistent in this table."""
        if self.profile == "log" and self.reference_height_m <= self.roughness_m:
            return [f"{prefix}reference_height_m: must exceed roughness_m "
                    f"({self.roughness_m}) for the log profile"]
        return []


@dataclass(frozen=True)
class TurbulenceConfig:
    """JSBSim's Dryden turbulence (``atmosphere/turb-type`` 3 or 4): the wind speed at 20 ft
    and the severity from a preset, or given (``intensity = "custom"``)."""

    model: str = choice("none", ("none", "milspec", "tustin"),
                        doc="none; milspec = turb-type 3 (MIL-F-8785C / MIL-HDBK-1797 Dryden); "
                            "tustin = turb-type 4 (the same spectra, Tustin-discretised)")
    intensity: str = choice("moderate", (*PRESETS, "custom"),
                            doc="preset: wind at 20 ft 15 / 30 / 45 kt, probability of "
                                "exceedance 1e-2 / 1e-3 / 1e-5 (severity 3 / 4 / 6); custom: "
                                "the two fields below")
    windspeed_at_20ft_kt: float = ranged(30.0, 0.0, 150.0,
                                         doc="intensity custom: W20; below 1000 ft "
                                             "σ_w = 0.1·W20 [kt]")
    severity: int = ranged(4, 1, 7,
                           doc="intensity custom: probability-of-exceedance index (MIL-F-8785C "
                               "Fig. 7: 1 = 2e-1 … 7 = 1e-6; sets σ above 2000 ft, blended "
                               "from 1000 ft)")

    @property
    def w20_kt(self) -> float:
        """The wind speed at 20 ft [kt] JSBSim is given."""
        if self.intensity == "custom":
            return self.windspeed_at_20ft_kt
        return PRESETS[self.intensity][0]

    @property
    def severity_index(self) -> int:
        """The probability-of-exceedance index JSBSim is given."""
        return self.severity if self.intensity == "custom" else PRESETS[self.intensity][1]

    def errors(self, prefix: str) -> list[str]:
        """What is inconsistent in this table: a custom value that would be ignored."""
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name in ("windspeed_at_20ft_kt", "severity"):
            if getattr(self, name) == defaults[name]:
                continue
            if self.model == "none":
                return [f"{prefix}{name}: has no effect with model 'none'; remove it or "
                        "choose milspec or tustin"]
            if self.intensity != "custom":
                return [f"{prefix}{name}: has no effect with intensity {self.intensity!r} "
                        "(the preset sets it); remove it or set intensity = \"custom\""]
        return []


@dataclass(frozen=True)
class GustConfig:
    """One JSBSim (1 − cos) gust (``atmosphere/cosine-gust/*``) at a time or a position."""

    magnitude_mps: float = required(0.0, 100.0, lo_open=True, doc="peak gust speed [m/s]")
    at_time_s: float | None = ranged(None, 0.0, 1e5, doc="starts at this time [s]")
    at_x_m: float | None = ranged(None, -1e6, 1e6,
                                  doc="starts when the agent's along-track position x reaches "
                                      "this (checked at every FDM tick) [m]")
    agent: str = documented("", doc="the agent it hits; empty: every agent")
    startup_s: float = ranged(1.0, 0.0, 600.0, lo_open=True,
                              doc="ramp up, (1 − cos(π t/startup_s))/2 [s]")
    steady_s: float = ranged(0.0, 0.0, 600.0, doc="held at the peak [s]")
    end_s: float = ranged(1.0, 0.0, 600.0, lo_open=True, doc="ramp down [s]")
    frame: str = choice("local", tuple(GUST_FRAME),
                        doc="frame of the direction: local = north, east, down; body; wind")
    direction_x: float = ranged(0.0, -1.0, 1.0, doc="direction, x component (JSBSim "
                                                     "normalises the vector)")
    direction_y: float = ranged(0.0, -1.0, 1.0, doc="direction, y component")
    direction_z: float = ranged(1.0, -1.0, 1.0, doc="direction, z component (local: +1 = a "
                                                     "downdraft, -1 = an updraft)")

    @property
    def duration_s(self) -> float:
        """From start to the end of the ramp down [s]."""
        return self.startup_s + self.steady_s + self.end_s

    def errors(self, prefix: str, agent_ids: Sequence[str]) -> list[str]:
        """What is inconsistent in this gust."""
        if (self.at_time_s is None) == (self.at_x_m is None):
            return [f"{prefix}at_time_s: give exactly one of at_time_s and at_x_m"]
        if self.agent and self.agent not in agent_ids:
            return [f"{prefix}agent: {self.agent!r} is not an agent id "
                    f"(agents: {', '.join(agent_ids)})"]
        if self.direction_x == self.direction_y == self.direction_z == 0.0:
            return [f"{prefix}direction_z: the direction (x, y, z) must not be zero"]
        return []


@dataclass(frozen=True)
class AtmosphereConfig:
    """Wind, turbulence and gusts from JSBSim's models (absent: still air, nothing written).
    See ``coland/harness/atmosphere.py`` for the formulas and what was measured."""

    wind: WindConfig = documented(default_factory=WindConfig, doc="steady wind and its shear")
    turbulence: TurbulenceConfig = documented(default_factory=TurbulenceConfig,
                                              doc="JSBSim's Dryden turbulence")
    gusts: tuple[GustConfig, ...] = documented(default_factory=tuple,
                                               doc="(1 − cos) gusts, one [[atmosphere.gusts]] "
                                                   "table each")
    downburst: bool = documented(False, doc="not supported: JSBSim 1.3.3 computes no "
                                            "downburst wind, so true is an error")

    def __post_init__(self) -> None:
        if isinstance(self.gusts, list):  # friendly: a list built in code
            object.__setattr__(self, "gusts", tuple(self.gusts))

    @property
    def still(self) -> bool:
        """No wind, no turbulence, no gust: the harness writes nothing."""
        return (self.wind.speed_mps == 0.0 and self.turbulence.model == "none"
                and not self.gusts)

    def errors(self, agent_ids: Sequence[str], prefix: str = "atmosphere.") -> list[str]:
        """What makes this table unflyable for these agents (one message per field)."""
        if self.downburst and not downburst_supported():
            return [f"{prefix}downburst: not supported on JSBSim "
                    f"{importlib.metadata.version('jsbsim')} (FGWinds computes no "
                    "up/downburst wind)"]
        errors = self.wind.errors(prefix + "wind.") + self.turbulence.errors(
            prefix + "turbulence.")
        for i, g in enumerate(self.gusts):
            errors += g.errors(f"{prefix}gusts[{i}].", agent_ids)
        if errors:
            return errors
        timed: dict[str, list[tuple[float, float, int]]] = {}
        for i, g in enumerate(self.gusts):
            if g.at_time_s is None:
                continue
            for a in ([g.agent] if g.agent else agent_ids):
                timed.setdefault(a, []).append((g.at_time_s, g.at_time_s + g.duration_s, i))
        for a, spans in timed.items():
            spans.sort()
            for (_, end, i), (start, _, j) in zip(spans, spans[1:], strict=False):
                if start < end:
                    return [f"{prefix}gusts[{j}].at_time_s: starts while gusts[{i}] still "
                            f"blows on {a} (JSBSim has one gust per aircraft)"]
        return errors


class Atmosphere:
    """What the harness writes into the FDMs for a scenario's atmosphere."""

    def __init__(self, cfg: AtmosphereConfig) -> None:
        self.cfg = cfg
        self.has_wind = cfg.wind.speed_mps > 0.0
        #: the wind changes with height: written at every controller tick
        self.sheared = self.has_wind and cfg.wind.profile != "uniform"
        self.turbulent = cfg.turbulence.model != "none"

    def ic_wind(self, altitude_m: float) -> dict[str, float]:
        """The wind at the start height as :func:`coland.harness.fdm.write_ic` keywords; empty
        in still air (the IC is then written exactly as without an atmosphere)."""
        if not self.has_wind:
            return {}
        n, e = self.cfg.wind.ned_at(altitude_m)
        return {"wind_north_mps": float(n), "wind_east_mps": float(e)}

    def after_ic(self, ac: Aircraft) -> None:
        """Turbulence settings, written after ``run_ic`` (see the module note on seeds). Still
        air writes nothing; a reused FDM has had JSBSim's defaults restored at its reset."""
        if not self.turbulent:
            return
        t = self.cfg.turbulence
        ac.write_sticky("atmosphere/turb-type", float(TURB_TYPE[t.model]))
        ac.write_sticky("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
                        t.w20_kt * KT / FT)
        ac.write_sticky("atmosphere/turbulence/milspec/severity", float(t.severity_index))

    def write_wind(self, agents: Sequence[Aircraft], rows: np.ndarray, h_m: np.ndarray) -> None:
        """The sheared wind at each active agent's height (controller ticks)."""
        n, e = self.cfg.wind.ned_at(h_m[rows])
        for r, wn, we in zip(rows.tolist(), (n / FT).tolist(), (e / FT).tolist(), strict=True):
            nodes = agents[r].wind_nodes()
            nodes[0].set_double_value(wn)
            nodes[1].set_double_value(we)

    @staticmethod
    def start_gust(ac: Aircraft, g: GustConfig) -> None:
        """Start gust ``g`` on ``ac`` now (it acts from this tick's FDM step on). The gust
        properties are write-only, so they cannot be restored: the FDM is rebuilt at its next
        reset."""
        fdm = ac.fdm
        for name, value in (("startup-duration-sec", g.startup_s),
                            ("steady-duration-sec", g.steady_s),
                            ("end-duration-sec", g.end_s),
                            ("magnitude-ft_sec", g.magnitude_mps / FT),
                            ("frame", float(GUST_FRAME[g.frame])),
                            ("X-velocity-ft_sec", g.direction_x),
                            ("Y-velocity-ft_sec", g.direction_y),
                            ("Z-velocity-ft_sec", g.direction_z),
                            ("start", 1.0)):
            fdm["atmosphere/cosine-gust/" + name] = value
        ac.invalidate()

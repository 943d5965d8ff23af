"""One JSBSim FDM: load our aircraft, set the initial condition, read state, write commands, step.

Determinism (measured on jsbsim 1.3.3, recorded here because the harness depends on it):

* Writing the ``ic/*`` properties is path dependent: writing the same values into an IC that
  already holds other values gives results that differ in the last bits. So an :class:`Aircraft`
  writes an initial condition exactly once per FGFDMExec; asking for a different IC builds a
  fresh FGFDMExec (≈2 ms), and the same IC again is only ``reset_to_initial_conditions``.
* Trimming changes the IC, so trim points are computed on throw-away instances (:mod:`.trim`).
* After a reset the FCS commands are zero and the servo lags start from zero. The harness writes
  the trim commands, then runs ``run_ic()`` with JSBSim's trim status on, which makes every
  actuator pass its input straight through, so a run starts with the surfaces at trim.

With these rules a reused instance flies bit-identically to a fresh one.

* Properties the harness changes for one run only (turbulence settings, actuator malfunctions,
  coefficients scaled by a fault or by the scenario's ``aero_scale``) go through
  :meth:`Aircraft.write_sticky`, which keeps the value before the first write; the next
  ``reset`` restores them before JSBSim's reset, so the next run starts from the model as
  loaded. What cannot be read back (JSBSim's write-only cosine-gust
  properties) makes the harness :meth:`Aircraft.invalidate` the instance: its next reset builds
  a fresh one.
* JSBSim does not re-seed its random generator on ``reset_to_initial_conditions`` (measured on
  1.3.3: the turbulence stream continues), so ``reset`` writes ``simulation/randomseed`` before
  every reset.

The time step is part of the model: JSBSim's FCS components (integrators, actuator lag filters
and rate limits) take the channel's time step when the model is *loaded*, so a later ``set_dt``
moves the rigid body at the new step while every FCS component keeps the old one (the default
1/120 s): at 240 Hz servos ran twice as fast in simulated time and J1/J2 came out doubled.
:func:`new_fdm` therefore sets the step before ``load_model``, an FGFDMExec is never given
another step afterwards, and an :class:`Aircraft` flies at the one step it was built with.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path

import jsbsim
import numpy as np

from coland.controllers import signals as sig
from coland.controllers.jit import kernel

FT = 0.3048
LBF = 4.4482216152605
DEG = math.pi / 180.0
SURFACE_LIMIT_RAD = 20.0 * DEG  # ±1 on a *-cmd-norm input is ±20° (aircraft FCS)
AERO_COEF = "aero/coef/"  # the aircraft file's run-time coefficient properties

AIRCRAFT_ROOT = Path(__file__).resolve().parent.parent  # holds aircraft/<name>/<name>.xml

# What the harness reads. The control state (layout ``controllers.signals.STATE``) is read at
# every controller tick; the extras only when a telemetry row or a contact needs them; the
# contact flag (sum of all WOW flags, computed in the aircraft's FCS) at every tick.
_READ_STATE = (
    ("position/from-start-neu-n-ft", FT), ("position/from-start-neu-e-ft", FT),
    ("position/h-agl-ft", FT), ("velocities/vt-fps", FT), ("aero/alpha-rad", 1.0),
    ("flight-path/gamma-rad", 1.0), ("attitude/theta-rad", 1.0), ("attitude/phi-rad", 1.0),
    ("attitude/psi-rad", 1.0), ("velocities/p-rad_sec", 1.0), ("velocities/q-rad_sec", 1.0),
    ("velocities/r-rad_sec", 1.0), ("velocities/h-dot-fps", FT),
)
assert len(_READ_STATE) == len(sig.STATE)
EXTRA = (
    "nz_g", "elevator_rad", "tvc_rad", "throttle", "thrust_n", "wow_main", "wow_nose",
    "strike_tail", "strike_nose", "J1_rad2s", "J2_rad2s",
)
E = {name: i for i, name in enumerate(EXTRA)}
_READ_EXTRA = (
    ("accelerations/Nz", 1.0), ("fcs/elevator-pos-rad", 1.0), ("fcs/tvc-pos-rad", 1.0),
    ("fcs/throttle-pos-norm[0]", 1.0), ("propulsion/engine[0]/thrust-lbs", LBF),
    ("gear/unit[1]/WOW", 1.0), ("gear/unit[0]/WOW", 1.0), ("contact/unit[3]/WOW", 1.0),
    ("contact/unit[4]/WOW", 1.0), ("fcs/J1-rad2s", 1.0), ("fcs/J2-rad2s", 1.0),
)
assert len(_READ_EXTRA) == len(EXTRA)
_SCALE_STATE = np.array([k for _, k in _READ_STATE])
_SCALE_EXTRA = np.array([k for _, k in _READ_EXTRA])

# Command vector (layout ``controllers.signals.CMD``, absolute, rad) → normalised FCS inputs.
_WRITE = (
    ("fcs/elevator-cmd-norm", 1.0 / SURFACE_LIMIT_RAD),
    ("fcs/tvc-cmd-norm", 1.0 / SURFACE_LIMIT_RAD),
    ("fcs/throttle-cmd-norm[0]", 1.0),
    ("fcs/aileron-cmd-norm", 1.0 / SURFACE_LIMIT_RAD),
    ("fcs/rudder-cmd-norm", 1.0 / SURFACE_LIMIT_RAD),
    ("fcs/speedbrake-cmd-norm", 1.0),
)
assert len(_WRITE) == len(sig.CMD)
_GET = jsbsim.FGPropertyNode.get_double_value
_SET = jsbsim.FGPropertyNode.set_double_value
GET_DOUBLE = _GET  # a property node's value (``GET_DOUBLE(node)``), for the tick loop


class AircraftNotFoundError(ValueError):
    """The scenario names an aircraft that has no definition under ``coland/aircraft``."""


def available_aircraft() -> list[str]:
    """Names of the shipped aircraft definitions."""
    root = AIRCRAFT_ROOT / "aircraft"
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.xml").is_file())


def aircraft_file(aircraft: str) -> Path:
    """The JSBSim definition file of a shipped aircraft."""
    if aircraft not in available_aircraft():
        raise AircraftNotFoundError(
            f"unknown aircraft {aircraft!r} (available: {', '.join(available_aircraft())})")
    return AIRCRAFT_ROOT / "aircraft" / aircraft / f"{aircraft}.xml"


def new_fdm(aircraft: str, dt_s: float) -> jsbsim.FGFDMExec:
    """A fresh FGFDMExec with ``aircraft`` loaded, output disabled, time step ``dt_s``.

    The step is set *before* the model is loaded, because the FCS components take it at load
    (see the module note); never call ``set_dt`` on the result: build a new FDM instead.
    """
    if aircraft not in available_aircraft():
        raise AircraftNotFoundError(
            f"unknown aircraft {aircraft!r} (available: {', '.join(available_aircraft())})")
    if not dt_s > 0.0:
        raise ValueError(f"time step must be positive, got {dt_s!r} s")
    jsbsim.FGJSBBase().debug_lvl = 0  # JSBSim's static debug level: no banner, no chatter
    fdm = jsbsim.FGFDMExec(str(AIRCRAFT_ROOT), None)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path("aircraft")
    fdm.set_dt(dt_s)  # before load_model: the FCS components read it there
    if not fdm.load_model(aircraft):
        raise AircraftNotFoundError(f"JSBSim could not load aircraft {aircraft!r}")
    if fdm.get_delta_t() != dt_s:  # loading must not have replaced the step
        raise RuntimeError(f"JSBSim changed the time step from {dt_s} to {fdm.get_delta_t()} s "
                           f"while loading {aircraft!r}")
    return fdm


def write_ic(fdm: jsbsim.FGFDMExec, *, altitude_m: float, ground_elevation_m: float,
             speed_mps: float, alpha_deg: float, theta_deg: float, beta_deg: float = 0.0,
             phi_deg: float = 0.0, psi_deg: float = 0.0, p_degps: float = 0.0,
             q_degps: float = 0.0, r_degps: float = 0.0, wind_north_mps: float = 0.0,
             wind_east_mps: float = 0.0) -> None:
    """Write an initial condition (always in this order; see the module note on determinism).

    Speed, α and β are air-relative. In a (horizontal) wind, JSBSim's IC wind setters keep the
    ground velocity and change the airspeed (``coland.harness.atmosphere``, module note), so the
    IC is first written ground-relative — the ground velocity is the air velocity plus the wind,
    in body axes — and the wind last; after ``run_ic`` JSBSim's airspeed, α and β are the ones
    asked for. Without wind nothing else is written (the IC of a still-air run is unchanged).
    """
    speed, alpha, beta = speed_mps, alpha_deg, beta_deg
    windy = wind_north_mps != 0.0 or wind_east_mps != 0.0
    if windy:
        speed, alpha, beta = ground_relative(speed_mps, alpha_deg, beta_deg, theta_deg, phi_deg,
                                             psi_deg, wind_north_mps, wind_east_mps)
    fdm["ic/terrain-elevation-ft"] = ground_elevation_m / FT
    fdm["ic/h-sl-ft"] = (ground_elevation_m + altitude_m) / FT
    fdm["ic/vt-fps"] = speed / FT
    fdm["ic/alpha-deg"] = alpha
    fdm["ic/beta-deg"] = beta
    fdm["ic/theta-deg"] = theta_deg
    fdm["ic/phi-deg"] = phi_deg
    fdm["ic/psi-true-deg"] = psi_deg
    fdm["ic/p-rad_sec"] = p_degps * DEG
    fdm["ic/q-rad_sec"] = q_degps * DEG
    fdm["ic/r-rad_sec"] = r_degps * DEG
    if windy:
        fdm["ic/vw-mag-fps"] = math.hypot(wind_north_mps, wind_east_mps) / FT
        # JSBSim's IC direction is where the wind blows *to*, degrees clockwise from north
        fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(wind_east_mps, wind_north_mps)) % 360.0


def ground_relative(speed_mps: float, alpha_deg: float, beta_deg: float, theta_deg: float,
                    phi_deg: float, psi_deg: float, wind_north_mps: float,
                    wind_east_mps: float) -> tuple[float, float, float]:
    """(ground speed [m/s], α [deg], β [deg]) of the ground velocity of an aircraft flying the
    air-relative (speed, α, β) at attitude (φ, θ, ψ) in the wind (north, east) (JSBSim's body
    axes: u = V cos α cos β, v = V sin β, w = V sin α cos β; ground = air + wind)."""
    a, b = math.radians(alpha_deg), math.radians(beta_deg)
    ph, th, ps = math.radians(phi_deg), math.radians(theta_deg), math.radians(psi_deg)
    cph, sph, cth, sth, cps, sps = (math.cos(ph), math.sin(ph), math.cos(th), math.sin(th),
                                    math.cos(ps), math.sin(ps))
    l2b = np.array([[cth * cps, cth * sps, -sth],
                    [sph * sth * cps - cph * sps, sph * sth * sps + cph * cps, sph * cth],
                    [cph * sth * cps + sph * sps, cph * sth * sps - sph * cps, cph * cth]])
    air = speed_mps * np.array([math.cos(a) * math.cos(b), math.sin(b),
                                math.sin(a) * math.cos(b)])
    g = air + l2b @ np.array([wind_north_mps, wind_east_mps, 0.0])
    vg = float(np.linalg.norm(g))
    return vg, math.degrees(math.atan2(g[2], g[0])), math.degrees(math.asin(g[1] / vg))


class Aircraft:
    """One agent's FDM, created once and reset between runs.

    ``reset`` puts it at an initial condition with the surfaces at the trim commands;
    ``read_state`` gives the control state (layout ``controllers.signals.STATE``, x and y with
    the agent's start offsets added), ``read_extra`` the telemetry extras (:data:`EXTRA`);
    ``write`` takes a command vector (layout
    ``controllers.signals.CMD``, absolute deflections in rad); ``step`` advances one dt.
    """

    def __init__(self, aircraft: str, dt_s: float) -> None:
        self.aircraft = aircraft
        self._dt_s = dt_s
        self._fdm: jsbsim.FGFDMExec | None = None
        self._ic_key: tuple | None = None
        self._offset = np.zeros(len(sig.STATE))
        self._sticky: dict[str, float] = {}  # property → its value before the harness wrote it
        self._wind_nodes: tuple | None = None

    @property
    def dt_s(self) -> float:
        """The time step [s], fixed at construction: every FGFDMExec of this agent is loaded
        with it (the FCS takes its step at load), so another step needs another ``Aircraft``."""
        return self._dt_s

    def reset(self, ic_key: tuple, ic: dict[str, float], x0_m: float, y0_m: float,
              trim_commands: np.ndarray, seed: int,
              after_ic: Callable[[Aircraft], None] | None = None,
              aero_scale: Mapping[str, float] | None = None) -> None:
        """Start a run: IC ``ic`` (kwargs of :func:`write_ic`), surfaces at ``trim_commands``.

        ``ic_key`` identifies the IC; the same key reuses the FGFDMExec, another builds a new one.
        ``seed`` is written to ``simulation/randomseed`` before JSBSim's reset (which does not
        re-seed). ``after_ic(self)`` runs after ``run_ic`` (the turbulence settings: JSBSim's
        Tustin turbulence, on during ``run_ic``'s zero time step, turns NaN).
        ``aero_scale`` (coefficient name → factor): ``aero/coef/<name>`` = its value as loaded
        × factor, written sticky before ``run_ic`` so the whole run, its first step included,
        flies the scaled airframe; restored at the next reset. Empty: nothing is written.
        """
        if self._fdm is not None and ic_key == self._ic_key:
            self._restore()
        else:
            self._fdm = new_fdm(self.aircraft, self._dt_s)
            write_ic(self._fdm, **ic)
            self._ic_key = ic_key
            self._sticky = {}
            pm = self._fdm.get_property_manager()
            self._state_nodes = [pm.get_node(name, False) for name, _ in _READ_STATE]
            self._extra_nodes = [pm.get_node(name, False) for name, _ in _READ_EXTRA]
            self._write_nodes = [pm.get_node(name, True) for name, _ in _WRITE]
            self._contact_node = pm.get_node("fcs/contact-any", False)
            self._trim_node = pm.get_node("fcs/elevator-trim-rad", False)
            self._wind_nodes = None
            self.run = self._fdm.run
        fdm = self._fdm
        fdm["simulation/randomseed"] = seed
        fdm.reset_to_initial_conditions(2)  # 2: skip RunIC, we run it below with trim status on
        self.write(trim_commands)
        fdm["fcs/elevator-trim-rad"] = float(trim_commands[sig.ELEVATOR])
        fdm["fcs/tvc-trim-rad"] = float(trim_commands[sig.TVC])
        fdm["propulsion/engine[0]/set-running"] = 1
        for name, factor in (aero_scale or {}).items():
            prop = AERO_COEF + name
            self.write_sticky(prop, fdm[prop] * factor)  # fdm[prop]: as loaded (restored)
        fdm.set_trim_status(True)
        fdm.run_ic()
        fdm.set_trim_status(False)
        if after_ic is not None:
            after_ic(self)
        self._offset[sig.X_] = x0_m
        self._offset[sig.Y_] = y0_m

    def write_sticky(self, name: str, value: float) -> None:
        """Write property ``name`` for this run only: its value before the first such write is
        restored at the next :meth:`reset` (see the module note)."""
        fdm = self.fdm
        if name not in self._sticky:
            self._sticky[name] = fdm[name]
        fdm[name] = value

    def _restore(self) -> None:
        fdm = self._fdm
        for name, value in reversed(list(self._sticky.items())):
            fdm[name] = value
        self._sticky = {}

    def invalidate(self) -> None:
        """This FGFDMExec holds state that cannot be restored: build a fresh one at the next
        :meth:`reset`."""
        self._ic_key = None

    def command_node(self, col: int) -> jsbsim.FGPropertyNode:
        """The FCS input node of command column ``col`` (layout ``controllers.signals.CMD``);
        its unit is the FCS's (normalised surface command, or the throttle setting)."""
        return self._write_nodes[col]

    def wind_nodes(self) -> tuple[jsbsim.FGPropertyNode, jsbsim.FGPropertyNode]:
        """The nodes of ``atmosphere/wind-north-fps`` and ``atmosphere/wind-east-fps``."""
        if self._wind_nodes is None:
            pm = self.fdm.get_property_manager()
            self._wind_nodes = (pm.get_node("atmosphere/wind-north-fps", False),
                                pm.get_node("atmosphere/wind-east-fps", False))
        return self._wind_nodes

    def state_value(self, k: int) -> float:
        """One entry of the control state (index ``k`` of ``controllers.signals.STATE``) in SI
        units, offsets included: what :meth:`read_state` would give, for one value."""
        return (_GET(self._state_nodes[k]) * _SCALE_STATE[k] + self._offset[k])

    def read_state(self) -> np.ndarray:
        """The control state (layout ``controllers.signals.STATE``) in SI units (one agent's
        :meth:`BatchIO.read_state`, for scripts and diagnostics)."""
        X = np.zeros((1, len(sig.STATE)))
        BatchIO([self], [0]).read_state(X)
        return X[0]

    def read_extra(self) -> np.ndarray:
        """The telemetry extras (layout :data:`EXTRA`) in SI units (one agent's
        :meth:`BatchIO.read_extra`)."""
        XE = np.zeros((1, len(EXTRA)))
        BatchIO([self], [0]).read_extra(XE)
        return XE[0]

    def write(self, commands: np.ndarray) -> None:
        """Write a command vector (layout ``controllers.signals.CMD``) to the FCS inputs."""
        for node, (_, k), value in zip(self._write_nodes, _WRITE, commands.tolist(), strict=True):
            _SET(node, value * k)

    def step(self) -> None:
        """Advance the FDM by one dt."""
        self._fdm.run()

    @property
    def offset(self) -> np.ndarray:
        """What ``read_state`` adds to the raw state (the agent's start x and lane y)."""
        return self._offset

    @property
    def fdm(self) -> jsbsim.FGFDMExec:
        """The underlying FGFDMExec (for tests and diagnostics)."""
        if self._fdm is None:
            raise RuntimeError("Aircraft.reset() has not been called")
        return self._fdm


@kernel
def _unpack(raw: np.ndarray, out: np.ndarray, rows: np.ndarray, scale: np.ndarray,
            offset: np.ndarray) -> None:
    m = scale.shape[0]
    for j in range(rows.shape[0]):
        for k in range(m):
            out[rows[j], k] = raw[j * m + k] * scale[k] + offset[j, k]


@kernel
def _pack(U: np.ndarray, R: np.ndarray, rows: np.ndarray, scale: np.ndarray, trim_col: int,
          out: np.ndarray) -> None:
    """Commands (scaled to the FCS inputs) and, after them, the reference's elevator trim."""
    m = scale.shape[0]
    nr = rows.shape[0]
    for j in range(nr):
        for k in range(m):
            out[j * m + k] = U[rows[j], k] * scale[k]
        out[nr * m + j] = R[rows[j], trim_col]


class BatchIO:
    """Batched property I/O over several agents: one flat node list per kind, one call each.

    Reading 13 properties of 3 agents through per-agent calls and arrays costs about half a
    JSBSim step of the three; one ``map`` over a flat node list plus one compiled unpack costs a
    fifth. Rebuild it when the set of active agents changes.
    """

    def __init__(self, aircraft: list[Aircraft], rows: list[int]) -> None:
        self.rows = np.asarray(rows, dtype=np.intp)
        sel = [aircraft[i] for i in rows]
        self._state = [n for a in sel for n in a._state_nodes]
        self._extra = [n for a in sel for n in a._extra_nodes]
        # command inputs of every agent, then every agent's elevator-trim property
        self._write = ([n for a in sel for n in a._write_nodes] + [a._trim_node for a in sel])
        self._contact = [a._contact_node for a in sel]
        self.contacts = self._contact  # each agent's contact flag node (> 0: touches)
        self._offset = np.array([a.offset for a in sel]).reshape(len(sel), len(sig.STATE))
        self._no_offset = np.zeros((len(sel), len(EXTRA)))
        self._wscale = np.array([k for _, k in _WRITE])
        self._wbuf = np.zeros(len(self._write))
        self.steppers = [a.run for a in sel]

    def read_state(self, X: np.ndarray) -> None:
        """Fill the rows of ``X`` (n_agents × len(STATE)) of the agents of this batch."""
        raw = np.fromiter(map(_GET, self._state), float, len(self._state))
        _unpack(raw, X, self.rows, _SCALE_STATE, self._offset)

    def read_extra(self, XE: np.ndarray) -> None:
        """Fill the rows of ``XE`` (n_agents × len(EXTRA)) of the agents of this batch."""
        raw = np.fromiter(map(_GET, self._extra), float, len(self._extra))
        _unpack(raw, XE, self.rows, _SCALE_EXTRA, self._no_offset)

    def write(self, U: np.ndarray, R: np.ndarray) -> None:
        """Write the command rows (layout ``controllers.signals.CMD``) of this batch, and the
        reference's elevator trim (``signals.ELEV_TRIM``) to the FCS, where the control effort
        J1 is integrated from it."""
        _pack(U, R, self.rows, self._wscale, sig.ELEV_TRIM, self._wbuf)
        deque(map(_SET, self._write, self._wbuf.tolist()), maxlen=0)

    def any_contact(self) -> bool:
        """True when any agent of the batch touches the ground."""
        return any(map(_GET, self._contact))

    def contact_rows(self) -> list[int]:
        """Rows (agent indices) of the batch whose agent touches the ground."""
        return [int(r) for r, n in zip(self.rows, self._contact, strict=True)
                if n.get_double_value() > 0.0]

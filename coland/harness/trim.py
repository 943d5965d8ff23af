"""Trim points from JSBSim's own trimmer (``simulation/do_simple_trim``).

A trim point is computed on a throw-away FGFDMExec (trimming rewrites the IC; see :mod:`.fdm`)
and cached per process, so every run that needs the same point gets bit-identical numbers.

JSBSim's trimmer reports a failure on its console ("Sorry, wdot doesn't appear to be
trimmable"), whatever ``debug_lvl`` says. The trim runs with JSBSim's log routed to a collector
(``jsbsim.set_logger``, per thread), so nothing reaches the terminal; the collected text becomes
part of :class:`TrimError`, and :func:`explain_trim_error` turns that into one line naming the
scenario field that cannot be trimmed.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Iterator, Sequence
from typing import Any, NamedTuple

import jsbsim

from coland.harness.fdm import DEG, FT, LBF, new_fdm, write_ic


class TrimError(RuntimeError):
    """JSBSim's trimmer found no steady state for the requested condition.

    The condition is kept as attributes (``aircraft``, ``altitude_m``, ``speed_mps``,
    ``gamma_deg``, ``ground_elevation_m``) and ``reason`` holds what JSBSim said.
    """

    def __init__(self, message: str, *, aircraft: str = "", altitude_m: float = math.nan,
                 speed_mps: float = math.nan, gamma_deg: float = math.nan,
                 ground_elevation_m: float = 0.0, reason: str = "") -> None:
        super().__init__(message)
        self.aircraft = aircraft
        self.altitude_m = altitude_m
        self.speed_mps = speed_mps
        self.gamma_deg = gamma_deg
        self.ground_elevation_m = ground_elevation_m
        self.reason = reason


class _LogCollector(jsbsim.FGLogger):
    """A JSBSim logger that keeps the messages instead of printing them."""

    def __init__(self) -> None:
        super().__init__()
        self.parts: list[str] = []

    def message(self, message: str) -> None:
        self.parts.append(message)

    @property
    def text(self) -> str:
        """The collected messages on one line, JSBSim's indentation and line breaks removed."""
        return "; ".join(ln.strip() for ln in "".join(self.parts).splitlines() if ln.strip())


@contextlib.contextmanager
def _jsbsim_quiet() -> Iterator[_LogCollector]:
    """Route JSBSim's log of this thread to a collector for the duration of the block."""
    previous = jsbsim.get_logger()
    collector = _LogCollector()
    jsbsim.set_logger(collector)
    try:
        yield collector
    finally:
        jsbsim.set_logger(previous)


class TrimPoint(NamedTuple):
    """A steady wings-level flight condition and the controls that hold it (TVC at 0)."""

    altitude_m: float
    speed_mps: float
    gamma_deg: float
    alpha_deg: float
    theta_deg: float
    elevator_deg: float
    throttle: float
    thrust_n: float
    tvc_deg: float = 0.0

    @property
    def elevator_rad(self) -> float:
        """Trim elevator [rad] (positive trailing edge down, nose down)."""
        return self.elevator_deg * DEG


@functools.lru_cache(maxsize=256)
def trim_point(aircraft: str, altitude_m: float, speed_mps: float, gamma_deg: float,
               ground_elevation_m: float = 0.0, speedbrake: float = 0.0) -> TrimPoint:
    """Trim ``aircraft`` at height ``altitude_m`` above the ground, airspeed and flight-path angle.

    ``speedbrake`` (0..1): the speed brake's deployment held during the trim (its drag then
    sits in the trimmed throttle, α and elevator). 0 writes nothing: the trim of an aircraft
    without a brake command, bit for bit.

    Raises:
        TrimError: when JSBSim's trimmer does not converge.
    """
    fdm = new_fdm(aircraft, 1.0 / 120.0)
    alpha0 = 8.0
    with _jsbsim_quiet() as log:
        write_ic(fdm, altitude_m=altitude_m, ground_elevation_m=ground_elevation_m,
                 speed_mps=speed_mps, alpha_deg=alpha0, theta_deg=alpha0 + gamma_deg)
        if speedbrake != 0.0:
            fdm["fcs/speedbrake-cmd-norm"] = speedbrake
        fdm.run_ic()
        fdm["propulsion/engine[0]/set-running"] = 1
        fdm["fcs/throttle-cmd-norm[0]"] = 0.2
        fdm["ic/gamma-deg"] = gamma_deg
        try:
            fdm["simulation/do_simple_trim"] = 0  # 0: longitudinal trim
            failure = ""
        except jsbsim.TrimFailureError as exc:
            failure = str(exc).strip() or "trim failed"
    if failure:
        reason = f"{failure}: {log.text}" if log.text else failure
        raise TrimError(f"no trim for {aircraft} at h={altitude_m:g} m, V={speed_mps:g} m/s, "
                        f"gamma={gamma_deg:g} deg ({reason})", aircraft=aircraft,
                        altitude_m=altitude_m, speed_mps=speed_mps, gamma_deg=gamma_deg,
                        ground_elevation_m=ground_elevation_m, reason=reason)
    return TrimPoint(
        altitude_m=altitude_m, speed_mps=speed_mps, gamma_deg=gamma_deg,
        alpha_deg=fdm["aero/alpha-deg"], theta_deg=fdm["attitude/theta-deg"],
        elevator_deg=math.degrees(fdm["fcs/elevator-pos-rad"]),
        throttle=fdm["fcs/throttle-pos-norm[0]"],
        thrust_n=fdm["propulsion/engine[0]/thrust-lbs"] * LBF,
    )


# What the search for the failing field puts in place of one value at a time: the paper's IC.
_PAPER_IC = {"altitude_m": 460.0, "speed_mps": 46.0, "gamma_deg": -3.0,
             "ground_elevation_m": 0.0}
_UNITS = {"altitude_m": "m", "speed_mps": "m/s", "gamma_deg": "deg", "ground_elevation_m": "m"}


def explain_trim_error(exc: TrimError, agents: Sequence[Any]) -> str:
    """One line for a failed trim of a scenario's agent, naming the field: ``agents[i].<field>:
    ...`` (the caller puts the file in front).

    ``agents`` are the scenario's agent ICs (``altitude_m``, ``speed_mps``, ``gamma_deg`` =
    ``theta_deg`` − ``alpha_deg``). The agent is the first whose speed and flight-path angle are
    the failed trim's and whose height is the trim's (its initial trim) or above it (its trim
    schedule, trimmed every ~25 m down to 2 m). The field named is the one whose value alone
    makes the trim fail: the trim is tried again with each field in turn at the paper's IC
    (460 m, 46 m/s, −3°, ground at 0 m); when no single field explains it, all are named.
    Without a matching agent the message is the error's own.
    """
    h, v, g, ground = exc.altitude_m, exc.speed_mps, exc.gamma_deg, exc.ground_elevation_m
    match = [(i, a) for i, a in enumerate(agents)
             if a.speed_mps == v and a.gamma_deg == g and a.altitude_m >= h]
    if not match:
        return str(exc)
    i, agent = next(((i, a) for i, a in match if a.altitude_m == h), match[0])
    at_ic = agent.altitude_m == h
    values = {"altitude_m": h, "speed_mps": v, "gamma_deg": g, "ground_elevation_m": ground}
    candidates = [k for k in values if abs(values[k] - _PAPER_IC[k]) > 1e-9
                  and (at_ic or k != "altitude_m")]
    culprits = [k for k in candidates if _trims(exc.aircraft, {**values, k: _PAPER_IC[k]})]
    names = culprits[:1] or candidates or ["altitude_m", "speed_mps", "gamma_deg"]
    path = ", ".join(_field(k, i, first=(j == 0)) for j, k in enumerate(names))
    height = (f"altitude_m {h:g} m" if at_ic else
              f"h {h:g} m (a height of its trim schedule, from 2 m up to altitude_m "
              f"{agent.altitude_m:g} m)")
    shown = ", ".join([height, f"speed_mps {v:g} m/s", f"theta_deg - alpha_deg {g:g} deg",
                       *([f"ground_elevation_m {ground:g} m"] if ground else [])])
    if culprits:
        k = culprits[0]
        fix = f"with {_label(k)} {_PAPER_IC[k]:g} {_UNITS[k]} it trims"
    else:
        fix = ("no single one of them set to the paper's 460 m, 46 m/s, -3 deg or ground at "
               "0 m makes it trim")
    return f"{path}: JSBSim finds no trim (steady glide) at {shown} ({fix}): {exc.reason}"


def _trims(aircraft: str, values: dict[str, float]) -> bool:
    try:
        trim_point(aircraft, values["altitude_m"], values["speed_mps"], values["gamma_deg"],
                   values["ground_elevation_m"])
    except TrimError:
        return False
    return True


def _label(key: str) -> str:
    return "theta_deg - alpha_deg" if key == "gamma_deg" else key


def _field(key: str, i: int, first: bool) -> str:
    """The field's path: top-level for the ground, the agent's (``agents[i].``) otherwise."""
    if key == "ground_elevation_m":
        return key
    name = "theta_deg" if key == "gamma_deg" else key
    return f"agents[{i}].{name}" if first else name


def trim_table(aircraft: str, altitudes_m: list[float], speed_mps: float = 46.0,
               gamma_deg: float = -3.0) -> list[TrimPoint]:
    """Trim points at several heights (the paper's IC: 46 m/s on a −3° glide)."""
    return [trim_point(aircraft, float(h), speed_mps, gamma_deg) for h in altitudes_m]


__all__ = ["FT", "TrimError", "TrimPoint", "explain_trim_error", "trim_point", "trim_table"]

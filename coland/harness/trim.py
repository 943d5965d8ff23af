"""Trim points from JSBSim's own trimmer (``simulation/do_simple_trim``).

A trim point is computed on a throw-away FGFDMExec (trimming rewrites the IC; see :mod:`.fdm`)
and cached per process, so every run that needs the same point gets bit-identical numbers.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jsbsim

from coland.harness.fdm import DEG, FT, LBF, new_fdm, write_ic


class TrimError(RuntimeError):
    """JSBSim's trimmer found no steady state for the requested condition."""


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
               ground_elevation_m: float = 0.0) -> TrimPoint:
    """Trim ``aircraft`` at height ``altitude_m`` above the ground, airspeed and flight-path angle.

    Raises:
        TrimError: when JSBSim's trimmer does not converge.
    """
    fdm = new_fdm(aircraft, 1.0 / 120.0)
    alpha0 = 8.0
    write_ic(fdm, altitude_m=altitude_m, ground_elevation_m=ground_elevation_m,
             speed_mps=speed_mps, alpha_deg=alpha0, theta_deg=alpha0 + gamma_deg)
    fdm.run_ic()
    fdm["propulsion/engine[0]/set-running"] = 1
    fdm["fcs/throttle-cmd-norm[0]"] = 0.2
    fdm["ic/gamma-deg"] = gamma_deg
    try:
        fdm["simulation/do_simple_trim"] = 0  # 0: longitudinal trim
    except jsbsim.TrimFailureError as exc:
        raise TrimError(f"no trim for {aircraft} at h={altitude_m} m, V={speed_mps} m/s, "
                        f"gamma={gamma_deg} deg: {exc}") from None
    return TrimPoint(
        altitude_m=altitude_m, speed_mps=speed_mps, gamma_deg=gamma_deg,
        alpha_deg=fdm["aero/alpha-deg"], theta_deg=fdm["attitude/theta-deg"],
        elevator_deg=math.degrees(fdm["fcs/elevator-pos-rad"]),
        throttle=fdm["fcs/throttle-pos-norm[0]"],
        thrust_n=fdm["propulsion/engine[0]/thrust-lbs"] * LBF,
    )


def trim_table(aircraft: str, altitudes_m: list[float], speed_mps: float = 46.0,
               gamma_deg: float = -3.0) -> list[TrimPoint]:
    """Trim points at several heights (the paper's IC: 46 m/s on a −3° glide)."""
    return [trim_point(aircraft, float(h), speed_mps, gamma_deg) for h in altitudes_m]


__all__ = ["FT", "TrimError", "TrimPoint", "trim_point", "trim_table"]

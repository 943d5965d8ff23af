"""Bring your own controller: a gain-scheduled PD on the flight-path angle, flown by coland.

coland flies any object with ``reset(trim)`` and ``step(X, R, U, dt_s)`` as the longitudinal
controller (the protocol ``coland.controllers.base.Controller``); the autothrottle and the
lateral hold fly after it. This file is such a controller, written with numpy and the signal
layouts of ``coland.controllers.signals`` only, and it shows both ways to fly it:

1. from Python: ``simulate("scenario1", controller=GammaPD(...))``;
2. from a scenario file: ``[controller] longitudinal = "own_controller:GammaPD"`` and the gains
   in ``[controller.custom]`` (keyword arguments of the constructor); the module is imported
   from ``sys.path``, so this folder must be on it (``PYTHONPATH=examples coland run FILE``).

It flies the shipped scenario1 (three aircraft, consensus, flare) both ways, checks that the two
flights are identical, and prints each agent's touchdown next to the shipped fuzzy allocator's.

    python examples/own_controller.py
"""

from __future__ import annotations

import math
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

from coland.controllers import signals as sig

# ---------------------------------------------------------------------------------------------
# The controller
# ---------------------------------------------------------------------------------------------


class GammaPD:
    """Flight-path tracking on the elevator: a PD on γ with pitch damping, gains scheduled with
    dynamic pressure. TVC is held at trim (this controller does not use thrust vectoring).

    Outer loop (altitude → flight path), as the shipped controllers do::

        γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_limit)

    Inner loop, with e = γ_cmd − γ and s = q̄_ref / q̄ (the elevator's moment grows with the
    dynamic pressure q̄ = ½ ρ V², so its gains shrink as 1/q̄)::

        δe = δe_trim(h) − s (k_p e + k_d ė) + s k_q q

    δe > 0 is nose down, so a positive γ error (too low) needs a negative δe. ``δe_trim(h)``
    is the equilibrium at the current height, carried by the reference (``R[:, ELEV_TRIM]``):
    the PD only has to supply the deviations, so it needs no integrator (the standing γ error
    where the schedule and the actual equilibrium differ is a few hundredths of a degree).
    ė is the backward difference of e over one controller step. ρ is the ISA density at the
    height above the runway (the controller does not know the runway elevation; over a 560 m
    approach density changes by < 6 %, the airspeed term matters when the autothrottle lags).

    Args (all also accepted from ``[controller.custom]``):
        k_h_degpm: altitude error → γ command [deg/m].
        gamma_limit_deg: bound of the altitude correction of γ_cmd [deg].
        kp: proportional gain on the γ error [rad of elevator per rad].
        kd_s: derivative gain on the γ error [s].
        k_q_s: pitch-rate damping [s].
        v_sched_mps, h_sched_m: the design point where s = 1 (scenario1's glide: 46 m/s, 500 m).
        scale_limits: bounds of the schedule factor s.
    """

    #: extra telemetry columns (logged by the harness, values from :meth:`telemetry`)
    TELEMETRY = ("gpd_gamma_cmd_deg", "gpd_gain_scale")

    def __init__(self, k_h_degpm: float = 0.15, gamma_limit_deg: float = 4.0, kp: float = 2.0,
                 kd_s: float = 0.1, k_q_s: float = 0.5, v_sched_mps: float = 46.0,
                 h_sched_m: float = 500.0, scale_limits: tuple[float, float] = (0.5, 2.0)) -> None:
        for name, value in (("kp", kp), ("kd_s", kd_s), ("k_q_s", k_q_s),
                            ("k_h_degpm", k_h_degpm)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0 (got {value!r})")
        if not 0.0 < scale_limits[0] <= 1.0 <= scale_limits[1]:
            raise ValueError(f"scale_limits must bracket 1 (got {scale_limits!r})")
        self.k_h = math.radians(k_h_degpm)
        self.gamma_limit = math.radians(gamma_limit_deg)
        self.kp, self.kd, self.k_q = kp, kd_s, k_q_s
        self.q_sched = _dynamic_pressure(v_sched_mps, h_sched_m)
        self.scale_limits = (float(scale_limits[0]), float(scale_limits[1]))

    def reset(self, trim: np.ndarray) -> None:
        """Start a run: keep each agent's trim TVC, forget the last γ error."""
        n = len(trim)
        self.trim_tvc = trim[:, sig.TVC].copy()
        self.e_prev: np.ndarray | None = None
        self.gamma_cmd = np.zeros(n)
        self.scale = np.ones(n)

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the elevator and TVC columns of ``U`` (absolute deflections, rad)."""
        h, v = X[:, sig.H], X[:, sig.V]
        correction = np.clip(self.k_h * (R[:, sig.H_REF] - h), -self.gamma_limit,
                             self.gamma_limit)
        self.gamma_cmd = R[:, sig.GAMMA_REF] + correction
        e = self.gamma_cmd - X[:, sig.GAMMA]
        e_dot = np.zeros_like(e) if self.e_prev is None else (e - self.e_prev) / dt_s
        self.e_prev = e
        self.scale = np.clip(self.q_sched / _dynamic_pressure(v, h), *self.scale_limits)
        s = self.scale
        U[:, sig.ELEVATOR] = (R[:, sig.ELEV_TRIM] - s * (self.kp * e + self.kd * e_dot)
                              + s * self.k_q * X[:, sig.Q])
        U[:, sig.TVC] = self.trim_tvc  # the harness clips both at the actuator limits

    def telemetry(self) -> np.ndarray:
        """The last γ command [deg] and gain-schedule factor, one row per agent."""
        return np.column_stack([np.degrees(self.gamma_cmd), self.scale])


def _dynamic_pressure(v_mps: np.ndarray | float, h_m: np.ndarray | float) -> np.ndarray:
    """q̄ = ½ ρ V² [Pa] with the ISA troposphere density at height h."""
    rho = 1.225 * (1.0 - 2.25577e-5 * np.asarray(h_m)) ** 4.2559
    return 0.5 * rho * np.asarray(v_mps) ** 2


# ---------------------------------------------------------------------------------------------
# Flying it
# ---------------------------------------------------------------------------------------------

GAINS = {"kp": 2.0, "kd_s": 0.1, "k_q_s": 0.5}  # the gains flown below (both ways)
TARGET = "own_controller:GammaPD"  # module (found on sys.path) : class


def scenario_text() -> str:
    """scenario1 (the shipped file) flown by this controller, with ``GAINS`` as its arguments.

    Only the ``[controller]`` table changes: ``longitudinal`` names the class, and the
    ``[controller.custom]`` table holds the constructor's keyword arguments (TOML numbers,
    strings, arrays).
    """
    from coland.harness.scenario import read_source

    text, _ = read_source("scenario1")
    shipped = 'longitudinal = "fuzzy"'
    assert text.count(shipped) == 1, "scenario1 names its longitudinal controller once"
    custom = "".join(f"{k} = {v!r}\n" for k, v in GAINS.items())
    # the fuzzy allocator's own table would have no effect with another controller: drop it
    text = re.sub(r"(?m)^\[controller\.fuzzy\]\n(?:[^\n\[]+\n)*", "", text)
    return text.replace(shipped, f'longitudinal = "{TARGET}"') + f"\n[controller.custom]\n{custom}"


def main() -> int:
    from coland.api import simulate

    # 1. from Python: pass an instance
    from_python = simulate("scenario1", controller=GammaPD(**GAINS))

    # 2. from a scenario file: the harness imports own_controller from sys.path
    here = str(Path(__file__).resolve().parent)
    if here not in sys.path:
        sys.path.insert(0, here)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario1_gamma_pd.toml"
        path.write_text(scenario_text(), encoding="utf-8")
        from_file = simulate(path)
    print(f'scenario file: scenario1 with longitudinal = "{TARGET}" and [controller.custom] '
          + ", ".join(f"{k} = {v}" for k, v in GAINS.items()))
    print(f"  (the CLI flies it the same way: PYTHONPATH={here} coland run FILE --out DIR)")
    same = from_python.telemetry.equals(from_file.telemetry)
    print(f"Python instance and scenario file fly the same flight: {same}")

    # the shipped controller of scenario1, the fuzzy elevator/TVC allocator, for comparison
    fuzzy = simulate("scenario1")
    flights = {"GammaPD": from_file, "fuzzy": fuzzy}

    print(f"\n{'agent':<6}{'controller':<11}{'termination':>12}{'t_td [s]':>10}"
          f"{'sink [m/s]':>11}{'J1 [deg2 s]':>12}{'J2 [deg2 s]':>12}")
    for aid in from_file.metrics["agents"]:
        for label, flight in flights.items():
            m = flight.metrics["agents"][aid]
            print(f"{aid:<6}{label:<11}{m['termination']:>12}{_f(m['touchdown_time_s'], 10)}"
                  f"{_f(m['touchdown_sink_rate_mps'], 11)}{_f(m['J1'], 12)}{_f(m['J2'], 12)}")
    for label, flight in flights.items():
        f = flight.metrics["fleet"]
        print(f"fleet {label:<8} landed_all {f['landed_all']}, touchdown spread "
              f"{_f(f['touchdown_spread_s'])} s, J1 total {_f(f['J1_total'])}, "
              f"J2 total {_f(f['J2_total'])}")
    return 0 if same and from_file.metrics["fleet"]["landed_all"] else 1


def _f(value: float | None, width: int = 0) -> str:
    return f"{'-':>{width}}" if value is None else f"{value:>{width}.2f}"


if __name__ == "__main__":
    sys.exit(main())

"""The energy manager (``coland.controllers.energy``): the managed law on arrays (deploys near
idle, retracts near full throttle, back to the nominal deployment in between, smooth: lag and
rate limit, held in the flare), the fixed mode, bad input as one line naming the field, where it
sits in the stack, and that its column exists only when it flies.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from coland.controllers import signals as sig
from coland.controllers.autothrottle import Autothrottle
from coland.controllers.energy import EnergyConfig, EnergyManager
from coland.controllers.lateral import LateralHold
from coland.harness.scenario import ScenarioError, load_scenario
from coland.harness.scenario.load import scenario_from_dict
from coland.harness.stack import build_stack

DT = 1.0 / 40.0
SCENARIO1 = Path(__file__).resolve().parents[2] / "coland" / "scenarios" / "scenario1.v1.toml"
MANAGED = EnergyConfig(mode="managed", deploy_norm=0.6)


def _manager(cfg: EnergyConfig, b0: np.ndarray) -> EnergyManager:
    m = EnergyManager.from_config(cfg)
    trim = np.zeros((len(b0), len(sig.CMD)))
    trim[:, sig.SPEEDBRAKE] = b0
    m.reset(trim)
    return m


def _run(m: EnergyManager, throttle: np.ndarray, seconds: float, h_m: float = 300.0
         ) -> list[np.ndarray]:
    n = len(throttle)
    X = np.zeros((n, len(sig.STATE)))
    X[:, sig.H] = h_m
    R = np.zeros((n, len(sig.REF)))
    out = []
    for _ in range(round(seconds / DT)):
        U = np.zeros((n, len(sig.CMD)))
        U[:, sig.THROTTLE] = throttle
        m.step(X, R, U, DT)
        out.append(U[:, sig.SPEEDBRAKE].copy())
    return out


def test_managed_deploys_at_idle_retracts_near_full_throttle_and_returns_in_between():
    c = MANAGED
    thr = np.array([0.0, 0.05, 0.4, 0.85, 1.0])
    m = _manager(c, np.full(5, c.deploy_norm))
    b = _run(m, thr, 30.0)[-1]  # 15 time constants: at the target
    hi = (0.85 - c.retract_throttle) / (1.0 - c.retract_throttle)
    lo = (c.deploy_throttle - 0.05) / c.deploy_throttle
    expected = [c.max_norm,                                        # idle: all out
                c.deploy_norm + (c.max_norm - c.deploy_norm) * lo,  # near idle: part way
                c.deploy_norm,                                     # the band: nominal
                c.deploy_norm - (c.deploy_norm - c.min_norm) * hi,  # near full: part way in
                c.min_norm]                                        # full throttle: all in
    assert b == pytest.approx(expected, abs=1e-6)
    # back in the band the brake returns to nominal by itself (no hold, no windup)
    back = _run(m, np.full(5, 0.4), 30.0)[-1]
    assert back == pytest.approx(np.full(5, c.deploy_norm), abs=1e-6)


def test_managed_is_smooth_lag_and_rate_limit():
    c = MANAGED
    m = _manager(c, np.array([c.deploy_norm]))
    b = np.array([x[0] for x in _run(m, np.array([1.0]), 10.0)])
    steps = np.abs(np.diff(np.concatenate([[c.deploy_norm], b])))
    assert steps.max() <= c.rate_ps * DT + 1e-12  # never faster than the rate limit
    # the first step is the lag's, not a jump: (target − b)·dt/τ
    assert steps[0] == pytest.approx(min(c.deploy_norm * DT / c.time_constant_s,
                                         c.rate_ps * DT), rel=1e-9)
    # monotone approach to the target, reached within a few time constants
    assert np.all(np.diff(b) <= 0.0) and b[-1] == pytest.approx(c.min_norm, abs=0.02)


def test_managed_holds_in_the_flare():
    c = MANAGED
    m = _manager(c, np.array([c.deploy_norm]))
    b = _run(m, np.array([1.0]), 5.0, h_m=c.flare_height_m - 1.0)
    assert all(x[0] == c.deploy_norm for x in b)


def test_managed_retracts_in_the_flare_when_asked():
    c = dataclasses.replace(MANAGED, flare="retract")
    m = _manager(c, np.array([c.deploy_norm]))
    b = np.array([x[0] for x in _run(m, np.array([0.4]), 5.0, h_m=c.flare_height_m - 1.0)])
    steps = np.diff(np.concatenate([[c.deploy_norm], b]))
    n = round(c.deploy_norm / (c.rate_ps * DT))  # 96 ticks: 0.6 at 0.25/s is 2.4 s
    # at the rate limit, no lag, until it is in (the last tick may carry rounding)
    assert steps[:n - 1] == pytest.approx(np.full(n - 1, -c.rate_ps * DT), rel=1e-9)
    assert b[n] == c.min_norm and b[-1] == c.min_norm
    # the throttle plays no part there: at full throttle it retracts the same way
    m2 = _manager(c, np.array([c.deploy_norm]))
    b2 = np.array([x[0] for x in _run(m2, np.array([1.0]), 5.0, h_m=c.flare_height_m - 1.0)])
    assert np.array_equal(b, b2)


def test_fixed_holds_its_deployment_whatever_the_throttle():
    c = EnergyConfig(mode="fixed", deploy_norm=0.7)
    m = _manager(c, np.array([0.7, 0.7]))
    b = _run(m, np.array([0.0, 1.0]), 3.0)
    assert all(np.array_equal(x, [0.7, 0.7]) for x in b)
    assert m.telemetry().shape == (2, 1) and m.TELEMETRY == ("speedbrake_cmd",)


def test_initial_deployment():
    # the default (issue 13) is the managed brake, starting fully out
    assert EnergyConfig().mode == "managed" and EnergyConfig().initial_norm == 1.0
    assert EnergyConfig(mode="off").initial_norm == 0.0
    assert EnergyConfig(mode="fixed", deploy_norm=0.4).initial_norm == 0.4
    assert MANAGED.initial_norm == 0.6
    with pytest.raises(ValueError):
        EnergyManager.from_config(EnergyConfig(mode="off"))


def _with_energy(**energy) -> dict:
    data = tomllib.loads(SCENARIO1.read_text(encoding="utf-8"))
    data["controller"]["energy"] = energy
    return data


@pytest.mark.parametrize(("energy", "field", "words"), [
    ({"mode": "brake"}, "controller.energy.mode", "must be one of"),
    ({"mode": "managed", "deploy_norm": 1.5}, "controller.energy.deploy_norm", "<= 1"),
    ({"mode": "managed", "rate_ps": math.nan}, "controller.energy.rate_ps", "finite"),
    ({"mode": "managed", "rate_ps": 0.0}, "controller.energy.rate_ps", ""),
    ({"mode": "managed", "min_norm": 0.8, "max_norm": 0.5}, "controller.energy.min_norm",
     "above max_norm"),
    ({"mode": "managed", "deploy_norm": 0.2, "min_norm": 0.5},
     "controller.energy.deploy_norm", "outside"),
    ({"mode": "managed", "deploy_throttle": 0.8, "retract_throttle": 0.7},
     "controller.energy.deploy_throttle", "below retract_throttle"),
    ({"mode": "fixed", "rate_ps": 0.5}, "controller.energy.rate_ps", "mode is 'fixed'"),
    ({"mode": "off", "deploy_norm": 0.5}, "controller.energy.deploy_norm", "mode is 'off'"),
    ({"mode": "fixed", "flare": "retract"}, "controller.energy.flare", "mode is 'fixed'"),
    ({"mode": "managed", "flare": "drop"}, "controller.energy.flare", "must be one of"),
    ({"mode": "managed", "brake": 1}, "controller.energy.brake", "unknown key"),
])
def test_bad_input_is_one_line_naming_the_field(energy, field, words):
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_with_energy(**energy), "bad.toml")
    msg = str(err.value)
    assert "\n" not in msg and "bad.toml" in msg and field in msg and words in msg


def test_stack_places_it_after_the_autothrottle_only_when_on():
    sc = load_scenario("scenario1.v1")  # pins mode = "off" (the v2 default is managed)
    kinds = [type(c) for c in build_stack(sc).controllers]
    assert EnergyManager not in kinds
    on = sc.replace(controller=dataclasses.replace(sc.controller, energy=MANAGED))
    kinds = [type(c) for c in build_stack(on).controllers]
    i = kinds.index(EnergyManager)
    assert kinds[i - 1] is Autothrottle and kinds[i + 1] is LateralHold


def test_column_only_when_on():
    from coland.api import simulate

    sc = load_scenario("scenario1.v1").replace(duration_s=1.0)  # mode = "off" pinned
    assert "speedbrake_cmd" not in simulate(sc).telemetry.columns
    on = sc.replace(controller=dataclasses.replace(sc.controller, energy=MANAGED))
    col = simulate(on).telemetry["speedbrake_cmd"]
    assert col.iloc[0] == MANAGED.deploy_norm and col.between(0.0, 1.0).all()


def _leader_start(brake: float, alpha_deg: float):
    from coland.api import simulate

    sc = load_scenario("scenario1.v1").replace(duration_s=3.0)  # the measured configuration
    a = dataclasses.replace(sc.agents[0], alpha_deg=alpha_deg, theta_deg=alpha_deg - 3.0)
    energy = (EnergyConfig(mode="fixed", deploy_norm=brake) if brake
              else EnergyConfig(mode="off"))
    sc = sc.replace(agents=(a,), coordination=dataclasses.replace(sc.coordination, mode="none"),
                    controller=dataclasses.replace(sc.controller, energy=energy))
    return simulate(sc).telemetry


def test_start_is_trimmed_with_the_brake():
    """Brake out from the start: the IC's throttle is JSBSim's trim with the brake's drag, so
    the airspeed holds as in the stowed start; with the IC's α moved by the trim's own shift
    (−0.22° at 560 m) the pitch rate is the stowed start's (measured: 0.19 against 0.16 °/s;
    at the paper's 8.2°, 0.62 °/s)."""
    from coland.harness.trim import trim_point

    shift = (trim_point("aerosonde_tvc", 560.0, 46.0, -3.0, 0.0, 1.0).alpha_deg
             - trim_point("aerosonde_tvc", 560.0, 46.0, -3.0).alpha_deg)
    stowed = _leader_start(0.0, 8.2)
    out = _leader_start(1.0, 8.2 + shift)
    assert out.throttle.iloc[0] > 0.45 and stowed.throttle.iloc[0] < 0.07
    assert (out.speed_mps - 46.0).abs().max() < 0.02  # stowed: 0.014 m/s
    assert out.q_degps.abs().max() < stowed.q_degps.abs().max() + 0.05
    unshifted = _leader_start(1.0, 8.2)
    assert unshifted.q_degps.abs().max() > 2 * out.q_degps.abs().max()

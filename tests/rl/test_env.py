"""The PettingZoo environment (coland.rl): the API test, determinism, trim flight with zero
actions, termination and removal of agents that end, and the reward's documented terms.

Short flights only: 20 s of scenario1 (three agents from 460–560 m), or the same three agents
started low so that they reach the ground within seconds.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from coland.controllers import signals as sig  # noqa: E402
from coland.harness.scenario import load_scenario  # noqa: E402
from coland.rl import OBSERVATION, RewardWeights, parallel_env  # noqa: E402

IDS = ("A1", "A2", "A3")


@pytest.fixture(scope="module")
def short():
    return load_scenario("scenario1").replace(duration_s=20.0)


@pytest.fixture(scope="module")
def low(short):
    """scenario1's agents started at 15, 12 and 60 m: zero actions land A1 within seconds."""
    agents = tuple(dataclasses.replace(a, altitude_m=h)
                   for a, h in zip(short.agents, (15.0, 12.0, 60.0), strict=True))
    return short.replace(agents=agents)


def _zero(env):
    return {a: np.zeros(2, np.float32) for a in env.agents}


def test_parallel_api(short):
    env = parallel_env(short)
    parallel_api_test(env, num_cycles=1000)  # random actions until every agent has ended


def test_parallel_seed(short):
    """PettingZoo's own determinism check: two envs, the same seed, the same sampled actions."""
    parallel_seed_test(lambda: parallel_env(short, duration_s=5.0), num_cycles=300)


def test_record_logs_the_actions(short):
    env = parallel_env(short, duration_s=1.0, record=True)
    env.reset()
    while env.agents:
        env.step({a: np.array([0.25, -0.5]) for a in env.agents})
    df = env.simulator.telemetry()
    last = df.groupby("agent").tail(1)
    assert last["rl_action_elevator"].tolist() == [0.25] * 3
    assert last["rl_action_tvc"].tolist() == [-0.5] * 3


def test_api_at_trim_until_the_time_limit(short):
    """The API test flies random actions, which end agents early; at trim all three fly to the
    time limit and are truncated together."""
    env = parallel_env(short, duration_s=2.0)
    obs, infos = env.reset(seed=0)
    assert env.agents == list(IDS) == env.possible_agents
    assert set(obs) == set(infos) == set(IDS)
    steps = 0
    while env.agents:
        obs, rew, term, trunc, infos = env.step(_zero(env))
        steps += 1
    assert steps == 2.0 * 40 + 1  # one period per step; the last one reports the truncation
    assert all(trunc.values()) and not any(term.values())
    assert {i["status"] for i in infos.values()} == {"time_limit"}
    assert env.step({}) == ({}, {}, {}, {}, {})


def test_spaces(short):
    env = parallel_env(short, max_deflection_deg=10.0)
    for a in IDS:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.observation_space(a).shape == (len(OBSERVATION),) == (12,)
        assert env.action_space(a).shape == (2,)
        assert env.action_space(a).dtype == np.float32
        assert np.all(env.action_space(a).low == -1) and np.all(env.action_space(a).high == 1)
    obs, _ = env.reset()
    for a in IDS:
        assert obs[a].dtype == np.float32 and env.observation_space(a).contains(obs[a])
    # at the IC: no tracking error; h / 100 m; θ / 10°
    h0 = {a.id: a.altitude_m for a in short.agents}
    for a in IDS:
        assert obs[a][:3] == pytest.approx(0.0, abs=1e-6)
        assert obs[a][OBSERVATION.index("h")] == pytest.approx(h0[a] / 100.0, rel=1e-4)
        assert obs[a][OBSERVATION.index("theta")] == pytest.approx(0.52, abs=1e-3)
    # consensus: h − h_cons is the height below the leader's reference (A1, 560 m)
    assert obs["A2"][11] == pytest.approx(-1.0, abs=1e-4)
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env(short, render_mode="human")


def test_action_scaling(short):
    """A full action is ±max_deflection around the trim elevator at the current height."""
    env = parallel_env(short, max_deflection_deg=5.0)
    env.reset()
    env.step({"A1": np.array([1.0, -1.0]), "A2": np.array([-0.5, 0.5]), "A3": np.array([3, 0])})
    U, R = env.simulator.commands, env.simulator.reference
    d = math.radians(5.0)
    assert U[0, sig.ELEVATOR] == pytest.approx(R[0, sig.ELEV_TRIM] + d)
    assert U[0, sig.TVC] == pytest.approx(-d)
    assert U[1, sig.ELEVATOR] == pytest.approx(R[1, sig.ELEV_TRIM] - 0.5 * d)
    assert U[1, sig.TVC] == pytest.approx(0.5 * d)
    assert U[2, sig.ELEVATOR] == pytest.approx(R[2, sig.ELEV_TRIM] + d)  # clipped to 1
    with pytest.raises(KeyError, match="B7"):
        env.step({"B7": np.zeros(2)})
    with pytest.raises(ValueError, match="not finite"):
        env.step({"A1": np.array([np.nan, 0.0])})
    obs, *_ = env.step({})  # no action: trim
    assert U[0, sig.ELEVATOR] == pytest.approx(R[0, sig.ELEV_TRIM]) and U[0, sig.TVC] == 0.0
    assert obs["A1"][8:10].tolist() == [0.0, 0.0]


def _episode(env, actions):
    obs, _ = env.reset()
    out = [obs]
    for k in range(len(actions)):
        if not env.agents:
            break
        obs, rew, term, trunc, _ = env.step({a: actions[k][i] for i, a in enumerate(IDS)
                                             if a in env.agents})
        out.append((obs, rew, term, trunc))
    return out


def test_deterministic(short):
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.3, 0.3, size=(200, 3, 2)).astype(np.float32)
    first = _episode(parallel_env(short), actions)
    env = parallel_env(short)
    second = _episode(env, actions)
    third = _episode(env, actions)  # and the same env after a reset
    for other in (second, third):
        assert len(first) == len(other)
        for a, b in zip(first, other, strict=True):
            a, b = (a,) if isinstance(a, dict) else a, (b,) if isinstance(b, dict) else b
            for da, db in zip(a, b, strict=True):
                assert da.keys() == db.keys()
                for k in da:
                    np.testing.assert_array_equal(da[k], db[k])


@pytest.fixture(scope="module")
def trimmed(short):
    """scenario1's agents started at the trim α of the configuration they fly: JSBSim's trim
    with the speed brake at its initial deployment (the default managed brake; Table 4's 8.2° is
    the stowed trim, 0.16–0.28° off with the brake out, a start transient of 0.7 °/s)."""
    from coland.harness.trim import trim_point

    brake = short.controller.energy.initial_norm
    agents = []
    for a in short.agents:
        alpha = trim_point(short.aircraft, a.altitude_m, a.speed_mps, a.gamma_deg,
                           short.ground_elevation_m, brake).alpha_deg
        agents.append(dataclasses.replace(a, alpha_deg=alpha, theta_deg=alpha + a.gamma_deg))
    return short.replace(agents=tuple(agents))


def test_zero_actions_fly_the_trim_glide(trimmed):
    """Zero actions hold the trim at the current height: the trimmed −3° glide of the IC
    continues (γ within 0.05° over 5 s, no pitch rate builds up; measured 0.001° and
    0.005 °/s with the managed brake)."""
    assert trimmed.controller.energy.mode != "off", "test setup: the default flies the brake"
    env = parallel_env(trimmed)
    env.reset()
    gamma0 = np.array([math.radians(a.gamma_deg) for a in trimmed.agents])
    for _ in range(5 * 40):
        obs, rew, *_ = env.step(_zero(env))
        X = env.simulator.state
        assert np.abs(X[:, sig.GAMMA] - gamma0).max() < math.radians(0.05)
        assert np.abs(X[:, sig.Q]).max() < math.radians(0.5)
    for a in IDS:
        assert abs(obs[a][OBSERVATION.index("alpha_minus_trim")]) < 0.05  # α ≈ trim α (5° units)
        assert rew[a] <= 0.0


def test_ended_agents_are_removed_and_rewarded(low):
    """A1 (15 m, zero actions) lands; A2 (full nose down) and A3 (full nose up) leave the α
    envelope: they are terminated, get the crash penalty and leave ``agents``; the others fly
    on, and an ended agent stays in its last state."""
    w = RewardWeights(crash_penalty=77.0, landing_bonus=50.0, touchdown_sink=4.0)
    env = parallel_env(low, reward=dataclasses.asdict(w))
    assert env.reward_weights == w
    env.reset()
    acts = {"A1": np.zeros(2), "A2": np.array([1.0, 1.0]), "A3": np.array([-1.0, -1.0])}
    ended = {}
    last_state = {}
    while env.agents:
        before = list(env.agents)
        obs, rew, term, trunc, infos = env.step({a: acts[a] for a in env.agents})
        assert set(obs) == set(rew) == set(term) == set(trunc) == set(infos) == set(before)
        for a in before:
            if term[a] or trunc[a]:
                assert a not in env.agents
                ended[a] = (infos[a], rew[a])
                last_state[a] = env.simulator.state[IDS.index(a)].copy()
            else:
                assert a in env.agents
        for a in ended:  # ended agents stay in their last state
            np.testing.assert_array_equal(env.simulator.state[IDS.index(a)], last_state[a])
    st = {a: i["status"] for a, (i, _) in ended.items()}
    assert st == {"A1": "landed", "A2": "diverged_alpha", "A3": "diverged_alpha"}
    for a in ("A2", "A3"):
        info, r = ended[a]
        assert info["reward_terms"]["terminal"] == -77.0
        assert r == pytest.approx(sum(info["reward_terms"].values())) and r <= -77.0
    info, r = ended["A1"]
    sink = -env.simulator.state[0, sig.HDOT]
    assert 1.5 < sink < 3.0  # the trimmed glide's 2.4 m/s, less the ground effect
    assert info["reward_terms"]["terminal"] == pytest.approx(50.0 - 4.0 * sink)
    assert r == pytest.approx(sum(info["reward_terms"].values()))


def test_tracking_terms(short):
    """The tracking and effort terms are −T·w·(error/scale)², T the step's duration."""
    w = RewardWeights(altitude=2.0, sink_rate=3.0, flight_path=4.0, effort=5.0)
    env = parallel_env(short, reward=w)
    env.reset()
    for _ in range(40):
        obs, rew, _, _, infos = env.step({a: np.array([0.1, -0.2]) for a in env.agents})
    T = short.dt_s * short.controller.rate_divisor
    for a in IDS:
        o, t = obs[a].astype(float), infos[a]["reward_terms"]
        assert t["altitude"] == pytest.approx(-T * 2.0 * o[0] ** 2, rel=1e-5)
        assert t["sink_rate"] == pytest.approx(-T * 3.0 * o[1] ** 2, rel=1e-5)
        assert t["flight_path"] == pytest.approx(-T * 4.0 * o[2] ** 2, rel=1e-5)
        assert t["effort"] == pytest.approx(-T * 5.0 * (0.01 + 0.04), rel=1e-6)
        assert t["terminal"] == 0.0
        assert rew[a] == pytest.approx(sum(t.values()))
        assert t["altitude"] < 0.0 and t["sink_rate"] < 0.0


def test_seed_sets_the_scenario_seed(short):
    env = parallel_env(short)
    env.reset(seed=5)
    assert env.scenario.seed == 5 and env.simulator.scenario.seed == 5
    env.reset()
    assert env.scenario.seed == 5


def test_optional_dependency():
    """``import coland`` and the harness do not import pettingzoo or gymnasium."""
    code = ("import sys, coland, coland.harness, coland.harness.simulator, coland.api; "
            "print(sorted(m for m in ('pettingzoo', 'gymnasium') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_sensors_warn_that_the_policy_observes_the_truth():
    """[sensors] reaches the built-in controllers and the coordination, not the observation:
    a request half ignored is a warning, not silence."""
    from coland.harness.sensors import SensorsConfig

    sc = load_scenario("scenario1").replace(sensors=SensorsConfig(), duration_s=2.0)
    with pytest.warns(UserWarning, match="policy observes the true state"):
        parallel_env(sc)

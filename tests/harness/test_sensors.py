"""Sensors: the chain (lag, sample-and-hold, bias, noise, quantisation, delay) on synthetic
inputs, its statistics, its seeds, what the controllers and the reference see in a flight, the
telemetry's measured columns, replays of such runs, one-line errors, and the missed-approach
hook of the simulator.

Statistical tolerances: n independent samples of a normal error with σ give a mean within
4 σ/√n of the bias and a sample σ within 4 σ/√(2n) of σ (4 standard errors: a false failure
about once in 16 000 runs; the seeds are fixed, so a test either always passes or always
fails)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from coland.api import run_scenario, simulate
from coland.cli import main as cli
from coland.controllers import signals as sig
from coland.harness import simulator as simulator_module
from coland.harness.atmosphere import agent_seed
from coland.harness.scenario import ScenarioError, load_scenario, scenario_from_dict
from coland.harness.sensors import BLOCK, Sensors, SensorsConfig
from coland.harness.simulator import Simulator
from coland.harness.telemetry import COLUMNS, MEASURED_COLUMNS
from coland.records.telemetry_csv import read_telemetry

SC1 = load_scenario("scenario1")
FC = 40  # scenario1's controller rate [Hz]
DEG = math.pi / 180.0
ZERO = {"m": dict(noise_sigma_m=0.0, quantum_m=0.0, lag_s=0.0, delay_s=0.0, rate_hz=0),
        "mps": dict(noise_sigma_mps=0.0, quantum_mps=0.0, lag_s=0.0, delay_s=0.0, rate_hz=0),
        "deg": dict(noise_sigma_deg=0.0, quantum_deg=0.0, lag_s=0.0, delay_s=0.0, rate_hz=0),
        "degps": dict(noise_sigma_degps=0.0, quantum_degps=0.0, lag_s=0.0, delay_s=0.0,
                      rate_hz=0)}


def perfect(**changes: dict) -> SensorsConfig:
    """Every signal exact (no noise, lag, delay, hold or rounding), then ``changes`` per
    signal (``h_m={"noise_sigma_m": 0.5}``)."""
    cfg = SensorsConfig()
    out = {}
    for name, s in cfg.signals():
        unit = name.rsplit("_", 1)[1]
        out[name] = dataclasses.replace(s, **{**ZERO[unit], **changes.get(name, {})})
    return SensorsConfig(**out)


def run_chain(cfg: SensorsConfig, X: np.ndarray, seed: int = 0) -> np.ndarray:
    """Measure the sequence of snapshots ``X`` (ticks × agents × signals) at k = 0, 1, …"""
    s = Sensors(cfg, seed, X.shape[1], FC)
    rows = np.arange(X.shape[1], dtype=np.intp)
    out = [s.reset(X[0]).copy()]
    for k in range(1, len(X)):
        out.append(s.measure(X[k], rows, k).copy())
    return np.array(out)


def state(n_ticks: int, n_agents: int = 1, seed: int = 7) -> np.ndarray:
    """A plausible, moving true state (ticks × agents × signals)."""
    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(scale=0.01, size=(n_ticks, n_agents, len(sig.STATE))), axis=0)
    X[..., sig.H] += 300.0
    X[..., sig.V] += 46.0
    X[..., sig.PSI] = np.mod(X[..., sig.PSI], 2 * math.pi)
    return X


# --- the chain on synthetic inputs -----------------------------------------------------------

def test_perfect_sensors_give_the_truth_bit_for_bit():
    X = state(500, 2)
    Xm = run_chain(perfect(), X)
    assert np.array_equal(Xm.view(np.int64), X.view(np.int64)), "no error: Xm is X exactly"


@pytest.mark.parametrize(("signal", "column", "sigma", "bias", "unit"), [
    ("h_m", sig.H, 0.5, 0.3, 1.0),
    ("alpha_deg", sig.ALPHA, 0.5, -0.2, DEG),
    ("q_degps", sig.Q, 0.1, 0.05, DEG),
    ("speed_mps", sig.V, 0.5, 1.0, 1.0),
])
def test_measured_minus_true_has_the_configured_sigma_and_bias(signal, column, sigma, bias,
                                                               unit):
    n = 20000
    u = signal.rsplit("_", 1)[1]
    cfg = perfect(**{signal: {f"noise_sigma_{u}": sigma, f"bias_{u}": bias}})
    X = state(n)
    err = (run_chain(cfg, X) - X)[:, 0, column] / unit  # in the file's unit
    assert abs(err.mean() - bias) < 4 * sigma / math.sqrt(n), f"{signal}: mean = bias"
    assert abs(err.std(ddof=1) - sigma) < 4 * sigma / math.sqrt(2 * n), f"{signal}: σ"
    e = err - err.mean()
    rho = float(e[1:] @ e[:-1] / (e @ e))
    assert abs(rho) < 4 / math.sqrt(n), f"{signal}: white (lag-1 autocorrelation {rho:.4f})"
    others = np.delete(run_chain(cfg, X) - X, column, axis=2)
    assert not others.any(), "the other signals stay exact"


def test_first_order_lag_follows_a_step_with_exp_of_minus_t_over_tau():
    tau = 0.1
    X = np.zeros((41, 1, len(sig.STATE)))
    X[1:, 0, sig.H] = 1.0  # a unit step after tick 0
    Xm = run_chain(perfect(h_m={"lag_s": tau}), X)[:, 0, sig.H]
    k = np.arange(41)
    want = np.where(k == 0, 0.0, 1.0 - np.exp(-k / (FC * tau)))
    assert np.allclose(Xm, want, rtol=0, atol=1e-12), "y_k = 1 - exp(-k T / τ)"
    assert Xm[4] == pytest.approx(1.0 - math.exp(-1.0)), "63 % after one time constant"


def test_delay_shifts_by_whole_controller_ticks_and_rate_holds_samples():
    n = 60
    X = np.zeros((n, 1, len(sig.STATE)))
    X[:, 0, sig.H] = np.arange(n, dtype=float)  # x_k = k
    X[:, 0, sig.X_] = np.arange(n, dtype=float)
    cfg = perfect(h_m={"delay_s": 0.1}, x_m={"rate_hz": 10})
    Xm = run_chain(cfg, X)[:, 0]
    k = np.arange(n)
    assert np.array_equal(Xm[:, sig.H], np.maximum(k - 4, 0)), "0.1 s at 40 Hz = 4 ticks late"
    assert np.array_equal(Xm[:, sig.X_], 4 * (k // 4)), "10 Hz: a sample every 4th tick, held"
    both = run_chain(perfect(h_m={"delay_s": 0.05, "rate_hz": 10}), X)[:, 0, sig.H]
    assert np.array_equal(both, np.maximum(4 * ((k - 2) // 4), 0)), "hold, then delay"


def test_quantisation_rounds_to_the_nearest_step():
    X = np.zeros((400, 1, len(sig.STATE)))
    X[:, 0, sig.H] = np.linspace(-1.0, 1.0, 400)
    Xm = run_chain(perfect(h_m={"quantum_m": 0.083}), X)[:, 0, sig.H]
    steps = Xm / 0.083
    assert np.allclose(steps, np.round(steps), atol=1e-9), "multiples of the quantum"
    assert np.abs(Xm - X[:, 0, sig.H]).max() <= 0.083 / 2 + 1e-12, "the nearest one"
    ang = np.zeros((50, 1, len(sig.STATE)))
    ang[:, 0, sig.ALPHA] = np.linspace(0.0, 0.2, 50)
    am = run_chain(perfect(alpha_deg={"quantum_deg": 0.088}), ang)[:, 0, sig.ALPHA]
    assert np.allclose(am / (0.088 * DEG), np.round(am / (0.088 * DEG)), atol=1e-9), (
        "an angle's quantum is in degrees in the file, rad in the state")


def test_a_lagged_heading_turns_the_short_way_across_north():
    X = np.zeros((20, 1, len(sig.STATE)))
    X[:, 0, sig.PSI] = 2 * math.pi - 0.01
    X[10:, 0, sig.PSI] = 0.01  # across north: 0.02 rad, not 2π - 0.02
    Xm = run_chain(perfect(psi_deg={"lag_s": 0.1}), X)[:, 0, sig.PSI]
    gap = (Xm - X[:, 0, sig.PSI] + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(gap).max() <= 0.02 + 1e-12, "the lag closes a 0.02 rad gap, not 6.26 rad"


def test_agents_get_independent_noise_and_the_seed_fixes_it():
    n = 4000
    X = state(n, 3)
    cfg = perfect(h_m={"noise_sigma_m": 1.0})
    e = (run_chain(cfg, X, seed=5) - X)[:, :, sig.H]
    r = np.corrcoef(e.T)
    assert np.abs(r[np.triu_indices(3, 1)]).max() < 4 / math.sqrt(n), "agents uncorrelated"
    again = (run_chain(cfg, X, seed=5) - X)[:, :, sig.H]
    assert np.array_equal(e, again), "same seed, same noise"
    other = (run_chain(cfg, X, seed=6) - X)[:, :, sig.H]
    assert not np.array_equal(e, other), "another seed, other noise"
    assert n > 2 * BLOCK, "several noise blocks drawn"


def test_one_signals_rate_or_delay_does_not_move_another_signals_noise():
    X = state(1000)
    a = run_chain(perfect(h_m={"noise_sigma_m": 1.0}, q_degps={"noise_sigma_degps": 1.0}), X)
    b = run_chain(perfect(h_m={"noise_sigma_m": 1.0, "rate_hz": 5, "delay_s": 0.5},
                          q_degps={"noise_sigma_degps": 1.0}), X)
    assert np.array_equal(a[:, :, sig.Q], b[:, :, sig.Q]), "q's noise is q's alone"
    assert not np.array_equal(a[:, :, sig.H], b[:, :, sig.H])


def test_noise_comes_from_the_documented_stream_not_the_turbulence_one():
    sigma = 0.7
    s = Sensors(perfect(h_m={"noise_sigma_m": sigma}), 3, 2, FC)
    first = s.reset(np.zeros((2, len(sig.STATE))))[:, sig.H]
    for i in range(2):  # PCG64(SeedSequence(seed, spawn_key=(i, STREAM))), STREAM = 1
        w = np.random.Generator(np.random.PCG64(np.random.SeedSequence(
            3, spawn_key=(i, 1)))).standard_normal((BLOCK, len(sig.STATE)))
        assert first[i] == sigma * w[0, sig.H], f"agent {i}: its own documented stream"
        jsbsim_node = np.random.default_rng(np.random.SeedSequence(3, spawn_key=(i,)))
        assert first[i] != sigma * jsbsim_node.standard_normal(len(sig.STATE))[sig.H], (
            "not the node agent_seed() gives JSBSim")
    assert agent_seed(3, 0) != agent_seed(3, 1)


# --- the scenario table and its errors ----------------------------------------------------------

def _file(tmp_path, body: str):
    text = (f'name = "s"\n[[agents]]\nid = "A1"\naltitude_m = 300.0\n{body}\n')
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_an_empty_sensors_table_is_the_small_uav_set_and_round_trips(tmp_path):
    sc = load_scenario(_file(tmp_path, "[sensors]"))
    assert sc.sensors == SensorsConfig()
    assert sc.sensors.h_m.noise_sigma_m == 0.5 and sc.sensors.x_m.rate_hz == 10
    d = sc.to_dict()
    assert d["sensors"]["h_m"]["bias_m"] == 0.0, "biases are plain dotted fields"
    assert scenario_from_dict(d, resolved=True) == sc, "the manifest's dict loads back"
    assert "sensors" not in SC1.to_dict(), "absent: nothing in the resolved scenario"
    over = load_scenario(_file(tmp_path, "[sensors.h_m]\nbias_m = 1.5\nrate_hz = 20"))
    assert over.sensors.h_m.bias_m == 1.5 and over.sensors.h_m.noise_sigma_m == 0.5


@pytest.mark.parametrize(("body", "field", "says"), [
    ("[sensors.h_m]\nrate_hz = 15", "sensors.h_m.rate_hz", "does not divide the controller"),
    ("[sensors.h_m]\nrate_hz = 80", "sensors.h_m.rate_hz", "does not divide the controller"),
    ("[sensors.q_degps]\ndelay_s = 0.01", "sensors.q_degps.delay_s",
     "not a whole number of controller periods"),
    ("[sensors.h_m]\nnoise_sigma_m = nan", "sensors.h_m.noise_sigma_m", "finite"),
    ("[sensors.h_m]\nnoise_sigma_m = -0.1", "sensors.h_m.noise_sigma_m", ">= 0"),
    ("[sensors.h_m]\nnoise_sigma_deg = 1.0", "sensors.h_m.noise_sigma_deg", "unknown key"),
    ("[sensors.height]\nbias_m = 1.0", "sensors.height", "unknown key"),
    ("[sensors.h_m]\nrate_hz = 10.5", "sensors.h_m.rate_hz", "integer"),
    ("[sensors.alpha_deg]\nbias_deg = 100.0", "sensors.alpha_deg.bias_deg", "<= 90"),
    ("[sensors]\nenabled = true", "sensors.enabled", "unknown key"),
])
def test_bad_sensor_fields_are_one_line_naming_file_and_field(tmp_path, body, field, says):
    path = _file(tmp_path, body)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: {field}:") and says in msg, msg
    res = CliRunner().invoke(cli.main, ["scenario", "check", str(path)])
    assert res.exit_code == 2, f"exit 2 (got {res.exit_code}): {res.output}"


def test_the_default_rates_fit_another_controller_rate_and_errors_follow_it():
    sc = SC1.replace(sensors=SensorsConfig(), controller=dataclasses.replace(
        SC1.controller, rate_divisor=4))  # 30 Hz controllers: 10 Hz GNSS, 0.1 s = 3 ticks
    assert sc.sensors.errors(sc.rate_hz, 4) == []
    bad = perfect(h_m={"rate_hz": 20})
    with pytest.raises(ScenarioError, match=r"sensors\.h_m\.rate_hz: 20 Hz does not divide "
                                            r"the controller rate 30 Hz"):
        sc.replace(sensors=bad)


# --- flights ---------------------------------------------------------------------------------

class Spy:
    """The shipped longitudinal controller, keeping a copy of every X it is given."""

    def __init__(self, sc):
        from coland.harness.stack import build_stack

        self.inner = build_stack(sc).controllers[0]
        self.seen: list[np.ndarray] = []

    def reset(self, trim):
        self.inner.reset(trim)

    def step(self, X, R, U, dt_s):
        self.seen.append(X.copy())
        self.inner.step(X, R, U, dt_s)


def test_perfect_sensors_fly_the_flight_without_sensors_bit_for_bit():
    sc = SC1.replace(duration_s=15.0)
    plain = simulate(sc).telemetry
    measured = simulate(sc.replace(sensors=perfect())).telemetry
    cut = list(plain.columns).index("J2_cum") + 1  # the controllers' columns follow J2_cum
    assert len(plain.columns) - cut > 1, "test setup: the shipped controllers declare columns"
    assert list(measured.columns) == list(plain.columns[:cut]) + list(MEASURED_COLUMNS) + list(
        plain.columns[cut:]), "measured columns after J2_cum, before the controller's"
    for c in plain.columns:
        assert plain[c].equals(measured[c]), f"{c}: same flight"
    for m in MEASURED_COLUMNS:
        true = m.replace("_meas", "")
        if true in COLUMNS:
            assert np.array_equal(measured[m], measured[true]), f"{m} is {true} exactly"


def test_the_controllers_get_the_measured_snapshot_and_telemetry_logs_it():
    sc = SC1.replace(duration_s=10.0, sensors=SensorsConfig())
    spy = Spy(sc)
    tel = simulate(sc, controller=spy).telemetry
    assert "h_meas_m" in tel.columns and "fis_tvc_in1" not in tel.columns
    div = sc.controller.rate_divisor
    flying = tel[tel.status == "flying"]
    for a, agent in enumerate(sc.agent_ids):
        rows = flying[(flying.agent == agent) & (flying.tick % div == 0)]
        seen = np.array([spy.seen[t // div][a] for t in rows.tick])
        assert np.array_equal(rows.h_meas_m.to_numpy(), seen[:, sig.H]), (
            "h_meas_m is the height the controller used")
        assert np.allclose(rows.alpha_meas_deg, np.degrees(seen[:, sig.ALPHA]), rtol=0,
                           atol=1e-12), "alpha_meas_deg, in degrees"
        assert not np.array_equal(rows.h_meas_m, rows.h_m), "and not the truth"
    err = flying.h_meas_m - flying.h_m  # lag 0.05 s: the sink adds ≈ 0.12 m of lag error
    n = len(err)
    assert abs(err.std() - 0.5) < 4 * 0.5 / math.sqrt(2 * n) + 0.02, "σ 0.5 m in a flight"


def test_measured_columns_equal_the_configured_errors_in_a_flight():
    sc = SC1.replace(duration_s=20.0, sensors=perfect(
        h_m={"noise_sigma_m": 0.5, "bias_m": 2.0}, q_degps={"bias_degps": -0.5}))
    tel = simulate(sc).telemetry
    f = tel[tel.status == "flying"]
    e = f.h_meas_m - f.h_m
    n = len(e)
    assert abs(e.mean() - 2.0) < 4 * 0.5 / math.sqrt(n), "bias 2 m"
    assert abs(e.std() - 0.5) < 4 * 0.5 / math.sqrt(2 * n), "σ 0.5 m"
    for a in sc.agent_ids:
        g = f[f.agent == a]
        assert np.allclose(g.q_meas_degps - g.q_degps, -0.5, rtol=0, atol=1e-9), "q bias"
    by_agent = np.array([e[f.agent == a].to_numpy()[:300] for a in sc.agent_ids])
    r = np.corrcoef(by_agent)
    assert np.abs(r[np.triu_indices(3, 1)]).max() < 4 / math.sqrt(300), "own noise per agent"


def test_the_reference_layer_gets_the_measured_snapshot(monkeypatch):
    seen = []
    real = simulator_module.build_stack

    def spying(sc, longitudinal=None):
        stack = real(sc, longitudinal)
        inner = stack.reference.reference

        def reference(X, t):
            seen.append(X.copy())
            return inner(X, t)

        stack.reference.reference = reference
        return stack

    monkeypatch.setattr(simulator_module, "build_stack", spying)
    sim = Simulator(SC1.replace(duration_s=2.0, sensors=SensorsConfig()), record=False)
    sim.reset()
    assert np.array_equal(seen[-1], sim.measured), "the reference sees Xm"
    assert not np.array_equal(sim.measured, sim.state), "not X"


def test_same_seed_same_bytes_and_replay_and_refly_of_a_sensor_run(tmp_path):
    sc = SC1.replace(duration_s=20.0, sensors=SensorsConfig())
    a = run_scenario(sc, out=tmp_path / "a", figures=False).run_dir
    b = run_scenario(sc, out=tmp_path / "b", figures=False).run_dir
    assert (a / "telemetry.csv").read_bytes() == (b / "telemetry.csv").read_bytes()
    other = run_scenario(sc.replace(seed=1), out=tmp_path / "c", figures=False).run_dir
    assert read_telemetry(other / "telemetry.csv").h_meas_m.to_list() != read_telemetry(
        a / "telemetry.csv").h_meas_m.to_list(), "another seed, other noise"
    runner = CliRunner()
    res = runner.invoke(cli.main, ["replay", str(a)])
    assert res.exit_code == 0, res.output
    assert (a / "replay" / "figures" / "states.png").is_file(), "replay draws a sensor run"
    replayed = json.loads((a / "replay" / "metrics.json").read_text())
    assert replayed == json.loads((a / "metrics.json").read_text()), "replay agrees exactly"
    res = runner.invoke(cli.main, ["run", str(a / "manifest.json"), "--out", str(tmp_path / "r"),
                                   "--no-figures"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "r" / "telemetry.csv").read_bytes() == (a / "telemetry.csv").read_bytes()


# --- hook A: missed approach ------------------------------------------------------------------

def _with_missed_approach(monkeypatch, decide):
    """Flights whose reference layer has ``missed_approach(X) = decide(X, calls)``."""
    real = simulator_module.build_stack
    calls = []

    def with_hook(sc, longitudinal=None):
        stack = real(sc, longitudinal)

        def missed_approach(X):
            calls.append(X.copy())
            return decide(X, len(calls))

        stack.reference.missed_approach = missed_approach
        return stack

    monkeypatch.setattr(simulator_module, "build_stack", with_hook)
    return calls


def test_missed_approach_ends_the_flagged_agent_and_the_others_fly_on(monkeypatch):
    # A2 is flagged from its 41st controller tick on (t = 1 s at 40 Hz)
    calls = _with_missed_approach(
        monkeypatch, lambda X, k: np.array([False, k > 40, False]))
    sc = SC1.replace(duration_s=3.0)
    sim = Simulator(sc)
    res = sim.reset()
    while not res.done:
        res = sim.step()
    out = sim.outcome()
    assert out.termination == ["time_limit", "missed_approach", "time_limit"]
    assert out.end_tick[1] == 40 * sc.controller.rate_divisor, "at the flagging tick"
    assert res.terminated.tolist() == [False, True, False], "terminated, not truncated"
    tel = sim.telemetry()
    a2 = tel[tel.agent == "A2"]
    assert a2.status.iloc[-1] == "missed_approach" and a2.tick.max() == 120
    assert (tel[tel.agent != "A2"].tick.max()) == sc.n_ticks, "the others fly to the end"
    assert len(calls) == sc.n_ticks // sc.controller.rate_divisor + 1, "every controller tick"
    assert all(c.shape == (3, len(sig.STATE)) for c in calls), "X: a row per agent"


def test_missed_approach_of_every_agent_ends_the_run_and_fails_the_verdict(monkeypatch):
    _with_missed_approach(monkeypatch, lambda X, k: np.full(len(X), k > 4))
    flight = simulate(SC1.replace(duration_s=5.0))
    assert {m["termination"] for m in flight.metrics["agents"].values()} == {"missed_approach"}
    assert not flight.metrics["fleet"]["verdict"]["passed"], "a missed approach is no success"
    assert flight.telemetry.tick.max() == 4 * SC1.controller.rate_divisor


def test_missed_approach_sees_the_measured_snapshot_and_a_bad_shape_is_an_error(monkeypatch):
    calls = _with_missed_approach(monkeypatch, lambda X, k: np.zeros(len(X), dtype=bool))
    sim = Simulator(SC1.replace(duration_s=1.0, sensors=SensorsConfig()), record=False)
    sim.run()
    assert np.array_equal(calls[-1], sim.measured), "called with Xm"
    _with_missed_approach(monkeypatch, lambda X, k: np.zeros(2, dtype=bool))
    with pytest.raises(ValueError, match="missed_approach"):
        Simulator(SC1.replace(duration_s=1.0), record=False).run()

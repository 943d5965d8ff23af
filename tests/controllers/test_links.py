"""The link model (controllers/links.py): what a receiver holds, how old it is, and whether the
delivered fraction and the delay statistics match the configuration.

Tolerances: a delivered fraction of N independent messages has σ = √(p(1 − p)/N); with
Gilbert–Elliott losses the indicator is a two-state Markov chain whose second eigenvalue is
λ = 1 − p_bg − p_gb, and the variance of its mean is inflated by (1 + λ)/(1 − λ). Runs of a
Markov state are geometric: mean 1/p, variance (1 − p)/p². Every bound is 4.5 σ (two-sided
probability 7·10⁻⁶ each, seeds fixed: the tests are deterministic and fail only when the model
is wrong).
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from scipy import stats as sps

from coland.controllers.links import (
    STREAM,
    EdgeOverride,
    LinkParams,
    LinksConfig,
    Network,
    link_key,
    uniform,
)
from coland.harness.scenario import ScenarioError, load_scenario
from coland.harness.scenario.dispersion import sample_scenario
from coland.harness.scenario.load import scenario_from_dict
from coland.harness.scenario.validate import validate

F = 40.0  # the shipped controller rate [Hz]
Z = 4.5


def ids(n: int) -> list[str]:
    return [f"A{k + 1}" for k in range(n)]


def complete(n: int) -> np.ndarray:
    return np.ones((n, n)) - np.eye(n)


def fly(cfg: LinksConfig | None, n: int = 2, ticks: int = 400, *, seed: int = 0,
        hears: np.ndarray | None = None, alive=None, record: bool = False,
        net: Network | None = None):
    """Exchange ``ticks`` ticks; payload[j] = (tick, j). Returns the network (``net``, reset,
    or a new one) and, with ``record``, sent_tick after every tick (ticks × n × n)."""
    A = complete(n) if hears is None else hears
    if net is None:
        net = Network(cfg, ids(n), A, seed, F, 2)
    else:
        net.reset()
    out = []
    for t in range(ticks):
        P = np.column_stack([np.full(n, float(t)), np.arange(n, dtype=float)])
        a = np.ones(n, bool) if alive is None else np.asarray(alive(t), bool)
        net.exchange(t, P, a)
        if record:
            out.append(net.sent_tick.copy())
    return net, np.array(out)


# --- the random streams ---------------------------------------------------------------------

def test_uniform_is_splitmix64():
    """Reference outputs of SplitMix64 seeded 1234567 (Vigna's splitmix64.c), as 53-bit
    fractions."""
    ref = [6457827717110365317, 3203168211198807973, 9817491932198370423,
           4593380528125082431, 16408922859458223821]
    got = [uniform(np.uint64(1234567), k) for k in range(5)]
    assert got == [(r >> 11) / 2.0**53 for r in ref]


def test_uniform_is_uniform_and_keys_follow_the_seed_sequence():
    key = link_key(7, 1, 0)
    ss = np.random.SeedSequence(7, spawn_key=(1, 0, STREAM))
    assert key == ss.generate_state(1, np.uint64)[0]
    u = np.array([uniform(key, k) for k in range(20000)])
    assert sps.kstest(u, "uniform").pvalue > 1e-4
    assert link_key(7, 1, 0) != link_key(7, 0, 1) != link_key(8, 0, 1)


# --- ideal links, rates ---------------------------------------------------------------------

def test_ideal_links_deliver_every_tick_with_age_zero():
    n = 3
    net, rec = fly(None, n, 50, record=True)
    off = ~np.eye(n, dtype=bool)
    for t in range(50):
        assert (rec[t][off] == t).all()
    assert (net.held[off][:, 0] == 49).all()
    assert (net.held[:, :, 1][off] == np.tile(np.arange(n), (n, 1))[off]).all()
    assert np.isnan(net.held[np.eye(n, dtype=bool)]).all()
    assert (net.age_s(49)[off] == 0).all() and np.isinf(np.diag(net.age_s(49))).all()
    s = net.stats()
    assert (s.sent == 50).all() and (s.delivered == 50).all() and (s.mean_latency_s == 0).all()


@pytest.mark.parametrize("rate", [10.0, 8.0, 0.5])
def test_a_message_every_controller_rate_over_rate_ticks(rate):
    period = round(F / rate)
    net, rec = fly(LinksConfig(rate_hz=rate), 2, 200, record=True)
    t = np.arange(200)
    assert (rec[:, 0, 1] == period * (t // period)).all()
    age = (t - rec[:, 0, 1]) / F
    assert age.max() == pytest.approx((period - 1) / F)
    assert net.stats().sent[0] == len(range(0, 200, period))


def test_only_the_graphs_edges_are_links():
    A = np.array([[0, 1, 0], [0, 0, 0], [1, 1, 0]], float)  # A1 hears A2, A2 nobody, A3 both
    net, _ = fly(LinksConfig(), 3, 10, hears=A)
    assert net.links == [(0, 1), (2, 0), (2, 1)]
    assert (net.sent_tick[A == 0] == -1).all()


# --- loss -----------------------------------------------------------------------------------

def test_independent_loss_delivers_one_minus_loss():
    n, ticks = 5, 5000
    net, _ = fly(LinksConfig(rate_hz=F, loss=0.2), n, ticks)
    s = net.stats()
    assert (s.sent == ticks).all()
    sigma = math.sqrt(0.2 * 0.8 / ticks)
    assert np.abs(s.delivered_fraction - 0.8).max() < Z * sigma
    pooled = s.delivered.sum() / s.sent.sum()
    assert abs(pooled - 0.8) < Z * sigma / math.sqrt(len(s.sent))
    assert sps.binomtest(int(s.delivered.sum()), int(s.sent.sum()), 0.8).pvalue > 1e-5


def _loss_runs(cfg: LinksConfig, n: int, ticks: int) -> tuple[list[int], list[int], float]:
    """Runs of consecutive lost and delivered messages on every link (a message every tick,
    no delay: a lost message is one whose sent_tick does not move), and the loss fraction."""
    _, rec = fly(cfg, n, ticks, record=True)
    lost_runs, ok_runs, losses, total = [], [], 0, 0
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            got = rec[:, i, j] == np.arange(ticks)
            losses += int((~got).sum())
            total += ticks
            edges = np.flatnonzero(np.diff(got.astype(int))) + 1
            pieces = np.split(got, edges)
            for p in pieces[1:-1]:  # whole runs only
                (ok_runs if p[0] else lost_runs).append(len(p))
    return lost_runs, ok_runs, losses / total


def test_gilbert_elliott_mean_loss_and_burst_length():
    loss, burst = 0.2, 4.0
    cfg = LinksConfig(rate_hz=F, loss=loss, model="gilbert_elliott", burst_length=burst)
    p_bg = 1 / burst
    p_gb = loss * p_bg / (1 - loss)  # 0.0625: good runs of 16 messages on average
    assert cfg.markov() == pytest.approx((loss, p_bg, p_gb))
    n, ticks = 4, 10000
    lost, ok, frac = _loss_runs(cfg, n, ticks)
    lam = 1 - p_bg - p_gb
    sigma = math.sqrt(loss * (1 - loss) / (n * (n - 1) * ticks) * (1 + lam) / (1 - lam))
    assert abs(frac - loss) < Z * sigma
    for runs, p in ((lost, p_bg), (ok, p_gb)):
        sd = math.sqrt((1 - p) / p**2 / len(runs))
        assert abs(np.mean(runs) - 1 / p) < Z * sd
    # the independent model at the same loss has runs of 1/(1 - loss) = 1.25
    lost_i, _, frac_i = _loss_runs(LinksConfig(rate_hz=F, loss=loss), n, ticks)
    assert abs(np.mean(lost_i) - 1.25) < Z * math.sqrt(loss / (1 - loss)**2 / len(lost_i))
    assert abs(frac_i - loss) < Z * math.sqrt(loss * (1 - loss) / (n * (n - 1) * ticks))


def test_gilbert_elliott_with_loss_in_both_states():
    cfg = LinksConfig(rate_hz=F, loss=0.3, model="gilbert_elliott", burst_length=8.0,
                      loss_bad=0.9, loss_good=0.1)
    pi, p_bg, p_gb = cfg.markov()
    assert pi == pytest.approx(0.25)
    n, ticks = 4, 8000
    net, _ = fly(cfg, n, ticks)
    s = net.stats()
    lam = 1 - p_bg - p_gb
    # loss indicator = state-dependent Bernoulli: var of the mean ≤ the chain's inflated
    # variance of the state term plus the Bernoulli noise
    var = (pi * (1 - pi) * 0.8**2 * (1 + lam) / (1 - lam) + 0.3 * 0.7) / (n * (n - 1) * ticks)
    assert abs(1 - s.delivered.sum() / s.sent.sum() - 0.3) < Z * math.sqrt(var)


# --- delay ----------------------------------------------------------------------------------

def test_latency_is_quantised_up_to_the_controller_tick():
    for lat, ticks in ((0.0, 0), (0.3, 12), (0.31, 13), (0.0249, 1)):
        net, rec = fly(LinksConfig(rate_hz=F, latency_s=lat), 2, 60, record=True)
        t = np.arange(60)
        assert (rec[:, 0, 1] == np.where(t >= ticks, t - ticks, -1)).all(), lat
        assert net.stats().mean_latency_s[0] == pytest.approx(ticks / F)


def test_latency_and_jitter_statistics():
    """latency 0.3 s, jitter 0.1 s at 40 Hz: the delay is 12 + {1, 2, 3, 4} ticks, uniformly
    (module docstring): mean 0.3 + 0.05 + 1/80 s, variance (4² − 1)/12 ticks²."""
    lat, jit, n, ticks = 0.3, 0.1, 4, 6000
    net, _ = fly(LinksConfig(rate_hz=F, latency_s=lat, jitter_s=jit), n, ticks + 20,
                 alive=lambda t: [t < ticks] * n)  # the last 20 ticks: what is in the air lands
    s = net.stats()
    m = jit * F
    mean = lat + jit / 2 + 1 / (2 * F)
    sd = math.sqrt((m * m - 1) / 12) / F
    assert sd == pytest.approx(jit / math.sqrt(12), abs=1 / (2 * F))
    count = s.delivered
    assert (count == s.sent).all()
    assert np.abs(s.mean_latency_s - mean).max() < Z * sd / math.sqrt(count.min())
    # sample sd of a uniform on 4 values: var of s² is (μ4 − σ⁴(N−3)/(N−1))/N
    mu4 = np.mean((np.arange(1, 5) - 2.5) ** 4) / F**4
    sd_s2 = math.sqrt((mu4 - sd**4) / count.min())
    assert np.abs(s.std_latency_s**2 - sd**2).max() < Z * sd_s2
    assert s.stale.sum() > 0  # jitter of 4 ticks at 1 tick spacing reorders messages


def test_newest_wins_over_late_arrivals():
    """Jitter of 1 s on messages 25 ms apart: messages overtake each other. The held message
    is at every tick the newest one sent among those that have arrived (a direct model)."""
    jit, ticks = 1.0, 400
    cfg = LinksConfig(rate_hz=F, jitter_s=jit)
    net, rec = fly(cfg, 2, ticks, seed=3, record=True)
    key = link_key(3, 0, 1)  # link A2 -> A1: receiver 0, sender 1
    arrive = np.array([k + max(0, math.ceil(jit * uniform(key, 3 * k + 2) * F - 1e-9))
                       for k in range(ticks)])
    expect = [max((k for k in range(t + 1) if arrive[k] <= t), default=-1)
              for t in range(ticks)]
    assert rec[:, 0, 1].tolist() == expect
    assert (np.diff(rec[:, 0, 1]) >= 0).all()
    assert (net.held[0, 1, 0] == rec[-1, 0, 1])
    s = net.stats()
    assert s.stale[0] > 0 and s.delivered[0] == (arrive <= ticks - 1).sum()


# --- lost senders, dead links ---------------------------------------------------------------

def test_a_dead_sender_stops_and_the_age_grows():
    cfg = LinksConfig(latency_s=0.1)  # 10 Hz, 4 ticks of delay
    net, rec = fly(cfg, 3, 200, alive=lambda t: [True, t < 101, True], record=True)
    last = 100  # the last broadcast instant of A2 (every 4 ticks) while alive
    assert rec[-1, 0, 1] == last and rec[-1, 2, 1] == last
    assert rec[104, 0, 1] == last  # in the air when it died: still delivered
    assert net.age_s(199)[0, 1] == pytest.approx((199 - last) / F)
    assert rec[-1, 0, 2] == 192  # the others still talk (196 is still in the air)
    s = net.stats()
    assert s.sent[net.links.index((0, 1))] == len(range(0, 101, 4))


def test_down_at_kills_one_link():
    edge = EdgeOverride(from_="A2", to="A1", down_at_s=2.0)
    net, rec = fly(LinksConfig(rate_hz=F, edge=(edge,)), 3, 200, record=True)
    assert rec[-1, 0, 1] == 79  # nothing sent at or after t = 2 s (tick 80)
    assert rec[-1, 2, 1] == 199 and rec[-1, 1, 0] == 199


def test_a_wildcard_silences_one_radio():
    edge = EdgeOverride(from_="A2", to="*", loss=1.0)
    net, rec = fly(LinksConfig(edge=(edge,)), 3, 100, record=True)
    assert (rec[-1][:, 1] == -1).all()
    assert rec[-1, 0, 2] == 96 and rec[-1, 1, 0] == 96
    assert LinksConfig(edge=(edge,)).params("A2", "A3").loss == 1.0
    assert LinksConfig(edge=(edge,)).params("A3", "A2").loss == 0.0


def test_overrides_merge_field_by_field_later_wins():
    cfg = LinksConfig(latency_s=0.2, loss=0.1,
                      edge=(EdgeOverride(to="A1", latency_s=0.5),
                            EdgeOverride(from_="A2", to="A1", loss=0.3)))
    assert cfg.params("A2", "A1") == LinkParams(latency_s=0.5, loss=0.3)
    assert cfg.params("A3", "A1") == LinkParams(latency_s=0.5, loss=0.1)
    assert cfg.params("A1", "A2") == LinkParams(latency_s=0.2, loss=0.1)


# --- determinism, independence --------------------------------------------------------------

CFG = LinksConfig(latency_s=0.3, jitter_s=0.1, loss=0.2, model="gilbert_elliott")


def test_same_seed_same_bytes_other_seed_other_draws():
    a, ra = fly(CFG, 4, 300, seed=5, record=True)
    b, rb = fly(CFG, 4, 300, seed=5, record=True)
    assert ra.tobytes() == rb.tobytes()
    assert a.held.tobytes() == b.held.tobytes()
    _, rc = fly(CFG, 4, 300, seed=6, record=True)
    assert ra.tobytes() != rc.tobytes()
    held, sent = a.held, a.sent_tick
    a.reset()
    assert a.held is held and a.sent_tick is sent  # cleared in place
    assert (sent == -1).all() and np.isnan(held).all()
    _, rd = fly(CFG, 4, 300, seed=5, record=True, net=a)  # the same flight again
    assert rd.tobytes() == ra.tobytes()


def test_a_link_does_not_depend_on_the_graph_or_who_is_alive():
    _, r2 = fly(CFG, 2, 300, seed=5, record=True)
    _, r5 = fly(CFG, 5, 300, seed=5, record=True, alive=lambda t: [1, 1, t < 50, 1, 0])
    chain = np.zeros((5, 5))
    chain[0, 1] = 1.0
    _, rc = fly(CFG, 5, 300, seed=5, record=True, hears=chain)
    assert (r2[:, 0, 1] == r5[:, 0, 1]).all() and (r2[:, 0, 1] == rc[:, 0, 1]).all()
    assert (r2[:, 1, 0] == r5[:, 1, 0]).all()
    assert (r2[:, 0, 1] != r2[:, 1, 0]).any()  # and the two directions differ


def test_ticks_must_be_consecutive():
    net = Network(None, ids(2), complete(2), 0, F, 1)
    net.exchange(0, np.zeros((2, 1)), np.ones(2, bool))
    with pytest.raises(ValueError, match="consecutive"):
        net.exchange(2, np.zeros((2, 1)), np.ones(2, bool))


# --- configuration errors -------------------------------------------------------------------

AG = ["A1", "A2", "A3"]
P = "coordination.links."


@pytest.mark.parametrize(("cfg", "message"), [
    (LinksConfig(rate_hz=15.0), "coordination.links.rate_hz: 15 Hz does not divide the "
                                "controller rate 40 Hz"),
    (LinksConfig(rate_hz=80.0), "coordination.links.rate_hz: 80 Hz does not divide"),
    (LinksConfig(down_at_s=-0.5), "coordination.links.down_at_s: must be -1 (never) or a "
                                  "time >= 0"),
    (LinksConfig(loss_bad=0.5), "coordination.links.loss_bad: has no effect with model "
                                "'independent'"),
    (LinksConfig(model="gilbert_elliott", loss=0.05, loss_good=0.1),
     "coordination.links.loss: the mean loss 0.05 must lie within [loss_good, loss_bad] = "
     "[0.1, 1]"),
    (LinksConfig(model="gilbert_elliott", loss=0.5, loss_bad=0.4),
     "coordination.links.loss: the mean loss 0.5 must lie within"),
    (LinksConfig(model="gilbert_elliott", loss_good=0.6, loss_bad=0.4, loss=0.5),
     "coordination.links.loss_good: loss_good 0.6 exceeds loss_bad 0.4"),
    (LinksConfig(model="gilbert_elliott", loss=0.9),
     "coordination.links.loss: a mean loss of 0.9 needs the bad state 0.9 of the time, more "
     "than bursts of 4 messages allow (at most 0.8)"),
    (LinksConfig(edge=(EdgeOverride(from_="A1", to="A9"),)),
     "coordination.links.edge[0].to: 'A9' is not an agent id (agents: A1, A2, A3)"),
    (LinksConfig(edge=(EdgeOverride(), EdgeOverride(from_="B", to="A1"))),
     "coordination.links.edge[1].from: 'B' is not an agent id"),
    (LinksConfig(edge=(EdgeOverride(from_="A2", to="A2"),)),
     "coordination.links.edge[0].to: 'A2' is also its sender"),
    (LinksConfig(edge=(EdgeOverride(from_="A2", rate_hz=3.0),)),
     "coordination.links.edge[0].rate_hz: 3 Hz does not divide"),
    (LinksConfig(model="gilbert_elliott", edge=(EdgeOverride(to="A3", loss=0.95),)),
     "coordination.links.edge[0].loss: a mean loss of 0.95"),
    (LinksConfig(edge=(EdgeOverride(to="A3", burst_length=2.0),)),
     "coordination.links.edge[0].burst_length: has no effect with model 'independent'"),
])
def test_one_line_naming_the_field(cfg, message):
    errs = cfg.errors(AG, P, controller_rate_hz=F)
    assert len(errs) == 1 and "\n" not in errs[0]
    assert errs[0].startswith(message), errs[0]
    with pytest.raises(ValueError, match=message.split(":")[0].replace("[", r"\[")
                       .replace("]", r"\]")):
        Network(cfg, AG, complete(3), 0, F, 1)


def test_valid_tables_have_no_errors():
    for cfg in (LinksConfig(), CFG, LinksConfig(rate_hz=0.5, down_at_s=0.0),
                LinksConfig(model="gilbert_elliott", loss=0.8),  # π_bad = 0.8 = 4/5: allowed
                LinksConfig(model="gilbert_elliott", loss=0.2, loss_good=0.2, loss_bad=0.2),
                LinksConfig(edge=(EdgeOverride(from_="*", to="*", loss=0.5),
                                  EdgeOverride(from_="A1", model="gilbert_elliott",
                                               loss=0.5, burst_length=9.0)))):
        assert cfg.errors(AG, P, controller_rate_hz=F) == []
    # without the controller rate, the broadcast rate is not checked
    assert LinksConfig(rate_hz=15.0).errors(AG) == []


def test_nan_and_ranges_are_the_schemas_checks():
    cfg = LinksConfig(loss=float("nan"), jitter_s=-1.0,
                      edge=(EdgeOverride(latency_s=float("inf"), loss=1.5),))
    errs = validate(cfg, P)
    assert "coordination.links.loss: must be a finite number (got nan)" in errs
    assert "coordination.links.jitter_s: must be >= 0.0 (got -1.0)" in errs
    assert "coordination.links.edge[0].latency_s: must be a finite number (got inf)" in errs
    assert "coordination.links.edge[0].loss: must be <= 1.0 (got 1.5)" in errs
    assert validate(LinksConfig(model="bursty"), P) == [
        "coordination.links.model: must be one of independent, gilbert_elliott (got 'bursty')"]


# --- scenario files ------------------------------------------------------------------------

FILE = """
name = "links"
[[agents]]
id = "A1"
altitude_m = 560.0
[[agents]]
id = "A2"
altitude_m = 510.0
[[agents]]
id = "A3"
altitude_m = 460.0
[coordination]
feedback = "measured"
[coordination.links]
latency_s = 0.3
jitter_s = 0.1
loss = 0.2
model = "gilbert_elliott"
[[coordination.links.edge]]
from = "A2"
to = "*"
down_at_s = 100.0
[[coordination.links.edge]]
from = "A3"
to = "A1"
loss = 0.5
"""


def test_a_scenario_file_says_from_and_round_trips(tmp_path):
    path = tmp_path / "links.toml"
    path.write_text(FILE, encoding="utf-8")
    sc = load_scenario(path)
    links = sc.coordination.links
    assert links.edge[0] == EdgeOverride(from_="A2", to="*", down_at_s=100.0)
    assert links.params("A3", "A1") == LinkParams(latency_s=0.3, jitter_s=0.1, loss=0.5,
                                                  model="gilbert_elliott")
    d = sc.to_dict()
    assert d["coordination"]["links"]["edge"][1] == {"from": "A3", "to": "A1", "loss": 0.5}
    again = scenario_from_dict(json.loads(json.dumps(d)), "manifest.json", resolved=True)
    assert again == sc and again.to_dict() == d


def test_link_fields_are_dispersable(tmp_path):
    text = FILE + """
[dispersion]
"coordination.links.latency_s" = { dist = "uniform", low = 0.0, high = 0.5 }
"coordination.links.edge.1.loss" = { dist = "uniform", low = -0.2, high = 0.2 }
"""
    path = tmp_path / "links.toml"
    path.write_text(text, encoding="utf-8")
    sc = load_scenario(path)
    for k in range(5):
        s = sample_scenario(sc, 1, k)
        links = s.scenario.coordination.links
        assert links.latency_s == 0.3 + s.values["coordination.links.latency_s"]
        assert links.edge[1].loss == 0.5 + s.values["coordination.links.edge.1.loss"]
        assert 0.3 <= links.latency_s <= 0.8 and 0.3 <= links.edge[1].loss <= 0.7


def bad_file(tmp_path, text: str, field: str, says: str) -> None:
    """Loading ``text`` fails in one line: the file, then ``field``, then ``says``."""
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {field}: ") and says in msg and "\n" not in msg, msg


@pytest.mark.parametrize(("old", "new", "field", "says"), [
    ('from = "A3"', 'from_ = "A3"', "coordination.links.edge[1].from_",
     "unknown key (expected one of: from, to, rate_hz"),
    ('from = "A3"', 'from = "A9"', "coordination.links.edge[1].from",
     "'A9' is not an agent id (agents: A1, A2, A3)"),
    ('from = "A3"', "from = 3", "coordination.links.edge[1].from", "expected a string"),
    ("loss = 0.5", "loss = nan", "coordination.links.edge[1].loss",
     "must be a finite number (got nan)"),
    ("loss = 0.2", "loss = 1.2", "coordination.links.loss", "must be <= 1.0 (got 1.2)"),
    ("loss = 0.5", "loss = 0.9", "coordination.links.edge[1].loss",
     "needs the bad state 0.9 of the time"),
    ('to = "*"', 'to = "A2"', "coordination.links.edge[0].to", "is also its sender"),
    ("jitter_s = 0.1", "jitter_s = 0.1\nburst = 3", "coordination.links.burst",
     "unknown key"),
    ("latency_s = 0.3", "latency_s = 0.3\nrate_hz = 15.0", "coordination.links.rate_hz",
     "15 Hz does not divide the controller rate 40 Hz"),  # 120 Hz / rate_divisor 3
    ("loss = 0.5", "loss = 0.5\nrate_hz = 0.3", "coordination.links.edge[1].rate_hz",
     "0.3 Hz does not divide the controller rate 40 Hz"),
    ('model = "gilbert_elliott"', 'model = "gilbert_elliott"\ndown_at_s = -0.2',
     "coordination.links.down_at_s", "must be -1 (never) or a time >= 0"),
])
def test_bad_link_tables_fail_in_one_line(tmp_path, old, new, field, says):
    assert old in FILE
    bad_file(tmp_path, FILE.replace(old, new, 1), field, says)


# --- cost -----------------------------------------------------------------------------------

def test_cost_of_fifty_agents_on_a_complete_graph():
    """2450 links at 40 Hz, 10 Hz broadcasts, 0.3 s latency, 0.1 s jitter, 20 % bursty loss:
    the budget is 100 µs per controller tick (measured ~30 µs; the best of 5 repetitions, so
    another process on the machine does not fail it)."""
    n = 50
    net = Network(CFG, ids(n), complete(n), 0, F, 8)
    P_ = np.zeros((n, 8))
    alive = np.ones(n, bool)
    best = math.inf
    t = 0
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(200):
            net.exchange(t, P_, alive)
            t += 1
        best = min(best, (time.perf_counter() - t0) / 200)
    assert best < 100e-6, f"{best * 1e6:.1f} µs per tick"

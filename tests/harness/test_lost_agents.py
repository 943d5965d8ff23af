"""Lost agents in measured feedback (issue 12 §4; semantics: coland/controllers/measured.py).

Every case is scenario 1 in still air with measured feedback over ideal links (40 Hz, no delay,
no loss, so times are exact to a controller tick) plus ``[[coordination.links.edge]]`` entries
with ``down_at_s``, or an agent that ends. The fleet starts 300 m lower than Table 4 (260 / 160 /
210 m: the same spread, so the same 40 s join, and a landing at ~121 s instead of ~245 s: about
1 s of computing per flight). What the laws used comes from the Coordinator at
every controller tick (:mod:`measured_support`): ``leader`` (leader_of), ``heard`` (n_used).

Timing. A link killed at ``down_at_s`` = D carries no message sent at or after D: the last is
sent one controller tick (1/40 s) before D, and its age exceeds ``timeout_s`` = T at the first
tick after D − 1/40 + T, i.e. at D + T exactly (D and T whole numbers of ticks). So a neighbour
is dropped, and an agent becomes lost, at D + T; the tests allow one controller tick.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from fleet_support import fleet_scenario
from measured_support import LOW_START_M, Trace, edge, fly, measured_scenario

from coland.controllers.links import LinksConfig
from coland.harness.faults import FaultConfig
from coland.harness.scenario import ScenarioError, load_scenario

TICK_S = 1.0 / 40.0
"""One controller tick of scenario 1 (120 Hz FDM / rate_divisor 3)."""
TIMEOUT_S = 2.0
"""``coordination.timeout_s``'s default."""
A1, A2, A3 = 0, 1, 2
SPREAD_S = 1.0
"""Landing together: issue 12's touchdown-spread goal for the fleet."""
GLIDE_TAN = math.tan(math.radians(3.0))


def lost(**kw: object):
    """Scenario 1 from :data:`LOW_START_M`, measured feedback; ``kw`` as
    :func:`measured_scenario`'s."""
    return measured_scenario(altitudes_m=LOW_START_M, **kw)


def first(tr: Trace, mask: np.ndarray) -> float:
    """The time of the first row where ``mask`` holds (inf: never)."""
    k = np.flatnonzero(mask)
    return float(tr.t_s[k[0]]) if len(k) else math.inf


def airborne(tr: Trace, t0: float) -> slice:
    """The rows from ``t0`` until the first agent's flight ends (a landed neighbour is left
    out of the laws, so counts of neighbours heard change then)."""
    end = min(np.flatnonzero(~tr.flying(i))[0] for i in (A1, A2, A3))
    return slice(tr.at(t0), int(end))


def landed_together(tr: Trace, agents: tuple[int, ...] = (A1, A2, A3)) -> None:
    for i in agents:
        assert tr.outcome.termination[i] == "landed", tr.outcome.termination
    t = [tr.touchdown_s()[i] for i in agents]
    assert max(t) - min(t) < SPREAD_S, t


def agree(tr: Trace, t0: float, agents: tuple[int, ...], tol_m: float) -> None:
    """The agents' true altitudes agree within ``tol_m`` from ``t0`` until the first of them is
    below the flare height (25 m)."""
    h = tr.h_m[:, list(agents)]
    end = np.flatnonzero(h.min(axis=1) < 25.0)[0]
    assert np.ptp(h[tr.at(t0):end], axis=1).max() < tol_m


def test_dead_link_is_bridged_by_relayed_heartbeats():
    """a. A1 → A3 dies at 50 s on a complete graph: A3 stops using A1's messages after the
    timeout but still hears A2, who hears A1 — A2's heartbeats carry fresh news of A1, so A1
    is not lost to A3: no handover, and the fleet lands together."""
    tr = fly(lost(edges=[edge("A1", "A3", 50.0)]))
    assert np.all(tr.leader == A1), "nobody hands over"
    # A3 used both neighbours, then only A2 from 50 s + timeout
    drop = first(tr, tr.heard[:, A3] < 2)
    assert drop == pytest.approx(50.0 + TIMEOUT_S, abs=TICK_S)
    assert np.all(tr.heard[airborne(tr, drop), A3] == 1)
    assert np.all(tr.heard[airborne(tr, 1.0), A2] == 2)
    # A3 keeps consensus through A2 (1 m: the bound of the intact fleet after its join)
    agree(tr, 40.0, (A1, A2, A3), 1.0)
    landed_together(tr)


def test_a_followers_radio_dies():
    """b. A2 sends nothing from 60 s: its neighbours drop it at 60 s + timeout and still land
    together; A2, which still hears them, keeps flying its law with them."""
    tr = fly(lost(edges=[edge("A2", "*", 60.0)]))
    drop = first(tr, tr.heard[:, A3] < 2)
    assert drop == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
    assert np.all(tr.heard[airborne(tr, drop), A3] == 1)
    # A2 still hears A1 and A3, to the end of the flight
    assert np.all(tr.heard[airborne(tr, 1.0), A2] == 2)
    assert np.all(tr.leader == A1), "A2 is no leader: nobody's leader changes"
    agree(tr, 40.0, (A1, A2, A3), 1.0)  # A2 still agrees: it hears the others
    landed_together(tr)


def test_a_follower_cut_off_holds_its_own_glide():
    """c. Nobody reaches A3 from 60 s: at 60 s + timeout it has no news of A1 (nor of anyone):
    it becomes its own leader and holds a 3° glide from where it is (sink V sin 3° = 2.41 m/s)
    to the runway."""
    tr = fly(lost(edges=[edge("*", "A3", 60.0)]))
    own = first(tr, tr.leader[:, A3] == A3)
    assert own == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
    k = tr.at(own)
    assert np.all(tr.leader[k:, A3] == A3), "and stays so (nobody is heard again)"
    assert np.all(tr.leader[:k, A3] == A1)
    assert np.all(tr.leader[:, [A1, A2]] == A1), "A1 and A2 still hear each other"
    assert np.all(tr.heard[airborne(tr, own), A3] == 0)
    # the glide: from the altitude and position at the handover, 3° down; 1 m: the
    # aircraft's tracking of a constant-slope reference in still air (measured on the intact
    # fleet's glide: agreement within 0.2 m after 60 s)
    low = np.flatnonzero(tr.h_m[:, A3] < 30.0)[0]  # to 5 m above the flare height
    glide = np.arange(tr.at(own + 5.0), low)
    assert len(glide) > 20 * 40
    line = tr.h_m[k, A3] - GLIDE_TAN * (tr.x_m[glide, A3] - tr.x_m[k, A3])
    assert np.abs(tr.h_m[glide, A3] - line).max() < 1.0
    sink = -np.diff(tr.h_m[glide, A3]) / TICK_S
    assert sink.mean() == pytest.approx(46.0 * math.sin(math.radians(3.0)), abs=0.05)
    landed_together(tr)  # it had joined before the cut, and every glide is the same 3°


@pytest.mark.parametrize("mode", ["consensus", "leader_follower"])
def test_a_lost_leader_hands_over_to_the_next(mode):
    """d. A1 sends nothing from 60 s: at 60 s + timeout A2 (next in the succession: the
    scenario's leader, then scenario order) leads A2 and A3; they land together, A1 on its own
    glide with them."""
    tr = fly(lost(edges=[edge("A1", "*", 60.0)], mode=mode))
    hand = first(tr, tr.leader[:, A3] != A1)
    assert hand == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
    k = tr.at(hand)
    assert np.all(tr.leader[k:, A2] == A2) and np.all(tr.leader[k:, A3] == A2)
    assert np.all(tr.leader[:, A1] == A1)
    # A3 now uses A2 alone (consensus: A1 is out; leader-follower: A2 is its leader)
    assert np.all(tr.heard[airborne(tr, hand), A3] == 1)
    assert np.all(tr.heard[airborne(tr, hand), A2] == 0), "the new leader flies its glide"
    agree(tr, hand + 5.0, (A2, A3), 1.0)
    landed_together(tr, (A2, A3))
    landed_together(tr)  # all three: every glide is 3° from where the fleet agreed


def test_a_crashed_agent_falls_silent():
    """e. A2's flight ends at 60 s (the simulator's ``agent_ended`` hook, reason
    crash_sink_rate): its radio goes silent, the last message was sent before, and A3 drops it
    at 60 s + timeout, not before."""
    def crash(sim):
        sim.stack.reference.agent_ended(A2, "crash_sink_rate")

    tr = fly(lost(), {60.0: crash})
    drop = first(tr, tr.heard[:, A3] < 2)
    assert drop == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
    assert np.all(tr.leader == A1)
    landed_together(tr, (A1, A3))


def test_a_landed_agent_is_left_out_at_once():
    """e. A landed agent's message says so: its neighbours leave it out at the next message
    (ideal links: the next controller tick), without waiting for the timeout."""
    def land(sim):
        sim.stack.reference.agent_ended(A2, "landed")

    tr = fly(lost(), {60.0: land})
    drop = first(tr, tr.heard[:, A3] < 2)
    assert drop == pytest.approx(60.0, abs=TICK_S)
    assert np.all(tr.heard[airborne(tr, drop), A3] == 1)


def test_an_agent_that_crashes_for_real_is_dropped():
    """e. A real end through the simulator: A2's elevator runs hard over at 60 s, A2 leaves
    the envelope (diverged) within a second, and A3 drops it a timeout after its end; A1 and
    A3 land together."""
    fault = FaultConfig(agent="A2", actuator="elevator", kind="hardover", direction="positive",
                        at_time_s=60.0)
    tr = fly(lost().replace(faults=(fault,)))
    end = tr.touchdown_s()[A2]
    assert tr.outcome.termination[A2] != "landed"
    assert 60.0 < end < 62.0
    drop = first(tr, tr.heard[:, A3] < 2)
    # the last message was sent at the last controller tick before the end
    assert end + TIMEOUT_S - TICK_S <= drop <= end + TIMEOUT_S + 2 * TICK_S
    # the crashed agent's frozen state is no target: A1 and A3 still agree within the intact
    # fleet's 1 m
    agree(tr, 40.0, (A1, A3), 1.0)
    landed_together(tr, (A1, A3))


def test_the_timeout_is_configurable():
    """f. The same dead radio as (b): timeout 0.5 s vs 5 s moves the drop by 4.5 s."""
    drops = {}
    for timeout in (0.5, 5.0):
        tr = fly(lost(edges=[edge("A2", "*", 60.0)], timeout_s=timeout,
                                   duration_s=80.0))
        drops[timeout] = first(tr, tr.heard[:, A3] < 2)
        assert drops[timeout] == pytest.approx(60.0 + timeout, abs=TICK_S)
    assert drops[5.0] - drops[0.5] == pytest.approx(4.5, abs=TICK_S)


def test_a_group_cut_off_follows_the_first_of_them():
    """Connectivity is rechecked online, along the graph: on a chain A1 → A2 → A3 (A3 hears
    only A2) the link A1 → A2 dies at 60 s. A3 still hears A2, but its news of A1 came only
    through A2 and stops: at 60 s + timeout both lose A1, and A3 follows A2."""
    tr = fly(lost(graph="chain", edges=[edge("A1", "A2", 60.0)]))
    hand = first(tr, tr.leader[:, A3] != A1)
    assert hand == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
    assert first(tr, tr.leader[:, A2] != A1) == hand
    k = tr.at(hand)
    assert np.all(tr.leader[k:, A2] == A2) and np.all(tr.leader[k:, A3] == A2)
    agree(tr, hand + 5.0, (A2, A3), 1.0)
    landed_together(tr, (A2, A3))



def test_the_succession_is_the_leader_then_scenario_order():
    """The scenario's leader is A2: when its radio dies (60 s) the next is A1, the first agent
    in scenario order, not A3; A1 leads A3 from where it is and they land together (A2, which
    lost its followers before the 460 m / 510 m / 560 m fleet had joined — descending, the
    gap closes at 3 − 2.41 = 0.6 m/s — lands alone on its own glide)."""
    # Table 4's altitudes: from the low starts A1 and A3 have too little time left to agree
    tr = fly(measured_scenario(leader="A2", edges=[edge("A2", "*", 60.0)]))
    hand = first(tr, tr.leader[:, A3] != A2)
    assert hand == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
    k = tr.at(hand)
    assert np.all(tr.leader[:k] == A2)
    assert np.all(tr.leader[k:, A1] == A1) and np.all(tr.leader[k:, A3] == A1)
    assert np.all(tr.leader[:, A2] == A2)
    landed_together(tr, (A1, A3))
    assert tr.outcome.termination[A2] == "landed"


def test_successive_losses_hand_over_down_the_order():
    """A1's radio dies at 60 s, A2's at 80 s: A2 leads A3 from 62 s, and from 82 s A3,
    the last, is its own leader; all three still land together (each re-anchored glide
    starts where the fleet agreed)."""
    tr = fly(lost(edges=[edge("A1", "*", 60.0), edge("A2", "*", 80.0)]))
    assert first(tr, tr.leader[:, A3] == A2) == pytest.approx(62.0, abs=TICK_S)
    assert first(tr, tr.leader[:, A3] == A3) == pytest.approx(82.0, abs=TICK_S)
    assert np.all(tr.leader[tr.at(82.0):] == [A1, A2, A3])
    landed_together(tr)


# -- leader-follower over links that do not reach the leader directly ------------------------
# (such a follower once flew the 3° line from its own initial condition, 50 m below the fleet)


def test_leader_follower_dead_link_keeps_the_fleet():
    """a, leader-follower: A1 → A3 dies at 50 s; A1 is still alive to A3 through A2's
    heartbeats, so no handover — and A3 must stay with the fleet (following what it hears, or
    at the least holding a glide from where it is: it was 0.9 m below A1 at 52 s), not dive to
    the glide from its own start 50 m below. 3 m: the 0.9 m at the hold, plus the join's 1.1 m
    tail (test_measured: leader-follower), with margin."""
    tr = fly(lost(mode="leader_follower", edges=[edge("A1", "A3", 50.0)]))
    assert np.all(tr.leader == A1)
    agree(tr, 40.0, (A1, A3), 3.0)
    landed_together(tr)


def test_leader_follower_over_a_chain():
    """Leader-follower on a chain A1 → A2 → A3: A3 never hears A1, only A2, who follows A1.
    A3 must follow the fleet (A2's state is A1's plus A2's offset, relayed one hop), like
    consensus on the same chain does (spread 0.008 s), not its own initial glide. From 45 s:
    A3's join runs a hop behind A2's (measured 2.6 m at 40 s, 1.4 m at 45 s, ≤ 1.45 m after)."""
    tr = fly(lost(mode="leader_follower", graph="chain"))
    agree(tr, 45.0, (A1, A2, A3), 3.0)
    landed_together(tr)


def test_six_agents_heartbeats_of_the_succession_only():
    """Six agents, complete graph (fleet_support: lanes 60 m apart, 260/160/210 m cycling):
    messages carry heartbeats of the first four of the succession only (measured.py). A1 lost
    at 60 s + timeout: A2 leads all five. The first four lost: nobody left to follow, each of
    A5 and A6 flies its own glide (they still land within the second: they had agreed).
    Flown on scenario1.v1 (no jerk bound): with v2's 1 m/s^3 jerk bound, measured feedback's
    consensus has not joined the six by the flare (2.7 m apart at 50 s, still 1.7 m at 90 s;
    the law has no feed-forward, measured.py) and A1 lost lands them 1.62 s apart (v1 0.375 s;
    v2 without the jerk bound 0.008 s) -- a limit of the coordination law, not of the
    heartbeats tested here."""
    for kills, leaders in ((("A1",), [A1, A2, A2, A2, A2, A2]),
                           (("A1", "A2", "A3", "A4"), [0, 1, 2, 3, 4, 5])):
        sc = fleet_scenario(6, "complete", base="scenario1.v1")
        sc = sc.replace(agents=tuple(dataclasses.replace(a, altitude_m=a.altitude_m - 300.0)
                                     for a in sc.agents))
        links = LinksConfig(rate_hz=40.0, edge=tuple(edge(k, "*", 60.0) for k in kills))
        sc = sc.replace(coordination=dataclasses.replace(sc.coordination, feedback="measured",
                                                         links=links))
        tr = fly(sc)
        hand = first(tr, np.any(tr.leader != A1, axis=1))
        assert hand == pytest.approx(60.0 + TIMEOUT_S, abs=TICK_S)
        assert np.all(tr.leader[tr.at(hand):tr.at(hand + 30.0)] == leaders)
        assert tr.outcome.termination == ["landed"] * 6
        assert tr.metrics["fleet"]["touchdown_spread_s"] < SPREAD_S


def test_a_lost_leader_in_the_real_world():
    """d, in scenario1-measured as shipped (its nominal sample: moderate turbulence, a 5 m/s
    headwind, sensor errors, 10 Hz links with 50 ms + 20 ms jitter and 2 % loss): A1's radio
    dies at 60 s. The last message was sent at 59.9 s (or a broadcast or two before, if lost):
    A2 takes over at 59.9 s + 2 s + one tick = 61.925 s at the latest (measured: 61.925 s); A2
    and A3 land within a second of each other (measured 0.18 s) and the verdict passes."""
    sc = load_scenario("scenario1-measured")
    links = dataclasses.replace(sc.coordination.links, edge=(edge("A1", "*", 60.0),))
    tr = fly(sc.replace(coordination=dataclasses.replace(sc.coordination, links=links)))
    hand = first(tr, tr.leader[:, A3] != A1)
    assert 61.925 - 0.2 - 1e-9 <= hand <= 61.925 + 1e-9
    k = tr.at(hand + 1.0)
    assert np.all(tr.leader[k:, A2] == A2) and np.all(tr.leader[k:, A3] == A2)
    landed_together(tr, (A2, A3))
    assert tr.metrics["fleet"]["verdict"]["passed"], tr.metrics["fleet"]["verdict"]["failures"]



def test_a_timeout_shorter_than_the_broadcast_period_is_an_error():
    """f, impossible values: with 10 Hz links a message arrives every 0.1 s, so a timeout of
    0.05 s drops every neighbour between two broadcasts (measured: A2 its own leader in 1000
    of 4001 controller ticks, its glide re-anchored each time). One line naming the field."""
    sc = measured_scenario(rate_hz=10.0)
    with pytest.raises(ScenarioError) as err:
        sc.replace(coordination=dataclasses.replace(sc.coordination, timeout_s=0.05))
    msg = str(err.value)
    assert "\n" not in msg and "coordination.timeout_s" in msg, msg

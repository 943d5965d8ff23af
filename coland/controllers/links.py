"""Links: what each agent hears of the others, message by message.

:class:`Network` carries the messages of one flight over the links that the graph and the
``[coordination.links]`` table (:mod:`coland.controllers.links_config`, re-exported here)
define: who holds which message of whom, and how old it is.

Readings and choices (the issue gives the fields, not their semantics):

* **Rate.** A sender broadcasts on a link every ``controller_rate / rate_hz`` controller ticks,
  at the ticks that are multiples of that period (tick 0 first; every sender in phase). The
  period must be a whole number of controller ticks.
* **Delay.** A message sent at controller tick k (time k/f, f the controller rate) arrives at
  k/f + ``latency_s`` + J, with J uniform in [0, ``jitter_s``] drawn per message, independently
  (so messages may overtake each other), quantised *up* to the next controller tick:
  d = ⌈(latency + J)·f − 10⁻⁹⌉ ticks (the 10⁻⁹ keeps 0.3 s · 40 Hz = 12.000000000000002 at 12
  ticks; a zero delay is delivered at the tick it was sent). Rounding up adds less than one tick,
  so the delivered delay's mean lies in [latency + jitter/2, latency + jitter/2 + 1/f) and its
  standard deviation within jitter/√12 ± 1/(2f). When latency·f and m = jitter·f are whole
  numbers, d − latency·f is uniform on {1, …, m} (m ≥ 1): mean latency + jitter/2 + 1/(2f),
  variance (m² − 1)/(12 f²).
* **Newest wins.** The receiver holds the last message *by send time*; an older message arriving
  after a newer one is dropped (counted ``stale``). ``held[i, j]`` is that payload, ``sent_tick[i,
  j]`` the tick it was sent, and its age is measured from its send time.
* **Loss.** Decided per message at its broadcast instant, ``independent`` or
  ``gilbert_elliott`` (its chain steps once per instant, sender alive or not; the
  parameterisation is :mod:`coland.controllers.links_config`'s).
* **Dead links, dead senders.** ``down_at_s`` ≥ 0: the link carries no message sent at or after
  that time (−1: never). A sender that is not ``alive`` sends nothing; messages already in the
  air still arrive. Either way the receiver keeps its last message, whose age then grows.
* **Seeds.** Link j → i draws from SplitMix64 (Steele, Lea & Flood 2014, the seeding generator
  of java.util.SplittableRandom; passes BigCrush) keyed with the first 64-bit word of
  ``SeedSequence(seed, spawn_key=(i, j, STREAM))`` (receiver, sender; the sensors use (i, 1),
  JSBSim (i,)). Draws 3k, 3k + 1, 3k + 2 of that stream (:func:`uniform`) are the loss, Markov
  and jitter uniforms of the link's broadcast instant k, whether or not its sender was alive or
  the link up: what a link does is a pure function of (seed, i, j, k), independent of the
  graph, of the other links and of who is alive. A counter-based stream, not a block of numpy
  draws per link, because 2450 links × a block of draws is megabytes that the per-tick kernel
  would walk through out of cache (measured: 50 → 28 µs per tick for 2450 links) and refills
  are a Python loop over thousands of generators.
* **Cost.** One compiled kernel per controller tick, O(links + messages delivered × width);
  the history ring (each sender's last messages) and each link's in-flight ring have
  power-of-two sizes so that indices are masks. Measured (best of 5 × 800 ticks, 40 Hz,
  8-column messages, complete graphs): 3 agents 1.5 µs per tick; 20 agents (380 links)
  8.6 µs ideal, 5.8 µs degraded (10 Hz, 0.3 s + 0.1 s jitter, 20 % Gilbert–Elliott); 50
  agents (2450 links) 46 µs ideal, 28 µs degraded. Ideal links deliver every message of every
  link at every tick, and the copy into ``held`` is then the cost: ~0.9 ns per delivered column
  (50 agents, 56 columns: 120 µs ideal, 23 µs at 10 Hz).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coland.controllers.jit import kernel
from coland.controllers.links_config import (
    ANY,
    MODELS,
    NEVER,
    EdgeOverride,
    LinkParams,
    LinksConfig,
)

__all__ = ["ANY", "MODELS", "NEVER", "STREAM", "EdgeOverride", "LinkParams", "LinkStats",
           "LinksConfig", "Network", "link_key", "uniform"]

STREAM = 3
"""The link streams' id in their seed: ``SeedSequence(seed, spawn_key=(i, j, STREAM))``."""

# --- the network ----------------------------------------------------------------------------

# integer columns of a link
_SRC, _DST, _PERIOD, _DOWN, _MODEL = range(5)
# float columns of a link
_LOSS, _PI, _PBG, _PGB, _LGOOD, _LBAD, _LAT, _JIT = range(8)


@dataclass(frozen=True)
class LinkStats:
    """What every link carried so far (arrays in link order: ``receiver[l]`` hears
    ``sender[l]``)."""

    receiver: np.ndarray   #: agent index
    sender: np.ndarray     #: agent index
    sent: np.ndarray       #: messages put on the link (sender alive, link up)
    delivered: np.ndarray  #: messages that arrived (stale ones included)
    stale: np.ndarray      #: arrived after a newer one, dropped
    mean_latency_s: np.ndarray  #: mean (arrival − send) of delivered messages; NaN: none
    std_latency_s: np.ndarray   #: their sample standard deviation; NaN: fewer than 2
    mean_age_s: np.ndarray      #: mean age of the held message over the ticks the receiver
    #: was alive and held one; NaN: never held

    @property
    def delivered_fraction(self) -> np.ndarray:
        """delivered / sent (NaN where nothing was sent)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.sent > 0, self.delivered / np.maximum(self.sent, 1), np.nan)

    def by_link(self, agent_ids: Sequence[str]) -> dict[str, dict[str, float]]:
        """Per link, keyed ``"A1->A2"`` (sender -> receiver): sent, delivered,
        delivered_fraction, mean_latency_s, mean_age_s."""
        frac = self.delivered_fraction
        return {f"{agent_ids[j]}->{agent_ids[i]}": {
            "sent": int(self.sent[k]), "delivered": int(self.delivered[k]),
            "delivered_fraction": float(frac[k]),
            "mean_latency_s": float(self.mean_latency_s[k]),
            "mean_age_s": float(self.mean_age_s[k])}
            for k, (i, j) in enumerate(zip(self.receiver, self.sender, strict=True))}


class Network:
    """The links of one flight: who holds which message of whom, and how old it is.

    Args:
        params: The ``[coordination.links]`` table; None: ideal links (a message every
            controller tick, no delay, no loss).
        agent_ids: Agents in scenario order.
        hears: n × n, ``hears[i, j] > 0``: agent i hears agent j (a link j → i; the diagonal is
            ignored).
        seed: The scenario's seed.
        controller_rate_hz: Controller ticks per second.
        width: Columns of a message (what a sender broadcasts).

    Call :meth:`exchange` once per controller tick, ticks 0, 1, 2, … after :meth:`reset`.
    """

    def __init__(self, params: LinksConfig | None, agent_ids: Sequence[str], hears: np.ndarray,
                 seed: int, controller_rate_hz: float, width: int) -> None:
        ids = list(agent_ids)
        n = len(ids)
        f = float(controller_rate_hz)
        if params is None:
            params = LinksConfig(rate_hz=f)
        bad = params.errors(ids, controller_rate_hz=f)
        if bad:
            raise ValueError("; ".join(bad))
        A = np.asarray(hears, dtype=float)
        if A.shape != (n, n):
            raise ValueError(f"hears: expected a {n} × {n} matrix, got shape {A.shape}")
        pairs = [(i, j) for i in range(n) for j in range(n) if i != j and A[i, j] > 0]
        L = len(pairs)
        self.n, self.width, self.rate_hz, self.seed = n, int(width), f, int(seed)
        self._I = np.zeros((L, 5), dtype=np.int64)
        self._F = np.zeros((L, 8))
        cache: dict[tuple[int, ...], LinkParams] = {}
        max_delay, cap = 0, 1
        self._key = np.zeros(L, dtype=np.uint64)
        for k, (i, j) in enumerate(pairs):
            which = tuple(e for e, o in enumerate(params.edge) if o.matches(ids[j], ids[i]))
            p = cache.get(which) or cache.setdefault(which, params._merged(which))
            period = round(f / p.rate_hz)
            down = 2**62 if p.down_at_s < 0 else math.ceil(p.down_at_s * f - 1e-9)
            ge = p.model == "gilbert_elliott"
            self._I[k] = (j, i, period, down, int(ge))
            pi, p_bg, p_gb = p.markov()
            lg, lb = (p.loss_good, p.loss_bad) if ge else (p.loss, p.loss)
            self._F[k] = (p.loss, pi, p_bg, p_gb, lg, lb, p.latency_s, p.jitter_s)
            d = _delay_ticks(p.latency_s + p.jitter_s, f)
            max_delay = max(max_delay, d)
            cap = max(cap, d // period + 1)
            if p.jitter_s > 0 or 0.0 < p.loss < 1.0:  # else it needs no random numbers
                self._key[k] = link_key(seed, i, j)
        # powers of two, so that the kernel's ring indices are masks, not divisions
        self._H = _pow2(max_delay + 1)  # sender history: a message is read <= max_delay later
        self._C = _pow2(cap)            # messages of one link in flight at once
        self.reset()

    @property
    def links(self) -> list[tuple[int, int]]:
        """(receiver, sender) of every link, in link order."""
        return [(int(i), int(j)) for j, i in self._I[:, :2]]

    def reset(self) -> None:
        """Forget every message: nothing held, nothing in flight, every link's chain unstarted
        (``held`` and ``sent_tick`` are cleared in place: references to them stay valid)."""
        n, w, L = self.n, self.width, len(self._I)
        if not hasattr(self, "held"):
            self.held = np.empty((n, n, w))
            self.sent_tick = np.empty((n, n), dtype=np.int64)
        self.held.fill(np.nan)
        self.sent_tick.fill(-1)
        self._hist = np.zeros((n, self._H, w))
        self._arrive = np.full((L, self._C), -1, dtype=np.int64)
        self._sent_at = np.zeros((L, self._C), dtype=np.int64)
        # per link: next broadcast tick, its instant's index, Markov state (-1: not started),
        # earliest arrival in flight (-1: none)
        self._S = np.zeros((L, 4), dtype=np.int64)
        self._S[:, 2:] = -1
        # sent, delivered, stale, Σ delay, Σ delay², Σ age [ticks]
        self._count = np.zeros((L, 6), dtype=np.int64)
        self._aged = np.zeros(L, dtype=np.int64)        # ticks counted in Σage
        self._last = -1

    def exchange(self, tick: int, payload: np.ndarray, alive: np.ndarray) -> None:
        """Controller tick ``tick``: every alive sender whose broadcast instant it is sends
        ``payload[j]`` (n × width) on its links; every message due by ``tick`` is delivered
        (the newest by send time is kept). ``alive`` (n,) bool: who may send (and whose held
        messages' ages count in the statistics)."""
        if self._last >= 0 and tick != self._last + 1:
            raise ValueError(f"exchange: tick {tick} after tick {self._last}; ticks are "
                             "consecutive (reset() starts again)")
        if self._last < 0:  # the first broadcast instants at or after the first tick
            per = self._I[:, _PERIOD]
            self._S[:, 1] = -(-tick // per)
            self._S[:, 0] = self._S[:, 1] * per
        self._last = tick
        _exchange(tick, np.ascontiguousarray(payload, dtype=np.float64),
                  np.ascontiguousarray(alive, dtype=np.bool_), self._I, self._F, self._key,
                  self.rate_hz, self._hist, self._arrive, self._sent_at, self._S,
                  self.held, self.sent_tick, self._count, self._aged)

    def age_s(self, tick: int) -> np.ndarray:
        """(n, n): age at ``tick`` of the message agent i holds from j [s]; inf: none yet."""
        with np.errstate(invalid="ignore"):
            return np.where(self.sent_tick >= 0, (tick - self.sent_tick) / self.rate_hz,
                            np.inf)

    def stats(self) -> LinkStats:
        """Counts and means per link so far."""
        c, f = self._count, self.rate_hz
        with np.errstate(invalid="ignore", divide="ignore"):
            m = np.maximum(c[:, 1], 1)
            lat = np.where(c[:, 1] > 0, c[:, 3] / m / f, np.nan)
            var = np.maximum(c[:, 4] / m - (c[:, 3] / m) ** 2, 0.0) * (m / np.maximum(m - 1, 1))
            std = np.where(c[:, 1] > 1, np.sqrt(var) / f, np.nan)
            age = np.where(self._aged > 0, c[:, 5] / np.maximum(self._aged, 1) / f, np.nan)
        return LinkStats(receiver=self._I[:, _DST].copy(), sender=self._I[:, _SRC].copy(),
                         sent=c[:, 0].copy(), delivered=c[:, 1].copy(), stale=c[:, 2].copy(),
                         mean_latency_s=lat, std_latency_s=std, mean_age_s=age)


def _delay_ticks(delay_s: float, rate_hz: float) -> int:
    """A delay in controller ticks, rounded up (within 10⁻⁹ of a tick)."""
    return max(0, math.ceil(delay_s * rate_hz - 1e-9))


def link_key(seed: int, receiver: int, sender: int) -> np.uint64:
    """The SplitMix64 key of link sender → receiver: the first 64-bit word of
    ``SeedSequence(seed, spawn_key=(receiver, sender, STREAM))``."""
    ss = np.random.SeedSequence(seed, spawn_key=(receiver, sender, STREAM))
    return ss.generate_state(1, np.uint64)[0]


_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@kernel
def uniform(key: np.uint64, n: int) -> float:
    """Draw ``n`` (0, 1, 2, …) of the SplitMix64 stream seeded with ``key``, in [0, 1)."""
    z = key + np.uint64(n + 1) * _GAMMA
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def _pow2(n: int) -> int:
    """The least power of two >= n."""
    return 1 << max(0, int(n) - 1).bit_length()


@kernel
def _exchange(tick: int, payload: np.ndarray, alive: np.ndarray, ints: np.ndarray,
              flt: np.ndarray, key: np.ndarray, rate: float, hist: np.ndarray,
              arrive: np.ndarray, sent_at: np.ndarray, S: np.ndarray, held: np.ndarray,
              sent_tick: np.ndarray, count: np.ndarray, aged: np.ndarray) -> None:
    """One controller tick of every link: send, then deliver what is due (see the module).
    Ring sizes (history, in flight) are powers of two: indices are masks."""
    mh = hist.shape[1] - 1
    mc = arrive.shape[1] - 1
    w = payload.shape[1]
    h = tick & mh
    for j in range(payload.shape[0]):
        for q in range(w):
            hist[j, h, q] = payload[j, q]
    for ln in range(ints.shape[0]):
        j = ints[ln, 0]
        i = ints[ln, 1]
        if tick == S[ln, 0]:
            k = S[ln, 1]
            S[ln, 0] = tick + ints[ln, 2]
            S[ln, 1] = k + 1
            kl = key[ln]
            p_loss = flt[ln, 0]
            if ints[ln, 4] == 1:  # Gilbert–Elliott: step the chain at every instant
                u = uniform(kl, 3 * k + 1)
                s = S[ln, 2]
                if s < 0:
                    bad = u < flt[ln, 1]
                elif s == 1:
                    bad = not u < flt[ln, 2]
                else:
                    bad = u < flt[ln, 3]
                S[ln, 2] = 1 if bad else 0
                p_loss = flt[ln, 5] if bad else flt[ln, 4]
            if alive[j] and tick < ints[ln, 3]:
                count[ln, 0] += 1
                if not uniform(kl, 3 * k) < p_loss:
                    delay = flt[ln, 6] + flt[ln, 7] * uniform(kl, 3 * k + 2)
                    d = int(math.ceil(delay * rate - 1e-9))
                    a = tick + max(d, 0)
                    c = k & mc
                    arrive[ln, c] = a
                    sent_at[ln, c] = tick
                    if S[ln, 3] < 0 or a < S[ln, 3]:
                        S[ln, 3] = a
        if 0 <= S[ln, 3] <= tick:
            nxt = -1
            for c in range(mc + 1):
                a = arrive[ln, c]
                if a < 0:
                    continue
                if a > tick:
                    if nxt < 0 or a < nxt:
                        nxt = a
                    continue
                s_t = sent_at[ln, c]
                count[ln, 1] += 1
                count[ln, 3] += a - s_t
                count[ln, 4] += (a - s_t) * (a - s_t)
                if s_t > sent_tick[i, j]:
                    sent_tick[i, j] = s_t
                    hs = s_t & mh
                    for q in range(w):
                        held[i, j, q] = hist[j, hs, q]
                else:
                    count[ln, 2] += 1
                arrive[ln, c] = -1
            S[ln, 3] = nxt
        if alive[i] and sent_tick[i, j] >= 0:
            count[ln, 5] += tick - sent_tick[i, j]
            aged[ln] += 1

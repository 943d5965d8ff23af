"""The link model's configuration: ``[coordination.links]`` and its ``[[edge]]`` overrides.

Every directed edge of the communication graph (i hears j) is a link j → i with its own
behaviour (:class:`LinkParams`): the table ``[coordination.links]`` (:class:`LinksConfig`) gives
the default and ``[[coordination.links.edge]]`` entries (:class:`EdgeOverride`, keys ``from`` =
sender, ``to`` = receiver, ``"*"`` = every agent) override single fields of single links, later
entries over earlier ones; a field an entry omits keeps what the table (or an earlier entry)
says. An override of a pair that is not an edge of the graph has no effect (the graph decides
who hears whom). What a link does with these values: :mod:`coland.controllers.links`.

**Loss.** ``independent``: each message is lost with probability ``loss``. ``gilbert_elliott``:
a two-state Markov chain per link, stepped once per broadcast instant, with loss probability
``loss_good`` / ``loss_bad`` in its states; p(bad→good) = 1/``burst_length`` (mean run length
of the bad state in messages), π_bad = (loss − loss_good)/(loss_bad − loss_good) and p(good→bad)
= π_bad·p_bg/(1 − π_bad), so ``loss`` is the stationary mean loss in both models. The chain
starts from its stationary distribution. p_gb ≤ 1 needs π_bad ≤ B/(B + 1), B = burst_length:
a mean loss higher than that cannot have runs that short, and is an error.

**Checks** (:meth:`LinksConfig.errors`, one line naming the field): a broadcast rate that is
not a whole fraction of the controller rate, ``down_at_s`` other than −1 or ≥ 0, an agent id in
``from``/``to`` that is not in the scenario, an edge from an agent to itself, a Gilbert–Elliott
field set while the model is ``independent`` (it would be ignored), and Gilbert–Elliott values
that no chain can have; every combination of overrides that some pair of agents gets is
checked, and the message names the last entry that applies. Ranges and NaN are the schema's
checks (the field metadata).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

from coland.controllers.config import choice, documented, ranged

NEVER = -1.0
"""``down_at_s`` of a link that never dies."""
MODELS = ("independent", "gilbert_elliott")
ANY = "*"

_LIMITS = {  # name -> (default, ranged() keywords, doc): shared by LinkParams and EdgeOverride
    "rate_hz": (10.0, {"lo": 0.0, "hi": 1000.0, "lo_open": True},
                "broadcast rate of the sender on this link (must divide the controller rate) "
                "[Hz]"),
    "latency_s": (0.0, {"lo": 0.0, "hi": 60.0}, "fixed delay of every message [s]"),
    "jitter_s": (0.0, {"lo": 0.0, "hi": 60.0},
                 "extra delay per message, uniform in [0, jitter_s] [s]"),
    "loss": (0.0, {"lo": 0.0, "hi": 1.0}, "mean fraction of messages lost"),
    "burst_length": (4.0, {"lo": 1.0, "hi": 1e6},
                     "gilbert_elliott: mean run of the bad state [messages]"),
    "loss_bad": (1.0, {"lo": 0.0, "hi": 1.0}, "gilbert_elliott: loss probability when bad"),
    "loss_good": (0.0, {"lo": 0.0, "hi": 1.0}, "gilbert_elliott: loss probability when good"),
    "down_at_s": (NEVER, {"lo": NEVER, "hi": 1e6},
                  "the link dies at this time (-1: never) [s]"),
}
_MODEL_DOC = "loss model: independent or gilbert_elliott (bursty)"
_GE_ONLY = ("burst_length", "loss_bad", "loss_good")


def _given(name: str) -> object:
    default, kw, doc = _LIMITS[name]
    return ranged(default, doc=doc, **kw)


def _override(name: str) -> object:
    _, kw, doc = _LIMITS[name]
    return ranged(None, doc=doc + " (omitted: the table's)", **kw)


@dataclass(frozen=True)
class LinkParams:
    """How one directed link behaves: broadcast rate, delay, loss, and when it dies."""

    rate_hz: float = _given("rate_hz")
    latency_s: float = _given("latency_s")
    jitter_s: float = _given("jitter_s")
    loss: float = _given("loss")
    model: str = choice("independent", MODELS, doc=_MODEL_DOC)
    burst_length: float = _given("burst_length")
    loss_bad: float = _given("loss_bad")
    loss_good: float = _given("loss_good")
    down_at_s: float = _given("down_at_s")

    def markov(self) -> tuple[float, float, float]:
        """(π_bad, p_bg, p_gb) of the Gilbert–Elliott chain (zeros for ``independent``)."""
        if self.model != "gilbert_elliott" or self.loss_bad == self.loss_good:
            return 0.0, 0.0, 0.0
        pi = (self.loss - self.loss_good) / (self.loss_bad - self.loss_good)
        p_bg = 1.0 / self.burst_length
        p_gb = 1.0 if pi >= 1.0 else min(1.0, pi * p_bg / (1.0 - pi))
        return pi, p_bg, p_gb

    def link_errors(self, controller_rate_hz: float | None, prefix: str,
                    given: Sequence[str] | None = None) -> list[str]:
        """What makes these values impossible (``given``: the fields a message may name as the
        culprit, default all)."""
        def name(f: str, *alts: str) -> str:
            for c in (f, *alts):
                if given is None or c in given:
                    return prefix + c
            return prefix + f
        out = []
        q = 1.0 if controller_rate_hz is None else controller_rate_hz / self.rate_hz
        if q < 1.0 - 1e-9 or abs(q - round(q)) > 1e-9 * q:
            out.append(f"{name('rate_hz')}: {self.rate_hz:g} Hz does not divide the controller "
                       f"rate {controller_rate_hz:g} Hz (a broadcast every whole number of "
                       "controller ticks)")
        if -1.0 < self.down_at_s < 0.0:
            out.append(f"{name('down_at_s')}: must be -1 (never) or a time >= 0 "
                       f"(got {self.down_at_s:g})")
        if self.model == "independent":
            changed = [f for f in _GE_ONLY if getattr(self, f) != _LIMITS[f][0]
                       and (given is None or f in given)]
            if changed:
                out.append(f"{prefix}{changed[0]}: has no effect with model 'independent' "
                           "(set model = \"gilbert_elliott\" or remove it)")
            return out
        lo, hi = self.loss_good, self.loss_bad
        if lo > hi:
            out.append(f"{name('loss_good', 'loss_bad')}: loss_good {lo:g} exceeds loss_bad "
                       f"{hi:g}")
        elif not lo <= self.loss <= hi:
            out.append(f"{name('loss', 'loss_good', 'loss_bad')}: the mean loss {self.loss:g} "
                       f"must lie within [loss_good, loss_bad] = [{lo:g}, {hi:g}]")
        elif lo < hi:
            pi = (self.loss - lo) / (hi - lo)
            b = self.burst_length
            if pi > b / (b + 1.0) + 1e-12:
                out.append(f"{name('loss', 'burst_length', 'loss_bad')}: a mean loss of "
                           f"{self.loss:g} needs the bad state {pi:.3g} of the time, more than "
                           f"bursts of {b:g} messages allow (at most {b / (b + 1.0):.3g}); "
                           "raise burst_length or loss_bad")
        return out


@dataclass(frozen=True)
class EdgeOverride:
    """``[[coordination.links.edge]]``: other values for the links from ``from`` to ``to``
    (``"*"``: every agent); omitted fields keep the table's."""

    from_: str = documented(ANY, doc="sending agent id ('*': every agent); written `from` "
                                     "in a file (the Python field is from_)")
    to: str = documented(ANY, doc="receiving agent id ('*': every agent)")
    rate_hz: float | None = _override("rate_hz")
    latency_s: float | None = _override("latency_s")
    jitter_s: float | None = _override("jitter_s")
    loss: float | None = _override("loss")
    model: str | None = choice(None, MODELS, doc=_MODEL_DOC + " (omitted: the table's)")
    burst_length: float | None = _override("burst_length")
    loss_bad: float | None = _override("loss_bad")
    loss_good: float | None = _override("loss_good")
    down_at_s: float | None = _override("down_at_s")

    def matches(self, sender: str, receiver: str) -> bool:
        """Whether this entry applies to the link ``sender`` → ``receiver``."""
        return self.from_ in (ANY, sender) and self.to in (ANY, receiver)

    def given(self) -> tuple[str, ...]:
        """The link fields this entry sets."""
        return tuple(f.name for f in fields(LinkParams) if getattr(self, f.name) is not None)


@dataclass(frozen=True)
class LinksConfig(LinkParams):
    """``[coordination.links]``: every link's behaviour (the fields below), and
    ``[[coordination.links.edge]]`` overrides of single edges (``from``, ``to``, same fields)."""

    edge: tuple[EdgeOverride, ...] = documented(
        default_factory=tuple, doc="overrides of single links, later entries win")

    @property
    def default(self) -> LinkParams:
        """The table's own values, without the overrides."""
        return LinkParams(**{f.name: getattr(self, f.name) for f in fields(LinkParams)})

    def params(self, sender: str, receiver: str) -> LinkParams:
        """The behaviour of the link ``sender`` → ``receiver`` (the table, then every matching
        override in order)."""
        return self._merged(tuple(k for k, e in enumerate(self.edge)
                                  if e.matches(sender, receiver)))

    def _merged(self, which: tuple[int, ...]) -> LinkParams:
        p = self.default
        for k in which:
            e = self.edge[k]
            p = replace(p, **{f: getattr(e, f) for f in e.given()})
        return p

    def errors(self, agent_ids: Sequence[str], prefix: str = "coordination.links.",
               controller_rate_hz: float | None = None) -> list[str]:
        """What makes this table unflyable for these agents, one line per problem naming the
        field (the field ranges are the schema's to check). The broadcast rates are checked
        against ``controller_rate_hz`` when it is given (the scenario's ``rate_hz /
        controller.rate_divisor``)."""
        if not isinstance(prefix, str):
            raise TypeError("LinksConfig.errors(agent_ids, prefix, controller_rate_hz=...): "
                            f"prefix must be a string, got {prefix!r}")
        ids = list(agent_ids)
        out = self.default.link_errors(controller_rate_hz, prefix)
        for k, e in enumerate(self.edge):
            for key, v in (("from", e.from_), ("to", e.to)):
                if v != ANY and v not in ids:
                    out.append(f"{prefix}edge[{k}].{key}: {v!r} is not an agent id "
                               f"(agents: {', '.join(ids)})")
            if e.from_ == e.to != ANY:
                out.append(f"{prefix}edge[{k}].to: {e.to!r} is also its sender (an agent has "
                           "no link to itself)")
        if out or not self.edge:
            return out
        # every combination of overrides that some pair of agents gets, checked once
        seen: set[tuple[int, ...]] = set()
        for s in ids:
            for r in ids:
                which = tuple(k for k, e in enumerate(self.edge) if s != r and e.matches(s, r))
                if not which or which in seen:
                    continue
                seen.add(which)
                last = which[-1]
                bad = self._merged(which).link_errors(
                    controller_rate_hz, f"{prefix}edge[{last}].", self.edge[last].given())
                if bad:
                    return [bad[0] + f" (link {s} -> {r})"]
        return out

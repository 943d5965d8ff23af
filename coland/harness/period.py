"""The FDM steps of one controller period, agent by agent (agent-major).

**Why.** Between two controller ticks the commands are held, and one agent's FDM does not
depend on another's, so the order in which the N FGFDMExec instances take their
``rate_divisor`` steps is free. Tick by tick (every agent one step, then every agent the next)
each step finds its instance's working set evicted by the N − 1 others: measured on this
machine's Xeon (4 MiB L2 per core), a JSBSim step of our aircraft costs 4.7–4.9 µs with 3–10
instances stepped round-robin, 7.0 µs with 20 and 10.5 µs with 50 (+120 %); three steps of one
instance in a row, 6.0 µs with 20 and 6.5 µs with 50 (``bench/bench_fleet.py`` then gives the
whole flight's cost per agent-tick). So each agent runs through the whole period, its contact
flag checked after every step (it stops at its first contact), before the next agent starts.

**What stays exactly as tick by tick.** The simulator (:meth:`Simulator._agent_major
<coland.harness.simulator.Simulator>`) replays the period afterwards in tick order: the
telemetry rows of ticks between controller ticks (their state and extras read here, at each
agent's own tick, into per-tick copies of the snapshots), then at each tick the contacts in
agent order, with the same calls as tick by tick (the recorder's rows, the reference's
``agent_ended``, the snapshots X and XE left as tick by tick leaves them). The state before each
step of an agent below the near-ground height is kept here, as tick by tick keeps it. Faults
and gusts fire per tick, across agents (:mod:`coland.harness.events`): while one is still to come
or a jam still moves, the simulator steps tick by tick. The shipped scenarios and the
turbulence scenarios write the same telemetry bytes either way (``cmp``), and
``tests/harness/test_fleet_scale.py`` compares both orders on contacts, near-ground rows, logs
between controller ticks, sensors and a time limit inside a period.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from coland.harness.fdm import GET_DOUBLE, BatchIO


def step_agent_major(active: Sequence[int], steppers: Sequence[Callable[[], object]],
                     contacts: Sequence[object], one: Sequence[BatchIO], t0: int, last: int,
                     staged: dict[int, tuple[np.ndarray, np.ndarray]], low: Sequence[int],
                     Xpre: np.ndarray, XEpre: np.ndarray) -> dict[int, list[int]]:
    """Step each agent of ``active`` (its ``steppers`` and contact nodes ``contacts``, aligned)
    through the ticks t0 … last − 1, or to its first contact. Before the step of a tick in
    ``staged`` the agent's state and extras go into that tick's (X, XE) copies; before every
    step of an agent in ``low``, into ``Xpre``/``XEpre`` (``one[i]``: agent i's own I/O).
    Returns tick → the agents that touched in its step (in ``active`` order)."""
    hit: dict[int, list[int]] = {}
    ticks = range(t0, last)
    if not staged and not low:  # the common case: nothing to read between the steps
        for i, run, node in zip(active, steppers, contacts, strict=True):
            for t in ticks:
                run()
                if GET_DOUBLE(node) > 0.0:
                    hit.setdefault(t, []).append(i)
                    break
        return hit
    lows = set(low)
    for i, run, node in zip(active, steppers, contacts, strict=True):
        io, near = one[i], i in lows
        for t in ticks:
            if t in staged:
                io.read_state(staged[t][0])
                io.read_extra(staged[t][1])
            if near:
                io.read_state(Xpre)
                io.read_extra(XEpre)
            run()
            if GET_DOUBLE(node) > 0.0:
                hit.setdefault(t, []).append(i)
                break
    return hit

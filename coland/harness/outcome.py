"""What a flight reports: per step (:class:`StepResult`, the Gymnasium-style step contract of
:class:`coland.harness.simulator.Simulator`) and at its end (:class:`Outcome`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coland.harness.trim import TrimPoint


@dataclass
class Outcome:
    """What a flight ended with, per agent (in scenario order)."""

    termination: list[str]
    end_tick: list[int]
    trims: list[TrimPoint]
    min_obstacle_clearance_m: list[float | None] = field(default_factory=list)
    #: per ``scenario.faults`` entry: the tick it struck at (None: it never struck)
    fault_ticks: list[int | None] = field(default_factory=list)
    #: per ``scenario.atmosphere.gusts`` entry, per agent: the tick it started on that agent
    #: (None: not on that agent, or never)
    gust_ticks: list[list[int | None]] = field(default_factory=list)


@dataclass(frozen=True)
class StepResult:
    """What one ``Simulator.step()`` reports, per agent in scenario order.

    ``terminated[i]``: agent i's flight ended by itself (landed, crash, strike, divergence);
    ``truncated[i]``: it was stopped by the time limit; ``status[i]``: ``flying`` or the
    termination reason. ``done``: no agent flies any more (the run is over).
    """

    tick: int
    time_s: float
    status: tuple[str, ...]
    terminated: np.ndarray
    truncated: np.ndarray

    @property
    def done(self) -> bool:
        """Whether every agent's flight has ended."""
        return bool(np.all(self.terminated | self.truncated))

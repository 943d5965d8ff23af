"""What every controller of the stack looks like, and the actuator limits.

A controller is stepped at its own rate (a divisor of the base rate, checked by the harness)
with the batched state ``X`` and reference ``R`` of all agents, and writes the command columns it
owns into ``U`` in place. ``reset`` is given the agents' trim commands at the initial condition;
the equilibrium at the current height comes with the reference (``signals.ELEV_TRIM``, ...).
A controller with a ``telemetry()`` method (n_agents × k values) and a ``TELEMETRY`` tuple of
k column names gets those columns logged.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.jit import kernel

SURFACE_LIMIT_RAD = math.radians(20.0)  # elevator and TVC: the paper's Table 2 (±20°)
#: lower and upper bound of every command column (layout ``signals.CMD``)
CMD_LOWER = np.array([-SURFACE_LIMIT_RAD, -SURFACE_LIMIT_RAD, 0.0, -SURFACE_LIMIT_RAD,
                      -SURFACE_LIMIT_RAD, 0.0])
CMD_UPPER = -CMD_LOWER
CMD_UPPER[sig.THROTTLE] = 1.0
CMD_UPPER[sig.SPEEDBRAKE] = 1.0
assert len(CMD_LOWER) == len(sig.CMD)


class Controller(Protocol):
    """A batched controller: owns some columns of the command matrix."""

    def reset(self, trim: np.ndarray) -> None:
        """Start a run; ``trim`` is the (n_agents × len(CMD)) trim command matrix at the IC."""

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write this controller's command columns of ``U`` from state ``X``, reference ``R``."""


@kernel
def _clip(U: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    for i in range(U.shape[0]):
        for k in range(U.shape[1]):
            U[i, k] = min(max(U[i, k], lo[k]), hi[k])


def clip_kernel(U: np.ndarray) -> np.ndarray:
    """Saturate a command matrix at the actuator limits (in place; returns ``U``)."""
    _clip(U, CMD_LOWER, CMD_UPPER)
    return U

"""What every controller of the stack looks like, and the actuator limits.

A controller is stepped at its own rate (a divisor of the base rate, checked by the harness)
with the batched state ``X`` and reference ``R`` of all agents, and writes the command columns it
owns into ``U`` in place. ``reset`` is given the agents' trim commands and their trim schedule.
A controller with a ``telemetry()`` method (n_agents × k values) and a ``TELEMETRY`` tuple of
k column names gets those columns logged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import signals as sig
from .jit import kernel

SURFACE_LIMIT_RAD = math.radians(20.0)  # elevator and TVC: the paper's Table 2 (±20°)
#: lower and upper bound of every command column (layout ``signals.CMD``)
CMD_LOWER = np.array([-SURFACE_LIMIT_RAD, -SURFACE_LIMIT_RAD, 0.0, -SURFACE_LIMIT_RAD,
                      -SURFACE_LIMIT_RAD])
CMD_UPPER = -CMD_LOWER
CMD_UPPER[sig.THROTTLE] = 1.0


@dataclass(frozen=True)
class TrimSchedule:
    """JSBSim's trim along the descent, per agent, for gain/trim scheduling.

    ``h_m`` (k,) ascending heights; ``elevator_rad``, ``alpha_rad``, ``throttle`` (n_agents × k)
    the trim at each height for the agent's own speed and flight-path angle.
    """

    h_m: np.ndarray
    elevator_rad: np.ndarray
    alpha_rad: np.ndarray
    throttle: np.ndarray


class Controller(Protocol):
    """A batched controller: owns some columns of the command matrix."""

    def reset(self, trim: np.ndarray, schedule: TrimSchedule | None = None) -> None:
        """Start a run; ``trim`` is the (n_agents × len(CMD)) trim command matrix at the initial
        condition, ``schedule`` the trim along the descent."""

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


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles [rad] to [−π, π)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi

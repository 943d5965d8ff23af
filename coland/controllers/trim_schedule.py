"""The equilibrium along the descent: JSBSim's trim at evenly spaced heights, per agent.

The harness computes it (controllers never run JSBSim) and hands it to the reference layer,
which puts the trim elevator and trim α at each agent's current height into the reference, so
every controller works in increments around the equilibrium of the moment, and the control
effort J1 = ∫(δe − δe_trim)² dt counts from it (the paper's δ_ele are "angle changes").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coland.controllers.jit import kernel


@dataclass(frozen=True)
class TrimSchedule:
    """Per agent i: trim at heights lo_m[i] + step_m[i]·k, k = 0…count[i]−1 (the top one is the
    agent's IC height, where the trim equals the IC trim exactly). Tables are n × max(count)."""

    lo_m: np.ndarray
    step_m: np.ndarray
    count: np.ndarray
    elevator_rad: np.ndarray
    alpha_rad: np.ndarray


@kernel
def lookup(lo: np.ndarray, step: np.ndarray, count: np.ndarray, table: np.ndarray, i: int,
           h: float) -> float:
    """Agent i's scheduled value at height h: linear interpolation, held beyond the ends."""
    k = count[i]
    u = (h - lo[i]) / step[i]
    if u <= 0.0:
        return table[i, 0]
    if u >= k - 1:
        return table[i, k - 1]
    j = min(int(u), k - 2)
    t = u - j
    return table[i, j] + t * (table[i, j + 1] - table[i, j])

"""Reinforcement learning over the simulator (the optional extra ``coland[rl]``).

:func:`parallel_env` builds a PettingZoo ``ParallelEnv`` with one agent per aircraft of a
scenario; its observation, action, reward and termination are documented in
:mod:`coland.rl.env`. Nothing else in ``coland`` imports this package, so ``pettingzoo`` and
``gymnasium`` are needed only here.
"""

from coland.rl.env import (
    OBS_SCALE,
    OBSERVATION,
    ActionController,
    LandingParallelEnv,
    RewardWeights,
    parallel_env,
)

__all__ = ["OBSERVATION", "OBS_SCALE", "ActionController", "LandingParallelEnv",
           "RewardWeights", "parallel_env"]

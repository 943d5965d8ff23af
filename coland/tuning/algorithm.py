"""NSGA-II of Table 3: the settings (validated) and the algorithm they make.

Settings (Table 3; every one is a ``coland optimize`` option): population 60, 1000
generations, SBX crossover η_c = 15 applied to a mating with probability 0.9 (the paper gives
no crossover probability; 0.9 is the usual NSGA-II value and pymoo's default) and each variable
exchanged with probability 0.5 (pymoo's SBX default), polynomial mutation η_m = 15 with
probability 0.10 *per variable* (every offspring is eligible: ``PM(prob=1.0, prob_var=0.1)``),
duplicates eliminated, uniform random initial population within the spec bounds, except for the
rows given as ``initial`` (:class:`SeededSampling`: known vectors first, then pymoo's uniform
random rows from the same seeded stream). Table 3's "M_p 0.06" has no stated meaning and is not
used.

The algorithm has no termination here: the driver (:mod:`.optimize`) sets it with the seed on
``setup`` (what ``minimize()`` does; never via ``NSGA2(termination=...)``, which pymoo
overwrites).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling


class OptimizeError(ValueError):
    """Invalid settings or an unusable run folder; the message names the field or file."""


@dataclass(frozen=True)
class Settings:
    """NSGA-II settings (Table 3) and the seed. :meth:`check` validates them."""

    pop_size: int = 60
    n_gen: int = 1000
    eta_c: float = 15.0
    eta_m: float = 15.0
    prob_mutation_var: float = 0.10
    prob_crossover: float = 0.9
    seed: int = 0

    def check(self) -> Settings:
        """Return self, or raise OptimizeError naming the first invalid field."""
        for name, lo in (("pop_size", 2), ("n_gen", 1), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise OptimizeError(f"{name}: expected an integer >= {lo}, got {v!r}")
        for name, lo, hi in (("eta_c", 1.0, 100.0), ("eta_m", 1.0, 100.0),
                             ("prob_mutation_var", 0.0, 1.0), ("prob_crossover", 0.0, 1.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (
                    math.isfinite(v) and lo <= v <= hi):
                raise OptimizeError(f"{name}: expected a number in [{lo}, {hi}], got {v!r}")
        return self


class SeededSampling(FloatRandomSampling):
    """The first population: the rows of ``initial`` (already in the bounds), then uniform
    random rows (pymoo's :class:`FloatRandomSampling`, same random stream) up to the size."""

    def __init__(self, initial: np.ndarray) -> None:
        super().__init__()
        self.initial = np.atleast_2d(np.asarray(initial, dtype=float))

    def _do(self, problem: Any, n_samples: int, *args: Any, random_state: Any = None,
            **kwargs: Any) -> np.ndarray:
        k = min(len(self.initial), n_samples)
        rest = super()._do(problem, n_samples - k, *args, random_state=random_state, **kwargs)
        return np.vstack([self.initial[:k], rest])


def make_algorithm(settings: Settings, initial: np.ndarray | None = None) -> NSGA2:
    """NSGA-II with ``settings`` (no termination here: it is set on :meth:`setup`); ``initial``
    rows (k × n_var, k ≤ pop_size) start the first population (:class:`SeededSampling`)."""
    s = settings.check()
    if initial is not None and len(initial) > s.pop_size:
        raise OptimizeError(f"initial: {len(initial)} vectors for a population of "
                            f"{s.pop_size}")
    sampling = (FloatRandomSampling() if initial is None or len(initial) == 0
                else SeededSampling(initial))
    return NSGA2(pop_size=s.pop_size, sampling=sampling,
                 crossover=SBX(prob=s.prob_crossover, prob_var=0.5, eta=s.eta_c),
                 mutation=PM(prob=1.0, prob_var=s.prob_mutation_var, eta=s.eta_m),
                 eliminate_duplicates=True)


__all__ = ["OptimizeError", "SeededSampling", "Settings", "make_algorithm"]

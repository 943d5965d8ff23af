"""The fuzzy allocator's configuration (``[controller.fuzzy]``): its outer loop, its damper, its
backend and the 10 fuzzy-set parameters (:data:`FuzzyParams`, bounds from ``spec.VARIABLES``,
the one place they are defined).

The parameters may be pinned by name and content hash: ``params = "tuned"`` with
``params_sha256 = "…"`` flies the shipped vector and fails to load if that vector ever changes
(a shipped scenario must not change behaviour under its name; a new behaviour is a new scenario
version, ``coland/scenarios/README.md``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from coland.controllers.config import choice, documented, ranged
from coland.controllers.fuzzy import spec
from coland.controllers.fuzzy.allocator import BACKENDS
from coland.controllers.fuzzy.moment import ALLOCATIONS, THRUST_MAX_N, TVC_REF_THRUST_N

FuzzyParams = dataclasses.make_dataclass(
    "FuzzyParams",
    [(v.name, float, field(metadata={"lo": v.lower, "hi": v.upper, "doc": v.doc}))
     for v in spec.VARIABLES],
    frozen=True)
FuzzyParams.__doc__ = ("The 10 fuzzy-set parameters (``spec.VARIABLES``, in that order), each "
                       "within its bounds.")
FuzzyParams.__module__ = __name__


def params_vector(p: Any) -> list[float]:
    """The decision vector (spec order) of a :data:`FuzzyParams`."""
    return [getattr(p, n) for n in spec.NAMES]


def params_from_vector(x: Any) -> Any:
    """A :data:`FuzzyParams` from a decision vector (spec order); ValueError naming the
    variable when it is out of bounds or not finite (``spec.check_vector``)."""
    a = spec.check_vector(np.asarray(x, dtype=float))
    if len(a) != 1:
        raise ValueError(f"expected one vector of {len(spec.NAMES)} fuzzy parameters")
    return FuzzyParams(**{n: float(v) for n, v in zip(spec.NAMES, a[0], strict=True)})


def default_params() -> Any:
    """The default controller's parameters: the shipped vector :data:`spec.DEFAULT_NAME`."""
    return params_from_vector(spec.shipped_vector(spec.DEFAULT_NAME))


@dataclass(frozen=True)
class FuzzyConfig:
    """The fuzzy control allocator: outer altitude loop (as the baseline's) and the FIS sets.

    γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit_deg); the FIS inputs are the
    deviations from it (``controllers/fuzzy/spec.py``). ``k_q_s``: the pitch-rate damper under
    the allocator (δe += k_q q; the paper's FIS see no pitch rate). ``backend``: ``fast``
    (compiled, exact, default), ``surface`` (each FIS tabulated exactly and interpolated,
    within 0.01° of ``fast``: ``fuzzy/surface.py``) or ``skfuzzy`` (the reference, ~10⁴× slower).
    ``params_name``: the shipped set the parameters were taken from (``tuned2``, ``tuned``,
    ``hand-tuned``)
    or empty when given as values; ``params_sha256``: when not empty, the content hash the
    parameters must have (``spec.vector_sha256``). ``allocation``: ``angle`` (the paper's)
    or ``moment`` (the FIS outputs mean pitching moments, ``controllers/fuzzy/moment.py``, with
    its fields ``tvc_ref_thrust_n``, ``thrust_max_n``, ``tvc_min_ratio``).
    """

    # k_h_degpm, k_q_s, tvc_ref_thrust_n (moment.py) and coordination.gamma_lead_s are the
    # gains the default vector tuned2 flies (its file's provenance.scenario_fields, exactly; a
    # test checks they agree): those it was tuned with, except the damper k_q_s, kept at 0.5 s
    # (the optimiser's 0.24 s lost α in turbulence: the file's provenance.adjusted). tuned and
    # hand-tuned flew k_h 0.3, k_q 0.5, T_ref 120 and lead 1.0: files before v3 pin those.
    k_h_degpm: float = ranged(0.8518956796438568, 0.0, 10.0,
                              doc="altitude error → γ command [deg/m]")
    gamma_cmd_limit_deg: float = ranged(4.0, 0.0, 30.0, lo_open=True,
                                        doc="bound of the γ command's correction [deg]")
    backend: str = choice("surface", BACKENDS, doc="fuzzy inference engine")
    k_q_s: float = ranged(0.5, 0.0, 100.0,
                          doc="pitch-rate damper under the allocator [s]")
    params: FuzzyParams = documented(  # type: ignore[valid-type]
        default_factory=default_params, doc="the 10 fuzzy-set parameters")
    params_name: str = documented(spec.DEFAULT_NAME,
                                  doc="shipped set the parameters come from, or ''")
    params_sha256: str = documented("", doc="content hash the parameters must have, or ''")
    allocation: str = choice("moment", ALLOCATIONS,
                             doc="angle: the TVC FIS output is a nozzle angle (the paper's); "
                                 "moment: a pitching moment, δT = M/(l T) (fuzzy/moment.py)")
    tvc_ref_thrust_n: float = ranged(TVC_REF_THRUST_N, 0.0, 1000.0, lo_open=True,
                                     doc="moment allocation: thrust at which the TVC FIS "
                                         "output's angle is its moment, M = l T_ref ΔδT [N]")
    thrust_max_n: float = ranged(THRUST_MAX_N, 0.0, 10000.0, lo_open=True,
                                 doc="moment allocation: the allocator's engine map, thrust = "
                                     "throttle × this [N] (aircraft file)")
    tvc_min_ratio: float = ranged(0.02, 0.0, 1.0,
                                  doc="moment allocation: below this ratio of the nozzle's to "
                                      "the elevator's N·m per degree the nozzle holds trim and "
                                      "the elevator takes its moment [-]")

    @property
    def vector(self) -> np.ndarray:
        """The parameters as a decision vector (spec order)."""
        return np.array(params_vector(self.params))

    @property
    def sha256(self) -> str:
        """The content hash of the parameters (``spec.vector_sha256``)."""
        return spec.vector_sha256(self.vector)

    def errors(self, prefix: str) -> list[str]:
        """What is inconsistent in this config (field names prefixed by ``prefix``)."""
        out = []
        if self.params_name and self.params_name not in spec.SHIPPED:
            out.append(f"{prefix}params_name: must be one of {', '.join(spec.SHIPPED)} or "
                       f"empty (got {self.params_name!r})")
        elif self.params_name and not np.array_equal(self.vector,
                                                     spec.shipped_vector(self.params_name)):
            out.append(f"{prefix}params: differ from the shipped {self.params_name!r} set that "
                       f"params_name names (set params_name = '' for other values)")
        if self.allocation == "angle":
            for name in _MOMENT_FIELDS:
                if getattr(self, name) != _DEFAULTS[name]:
                    out.append(f"{prefix}{name}: only allocation = 'moment' uses it "
                               f"(allocation is 'angle'); remove it")
        if self.params_sha256 and self.params_sha256 != self.sha256:
            what = f"the shipped {self.params_name!r} vector" if self.params_name else \
                "the parameters"
            out.append(f"{prefix}params_sha256: {what} has hash {self.sha256}, the scenario "
                       f"pins {self.params_sha256}: the vector changed; a new behaviour needs a "
                       "new scenario version")
        return out

    def build(self) -> Any:
        """The allocator this config describes."""
        from coland.controllers.fuzzy.allocator import FuzzyAllocator
        from coland.controllers.fuzzy.moment import MomentAllocation

        moment = MomentAllocation(self.tvc_ref_thrust_n, self.thrust_max_n, self.tvc_min_ratio)
        return FuzzyAllocator(self.vector, self.k_h_degpm, self.gamma_cmd_limit_deg,
                              backend=self.backend, k_q_s=self.k_q_s,
                              allocation=self.allocation, moment=moment)


_MOMENT_FIELDS = ("tvc_ref_thrust_n", "thrust_max_n", "tvc_min_ratio")
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(FuzzyConfig)}

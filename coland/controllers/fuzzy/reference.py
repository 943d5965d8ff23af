"""Reference FIS backend: the paper's Mamdani systems evaluated by scikit-fuzzy itself.

:func:`evaluate_reference` has the contract of ``engine.evaluate`` (one output per parameter row;
row r uses the sets of row r; inputs outside the universe are clipped to it; 0.0 when no rule
fires) but computes every output with ``skfuzzy.control`` 0.5.0: an ``Antecedent`` pair and a
``Consequent`` whose terms *are* the sampled arrays of :func:`spec.sample` (assigned, not
recomputed), the 49 rules of ``fis.rules`` with skfuzzy's defaults (``np.fmin`` AND, clipping
implication, ``np.fmax`` accumulation), centroid defuzzification, and a
``ControlSystemSimulation`` with ``clip_to_bounds=True``. It is not a re-implementation: it is
the yardstick the fast backend is tested against (to 1e-9, ``tests/controllers``), so it must
stay as close to plain skfuzzy usage as possible.

It is slow (tens of ms per output). Two things keep tests tolerable without changing any
number: the systems are cached per row content (:data:`_CACHE_SIZE` most recent), and
:class:`_CachedOrderSystem` keeps the rule order that ``ControlSystem.rules`` would otherwise
recompute from the rule graph on every access (measured: README, design notes); the order is
the one skfuzzy computes, and with max accumulation the order cannot change the result anyway.

skfuzzy is imported lazily, inside the functions: importing it pulls in matplotlib, which
``coland/controllers`` must not import at import time. ``MPLCONFIGDIR`` is pointed at a
temporary directory first (when unset) so that matplotlib writes nothing into the user's home.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import warnings
from collections import OrderedDict
from typing import Any

import numpy as np

from coland.controllers.fuzzy import spec

#: How many per-row systems are kept (a row's system is rebuilt when it was evicted).
_CACHE_SIZE = 64
_systems: OrderedDict[bytes, Any] = OrderedDict()


def evaluate_reference(s: spec.Sampled, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Evaluate the sampled FIS ``s`` through scikit-fuzzy, one output per parameter row.

    Args:
        s: the sampled sets of one FIS for n parameter rows (:func:`spec.sample`).
        x1: input 1 per row, shape (n,). Values outside the row's universe (±inf included) are
            clipped to it (skfuzzy's ``clip_to_bounds``).
        x2: input 2 per row, shape (n,).

    Returns:
        Array (n,) of crisp outputs. 0.0 for a row where no rule fires (skfuzzy then finds an
        empty output membership and, being lenient, leaves the output unset) and, as in
        ``engine.evaluate``, for a row with a NaN input (skfuzzy itself would not clip NaN and
        its ``np.fmin`` AND would silently ignore it).

    Raises:
        ValueError: when ``x1`` or ``x2`` is not of shape (n,) for the n rows of ``s``.
    """
    n = s.u1.shape[0]
    a1 = np.asarray(x1, dtype=float)
    a2 = np.asarray(x2, dtype=float)
    if a1.shape != (n,) or a2.shape != (n,):
        raise ValueError(f"inputs must have shape ({n},) (one value per parameter row of "
                         f"{s.fis.name!r}), got {a1.shape} and {a2.shape}")
    out = np.zeros(n)
    for r in range(n):
        if not (np.isnan(a1[r]) or np.isnan(a2[r])):
            out[r] = _evaluate_row(s, r, float(a1[r]), float(a2[r]))
    return out


def _evaluate_row(s: spec.Sampled, r: int, x1: float, x2: float) -> float:
    _ensure_mplconfigdir()
    from skfuzzy.control.exceptions import CrispValueCalculatorError

    sim = _simulation(s, r)
    sim.input[s.fis.inputs[0]] = x1
    sim.input[s.fis.inputs[1]] = x2
    try:
        with warnings.catch_warnings():
            # skfuzzy 0.5.0 calls np.maximum(a, b, out) positionally, deprecated in recent numpy
            warnings.filterwarnings("ignore", "Passing more than 2 positional arguments",
                                    DeprecationWarning)
            sim.compute()
        # Lenient skfuzzy swallows NoTermMemberships/EmptyMembership and leaves the key unset.
        return float(sim.output[s.fis.output])
    except (KeyError, CrispValueCalculatorError):
        return 0.0


def _row_key(s: spec.Sampled, r: int) -> bytes:
    h = hashlib.sha1(s.fis.name.encode())
    for a in (s.u1[r], s.u2[r], s.uo[r], s.mf1[r], s.mf2[r], s.mfo[r], s.fis.rules):
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.digest()


def _simulation(s: spec.Sampled, r: int) -> Any:
    key = _row_key(s, r)
    sim = _systems.get(key)
    if sim is None:
        _ensure_mplconfigdir()
        from skfuzzy import control as ctrl

        sim = ctrl.ControlSystemSimulation(build_system(s, r, cached_order=True),
                                           clip_to_bounds=True)
        _systems[key] = sim
        while len(_systems) > _CACHE_SIZE:
            _systems.popitem(last=False)
    else:
        _systems.move_to_end(key)
    return sim


def build_system(s: spec.Sampled, r: int, cached_order: bool = False) -> Any:
    """The ``skfuzzy.control.ControlSystem`` of row ``r`` of ``s``.

    Args:
        s: the sampled sets.
        r: the parameter row.
        cached_order: use :class:`_CachedOrderSystem` (same rules, same order, same outputs;
            only avoids recomputing the order on every ``compute()``) instead of the plain
            ``ControlSystem``.

    Returns:
        The control system; wrap it in ``ControlSystemSimulation`` to evaluate it.
    """
    _ensure_mplconfigdir()
    from skfuzzy import control as ctrl

    fis = s.fis
    in1 = ctrl.Antecedent(np.array(s.u1[r]), fis.inputs[0])
    in2 = ctrl.Antecedent(np.array(s.u2[r]), fis.inputs[1])
    out = ctrl.Consequent(np.array(s.uo[r]), fis.output, defuzzify_method="centroid")
    for k, label in enumerate(spec.IN_LABELS):
        in1[label] = np.array(s.mf1[r, k])
        in2[label] = np.array(s.mf2[r, k])
    for m, label in enumerate(spec.OUT_LABELS):
        out[label] = np.array(s.mfo[r, m])
    rules = []
    for i, a in enumerate(spec.IN_LABELS):
        for j, b in enumerate(spec.IN_LABELS):
            c = spec.OUT_LABELS[int(fis.rules[i, j])]
            rules.append(ctrl.Rule(in1[a] & in2[b], out[c], label=f"{a}&{b}->{c}"))
    system_class = _cached_order_class() if cached_order else ctrl.ControlSystem
    return system_class(rules)


def _ensure_mplconfigdir() -> None:
    if not os.environ.get("MPLCONFIGDIR"):
        os.environ["MPLCONFIGDIR"] = tempfile.mkdtemp(prefix="coland-mpl-")


@functools.cache
def _cached_order_class() -> type:
    """``_CachedOrderSystem``, defined on first use (its base class lives in skfuzzy)."""
    _ensure_mplconfigdir()
    from skfuzzy.control import ControlSystem
    from skfuzzy.control.controlsystem import RuleOrderGenerator

    class _CachedOrderSystem(ControlSystem):
        """``ControlSystem`` whose ``rules`` reuses skfuzzy's computed rule order.

        skfuzzy 0.5.0 builds a new ``RuleOrderGenerator`` (and so a new order) on every
        access; here the list it yields is kept until the rule graph object changes
        (``addrule`` replaces ``self.graph``), so the order is exactly skfuzzy's.
        """

        @property
        def rules(self) -> list:
            graph = self.graph
            if getattr(self, "_order_graph", None) is not graph:
                self._order = list(RuleOrderGenerator(self))
                self._order_graph = graph
            return self._order

    return _CachedOrderSystem

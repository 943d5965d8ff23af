"""Shares of a cProfile run's own time by where it is spent, for the benches' ``--profile``.

``shares(prof, groups, rest)``: each profiled function goes to the first group one of whose keys
is in its "file function" name, the others to ``rest``; the result is the fraction of the total
own time per group (JSBSim's run is C++ called from ``harness/period.py``, so its time is that
function's own).
"""

from __future__ import annotations

import cProfile
import pstats
from collections.abc import Sequence


def shares(prof: cProfile.Profile, groups: Sequence[tuple[str, Sequence[str]]],
           rest: str) -> dict[str, float]:
    """Fractions of ``prof``'s own time per group (``groups`` in order, then ``rest``)."""
    st = pstats.Stats(prof).stats  # (file, line, fn) -> (cc, nc, tt, ct, callers)
    total = sum(v[2] for v in st.values())
    out = {g: 0.0 for g, _ in groups} | {rest: 0.0}
    for (file, _, fn), v in st.items():
        where = f"{file} {fn}"
        group = next((g for g, keys in groups if any(k in where for k in keys)), rest)
        out[group] += v[2] / total
    return out

"""The non-dominated feasible rows of a synthetic history, by J1: the Pareto figure tests'
own small oracle (``coland.tuning.history.pareto_front`` needs the decision columns)."""

import numpy as np
import pandas as pd


def pareto_front(h: pd.DataFrame) -> pd.DataFrame:
    f = h[h["feasible"]].sort_values(["F_J1", "F_J2"])
    best, keep = np.inf, []
    for i, j2 in zip(f.index, f["F_J2"], strict=True):
        if j2 < best:
            keep.append(i)
            best = j2
    return h.loc[keep]

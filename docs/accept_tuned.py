"""Pick the shipped tuned vector: the paper's rule plus a no-regression gate on both scenarios.

The gate now lives in the package (``coland.tuning.gate``) and is part of ``coland pareto
--choose`` (``--gate``, on by default for issue-13 runs); this script is kept to reproduce the
shipped ``tuned.json`` from a paper run's folder.

    python docs/accept_tuned.py OPT_DIR [--workers 2] [--out FILE]

The optimisation (``coland optimize``) judges Table 2's h and ḣ rows in regulation only
(``tuning/constraints.py``), so a cheap controller may follow the coordination layer's
transients lazily; and it flies scenario1 only (the budget of one session), so nothing there
exercises the obstacle climb. Before a vector replaces the hand-tuned default it must not be
worse than it where the optimisation did not look. Candidates are the optimisation's feasible
evaluations in ascending J1 + J2 (the paper's lowest-cost order), cheaper than the hand-tuned
vector on the optimisation's scenario; the first that passes every gate is chosen:

1. scenario1 and scenario2: the whole-flight tracking lag max |ḣ − ḣ_ref| over airborne rows
   is at most the hand-tuned vector's (+1 %);
2. scenario2: every agent lands, touchdown spread ≤ 1 s, obstacle cleared with its margin, and
   Table 2's total violation Σ max(0, G) at most the hand-tuned vector's (+1 %);
3. both: no oscillation near the ground (``tuning/oscillation.py``'s test).

Prints the gate values of every candidate it flew and of the hand-tuned vector; with ``--out``
writes the chosen vector as a parameter file whose provenance records this gate. Exits 1 when no
candidate passes (the hand-tuned vector then stays the default).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from coland.controllers.fuzzy import spec
from coland.records.params import save_params
from coland.tuning import gate as _gate
from coland.tuning.history import X_COLUMNS

SLACK = _gate.SLACK


def gates(x: np.ndarray, ref: dict | None = None) -> dict:
    """The gate values of one vector on both shipped scenarios as they were when the shipped
    vector was chosen (v1, the paper's configuration; ``coland.tuning.gate``)."""
    return _gate.gates(x, _gate.gate_scenarios(("scenario1.v1", "scenario2.v1")), ref)


def passes(g: dict, ref: dict) -> bool:
    """Every gate of the module docstring (``coland.tuning.gate.passes``)."""
    return _gate.passes(g, ref)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("opt_dir", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    ref = gates(spec.HAND_TUNED)
    h = pd.read_csv(args.opt_dir / "history.csv")
    f = h[h["feasible"]].copy()
    f["S"] = f["F_J1"] + f["F_J2"]
    f = f[f["S"] < ref["scenario1_J"]].sort_values(["S", "eval"])
    print(f"hand-tuned: {ref}")
    print(f"{len(f)} feasible evaluations cheaper than the hand-tuned vector on scenario1")
    X = f[list(X_COLUMNS)].to_numpy(float)
    chosen = None
    with ProcessPoolExecutor(args.workers) as pool:
        for start in range(0, len(X), 8 * args.workers):
            batch = list(range(start, min(start + 8 * args.workers, len(X))))
            for k, g in zip(batch, pool.map(gates, X[batch], [ref] * len(batch)),
                            strict=True):
                row = f.iloc[k]
                ok = passes(g, ref)
                print(f"eval {int(row['eval'])} J1+J2 {row['S']:.3f}: "
                      + ", ".join(f"{key} {v:.3g}" if isinstance(v, float) else f"{key} {v}"
                                  for key, v in g.items()) + (" PASS" if ok else ""))
                if ok and chosen is None:
                    chosen = (row, g)
            if chosen is not None:
                break
    if chosen is None:
        print("no candidate passes: the hand-tuned vector stays the default")
        return 1
    row, g = chosen
    print(f"chosen: eval {int(row['eval'])} (generation {int(row['generation'])}), "
          f"J1 {row['F_J1']:.4f}, J2 {row['F_J2']:.4f}")
    if args.out is not None:
        save_params(args.out, row[list(X_COLUMNS)].to_numpy(float),
                    {"command": " ".join(["python docs/accept_tuned.py", args.opt_dir.name]),
                     "eval": int(row["eval"]), "generation": int(row["generation"]),
                     "J1_deg2s": float(row["F_J1"]), "J2_deg2s": float(row["F_J2"]),
                     "gate": g, "hand_tuned_gate": ref})
    return 0


if __name__ == "__main__":
    sys.exit(main())

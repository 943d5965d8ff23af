"""The cheapest feasible evaluations of an issue-13 run, flown per gate scenario, with the gate.

    python docs/front_per_scenario.py OPT_DIR [--top N]

For each of the N feasible evaluations with the lowest J1 + J2 (``history.csv``), flies it on
the gate's scenarios (``coland.tuning.gate.GATE_SCENARIOS``: scenario1.v2, scenario2.v2, with
the evaluation's scenario fields) and prints, per scenario, J1 + J2 and its ratio to the
hand-tuned vector's (issue 13's goal: ≤ 0.85 on both), the whole-flight peak |ḣ − ḣ_ref| and
its ratio to the hand-tuned vector's (the gate: ≤ 1.01), and whether the gate passes
(``coland.tuning.gate.failures``: tracking lag, landing together, Table 2's violation, no
oscillation). The README's tuning numbers come from it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from coland.tuning import gate
from coland.tuning.history import read_history, x_columns


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("opt_dir", type=Path)
    ap.add_argument("--top", type=int, default=5)
    args = ap.parse_args()
    h = read_history(args.opt_dir / "history.csv")
    h = h[h["feasible"]].assign(S=lambda d: d["F_J1"] + d["F_J2"]).sort_values("S")
    cols = x_columns(h)
    scs = gate.gate_scenarios()
    names = gate.GATE_NAMES
    ref = gate.gates(gate.hand_tuned_x(len(cols), scs[0]), scs)
    print("hand-tuned: " + ", ".join(f"{n} J {ref[f'{n}_J']:.2f} lag {ref[f'{n}_hdot_lag']:.3f}"
                                     for n in names))
    for _, row in h.head(args.top).iterrows():
        x = row[cols].to_numpy(float)
        g = gate.gates(x, scs)
        per = [f"{n} J {g[f'{n}_J']:.2f} ({g[f'{n}_J'] / ref[f'{n}_J']:.3f}) lag "
               f"{g[f'{n}_hdot_lag']:.3f} ({g[f'{n}_hdot_lag'] / ref[f'{n}_hdot_lag']:.3f})"
               for n in names]
        bad = gate.failures(g, ref, names)
        extra = ", ".join(f"{c[2:]} {v:.4g}" for c, v in zip(cols[10:], x[10:], strict=True))
        print(f"eval {int(row['eval'])} (gen {int(row['generation'])}): " + " | ".join(per)
              + f" | gate {'passes' if not bad else 'fails: ' + '; '.join(bad)}"
              + (f" | {extra}" if extra else ""))
    return 0


if __name__ == "__main__":
    pd.set_option("display.width", 200)
    np.set_printoptions(precision=4)
    raise SystemExit(main())

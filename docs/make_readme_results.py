"""Regenerate the README's results: figures of both scenarios and the metrics tables.

    python docs/make_readme_results.py [--runs runs/readme] [--optimization DIR]

Flies scenario1 and scenario2 at their latest versions (v3: the approach configuration of
issue 13 with the re-tuned default vector ``tuned2``) with the default controller and with
the PID baseline; the v2 files (the same configuration with the schema's earlier gains) with
their own vector (``tuned``) and with the hand-tuned vector — the reference of issue 13's goal
—; the paper's configuration (scenario1.v1, scenario2.v1) with its vector; scenario3 (an
elevator jammed at trim) and its hard-over variant. It copies the default runs' figures to
docs/figures/ and prints the Markdown tables the README shows (per-agent metrics of each
scenario, and `coland compare` of the runs). With ``--optimization DIR`` (the folder of the
`coland optimize` run that produced the default vector) it also copies that run's
Pareto-front figure (`coland pareto DIR` draws it).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from coland.analysis.compare import format_table, summarize
from coland.api import run_scenario
from coland.controllers.fuzzy import spec

HERE = Path(__file__).resolve().parent
AGENT_COLS = (("termination", "termination", "s"), ("touchdown_time_s", "t_td [s]", ".2f"),
              ("touchdown_x_m", "x_td [m]", ".1f"),
              ("touchdown_sink_rate_mps", "sink [m/s]", ".2f"), ("J1", "J1 [deg²s]", ".3f"),
              ("J2", "J2 [deg²s]", ".3f"), ("max_abs_tvc_deg", "max abs δT [deg]", ".2f"),
              ("max_load_factor_g", "max n [g]", ".3f"),
              ("max_alpha_dev_deg", "max abs α−α_trim [deg]", ".2f"),
              ("overshoot_pct", "overshoot [%]", ".1f"), ("rise_time_s", "rise [s]", ".1f"),
              ("min_obstacle_clearance_m", "clearance [m]", ".1f"),
              ("tvc_moment_share", "nozzle share", ".2f"))


def agent_table(metrics: dict) -> str:
    """Markdown table of the per-agent metrics, then the fleet line."""
    heads = ["agent"] + [h for _, h, _ in AGENT_COLS]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for aid, m in metrics["agents"].items():
        cells = [aid] + ["-" if m.get(k) is None else format(m[k], s) for k, _, s in AGENT_COLS]
        lines.append("| " + " | ".join(cells) + " |")
    f = metrics["fleet"]
    clearance = f["min_obstacle_clearance_m"]
    clearance_txt = "-" if clearance is None else format(clearance, ".1f")
    lines.append("")
    lines.append(f"Fleet: landed all **{f['landed_all']}**, touchdown spread "
                 f"**{f['touchdown_spread_s']:.2f} s**, min separation "
                 f"{f['min_separation_m']:.1f} m, consensus error (RMS) "
                 f"{f['consensus_error_rms_m']:.2f} m, min obstacle clearance "
                 f"{clearance_txt} m, "
                 f"separation events {len(f['separation_events'])}.")
    return "\n".join(lines)


CONTROLLERS = {"default": ("fuzzy", None), "hand-tuned": ("fuzzy", spec.HAND_TUNED),
               "pid": ("pid", None)}
"""Run-folder suffix → (longitudinal controller, fuzzy parameter vector or the scenario's)."""

RUNS = (("scenario1", ("default", "pid")), ("scenario2", ("default", "pid")),
        ("scenario1.v2", ("default", "hand-tuned")), ("scenario2.v2", ("default", "hand-tuned")),
        ("scenario1.v1", ("default",)), ("scenario2.v1", ("default",)),
        ("scenario3", ("default",)), ("scenario3-hardover", ("default",)))
"""What is flown: (scenario, run labels); the latest versions' default runs give the figures."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("runs/readme"))
    ap.add_argument("--optimization", type=Path, default=None,
                    help="coland optimize folder whose pareto.png to copy")
    args = ap.parse_args()
    if args.runs.exists():
        shutil.rmtree(args.runs)
    rows = []
    for name, labels in RUNS:
        latest = "." not in name
        for label in labels:
            ctl, params = CONTROLLERS[label]
            res = run_scenario(name, out=args.runs / f"{name}-{label}", controller=ctl,
                               params=params)
            rows.append(summarize(res.run_dir))
            if label == "default" and latest:
                for png in sorted((res.run_dir / "figures").glob("*.png")):
                    shutil.copy(png, HERE / "figures" / f"{name}_{png.name}")
                print(f"### {name} (fuzzy allocator, default)\n\n{agent_table(res.metrics)}\n")
    print("### default vs hand-tuned vs PID baseline (`coland compare`)\n")
    print(format_table(rows, markdown=True))
    if args.optimization is not None:
        shutil.copy(args.optimization / "pareto.png", HERE / "figures" / "pareto.png")


if __name__ == "__main__":
    main()

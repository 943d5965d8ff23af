"""Compare runs: one row of headline metrics per run folder, from its metrics.json and manifest.

Columns: the run, its longitudinal controller, whether all agents landed, fleet J1 and J2
(deg²·s), the largest |δe| and |δT| over agents (deg), the largest load factor (g), the
touchdown spread (s), the largest touchdown sink rate (m/s), and the worst consensus step
response over agents: overshoot (%) and rise time (s) (Table 2's PO and TR; "-" without a
step), and the run against the paper's Table 2 as the optimiser judges it
(:func:`coland.analysis.requirements.assess` on the run's telemetry and metrics): ``ok``,
the violated rows, or why the flight failed. ``format_table`` prints plain text or a Markdown
table (for the README).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

COLUMNS = (
    ("run", "run", "s"), ("controller", "controller", "s"), ("landed_all", "landed", "s"),
    ("J1_total", "J1 [deg²s]", ".4f"), ("J2_total", "J2 [deg²s]", ".4f"),
    ("max_abs_elevator_deg", "max abs δe [deg]", ".3f"),
    ("max_abs_tvc_deg", "max abs δT [deg]", ".3f"),
    ("max_load_factor_g", "max n [g]", ".3f"), ("touchdown_spread_s", "spread [s]", ".2f"),
    ("touchdown_sink_rate_mps", "max sink [m/s]", ".2f"), ("overshoot_pct", "max PO [%]", ".1f"),
    ("rise_time_s", "max TR [s]", ".1f"), ("table2", "Table 2", "s"),
)


class CompareError(ValueError):
    """A run folder is missing or incomplete."""


def _read(path: Path, name: str) -> dict[str, Any]:
    f = path / name
    if not f.is_file():
        raise CompareError(f"{path}: no {name} (not a complete coland run folder)")
    try:
        return json.loads(f.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise CompareError(f"{f}: cannot be read: {exc}") from None


def summarize(run_dir: Path) -> dict[str, Any]:
    """The comparison row of one run folder."""
    m = _read(run_dir, "metrics.json")
    man = _read(run_dir, "manifest.json")
    agents = m["agents"].values()

    def top(key: str) -> float | None:
        vals = [a[key] for a in agents if a.get(key) is not None]
        return max(vals) if vals else None

    f = m["fleet"]
    return {"run": run_dir.name,
            "table2": _table2(run_dir, m),
            "controller": man.get("scenario", {}).get("controller", {}).get("longitudinal", "?"),
            "landed_all": "yes" if f["landed_all"] else "no",
            "J1_total": f["J1_total"], "J2_total": f["J2_total"],
            "max_abs_elevator_deg": top("max_abs_elevator_deg"),
            "max_abs_tvc_deg": top("max_abs_tvc_deg"),
            "max_load_factor_g": top("max_load_factor_g"),
            "touchdown_spread_s": f["touchdown_spread_s"],
            "touchdown_sink_rate_mps": top("touchdown_sink_rate_mps"),
            "overshoot_pct": top("overshoot_pct"), "rise_time_s": top("rise_time_s")}


def _table2(run_dir: Path, metrics: dict[str, Any]) -> str:
    """``ok``, ``violated: <rows>`` or the failure, from the run's telemetry and metrics."""
    from coland.analysis.requirements import assess
    from coland.records.telemetry_csv import TelemetryError, read_telemetry

    try:
        df = read_telemetry(run_dir / "telemetry.csv")
    except (OSError, TelemetryError) as exc:
        raise CompareError(f"{run_dir / 'telemetry.csv'}: cannot be read: {exc}") from None
    a = assess([(run_dir.name, df, metrics)])
    return "ok" if a.feasible else a.reason


def _cell(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def format_table(rows: list[dict[str, Any]], markdown: bool = False) -> str:
    """Rows as an aligned text table, or as Markdown."""
    heads = [h for _, h, _ in COLUMNS]
    cells = [[_cell(r[k], s) for k, _, s in COLUMNS] for r in rows]
    if markdown:
        lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
        lines += ["| " + " | ".join(c) + " |" for c in cells]
        return "\n".join(lines)
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    fmt = "  ".join(f"{{:>{w}}}" if i > 1 else f"{{:<{w}}}" for i, w in enumerate(widths))
    return "\n".join([fmt.format(*heads)] + [fmt.format(*c) for c in cells])

"""The printed tables of a campaign's summary (:mod:`.stats`) and of a comparison
(:mod:`.compare`): plain text, one quantity a line, units in the labels."""

from __future__ import annotations

from typing import Any


def _f(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return format(v, spec)


def _pct_line(label: str, d: dict[str, Any], keys: tuple[str, ...], spec: str) -> str:
    cells = "  ".join(f"{k} {_f(d.get(k), spec):>8}" for k in keys)
    return f"  {label:<34} {cells}  (n {d['n']})"


def success_line(s: dict[str, Any]) -> str:
    """``success 97/100 = 97.0 % (95 % CI 91.5–99.4 %)``."""
    if not s["n"]:
        return "success -"
    return (f"success {s['k']}/{s['n']} = {100 * s['rate']:.1f} % (95 % Clopper–Pearson "
            f"{100 * s['ci95_low']:.1f}–{100 * s['ci95_high']:.1f} %)")


def format_summary(summary: dict[str, Any], title: str = "") -> str:
    """The campaign's table: success, the distributions' tails, terminations, goals."""
    lines = [title] if title else []
    lines.append(f"runs {summary['runs']}, errors {summary['errors']}; "
                 + success_line(summary["success"]))
    p3 = ("p50", "p95", "p99", "max")
    lines.append(_pct_line("touchdown sink rate [m/s] (pooled)",
                           summary["touchdown_sink_rate_mps"], p3, ".3f"))
    lines.append(_pct_line("touchdown spread [s]", summary["touchdown_spread_s"], p3, ".2f"))
    lines.append(_pct_line("max load factor [g] (pooled)", summary["max_load_factor_g"], p3,
                           ".3f"))
    lines.append(_pct_line("max |alpha - alpha_trim| [deg]", summary["max_alpha_dev_deg"], p3,
                           ".2f"))
    lines.append(_pct_line("min obstacle clearance [m]", summary["min_obstacle_clearance_m"],
                           ("p1", "min"), ".1f"))
    lines.append(_pct_line("min separation [m]", summary["min_separation_m"], ("p1", "min"),
                           ".1f"))
    tx = summary["touchdown_x_m"]
    for who, d in [*tx["agents"].items(), ("all", tx["all"])]:
        lines.append(f"  touchdown x [m] {who:<18} mean {_f(d['mean'], '.1f'):>8}  sigma "
                     f"{_f(d['std'], '.1f'):>6}  2 sigma {_f(d['two_sigma'], '.1f'):>6}  "
                     f"(n {d['n']})")
    terms = ", ".join(f"{k} {v}" for k, v in summary["terminations"].items()) or "-"
    lines.append(f"  terminations (agents): {terms}")
    goals = summary["goals"]
    marks = []
    for name, g in goals.items():
        state = "-" if g["met"] is None else ("met" if g["met"] else "MISSED")
        marks.append(f"{name} {_f(g['value'], '.4g')} {g['goal']} {state}")
    lines.append("  goals: " + "; ".join(marks))
    sweep = summary.get("sweep")
    if sweep and "cells" in sweep:
        lines += grid_lines(sweep)
    elif sweep:
        lines.append(f"by {sweep['name']}:")
        for v in sweep["values"]:
            lines.append(f"  {sweep['name']} = {v['value']}: " + success_line(v["success"])
                         + f", p99 sink {_f(v['touchdown_sink_rate_mps']['p99'], '.3f')} m/s,"
                         f" p95 spread {_f(v['touchdown_spread_s']['p95'], '.2f')} s")
    return "\n".join(lines)


def grid_lines(sweep: dict[str, Any]) -> list[str]:
    """The table of a grid's cells (``summary["sweep"]`` of :mod:`.grid`): a row per cell,
    the swept values first, then success k/n, its rate and Clopper–Pearson interval, the p95
    touchdown spread, the p99 sink rate and the p1 separation."""
    names = sweep["names"]
    widths = [max(len(n), 6) for n in names]
    head = "  ".join(f"{n:>{w}}" for n, w in zip(names, widths, strict=True))
    out = [f"by {' x '.join(names)}:",
           f"  {head}  {'success':>9} {'rate %':>6} {'95 % CP %':>11} {'p95 spread s':>12} "
           f"{'p99 sink m/s':>12} {'p1 sep m':>8}"]
    for cell in sweep["cells"]:
        vals = "  ".join(f"{_f(cell['values'][n], '.4g'):>{w}}"
                         for n, w in zip(names, widths, strict=True))
        s = cell["success"]
        rate = "-" if s["rate"] is None else f"{100 * s['rate']:.1f}"
        ci = ("-" if s["ci95_low"] is None else
              f"{100 * s['ci95_low']:.1f}-{100 * s['ci95_high']:.1f}")
        out.append(f"  {vals}  {str(s['k']) + '/' + str(s['n']):>9} {rate:>6} {ci:>11} "
                   f"{_f(cell['touchdown_spread_s']['p95'], '.2f'):>12} "
                   f"{_f(cell['touchdown_sink_rate_mps']['p99'], '.3f'):>12} "
                   f"{_f(cell['min_separation_m']['p1'], '.1f'):>8}")
    return out


def format_comparison(doc: dict[str, Any]) -> str:
    """The table of a paired comparison (:func:`.compare.compare`)."""
    a, b = doc["a"], doc["b"]
    m = doc["mcnemar"]
    lines = [f"A {a['folder']}: " + success_line(a["success"]),
             f"B {b['folder']}: " + success_line(b["success"]),
             f"paired runs {doc['runs']}: both succeed {m['both']}, only A {m['only_a']}, only "
             f"B {m['only_b']}, neither {m['neither']}; McNemar exact p = "
             f"{_f(m['p_value'], '.4g')}",
             f"  {'metric (B - A)':<34} {'pairs':>6} {'mean':>9} {'median':>9} {'p5':>9} "
             f"{'p95':>9}"]
    for name, d in doc["differences"].items():
        lines.append(f"  {name:<34} {d['n']:>6} {_f(d['mean'], '.4g'):>9} "
                     f"{_f(d['median'], '.4g'):>9} {_f(d['p5'], '.4g'):>9} "
                     f"{_f(d['p95'], '.4g'):>9}")
    return "\n".join(lines)


__all__ = ["format_comparison", "format_summary", "grid_lines", "success_line"]

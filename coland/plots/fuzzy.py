"""Fuzzy inference systems (``coland fis plot``): membership functions (the paper's Figure 1)
and control surfaces. ``engine`` is imported inside :func:`control_surface`: it pulls in
numba-compiled kernels that the other figures do not need."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from coland.controllers.fuzzy import spec
from coland.plots.style import FONT_PT, PAPER_WIDTH_IN, _panel, layout, new_figure

_UNITS = {"mps": "m/s", "deg": "deg"}
_QUANTITIES = {"hdot_dev": r"$\dot h - \dot h_{cmd}$", "gamma_dev": r"$\gamma - \gamma_{cmd}$",
               "alpha_dev": r"$\alpha - \alpha_{trim}$",
               "tvc_delta": r"TVC increment $\Delta\delta_T$",
               "elevator_delta": r"elevator increment $\Delta\delta_e$"}


def fis_axis_label(name: str) -> str:
    """Axis label of a FIS variable from its unit-suffixed name (``hdot_dev_mps`` → … [m/s])."""
    base, _, unit = name.rpartition("_")
    if not base or unit not in _UNITS:
        return name.replace("_", " ")
    return f"{_QUANTITIES.get(base, base.replace('_', ' '))} [{_UNITS[unit]}]"


def set_colors(n: int) -> list[tuple[float, float, float, float]]:
    """One colour per set, in their order NB … PB: blues for the negative sets (darkest at
    NB), black for ZE, reds for the positive ones (darkest at PB); no colour repeats."""
    from matplotlib import colormaps

    half = n // 2
    shades = np.linspace(0.95, 0.45, half) if half else np.array([])
    blues = [colormaps["Blues"](v) for v in shades]
    reds = [colormaps["Reds"](v) for v in shades[::-1]]
    return [*blues, (0.0, 0.0, 0.0, 1.0), *reds] if n % 2 else [*blues, *reds]


def membership_figure(s: spec.Sampled, row: int = 0) -> Figure:
    """The sampled Gaussian sets of every variable of one FIS (the paper's Figure 1).

    One panel per variable (input 1, input 2, output), each set drawn over its universe at the
    samples the engine evaluates, and labelled (NB … PB) above its peak, in its colour
    (:func:`set_colors`); neighbouring sets alternate solid and dashed lines, and where the
    labels would be closer than their width (the 13 output sets) they alternate between two
    heights.

    Args:
        s: Sampled sets (:func:`spec.sample`) of one FIS.
        row: Which parameter row of ``s`` to draw.
    """
    n_rows = s.u1.shape[0]
    if not 0 <= row < n_rows:
        raise IndexError(f"row {row} out of range: the sampled sets have {n_rows} rows")
    fis = s.fis
    panels = [("input 1", fis.inputs[0], s.u1[row], s.mf1[row], s.centers1[row], s.sigma1[row],
               spec.IN_LABELS),
              ("input 2", fis.inputs[1], s.u2[row], s.mf2[row], s.centers2[row], s.sigma2[row],
               spec.IN_LABELS),
              ("output", fis.output, s.uo[row], s.mfo[row], s.centerso[row], s.sigmao[row],
               spec.OUT_LABELS)]
    fig = new_figure(PAPER_WIDTH_IN)
    axes = [fig.add_axes((0.0, 0.0, 1.0, 1.0)) for _ in panels]
    width_in = PAPER_WIDTH_IN * 0.86  # about the panel's width
    for ax, letter, (role, name, u, mf, centers, sigma, labels) in zip(
            axes, "abc", panels, strict=True):
        colors = set_colors(len(labels))
        gap_in = width_in * float(np.min(np.diff(centers))) / float(u[-1] - u[0])
        longest_in = max(len(x) for x in labels) * 0.6 * FONT_PT / 72.0
        stagger = gap_in < 1.3 * longest_in
        for k, label in enumerate(labels):
            ax.plot(u, mf[k], lw=1.3, color=colors[k], ls="-" if k % 2 == 0 else "--")
            ha = "left" if k == 0 else "right" if k == len(labels) - 1 else "center"
            ax.text(centers[k], 1.11 if stagger and k % 2 else 1.03, label, ha=ha,
                    va="bottom", color=colors[k], fontsize=FONT_PT)
        ax.set_xlim(u[0], u[-1])
        ax.set_ylim(0.0, 1.27 if stagger else 1.17)
        ax.set_yticks([0.0, 0.25, 0.5, 0.75, 1.0])
        _panel(ax, letter, f"{role}: {len(labels)} Gaussian sets, $\\sigma$ = {sigma:.4g}, "
               f"{u.size} samples", fis_axis_label(name), r"membership $\mu$ [-]")
    layout(fig, [[ax] for ax in axes], [1.45] * 3, title=f"{fis.name} FIS: membership functions")
    return fig


def control_surface(fis: spec.FisDef, block: np.ndarray, n: int = 61
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The FIS output over an n × n grid of its input plane, from ``engine.evaluate``.

    Args:
        fis: :data:`spec.TVC` or :data:`spec.ELEVATOR`.
        block: Its 5 parameters (span 1, span 2, span out, input σ ratio, output σ ratio).
        n: Grid points per input (≥ 2), spanning each input's universe.

    Returns:
        ``x1`` (n,), ``x2`` (n,) and ``z`` (n × n) with ``z[j, i]`` the output at
        (``x1[i]``, ``x2[j]``) (matplotlib's contour layout).
    """
    from coland.controllers.fuzzy import engine

    b = np.asarray(block, dtype=float).reshape(-1)
    if b.shape != (5,):
        raise ValueError(f"{fis.name}: expected 5 parameters, got shape {np.shape(block)}")
    if n < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    s = spec.sample(fis, np.repeat(b[None, :], n, axis=0))  # one row per x1 grid point
    x1 = np.linspace(-b[0], b[0], n)
    x2 = np.linspace(-b[1], b[1], n)
    z = np.empty((n, n))
    for j, v in enumerate(x2):
        z[j] = engine.evaluate(s, x1, np.full(n, v))
    return x1, x2, z


def surface_figure(fis: spec.FisDef, block: np.ndarray, n: int = 61) -> Figure:
    """Filled contours of the FIS output over its input plane, with a colour bar in its units.

    Args:
        fis: :data:`spec.TVC` or :data:`spec.ELEVATOR`.
        block: Its 5 parameters (see :func:`control_surface`).
        n: Grid points per input.
    """
    from matplotlib.ticker import MaxNLocator

    x1, x2, z = control_surface(fis, block, n)
    lim = float(np.max(np.abs(z))) or 1.0
    fig = new_figure(PAPER_WIDTH_IN * 0.7)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    cax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    cs = ax.contourf(x1, x2, z, levels=np.linspace(-lim, lim, 25), cmap="RdBu_r")
    ax.contour(x1, x2, z, levels=[0.0], colors="k", linewidths=0.8)
    bar = fig.colorbar(cs, cax=cax, ticks=MaxNLocator(9, symmetric=True))
    bar.set_label(fis_axis_label(fis.output), fontsize=FONT_PT)
    bar.ax.tick_params(labelsize=FONT_PT)
    _panel(ax, "", "black line: zero output", fis_axis_label(fis.inputs[0]),
           fis_axis_label(fis.inputs[1]))
    ax.grid(False)
    layout(fig, [[ax]], [3.3], title=f"{fis.name} FIS: control surface", right_em=9.0)
    p = ax.get_position()
    w = fig.get_figwidth()
    cax.set_position((p.x1 + 0.12 / w, p.y0, 0.14 / w, p.height))
    return fig

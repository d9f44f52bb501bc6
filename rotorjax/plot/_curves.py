"""Two-parameter bifurcation curves, alone or drawn over an atlas map (the Fig. 4 symbols or
the lambda_1 colours): fold, period-doubling and Neimark-Sacker curves each in their style,
neutral-saddle stretches dotted, codimension-two points marked and named.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._orbits import BifurcationCurve, read_curve
from ._legend import drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The line style of each kind of curve.
CURVE_STYLES = {
    "fold": dict(color="tab:blue", linestyle="-", linewidth=1.8),
    "period_doubling": dict(color="tab:red", linestyle="--", linewidth=1.8),
    "neimark_sacker": dict(color="tab:green", linestyle="-.", linewidth=1.8),
}
#: How the curves are named in the legend.
CURVE_LABELS = {
    "fold": "fold (+1)",
    "period_doubling": "period doubling (-1)",
    "neimark_sacker": "Neimark-Sacker",
}
#: The marker of each kind of codimension-two point.
CODIM2_MARKERS = {
    "cusp": dict(marker="*", s=150, c="gold", edgecolors="k", zorder=5),
    "1:1": dict(marker="D", s=60, c="tab:purple", edgecolors="k", zorder=5),
    "1:2": dict(marker="s", s=60, c="tab:orange", edgecolors="k", zorder=5),
    "fold_flip": dict(marker="P", s=90, c="tab:cyan", edgecolors="k", zorder=5),
    "generalized_period_doubling": dict(marker="v", s=80, c="tab:red", edgecolors="k", zorder=5),
}


def _curves(curves) -> list[BifurcationCurve]:
    if isinstance(curves, BifurcationCurve | str):
        curves = [curves]
    return [read_curve(c) if isinstance(c, str) else c for c in curves]


def _columns(curve: BifurcationCurve, x: str, y: str) -> tuple[int, int]:
    names = list(curve.parameters)
    if sorted(names) != sorted([x, y]):
        raise ValueError(
            f"a {curve.kind} curve in ({names[0]}, {names[1]}) cannot be drawn over ({x}, {y})"
        )
    return names.index(x), names.index(y)


def _note(seen: dict, label: str, artist) -> None:
    """Add a legend entry for ``artist`` unless its label has one, or it shows nothing (the
    plain line of a curve that is all neutral saddles)."""
    if label not in seen and drawn(artist):
        seen[label] = artist


def draw_curves(ax, curves, x: str, y: str, *, seen: dict | None = None) -> dict:
    """Draw bifurcation curves on one set of axes whose x and y are two parameters.

    **Arguments:**

    - ``ax``: a matplotlib ``Axes``;
    - ``curves``: :class:`rotorjax.BifurcationCurve` s or curve-file paths (one or a list);
    - ``x``, ``y``: the parameters along the axes (the curves' two, in either order);
    - ``seen``: a ``{label: handle}`` dict to add the legend entries to.

    **Returns:** the ``{label: handle}`` legend entries.

    **Raises:** ``ValueError`` for a curve whose parameters are not ``x`` and ``y``.
    """
    seen = {} if seen is None else seen
    for curve in _curves(curves):
        i, j = _columns(curve, x, y)
        pts = np.asarray(curve.points)
        style = CURVE_STYLES[curve.kind]
        label = CURVE_LABELS[curve.kind]
        if curve.period > 1:  # the curves of a period-n orbit: thinner, named by their period
            style, label = {**style, "linewidth": 1.0}, f"{label}, period {curve.period}"
        neutral = np.asarray(curve.neutral, bool)
        real = np.where(neutral, np.nan, 1.0)
        (line,) = ax.plot(pts[:, i] * real, pts[:, j] * real, **style)
        _note(seen, label, line)
        if neutral.any():
            dotted = {**style, "linestyle": ":"}
            mask = np.where(neutral, 1.0, np.nan)
            (nl,) = ax.plot(pts[:, i] * mask, pts[:, j] * mask, **dotted)
            _note(seen, "neutral saddle", nl)
        for c in curve.codim2:
            p = (c.p1, c.p2)
            h = ax.scatter([p[i]], [p[j]], **CODIM2_MARKERS[c.type])
            _note(seen, c.type, h)
    return seen


def overlay_curves(fig: Figure, curves, x: str, y: str) -> Figure:
    """Draw bifurcation curves over every panel of a figure (an atlas map of
    :func:`rotorjax.plot_motion_map` or :func:`rotorjax.plot_lyapunov_map`), with a legend of
    the curves and codimension-two points (beside the maps, under the figure's own legend,
    on a figure with a constrained layout; else in the first panel).

    **Arguments:**

    - ``fig``: the figure; ``curves``: curves or curve-file paths; ``x``, ``y``: its axes.

    **Returns:** the same figure.

    **Raises:** ``ValueError`` as :func:`draw_curves`.
    """
    curves = _curves(curves)
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
    seen: dict = {}
    for ax in panels:
        lims = ax.get_xlim(), ax.get_ylim()
        draw_curves(ax, curves, x, y, seen=seen)
        ax.set_xlim(*lims[0])
        ax.set_ylim(*lims[1])
    if panels and seen:
        from matplotlib.layout_engine import ConstrainedLayoutEngine

        if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):  # beside the maps
            fig.legend(list(seen.values()), list(seen), loc="outside right lower", fontsize=7,
                       frameon=False)  # fmt: skip
        else:
            panels[0].legend(list(seen.values()), list(seen), loc="lower right", fontsize=7)
    return fig


def plot_curves(curves, x: str | None = None, y: str | None = None, *, title=None) -> Figure:
    """Two-parameter bifurcation curves in their parameter plane, with their codimension-two
    points.

    **Arguments:**

    - ``curves``: :class:`rotorjax.BifurcationCurve` s or curve-file paths (one or a list);
    - ``x``, ``y``: the parameters along the axes (default: the first curve's ``p1, p2``);
    - ``title``: the figure's title.

    **Returns:** the :class:`matplotlib.figure.Figure`.

    **Raises:** ``ValueError`` for no curves, or one in other parameters.
    """
    curves = _curves(curves)
    if not curves:
        raise ValueError("no curves to plot")
    x = curves[0].parameters[0] if x is None else x
    y = curves[0].parameters[1] if y is None else y
    from matplotlib.figure import Figure  # lazily: importing matplotlib costs ~1 s

    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.subplots()
    seen = draw_curves(ax, curves, x, y)
    ax.legend(list(seen.values()), list(seen), fontsize=8)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if title:
        ax.set_title(title)
    return fig

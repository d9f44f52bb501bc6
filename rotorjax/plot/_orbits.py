"""Plots of continued branches: stable solid, unstable dashed, bifurcations marked.

The state components a branch is drawn in are named as everywhere (``STATE_COMPONENTS`` of
``rotorjax._model``), plus ``"amplitude"``, the whirl radius of the displacements.
"""

from __future__ import annotations

import numpy as np

from .._model import DISPLACEMENTS, STATE_COMPONENTS
from .._orbits import Branch
from ._legend import legend
from ._span import keep_span, motion_scale

#: The components :func:`plot_branches` draws, by label (besides ``"amplitude"``).
COMPONENTS = STATE_COMPONENTS
MARKERS = {"fold": "o", "period_doubling": "s", "neimark_sacker": "D", "branch_point": "^"}


def _values(orbits: np.ndarray, component) -> np.ndarray:
    """``(N, n)`` values of ``component`` at every section point of each orbit."""
    if component == "amplitude":
        iu, iv = DISPLACEMENTS
        return np.hypot(orbits[..., iu], orbits[..., iv])
    if component in COMPONENTS:
        return orbits[..., COMPONENTS[component]]
    raise ValueError(
        f"component must be 'amplitude' or one of {list(COMPONENTS)}, got {component!r}"
    )


def _runs(mask: np.ndarray):
    """Maximal runs of equal values of a boolean mask, as (start, stop, value) (inclusive)."""
    start = 0
    for i in range(1, len(mask) + 1):
        if i == len(mask) or mask[i] != mask[start]:
            yield start, i, bool(mask[start])
            start = i


def plot_branches(
    branches,
    *,
    component: str = "amplitude",
    sweep=None,
    ax=None,
    labels=None,
    annotate: bool = True,
):
    """Draw continued branches of periodic orbits against their parameter, with stability.

    Every section point of each orbit (``n`` curves for a period-``n`` branch), solid where
    stable, dashed where unstable, with the located bifurcations marked and labelled: the
    branches behind the bifurcation diagram of Fig. 6 of the seed paper.

    **Arguments:**

    - ``branches``: a :class:`~rotorjax.Branch` or a list of them;
    - ``component``: ``"amplitude"`` (``sqrt(u^2 + v^2)``) or ``"u"``, ``"u'"``, ``"v"``,
      ``"v'"``;
    - ``sweep``: an optional simulated sweep to overlay, ``(values, points)`` with ``values``
      ``(M,)`` and ``points`` ``(M, K, 4)`` section points (the bifurcation diagram of
      Fig. 6), drawn as dots;
    - ``ax``: the matplotlib axes to draw on (``None``: a new figure);
    - ``labels``: one legend label per branch (default ``"period n"``);
    - ``annotate``: mark and name the bifurcations.

    **Returns:** the matplotlib ``Figure`` drawn on.

    **Raises:** ``ValueError`` for an unknown ``component`` or a ``sweep`` of the wrong
    shapes.
    """
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.5))
    else:
        fig = ax.figure
    if isinstance(branches, Branch):
        branches = [branches]
    if sweep is not None:
        values, points = sweep
        values = np.asarray(values, float)
        points = np.asarray(points, float)
        if points.ndim != 3 or points.shape[0] != values.shape[0] or points.shape[-1] != 4:
            raise ValueError(
                f"sweep must be (values (M,), points (M, K, 4)), got {values.shape}, {points.shape}"
            )
        y = _values(points, component)
        ax.plot(
            np.repeat(values, y.shape[1]), y.ravel(), ".", ms=1.5, color="0.6", label="simulated"
        )
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, br in enumerate(branches):
        color = colors[k % len(colors)]
        lam = np.asarray(br.values)
        y = _values(np.asarray(br.orbits), component)
        stable = np.asarray(br.stable)
        label = labels[k] if labels is not None else f"period {br.period}"
        for a, b, st in _runs(stable):
            sl = slice(max(a - 1, 0), b)  # overlap one point so the curve is continuous
            for j in range(y.shape[1]):
                ax.plot(
                    lam[sl],
                    y[sl, j],
                    "-" if st else "--",
                    color=color,
                    lw=1.5,
                    label=label if (a == 0 and j == 0) else None,
                )
        if annotate:
            for bp in br.bifurcations:
                yb = _values(np.asarray(bp.state)[None, None, :], component)[0, 0]
                ax.plot(bp.value, yb, MARKERS.get(bp.kind, "x"), color="k", ms=6, mfc="none")
                ax.annotate(
                    bp.kind.replace("_", " "),
                    (bp.value, yb),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize=7,
                )
    ax.set_xlabel(branches[0].parameter if branches else "parameter")
    ax.set_ylabel(component)
    drawn = [line.get_ydata() for line in ax.get_lines()]
    keep_span(ax, motion_scale(*drawn), axes="y")  # a flat branch: a line, not noise
    legend(ax, fontsize=8)
    ax.set_title("periodic orbits: solid stable, dashed unstable")
    return fig

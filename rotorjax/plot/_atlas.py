"""Maps of an atlas: the symbols of the seed paper's Fig. 4 and a colour map of lambda_1.

Both take an atlas (an ``open_atlas`` Dataset or a file path), the two grid axes to plot
(``x``, ``y``) and a selection of the other axes; one panel is drawn per value of every
remaining axis of length > 1. They return a :class:`matplotlib.figure.Figure` (no pyplot
state is touched; ``fig.savefig(path)`` writes it).
"""

from __future__ import annotations

import itertools
import json
import math
import textwrap

import numpy as np

from .._analysis import INCONSISTENT, MOTION_LABELS, ClassifierSettings, Motion
from .._studies import open_atlas
from ._curves import overlay_curves
from ._span import plain_ticks

#: The width of a panel and the room of the legend beside the panels (inches).
PANEL_WIDTH, LEGEND_WIDTH = 5.0, 2.6
#: The size of the panels' titles (points) and the mean width of a character of them (as a
#: fraction of the size): a title is wrapped to the width of its panel.
TITLE_SIZE, CHAR_WIDTH = 10, 0.55

_SYMBOLS = {
    "synchronous": dict(marker="o", s=14, facecolors="k", edgecolors="k"),
    "period-2": dict(marker="x", s=40, c="k", linewidths=1.2),
    "period-4": dict(marker="$\\ast$", s=70, c="k"),
    "period-8": dict(marker="$\\dagger$", s=70, c="k"),
    "synchronous-after-chaotic-transient": dict(marker="$\\odot$", s=90, c="k"),
    "quasi-periodic": dict(marker="o", s=70, facecolors="none", edgecolors="k", linewidths=1.2),
    "chaotic": dict(marker="o", s=110, facecolors="k", edgecolors="k"),
    "unsettled": dict(marker="v", s=45, facecolors="none", edgecolors="tab:purple"),
    "unbounded": dict(marker="^", s=50, facecolors="none", edgecolors="tab:red"),
    "failed": dict(marker="s", s=40, facecolors="none", edgecolors="tab:gray"),
    "not computed": dict(marker=".", s=10, c="0.8"),
}

#: How the legend names each symbol (the captions of the paper's Fig. 4).
LEGEND = {
    "synchronous": "synchronous (period $T_s$)",
    "period-2": "period $2T_s$",
    "period-4": "period $4T_s$",
    "period-8": "period $8T_s$",
    "synchronous-after-chaotic-transient": "synchronous after chaotic transient",
    "quasi-periodic": "quasi-periodic",
    "chaotic": "chaotic",
    "unsettled": "unsettled (still converging)",
    "unbounded": "unbounded",
    "failed": "integration failed",
    "not computed": "not computed",
}


def symbol(code: int, period: int) -> tuple[str, dict]:
    """The symbol the seed paper's Fig. 4 draws a motion with.

    • synchronous, × period 2, * period 4, † period 8, ⊙ synchronous after a chaotic
    transient, O quasi-periodic, ● chaotic; any other period n is drawn as the number n;
    unsettled, unbounded and failed lanes get their own markers, unknown codes (lanes not
    computed) a grey dot.

    **Arguments:** ``code``: a :class:`~rotorjax.Motion` code; ``period``: its period.

    **Returns:** ``(key, style)``: the legend key (the motion's label) and the keyword
    arguments of ``Axes.scatter``.
    """
    code, period = int(code), int(period)
    if code == Motion.periodic:
        key = f"period-{period}"
        if key in _SYMBOLS:
            return key, _SYMBOLS[key]
        return key, dict(marker=f"${period}$", s=60 + 30 * len(str(period)), c="tab:blue")
    key = MOTION_LABELS.get(code, "not computed")
    return key, _SYMBOLS[key]


def _legend_label(key: str) -> str:
    if key in LEGEND:
        return LEGEND[key]
    return f"period ${key.split('-')[1]}T_s$"


def _dataset(atlas):
    if isinstance(atlas, str):
        return open_atlas(atlas)
    return atlas


def _select(ds, select: dict | None):
    """Apply ``{name: value}`` selections: dims by value (nearest for numbers), members of
    a zipped axis (e.g. ``he`` of ``damping``) by their nearest value."""
    for name, value in (select or {}).items():
        if name in ds.dims:
            if np.issubdtype(ds[name].dtype, np.number):
                ds = ds.sel({name: [float(value)]}, method="nearest")
            else:
                if str(value) not in [str(v) for v in ds[name].values]:
                    raise ValueError(
                        f"select {name}={value}: no such value "
                        f"(have {', '.join(map(str, ds[name].values))})"
                    )
                ds = ds.sel({name: [str(value)]})
        elif name in ds.coords and ds[name].ndim == 1:
            dim = ds[name].dims[0]
            coord = np.asarray(ds[name].values, float)
            dist = np.abs(coord - float(value))
            idx = np.flatnonzero(dist <= dist.min() + 1e-12 * max(1.0, abs(float(value))))
            ds = ds.isel({dim: idx})
        else:
            raise ValueError(f"select {name}: not an axis of this atlas (axes: {_axes(ds)})")
    return ds


def _axes(ds) -> str:
    return ", ".join(ds["motion"].dims)


def _panels(ds, x: str, y: str):
    for name in (x, y):
        if name not in ds["motion"].dims:
            raise ValueError(f"x/y {name}: not an axis of this atlas (axes: {_axes(ds)})")
    if x == y:
        raise ValueError(f"x and y are both {x}")
    rest = [d for d in ds["motion"].dims if d not in (x, y) and ds.sizes[d] > 1]
    combos = list(itertools.product(*(range(ds.sizes[d]) for d in rest))) or [()]
    for combo in combos:
        sub = ds.isel(dict(zip(rest, combo, strict=True)))
        sub = sub.isel({d: 0 for d in sub["motion"].dims if d not in (x, y)})
        parts = []
        for d, i in zip(rest, combo, strict=True):
            value = ds[d].values[i]
            parts.append(f"{d}={value:g}" if isinstance(value, float | np.floating) else str(value))
        yield sub.transpose(y, x, ...), ", ".join(parts)


def _wrapped(text: str, inches: float, size: float) -> str:
    """``text`` broken into lines that fit ``inches`` at a font of ``size`` points (a long
    title stays over its panel, clear of the legend beside it)."""
    chars = max(12, int(0.85 * inches * 72 / (CHAR_WIDTH * size)))
    return "\n".join(textwrap.wrap(text, chars, break_on_hyphens=False)) if text else ""


def _titles(fig, ax, label: str, title, cols: int, many: bool) -> None:
    """A panel's title (its values of the other axes, or the figure's title for one panel)
    and the figure's title over several panels, each wrapped to the width it has."""
    ax.set_title(_wrapped(label or (title or ""), PANEL_WIDTH, TITLE_SIZE), fontsize=TITLE_SIZE)
    if title and many:
        width = PANEL_WIDTH * cols + LEGEND_WIDTH
        fig.suptitle(_wrapped(title, width, 1.2 * TITLE_SIZE), fontsize=1.2 * TITLE_SIZE)
    plain_ticks(ax)  # the grid's values in full: a zoom's narrow range, no offset


def _figure(n: int, width: float = PANEL_WIDTH, height: float = 4.2):
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    from matplotlib.figure import Figure  # lazily: importing matplotlib costs ~1 s

    size = (width * cols + (LEGEND_WIDTH if n else 0), height * rows)
    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes


#: The ring drawn around a point whose verdict is inconsistent (``rotorjax.INCONSISTENT``).
INCONSISTENT_RING = dict(marker="o", s=260, facecolors="none", edgecolors="tab:red", linewidths=1)
INCONSISTENT_LABEL = "inconsistent verdict (tests disagree)"


def _mark_inconsistent(ax, sub, x, y):
    """Ring the points of one panel whose flags make the verdict inconsistent; the handle or
    None (an atlas without flags, format version 1, marks nothing)."""
    if "flags" not in sub:
        return None
    xs, ys = np.meshgrid(sub[x].values, sub[y].values)
    bad = (np.asarray(sub["flags"].values, int) & int(INCONSISTENT)) != 0
    if not bad.any():
        return None
    return ax.scatter(xs[bad], ys[bad], label=INCONSISTENT_LABEL, **INCONSISTENT_RING)


def plot_motion_map(
    atlas, x: str = "B1", y: str = "B0", *, select: dict | None = None, title=None, curves=None
):
    """The map of motion kinds over two axes of an atlas: the seed paper's Fig. 4.

    The symbols of Fig. 4 (see :func:`symbol`) and a legend; one panel per value of every
    other axis of length > 1 left after ``select``. Points whose verdict is inconsistent
    (their tests disagree, or the exponents miss the sum rule: ``rotorjax.INCONSISTENT``)
    are ringed in red.

    **Arguments:**

    - ``atlas``: an atlas Dataset (:func:`rotorjax.open_atlas`) or the path of its file;
    - ``x``, ``y``: the grid axes of the map;
    - ``select``: ``{axis or zipped member: value}`` (the nearest value is taken);
    - ``title``: the figure's title (panels are titled by the values of the other axes);
    - ``curves``: two-parameter bifurcation curves (or curve files) in ``(x, y)`` drawn over
      every panel (:func:`rotorjax.plot.overlay_curves`).

    **Returns:** the :class:`matplotlib.figure.Figure`.

    **Raises:** ``ValueError`` for an axis the atlas lacks, ``x == y``, a selection that
    matches no value, or a curve in other parameters.
    """
    ds = _select(_dataset(atlas), select)
    panels = list(_panels(ds, x, y))
    fig, axes = _figure(len(panels))
    seen: dict[str, object] = {}
    for ax, (sub, label) in zip(axes, panels, strict=False):
        xs, ys = np.meshgrid(sub[x].values, sub[y].values)
        codes = np.asarray(sub["motion"].values, int)
        periods = np.asarray(sub["period"].values, int)
        groups: dict[str, list] = {}
        for idx in np.ndindex(codes.shape):
            key, style = symbol(codes[idx], periods[idx])
            groups.setdefault(key, [style, [], []])
            groups[key][1].append(xs[idx])
            groups[key][2].append(ys[idx])
        for key, (style, gx, gy) in groups.items():
            handle = ax.scatter(gx, gy, label=_legend_label(key), **style)
            seen.setdefault(key, handle)
        ring = _mark_inconsistent(ax, sub, x, y)
        if ring is not None:
            seen.setdefault(INCONSISTENT_LABEL, ring)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        _titles(fig, ax, label, title, min(len(panels), 3), bool(panels[0][1]))
        ax.margins(0.06)
    order = list(_SYMBOLS) + sorted(
        k for k in seen if k not in _SYMBOLS and k != INCONSISTENT_LABEL
    )
    order.append(INCONSISTENT_LABEL)
    handles = [seen[k] for k in order if k in seen]
    fig.legend(
        handles,
        [k if k == INCONSISTENT_LABEL else _legend_label(k) for k in order if k in seen],
        loc="outside right upper",
        fontsize=8,
        frameon=False,
    )
    return fig if curves is None else overlay_curves(fig, curves, x, y)


def _chaos_threshold(ds) -> float:
    """The largest exponent above which the atlas's classifier calls a motion chaotic (its
    spec's ``[analysis.classifier] chaos_threshold``, else the default)."""
    default = ClassifierSettings().chaos_threshold
    try:
        analysis = json.loads(ds.attrs["spec"]).get("analysis", {})
        return float((analysis.get("classifier") or {}).get("chaos_threshold", default))
    except (KeyError, TypeError, ValueError):
        return default


def plot_lyapunov_map(
    atlas, x: str = "B1", y: str = "B0", *, select: dict | None = None, title=None, curves=None
):
    """A colour map of the largest Lyapunov exponent over two axes of an atlas.

    ``lambda_1`` (1/tau) in diverging colours centred on 0 (red chaotic, blue stable),
    spanning at least the classifier's chaos threshold (a map without chaos is pale, not
    noise in full colour), panels and inconsistent points as in :func:`plot_motion_map`.

    **Arguments:** as :func:`plot_motion_map`.

    **Returns:** the :class:`matplotlib.figure.Figure`.

    **Raises:** ``ValueError`` as :func:`plot_motion_map`, and for an atlas computed
    without exponents.
    """
    ds = _select(_dataset(atlas), select)
    if "lyapunov" not in ds:
        raise ValueError(f"{ds.attrs.get('source_file', 'atlas')}: no lyapunov results")
    panels = list(_panels(ds, x, y))
    fig, axes = _figure(len(panels))
    values = np.asarray(ds["lyapunov"].isel(exponent=0).values, float)
    finite = values[np.isfinite(values)]
    # the colours span at least the chaos threshold: exponents of stable and quasi-periodic
    # rotors (|lambda_1| ~ 1e-4) stay pale, never the full red of chaos
    span = max(float(np.max(np.abs(finite))) if finite.size else 0.0, _chaos_threshold(ds))
    from matplotlib.colors import TwoSlopeNorm  # lazily: importing matplotlib costs ~1 s

    norm = TwoSlopeNorm(vcenter=0.0, vmin=-span, vmax=span)
    mesh = ring = None
    for ax, (sub, label) in zip(axes, panels, strict=False):
        z = np.asarray(sub["lyapunov"].isel(exponent=0).values, float)
        mesh = ax.pcolormesh(
            sub[x].values, sub[y].values, z, shading="nearest", cmap="RdBu_r", norm=norm
        )
        ring = _mark_inconsistent(ax, sub, x, y) or ring
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        _titles(fig, ax, label, title, min(len(panels), 3), bool(panels[0][1]))
    fig.colorbar(mesh, ax=list(axes[: len(panels)]), label="$\\lambda_1$ (1/$\\tau$)")
    if ring is not None:  # under the maps, never over a cell
        fig.legend([ring], [INCONSISTENT_LABEL], loc="outside lower center", fontsize=8,
                   frameon=False)  # fmt: skip
    return fig if curves is None else overlay_curves(fig, curves, x, y)

"""Legends that list only what is drawn.

A figure labels its artists as it draws them, and some of them can come out empty: the
coast-down half of a run-up that has none, the unstable whirl of a frequency response whose
range holds no fold, the section points of a lane that failed. :func:`legend` builds an axes'
legend from the labelled artists that show at least one finite point, one entry per label
(the first such artist), and draws no legend when nothing labelled is drawn.
"""

from __future__ import annotations

import numpy as np


def drawn(artist) -> bool:
    """Whether an artist shows anything: a line with a finite ``(x, y)`` point, a collection
    (scatter) with a finite offset, or any other kind of artist (text, patches, images)."""
    if hasattr(artist, "get_xydata"):  # Line2D
        xy = np.asarray(artist.get_xydata(), float).reshape(-1, 2)
        return bool(np.any(np.all(np.isfinite(xy), axis=-1)))
    if hasattr(artist, "get_offsets"):  # PathCollection, PolyCollection, ...
        xy = np.ma.filled(np.ma.asarray(artist.get_offsets(), float), np.nan).reshape(-1, 2)
        return bool(np.any(np.all(np.isfinite(xy), axis=-1)))
    return True


def entries(ax) -> tuple[list, list[str]]:
    """The ``(handles, labels)`` of :func:`legend`: for each label of the axes' artists, the
    first artist with that label that is :func:`drawn`."""
    handles, labels = ax.get_legend_handles_labels()
    seen: dict[str, object] = {}
    for handle, label in zip(handles, labels, strict=True):
        if label not in seen and drawn(handle):
            seen[label] = handle
    return list(seen.values()), list(seen)


def legend(ax, **kwargs):
    """The axes' legend of the drawn artists (:func:`entries`), or ``None`` (and no legend)
    when no labelled artist is drawn.

    **Arguments:**

    - ``ax``: the matplotlib ``Axes``;
    - ``kwargs``: passed to ``Axes.legend`` (``fontsize``, ``loc``, ...).

    **Returns:** the ``Legend``, or ``None``.
    """
    handles, labels = entries(ax)
    if not handles:
        return None
    return ax.legend(handles, labels, **kwargs)

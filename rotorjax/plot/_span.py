"""Axes that keep a sensible span: a periodic section drawn as its n points, not as a cloud.

matplotlib autoscales an axis onto the range of its data, however small, and then prints the
common part of the tick values as an offset (``1e-11 +2.345e-1``). A synchronous rotor's
Poincare section is one point repeated to within the integrator's tolerance (~1e-11): drawn
that way its points spread over the whole panel and look chaotic. :func:`keep_span` widens
such a range to a fixed fraction of the motion's own scale (:func:`motion_scale`), centred on
the data, and turns the offset off, so a period-n section shows n points and every tick label
reads as a plain value. Ranges wider than that floor are left as matplotlib drew them.
"""

from __future__ import annotations

import numpy as np

#: The least span an axis keeps: this fraction of the motion's scale (the largest |value|).
MIN_SPAN_FRACTION = 0.05
#: The least scale of a motion (dimensionless state units): below it a rotor is at rest, and
#: its section drawn as one point (integration tolerances, ~1e-10, sit far below it).
REST_SCALE = 1e-6


def motion_scale(*arrays) -> float:
    """The scale of a motion: the largest finite ``|value|`` of the arrays (its samples, its
    section, the values an axis draws), never below :data:`REST_SCALE`.

    **Arguments:** ``arrays``: array-likes (any shapes; NaN and inf are ignored).

    **Returns:** the scale, a float.
    """
    scale = REST_SCALE
    for a in arrays:
        a = np.abs(np.asarray(a, float))
        a = a[np.isfinite(a)]
        if a.size:
            scale = max(scale, float(a.max()))
    return scale


def keep_span(ax, scale: float, *, axes: str = "xy", fraction: float = MIN_SPAN_FRACTION):
    """Give the linear axes of ``ax`` at least ``fraction * scale`` of span, and no offset.

    Call it once the data are drawn (and autoscaled): an axis whose view range is narrower
    than ``fraction`` times the larger of ``scale`` and its own largest ``|limit|`` gets that
    span, centred on its data (the data limits are widened and the axis autoscaled again, so
    autoscaling stays on: ``ax.relim()`` and a redraw start afresh, and an equal aspect still
    adjusts the limits); every linear axis of ``ax`` then prints plain tick values
    (``useOffset=False``), a widened one at most four tick intervals (its labels are long).
    Log axes, and axes whose limits were set by hand, are left as they are.

    **Arguments:**

    - ``ax``: a matplotlib ``Axes``;
    - ``scale``: the motion's scale (:func:`motion_scale`);
    - ``axes``: which axes, ``"x"``, ``"y"`` or ``"xy"``;
    - ``fraction``: the least span, as a fraction of the scale.

    **Returns:** the names of the axes widened (e.g. ``"y"``; ``""`` when none).

    **Raises:** ``ValueError`` for a ``scale`` or ``fraction`` that is not a positive number,
    or ``axes`` other than ``"x"``, ``"y"``, ``"xy"``.
    """
    if axes not in ("x", "y", "xy"):
        raise ValueError(f"axes must be 'x', 'y' or 'xy', got {axes!r}")
    for name, value in (("scale", scale), ("fraction", fraction)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    widened = ""
    for name in axes:
        axis = ax.xaxis if name == "x" else ax.yaxis
        if axis.get_scale() != "linear":
            continue
        lo, hi = sorted(ax.get_xlim() if name == "x" else ax.get_ylim())
        least = fraction * max(scale, abs(lo), abs(hi))
        auto = ax.get_autoscalex_on() if name == "x" else ax.get_autoscaley_on()
        if auto and np.isfinite(lo) and np.isfinite(hi) and hi - lo < least:
            data = ax.dataLim.intervalx if name == "x" else ax.dataLim.intervaly
            mid = 0.5 * (data[0] + data[1]) if np.all(np.isfinite(data)) else 0.5 * (lo + hi)
            corners = np.zeros((2, 2))
            corners[:, 0 if name == "x" else 1] = mid - least / 2, mid + least / 2
            ax.update_datalim(corners, updatex=name == "x", updatey=name == "y")
            ax.autoscale_view(scalex=name == "x", scaley=name == "y")
            axis.set_major_locator(_few_ticks())  # labels of a narrow span are long
            widened += name
        elif getattr(axis.get_major_locator(), "_keep_span", False):
            from matplotlib.ticker import AutoLocator

            axis.set_major_locator(AutoLocator())  # a redrawn axis, wide again
    plain_ticks(ax, axes)
    return widened


def _few_ticks():
    """The ticks of a widened axis: at most 4 intervals of 1, 2 or 5 units (its labels carry
    the digits of the centre, so the default's 2.5-steps would crowd them)."""
    from matplotlib.ticker import MaxNLocator  # lazily: importing matplotlib costs ~1 s

    locator = MaxNLocator(nbins=4, steps=[1, 2, 5, 10])
    locator._keep_span = True
    return locator


def plain_ticks(ax, axes: str = "xy") -> None:
    """Print the plain values on the linear axes of ``ax``: no offset (``+2.345e-1``), which
    makes a narrow range read as noise around zero.

    **Arguments:** ``ax``: a matplotlib ``Axes``; ``axes``: ``"x"``, ``"y"`` or ``"xy"``.
    """
    from matplotlib.ticker import ScalarFormatter  # lazily: importing matplotlib costs ~1 s

    for name in axes:
        formatter = (ax.xaxis if name == "x" else ax.yaxis).get_major_formatter()
        if isinstance(formatter, ScalarFormatter):
            formatter.set_useOffset(False)

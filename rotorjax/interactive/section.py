"""Sections that start where the user clicks: coexisting attractors appear one colour each.

:class:`SectionRuns` (the logic, headless) turns clicks on the ``(u, u')`` or ``(v, v')``
plane into initial states and runs every pending click as one batch of
:func:`rotorjax.analyse` (the section and the verdict of each rotor, with its largest
exponent; padded to a fixed number of lanes, so a new batch compiles
nothing); :class:`SectionExplorer` (:func:`explore_section`) is its widgets.
"""

from __future__ import annotations

import numpy as np

from .._analysis import analyse
from .._model import STATE_LABELS, Params
from .logic import require_widgets, widget_canvas

#: The planes a click may be on, and the state components it sets.
PLANES = {"u": (0, 1), "v": (2, 3)}
#: The planes' extent before any section leaves it (a section outside widens it).
EXTENT = 1.5
#: The longest period a section's verdict looks for.
MAX_PERIOD = 32
#: The sizes of the rotors' section markers, in turn: the first rotors' larger, so that two
#: rotors on one attractor show both colours (a ring around a dot).
RUN_SIZES = (6.0, 4.5, 3.0)
#: The most rotors the legend lists (the latest ones), and what its lines say.
LEGEND_ROTORS = 16
LEGEND_TITLE = (
    "Poincaré sections, one colour per rotor:\nrotor (its start u, u′, v, v′): its motion"
)


class SectionRuns:
    """Rotors started from clicked states, each with its Poincaré section.

    **Arguments:**

    - ``model``, ``params`` (a scalar :class:`rotorjax.Params` or a dict of its fields),
      ``integrator``: as :func:`rotorjax.simulate`;
    - ``y0``: the state whose other two components a click keeps (default: rest);
    - ``transient_cycles``, ``record_cycles``: each run's horizon;
    - ``lanes``: the batch is padded to a multiple of this many rotors (one compilation
      serves every batch up to it).

    ``pending`` holds the states clicked and not yet run; ``runs`` the ``(y0, section)`` of
    each run, in order (run ``i`` is drawn in colour ``C{i}``), with ``labels`` and
    ``periods`` its verdict: :func:`rotorjax.analyse` with the largest exponent (``"unsettled"``
    for a section still converging), the period in forcing cycles (0: none).
    """

    def __init__(self, model="coupled", params=None, y0=None, *, transient_cycles=100,
                 record_cycles=300, lanes=8, integrator=None):  # fmt: skip
        from ..paper import CASE_26

        params = dict(CASE_26) if params is None else params
        self.params = params if isinstance(params, Params) else Params(**params)
        if np.asarray(self.params.r).shape != ():
            raise ValueError("params must be one rotor's (scalar fields)")
        self.model, self.integrator = model, integrator
        self.base = np.zeros(4) if y0 is None else np.asarray(y0, float).reshape(-1)
        if self.base.shape != (4,):
            raise ValueError(f"y0 must be 4 numbers (u, u', v, v'), got {y0!r}")
        if isinstance(lanes, bool) or not isinstance(lanes, int) or lanes < 1:
            raise ValueError(f"lanes must be a positive integer, got {lanes!r}")
        self.transient_cycles, self.record_cycles, self.lanes = (
            transient_cycles,
            record_cycles,
            lanes,
        )
        self.pending: list[np.ndarray] = []
        self.runs: list[tuple[np.ndarray, np.ndarray]] = []
        self.labels: list[str] = []
        self.periods: list[int] = []
        self.batches = 0

    def click(self, plane: str, x: float, xdot: float) -> np.ndarray:
        """Queue a rotor started at a point of a plane (``"u"``: ``(u, u')``, ``"v"``:
        ``(v, v')``; the other components from ``y0``); returns its initial state."""
        if plane not in PLANES:
            raise ValueError(f"plane must be one of {', '.join(PLANES)}, got {plane!r}")
        state = self.base.copy()
        i, j = PLANES[plane]
        state[i], state[j] = float(x), float(xdot)
        self.pending.append(state)
        return state

    def run(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Run every pending click as one batch (:func:`rotorjax.analyse`, with lambda_1).

        **Returns:** the new runs ``(y0, section (K, 4))`` (also appended to ``runs``).
        """
        if not self.pending:
            return []
        states = np.array(self.pending)
        n = len(states)
        size = -(-n // self.lanes) * self.lanes
        batch = np.concatenate([states, np.repeat(states[:1], size - n, axis=0)])
        # the verdict on each rotor with its largest exponent: without it a chaotic set of
        # a short run reads as "unsettled"
        result = analyse(
            self.model, self.params, batch, transient_cycles=self.transient_cycles,
            record_cycles=self.record_cycles, integrator=self.integrator, lyapunov="largest",
            max_period=MAX_PERIOD, keep_trajectory=True, tolerance_check=None,  # at once
        )  # fmt: skip
        sections = np.asarray(result.trajectory.section)[:n]
        new = [(states[k], sections[k]) for k in range(n)]
        self.runs.extend(new)
        self.labels.extend(str(v) for v in np.asarray(result.labels)[:n])
        self.periods.extend(int(v) for v in np.asarray(result.period)[:n])
        self.pending = []
        self.batches += 1
        return new

    def clear(self) -> None:
        """Forget every run and pending click."""
        self.runs, self.pending, self.labels, self.periods = [], [], [], []


class SectionExplorer:
    """The widgets of :func:`explore_section` around :class:`SectionRuns` (``runs``,
    ``figure``, ``axes``, ``legend_axes``, ``canvas``, ``auto``, ``run_button``,
    ``clear_button``, ``label``, ``widget``); the legend names what each marker and colour
    is."""

    def __init__(self, runs: SectionRuns, auto: bool = True):
        widgets, _ = require_widgets()
        self.runs = runs
        from matplotlib.figure import Figure  # matplotlib only where a figure is drawn

        self.figure = Figure(figsize=(12.5, 4.6), layout="constrained", dpi=72)
        # the legend in a column of its own, left out of the layout: the planes keep their
        # place however long the legend grows (a click lands where it was aimed)
        grid = self.figure.add_gridspec(1, 3, width_ratios=(1.0, 1.0, 0.95))
        self.axes = {plane: self.figure.add_subplot(grid[0, i]) for i, plane in enumerate(PLANES)}
        self.legend_axes = self.figure.add_subplot(grid[0, 2])
        self.legend_axes.axis("off")
        for plane, ax in self.axes.items():
            i, j = PLANES[plane]
            ax.set_xlabel(STATE_LABELS[i])
            ax.set_ylabel(STATE_LABELS[j])
            ax.set_xlim(-EXTENT, EXTENT)
            ax.set_ylim(-EXTENT, EXTENT)
            ax.set_title(f"click on ({STATE_LABELS[i]}, {STATE_LABELS[j]}) to start a rotor",
                         fontsize="medium", loc="left")  # fmt: skip
        self.canvas = widget_canvas(self.figure)
        self.canvas.mpl_connect("button_press_event", self._on_click)
        self.auto = widgets.Checkbox(value=auto, description="run each click at once")
        self.run_button = widgets.Button(description="run pending clicks")
        self.clear_button = widgets.Button(description="clear")
        self.label = widgets.HTML()
        self.run_button.on_click(lambda _: self.run())
        self.clear_button.on_click(lambda _: self.clear())
        tools = widgets.HBox([self.auto, self.run_button, self.clear_button])
        self.widget = widgets.VBox([tools, self.canvas, self.label])
        self.widget.add_class("rotorjax-explore-section")  # a handle for pages and tests
        self._legend()
        self._say()

    def _say(self):
        self.label.value = (
            f"{len(self.runs.runs)} rotors in {self.runs.batches} batches; "
            f"{len(self.runs.pending)} clicks pending"
        )

    def _on_click(self, event):
        plane = next((p for p, ax in self.axes.items() if event.inaxes is ax), None)
        if plane is None or event.xdata is None:
            return
        self.click(plane, event.xdata, event.ydata)

    def click(self, plane: str, x: float, xdot: float) -> None:
        """A click on a plane: queue that state (and run it at once in the ``auto`` mode)."""
        self.runs.click(plane, x, xdot)
        self.axes[plane].plot([x], [xdot], "x", color="0.4", ms=6)
        if self.auto.value:
            self.run()
        else:
            self._say()
            self.canvas.draw_idle()

    def run(self) -> None:
        """Run the pending clicks as one batch and add each section in its own colour."""
        first = len(self.runs.runs)
        for k, (_, section) in enumerate(self.runs.run(), start=first):
            for plane, ax in self.axes.items():
                i, j = PLANES[plane]
                ax.plot(section[:, i], section[:, j], "o", mew=0, color=f"C{k % 10}",
                        ms=RUN_SIZES[k % len(RUN_SIZES)])  # fmt: skip
        self._redraw()

    def clear(self) -> None:
        """Remove every section."""
        self.runs.clear()
        for ax in self.axes.values():
            for line in list(ax.lines):
                line.remove()
        self._redraw()

    def _redraw(self) -> None:
        self._fit()
        self._legend()
        self._say()
        self.canvas.draw_idle()

    def _fit(self) -> None:
        """Each plane: +-EXTENT, widened (by a margin) to hold every section and click."""
        for ax in self.axes.values():
            lo, hi = np.full(2, -EXTENT), np.full(2, EXTENT)
            for line in ax.lines:
                xy = np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
                xy = xy[np.all(np.isfinite(xy), axis=1)]
                if len(xy):
                    lo, hi = np.minimum(lo, xy.min(axis=0)), np.maximum(hi, xy.max(axis=0))
            pad = 0.05 * (hi - lo)
            lo = np.where(lo < -EXTENT, lo - pad, lo)
            hi = np.where(hi > EXTENT, hi + pad, hi)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])

    def _legend(self) -> None:
        """The legend beside the planes: the clicked starts' marker, then each rotor's colour,
        its initial state and its section's period (the last :data:`LEGEND_ROTORS`)."""
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], ls="none", marker="x", color="0.4", ms=6)]
        labels = ["a clicked start"]
        runs = list(enumerate(zip(self.runs.runs, self.runs.labels, strict=True)))
        if len(runs) > LEGEND_ROTORS:
            handles.append(Line2D([], [], ls="none"))
            labels.append(f"({len(runs) - LEGEND_ROTORS} earlier rotors not listed)")
        for k, ((y0, _), label) in runs[-LEGEND_ROTORS:]:
            handles.append(Line2D([], [], ls="none", marker="o", ms=5, mew=0, color=f"C{k % 10}"))
            start = ", ".join(f"{round(v, 3) + 0.0:.3g}" for v in y0)  # a click: ~1/1000
            labels.append(f"rotor {k + 1} ({start}): {label}")
        legend = self.legend_axes.legend(handles, labels, loc="upper left", fontsize="small",
                                         title=LEGEND_TITLE, frameon=False, borderaxespad=0,
                                         title_fontsize="small", alignment="left")  # fmt: skip
        legend.set_in_layout(False)

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def explore_section(model="coupled", params=None, y0=None, *, transient_cycles=100,
                    record_cycles=300, lanes=8, auto=True, integrator=None):  # fmt: skip
    """Start rotors by clicking on their Poincaré section in Jupyter: each click on the
    ``(u, u')`` or ``(v, v')`` plane starts a rotor there, and its section (the
    stroboscopic map of the seed paper's section 4, Figs. 5(e, f)) is added in its own
    colour, so coexisting attractors appear as the user clicks. A legend beside the planes
    names the clicked starts' marker and, for each rotor, its colour, its initial state and
    its motion (the verdict of :func:`rotorjax.analyse`: ``synchronous``, ``period-2``,
    ``unsettled``, ``chaotic``, ...); a section that leaves the planes' +-1.5 widens them.

    With ``auto`` off, clicks accumulate and *run pending clicks* runs them as one batch.

    **Arguments:** as :class:`SectionRuns`; ``auto``: run each click at once.

    **Returns:** a :class:`SectionExplorer` (shown by Jupyter; ``.widget`` is the ipywidget).

    **Raises:** ``ImportError`` without the ``[jupyter]`` extra; ``ValueError`` as
    :class:`SectionRuns`.
    """
    require_widgets()
    runs = SectionRuns(
        model, params, y0, transient_cycles=transient_cycles, record_cycles=record_cycles,
        lanes=lanes, integrator=integrator,
    )  # fmt: skip
    return SectionExplorer(runs, auto=auto)

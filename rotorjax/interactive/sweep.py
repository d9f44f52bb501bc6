"""A bifurcation sweep to navigate: a click on the seed paper's Fig. 6 diagram loads that
value's rotor into the single-rotor view, recomputed beside its stored label.

:class:`SweepNavigator` is the logic (the swept value nearest a click, its parameters and
initial state from the file, the sweep's settings) and runs headless;
:class:`SweepExplorer` (:func:`explore_sweep`) is its widgets.
"""

from __future__ import annotations

import json
import os

import numpy as np

from .._model import PARAM_NAMES
from .._specs import parse_analysis, parse_integration
from .._studies import open_sweep
from ..plot import plot_bifurcation
from .logic import require_widgets, summary_text, widget_canvas
from .rotor import RotorState, show_rotor

#: The resolution of the diagram in the page (pixels per inch): 8 in wide, 800 px.
DIAGRAM_DPI = 100


class SweepNavigator:
    """The state of a sweep explorer: the sweep, the direction and IC set a click loads.

    **Arguments:** ``sweep``: the path of a sweep file (:func:`rotorjax.run_sweep`) or its
    :func:`rotorjax.open_sweep` Dataset; ``direction``, ``ic``: the ones a click loads
    (default: the first of each).

    **Raises:** ``ValueError`` for a direction or IC set the sweep does not hold.
    """

    def __init__(self, sweep, direction=None, ic=None):
        self.ds = open_sweep(os.fspath(sweep)) if isinstance(sweep, str | os.PathLike) else sweep
        self.parameter = str(self.ds.attrs["parameter"])
        data = json.loads(self.ds.attrs["spec"])
        self.integration = parse_integration(data.get("integration"))
        self.analysis = parse_analysis(data.get("analysis"))
        self.mode = str(self.ds.attrs.get("mode", "independent"))
        self.direction = self._check("direction", direction)
        self.ic = self._check("ic", ic)

    def _check(self, dim: str, value):
        values = [str(v) for v in self.ds[dim].values]
        if value is None:
            return values[0]
        if str(value) not in values:
            raise ValueError(f"{dim} {value!r}: not in this sweep (have {', '.join(values)})")
        return str(value)

    def choose(self, direction=None, ic=None) -> None:
        """Change the direction and/or IC set that a click loads."""
        if direction is not None:
            self.direction = self._check("direction", direction)
        if ic is not None:
            self.ic = self._check("ic", ic)

    def index_at(self, xdata: float) -> int:
        """The step of the sweep nearest to a value of the swept parameter."""
        values = np.asarray(self.ds[self.parameter].values, float)
        return int(np.argmin(np.abs(values - float(xdata))))

    def point(self, step: int) -> dict:
        """One step of the sweep as stored: ``value``, ``params``, ``y0`` (the IC set's
        state; in a continuation, the previous step's final state) and ``stored`` (label,
        period, lambda1)."""
        sel = dict(direction=self.direction, ic=self.ic)
        ds = self.ds.sel(sel).isel({self.parameter: step})
        params = {k: float(ds[k].values) for k in PARAM_NAMES if k in ds}
        y0 = np.asarray(self.ds["initial_state"].sel(ic=self.ic).values, float)
        if self.mode != "independent":
            order = np.argsort(np.asarray(self.ds[self.parameter].values, float))
            if self.direction == "down":
                order = order[::-1]
            pos = int(np.flatnonzero(order == step)[0])
            if pos > 0:
                prev = self.ds["final_state"].sel(sel).isel({self.parameter: order[pos - 1]})
                y0 = np.asarray(prev.values, float)
        lyap = np.asarray(ds["lyapunov"].values).ravel() if "lyapunov" in ds else np.array([])
        stored = {
            "label": str(ds["motion_label"].values),
            "period": int(ds["period"].values),
            "lambda1": float(lyap[0]) if lyap.size else float("nan"),
            "margin": float("nan"),
        }
        value = float(self.ds[self.parameter].values[step])
        return {"value": value, "params": params, "y0": y0, "stored": stored}

    def rotor(self, step: int, samples_per_cycle: int = 32) -> RotorState:
        """A :class:`RotorState` of one step with the sweep's model, parameters, initial
        state, horizon and settings (not yet run)."""
        point = self.point(step)
        kw = self.analysis.kwargs()
        return RotorState(
            str(self.ds.attrs.get("model", "coupled")), point["params"], point["y0"],
            transient_cycles=self.integration.transient_cycles,
            record_cycles=self.integration.record_cycles, samples_per_cycle=samples_per_cycle,
            lyapunov=kw["lyapunov"], max_period=kw["max_period"],
            integrator=self.integration.integrator(), settings=kw.get("settings"),
        )  # fmt: skip


class SweepExplorer:
    """The widgets of :func:`explore_sweep` around a :class:`SweepNavigator`: the diagram
    (``canvas``), the direction and IC selectors, and the single-rotor view (``rotor``)."""

    def __init__(self, nav: SweepNavigator):
        widgets, _ = require_widgets()
        import matplotlib.pyplot as plt

        self.nav, self.rotor = nav, None
        fig = plot_bifurcation(nav.ds)
        plt.close(fig)  # drawn through pyplot: handed over to the widget canvas
        fig.set_dpi(DIAGRAM_DPI)  # its size in the page, whatever the user's rcParams say
        self.canvas = widget_canvas(fig)
        self.canvas.mpl_connect("button_press_event", self._on_click)
        self.axes = list(fig.axes)
        self.direction = widgets.Dropdown(
            options=[str(v) for v in nav.ds["direction"].values], value=nav.direction,
            description="direction",
        )  # fmt: skip
        self.ic = widgets.Dropdown(
            options=[str(v) for v in nav.ds["ic"].values], value=nav.ic, description="ic"
        )
        self.direction.observe(lambda c: nav.choose(direction=c["new"]), "value")
        self.ic.observe(lambda c: nav.choose(ic=c["new"]), "value")
        self.compare = widgets.HTML(f"<i>click on the diagram: that {nav.parameter}'s rotor</i>")
        self.rotor_box = widgets.VBox([self.compare])
        selectors = widgets.HBox([self.direction, self.ic])
        self.widget = widgets.VBox([selectors, self.canvas, self.rotor_box])
        self.widget.add_class("rotorjax-explore-sweep")  # a handle for pages and tests

    def _on_click(self, event):
        if event.inaxes in self.axes and event.xdata is not None and event.button == 1:
            self.click(event.xdata)

    def click(self, xdata: float) -> dict:
        """Load the step nearest to a value of the swept parameter, recomputed, beside its
        stored verdict; returns its :meth:`SweepNavigator.point`."""
        step = self.nav.index_at(xdata)
        point = self.nav.point(step)
        state = self.nav.rotor(step)
        self.recomputed = show_rotor(self, state)
        self.compare.value = (
            f"<b>{self.nav.parameter} = {point['value']:.4g} "
            f"({self.nav.ic}, {self.nav.direction}): "
            f"{summary_text(point['stored'], 'stored ')}</b><br>"
            f"<b>{summary_text(self.recomputed, 'recomputed ')}</b>"
        )
        return point

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def explore_sweep(sweep, *, direction=None, ic=None):
    """Explore a bifurcation sweep in Jupyter: a click on the seed paper's Fig. 6 diagram
    loads that value's rotor (its parameters and initial state from the file) into the
    single-rotor view of :func:`explore`, recomputed with the sweep's settings, its stored
    label beside the recomputed one.

    **Arguments:** as :class:`SweepNavigator`.

    **Returns:** a :class:`SweepExplorer` (shown by Jupyter; ``.widget`` is the ipywidget).

    **Raises:** ``ImportError`` without the ``[jupyter]`` extra; ``ValueError`` as
    :class:`SweepNavigator`; ``FileNotFoundError`` for a missing file.
    """
    require_widgets()
    return SweepExplorer(SweepNavigator(sweep, direction, ic))

"""One rotor on sliders: the interactive counterpart of the seed paper's Figs. 5 and 7.

:class:`RotorState` holds the model, the parameters (dimensionless, eq. (17), or the rig of
section 7 in SI units through :class:`rotorjax.PhysicalRotor`) and the initial state, and
runs :func:`rotorjax.analyse` on them; :class:`RotorFigure` draws a run in the layout of
Fig. 5 (time series, phase planes, section, RMS spectra) with the uv orbit of Fig. 7,
updating its lines in place. :func:`explore` puts both behind ipywidgets sliders. The
parameters are traced values in the engine: after the first run a new value redraws without
compiling again.
"""

from __future__ import annotations

import numpy as np

from .._analysis import trajectory_spectra
from .._engine import TWO_PI
from .._model import DISPLACEMENTS, PARAM_NAMES, STATE_LABELS, STATE_NAMES, Params, PhysicalRotor
from ..paper import RIG, RIG_OMEGA
from ..plot import keep_span, motion_scale
from .logic import require_widgets, run_rotor, summary, summary_text, widget_canvas

#: The dimensionless sliders: (min, max, step) for each parameter of eq. (17) and state.
PARAM_RANGES = {
    "r": (0.1, 12.0, 0.01),
    "he": (0.0, 0.5, 0.001),
    "hi": (0.0, 0.5, 0.001),
    "B0": (0.0, 0.3, 0.001),
    "B1": (0.0, 0.6, 0.001),
    "mu": (1.0, 1e5, 1.0),
}
STATE_RANGES = {name: (-2.0, 2.0, 0.001) for name in STATE_NAMES}
#: The rig sliders in SI units (section 7 of the paper): (min, max, step).
RIG_RANGES = {
    "L": (0.05, 1.0, 0.005),
    "d": (2e-4, 5e-3, 1e-5),
    "m": (0.05, 2.0, 0.01),
    "E": (1e10, 4e11, 1e9),
    "T0": (10.0, 1000.0, 1.0),
    "e": (0.0, 5e-3, 1e-5),
    "zeta_e": (0.0, 0.2, 0.0005),
    "zeta_i": (0.0, 0.2, 0.0005),
    "omega": (1.0, 600.0, 0.1),
}


def _scalar(value, name: str) -> float:
    try:
        out = float(np.asarray(value))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


class RotorState:
    """One rotor to explore: the values behind the sliders and the run they give.

    **Arguments:**

    - ``model``: a model name or vector field (as :func:`rotorjax.analyse`);
    - ``params``: a scalar :class:`rotorjax.Params` or a dict of its fields (default: case
      (26) of the paper);
    - ``y0``: the initial state ``(u, u', v, v')`` (default: rest);
    - ``rig``: a dict of :class:`rotorjax.PhysicalRotor` fields and ``omega`` [rad/s]: start
      in the physical-rig mode (eqs. (7), (14), (17));
    - ``transient_cycles``, ``record_cycles``, ``samples_per_cycle``, ``lyapunov``,
      ``max_period``, ``integrator``, ``settings``: the run (:func:`rotorjax.analyse`).

    **Raises:** ``ValueError`` naming a bad parameter, state or rig value.
    """

    def __init__(self, model="coupled", params=None, y0=None, *, rig=None,
                 transient_cycles=500, record_cycles=500, samples_per_cycle=32,
                 lyapunov="largest", max_period=32, integrator=None, settings=None):  # fmt: skip
        from ..paper import CASE_26

        self.model = model
        params = dict(CASE_26) if params is None else params
        if isinstance(params, Params):
            params = {k: getattr(params, k) for k in PARAM_NAMES}
        self.values = {"mu": float(Params(r=1.0).mu)}
        self.set(**params)
        self.state = np.zeros(4) if y0 is None else np.asarray(y0, float).reshape(-1)
        if self.state.shape != (4,) or not np.all(np.isfinite(self.state)):
            raise ValueError(f"y0 must be 4 finite numbers (u, u', v, v'), got {y0!r}")
        self.rig = {**RIG, "zeta_e": 0.0015 * 2.16 / 2, "zeta_i": 0.002 * 2.16 / 2}
        self.rig["omega"] = RIG_OMEGA
        self.physical = rig is not None
        if rig is not None:
            self.set_rig(**rig)
        self.run_options = dict(
            transient_cycles=transient_cycles, record_cycles=record_cycles,
            samples_per_cycle=samples_per_cycle, lyapunov=lyapunov, max_period=max_period,
            integrator=integrator, settings=settings,
        )  # fmt: skip
        self.analysis = None

    def set(self, **changes) -> None:
        """Change dimensionless parameters (``r, he, hi, B0, B1, mu``) or state components
        (``u, up, v, vp``); ``zeta_e``/``zeta_i`` set ``he``/``hi`` by eq. (17)."""
        for name, value in changes.items():
            if name in ("zeta_e", "zeta_i"):
                r = self.values.get("r", changes.get("r"))
                if r is None:
                    raise ValueError(f"{name} needs r")
                key = "he" if name == "zeta_e" else "hi"
                self.values[key] = 2.0 * _scalar(value, name) / _scalar(r, "r")
            elif name in PARAM_NAMES:
                self.values[name] = _scalar(value, name)
            elif name in STATE_NAMES:
                self.state = self.state.copy()
                self.state[STATE_NAMES.index(name)] = _scalar(value, name)
            else:
                raise ValueError(
                    f"{name}: not a parameter ({', '.join(PARAM_NAMES)}) or state component "
                    f"({', '.join(STATE_NAMES)})"
                )
        Params(**self.values)  # validates (a ValueError names the field)

    def set_rig(self, **changes) -> None:
        """Change rig values (:class:`rotorjax.PhysicalRotor` fields, ``omega``) and switch
        to the physical-rig mode."""
        for name, value in changes.items():
            if name not in RIG_RANGES:
                raise ValueError(f"rig {name}: not a rig value ({', '.join(RIG_RANGES)})")
            self.rig[name] = _scalar(value, f"rig {name}")
        self.physical = True
        self.params()  # validates

    def params(self) -> Params:
        """The scalar :class:`rotorjax.Params` of the current values (from the rig in the
        physical mode)."""
        if not self.physical:
            return Params(**self.values)
        rig = {k: v for k, v in self.rig.items() if k != "omega"}
        return PhysicalRotor(**rig).params(self.rig["omega"])

    def compute(self):
        """Run the rotor (:func:`rotorjax.analyse` with its trajectory) and keep the result.

        **Returns:** the :class:`rotorjax.Analysis`.
        """
        self.analysis = run_rotor(self.model, self.params(), self.state, **self.run_options)
        return self.analysis

    def summary(self) -> dict:
        """The last run's verdict (:func:`rotorjax.interactive.logic.summary`)."""
        if self.analysis is None:
            raise ValueError("no run yet: call compute() first")
        return summary(self.analysis)

    def text(self) -> str:
        """The last run's parameters and verdict, in one line each."""
        p = self.params()
        values = ", ".join(
            f"{k} = {float(getattr(p, k)):.4g}" for k in ("r", "he", "hi", "B0", "B1")
        )
        return f"{values}\n{summary_text(self.summary())}"


class RotorFigure:
    """A figure of one rotor's run whose lines are updated in place: panels (a)-(h) of the
    seed paper's Fig. 5 in two columns (u, v) and the uv orbit with its section (Fig. 7).
    Each state axis keeps a span of at least a twentieth of the motion's largest ``|value|``,
    with no offset (a synchronous section is one point, not a cloud on a 1e-11 axis).

    **Arguments:** ``cycles``: how many recorded cycles the time series and phase planes
    show; ``figsize``: inches.
    """

    def __init__(self, cycles: int = 20, figsize=(12.0, 9.0)):
        self.cycles = int(cycles)
        from matplotlib.figure import Figure  # matplotlib only where a figure is drawn

        self.figure = Figure(figsize=figsize, layout="constrained", dpi=72)
        grid = self.figure.add_gridspec(4, 3)
        self.axes = {}
        self.lines = {}
        for j, (i, name) in enumerate(zip(DISPLACEMENTS, ("u", "v"), strict=True)):
            lab, dlab = STATE_LABELS[i], STATE_LABELS[i + 1]
            panels = {
                f"time_{name}": ("τ", lab, dict(lw=0.7, color="C0")),
                f"phase_{name}": (lab, dlab, dict(lw=0.6, color="C0")),
                f"section_{name}": (lab, dlab, dict(ls="none", marker=".", ms=3, color="C3")),
                f"spectrum_{name}": ("order", f"RMS {lab}", dict(lw=0.8, color="C0")),
            }
            for row, (key, (xl, yl, style)) in enumerate(panels.items()):
                ax = self.figure.add_subplot(grid[row, j])
                ax.set_xlabel(xl)
                ax.set_ylabel(yl)
                (self.lines[key],) = ax.plot([], [], **style)
                self.axes[key] = ax
            self.axes[f"spectrum_{name}"].set_yscale("log")
        self._orbit_axes(grid)

    def _orbit_axes(self, grid):
        ax = self.figure.add_subplot(grid[0:2, 2])
        (self.lines["orbit"],) = ax.plot([], [], lw=0.6, color="C0")
        (self.lines["orbit_section"],) = ax.plot([], [], ls="none", marker="o", ms=3, color="C3")
        ax.set_title("uv orbit (Fig. 7)", fontsize="medium", loc="left")
        ax.legend([self.lines["orbit"], self.lines["orbit_section"]],
                  ["orbit", "its Poincaré section points"], loc="best",
                  fontsize="x-small", framealpha=0.8)  # fmt: skip
        self.axes["orbit"] = ax
        ax = self.figure.add_subplot(grid[2:4, 2])
        (self.lines["uv_section"],) = ax.plot([], [], ls="none", marker=".", ms=3, color="C3")
        ax.set_title("Poincaré section, uv", fontsize="medium", loc="left")
        self.axes["uv_section"] = ax
        for ax in (self.axes["orbit"], self.axes["uv_section"]):
            ax.set_xlabel(STATE_LABELS[0])
            ax.set_ylabel(STATE_LABELS[2])

    def _titles(self, cycles: int, points: int) -> None:
        """Say what each panel of Fig. 5 shows: how many cycles, how many section points."""
        captions = {
            "time": f"{cycles} cycles",
            "phase": f"phase plane, {cycles} cycles",
            "section": f"Poincaré section, {points} points",
            "spectrum": f"RMS spectrum, {points} cycles",
        }
        for key, ax in self.axes.items():
            kind = key.split("_")[0]
            if kind in captions:
                ax.set_title(captions[kind], fontsize="small", loc="left")
        self.axes["uv_section"].set_title(f"Poincaré section, uv, {points} points",
                                          fontsize="medium", loc="left")  # fmt: skip

    def update(self, analysis, title: str = "") -> None:
        """Draw one rotor's run (an :class:`rotorjax.Analysis` kept with its trajectory)."""
        traj = analysis.trajectory
        samples, section = np.asarray(traj.samples), np.asarray(traj.section)
        c = min(self.cycles, samples.shape[0])
        tau = np.asarray(traj.sample_tau)[:c].ravel()
        y = samples[:c].reshape(-1, samples.shape[-1])
        orders, rms = trajectory_spectra(traj)
        orders, rms = np.asarray(orders), np.asarray(rms)
        keep = orders <= 3.0
        iu, iv = DISPLACEMENTS
        for j, (i, name) in enumerate(zip(DISPLACEMENTS, ("u", "v"), strict=True)):
            self.lines[f"time_{name}"].set_data(tau / TWO_PI, y[:, i])
            self.lines[f"phase_{name}"].set_data(y[:, i], y[:, i + 1])
            self.lines[f"section_{name}"].set_data(section[:, i], section[:, i + 1])
            self.lines[f"spectrum_{name}"].set_data(orders[keep], np.maximum(rms[j][keep], 1e-12))
        self.axes["time_u"].set_xlabel("τ / 2π")
        self.axes["time_v"].set_xlabel("τ / 2π")
        self._titles(c, section.shape[0])
        self.lines["orbit"].set_data(y[:, iu], y[:, iv])
        self.lines["orbit_section"].set_data(section[:c, iu], section[:c, iv])
        self.lines["uv_section"].set_data(section[:, iu], section[:, iv])
        scale = motion_scale(samples, section)
        for key, ax in self.axes.items():
            ax.relim()
            ax.autoscale_view()
            if not key.startswith("spectrum"):  # a synchronous section: one point
                keep_span(ax, scale, axes="y" if key.startswith("time") else "xy")
        self.figure.suptitle(title, fontsize="medium")
        self.figure.canvas.draw_idle()


class RotorExplorer:
    """The widgets of :func:`explore` around a :class:`RotorState` and a :class:`RotorFigure`
    (``state``, ``figure``, ``sliders``, ``rig_sliders``, ``label``, ``widget``)."""

    def __init__(self, state: RotorState, cycles: int = 20, continuous: bool = False):
        widgets, _ = require_widgets()
        self._holding = False
        self.state, self.figure = state, RotorFigure(cycles)
        self.canvas = widget_canvas(self.figure.figure)
        self.sliders = self._sliders(widgets, PARAM_RANGES, state.values, continuous)
        self.sliders.update(
            self._sliders(
                widgets, STATE_RANGES, dict(zip(STATE_NAMES, state.state, strict=True)), continuous
            )
        )
        self.rig_sliders = self._sliders(widgets, RIG_RANGES, state.rig, continuous)
        self.mode = widgets.ToggleButtons(
            options=["dimensionless", "physical rig"],
            value="physical rig" if state.physical else "dimensionless",
        )
        self.label = widgets.HTML()
        self.mode.observe(self._on_mode, "value")
        for name, s in self.sliders.items():
            s.observe(lambda change, n=name: self._on_value(n, change["new"]), "value")
        for name, s in self.rig_sliders.items():
            s.observe(lambda change, n=name: self._on_rig(n, change["new"]), "value")
        self.dimensionless = widgets.VBox([self.sliders[k] for k in PARAM_RANGES])
        self.physical = widgets.VBox(list(self.rig_sliders.values()))
        states = widgets.VBox([self.sliders[k] for k in STATE_NAMES])
        controls = widgets.VBox([self.mode, self.dimensionless, self.physical, states])
        self._show_mode()
        self.widget = widgets.VBox([widgets.HBox([controls, self.canvas]), self.label])
        self.widget.add_class("rotorjax-explore")  # a handle for pages and tests
        self.redraw()

    @staticmethod
    def _sliders(widgets, ranges, values, continuous):
        return {
            name: widgets.BoundedFloatText(
                value=float(values[name]), min=lo, max=hi, step=step, description=name,
                continuous_update=continuous, layout=widgets.Layout(width="220px"),
            ) if name in ("mu", "E") else widgets.FloatSlider(
                value=float(np.clip(values[name], lo, hi)), min=lo, max=hi, step=step,
                description=name, readout_format=".4g", continuous_update=continuous,
            )
            for name, (lo, hi, step) in ranges.items()
        }  # fmt: skip

    def _show_mode(self):
        self.dimensionless.layout.display = "none" if self.state.physical else None
        self.physical.layout.display = None if self.state.physical else "none"

    def _on_mode(self, change):
        if self._holding:
            return
        self.state.physical = change["new"] == "physical rig"
        self._show_mode()
        self.redraw()

    def _on_value(self, name, value):
        if self._holding:
            return
        self.state.set(**{name: value})
        self.redraw()

    def _on_rig(self, name, value):
        if self._holding:
            return
        self.state.set_rig(**{name: value})
        self.redraw()

    def load(self, state: RotorState) -> None:
        """Show another rotor (e.g. one clicked on an atlas): its values on the sliders, one
        run and one redraw."""
        self._holding = True
        try:
            self.state = state
            values = {**state.values, **dict(zip(STATE_NAMES, state.state, strict=True))}
            for name, slider in self.sliders.items():
                slider.value = float(np.clip(values[name], slider.min, slider.max))
            self.mode.value = "physical rig" if state.physical else "dimensionless"
            self._show_mode()
        finally:
            self._holding = False
        self.redraw()

    def redraw(self) -> None:
        """Run the rotor with the current values and draw it (no compilation after the
        first run)."""
        self.label.value = "<i>computing…</i>"
        analysis = self.state.compute()
        text = self.state.text()
        self.figure.update(analysis, title=text.splitlines()[0])
        self.label.value = "<pre>" + text + "</pre>"

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def explore(model="coupled", params=None, y0=None, *, rig=None, transient_cycles=500,
            record_cycles=500, samples_per_cycle=32, lyapunov="largest", cycles=20,
            continuous=False, integrator=None):  # fmt: skip
    """Explore one rotor on sliders in Jupyter: the seed paper's Figs. 5 and 7, redrawn as
    the parameters move.

    Sliders for ``r, he, hi, B0, B1`` (``mu`` as a number box) and the initial state, or in
    the physical-rig mode the rig of section 7 in SI units (``L, d, m, E, T0, e, zeta_e,
    zeta_i, omega``) converted by :class:`rotorjax.PhysicalRotor` (eqs. (7), (14), (17));
    panels in the layout of Fig. 5 and the uv orbit of Fig. 7; the motion label, period,
    lambda_1 and margin as text. The first run compiles; later values redraw without
    compiling (parameters are traced values in the engine).

    **Arguments:**

    - ``model``, ``params``, ``y0``, ``rig``, ``transient_cycles``, ``record_cycles``,
      ``samples_per_cycle``, ``lyapunov``, ``integrator``: as :class:`RotorState`;
    - ``cycles``: recorded cycles shown in the time series and phase planes;
    - ``continuous``: recompute while a slider is dragged (default: on release).

    **Returns:** a :class:`RotorExplorer` (shown by Jupyter; ``.widget`` is the ipywidget).

    **Raises:** ``ImportError`` without the ``[jupyter]`` extra; ``ValueError`` for bad
    values (as :class:`RotorState`).
    """
    require_widgets()
    state = RotorState(
        model, params, y0, rig=rig, transient_cycles=transient_cycles,
        record_cycles=record_cycles, samples_per_cycle=samples_per_cycle, lyapunov=lyapunov,
        integrator=integrator,
    )  # fmt: skip
    return RotorExplorer(state, cycles=cycles, continuous=continuous)


def show_rotor(view, state: RotorState) -> dict:
    """Load a clicked rotor into an explorer's single-rotor view: ``view.rotor``, a
    :class:`RotorExplorer` made on first use and shown in ``view.rotor_box`` under
    ``view.compare``, or the existing one loaded with `state`; returns its recomputed
    :func:`summary`."""
    if view.rotor is None:
        view.rotor = RotorExplorer(state)
        view.rotor_box.children = [view.compare, view.rotor.widget]
    else:
        view.rotor.load(state)
    return view.rotor.state.summary()

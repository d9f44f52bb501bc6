"""An atlas to navigate: the seed paper's Fig. 4 map (and the lambda_1 map) of an atlas file,
a click loading that rotor, recomputed beside its stored label, and a zoom that computes the
region dragged afresh at a finer resolution, as one batched atlas run.

:class:`AtlasNavigator` is the logic (a click's grid point, its parameters and initial state
from the file, the zoomed :class:`rotorjax.AtlasSpec`, the history of views) and runs
headless; :class:`AtlasExplorer` (:func:`explore_atlas`) is its widgets.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile

import jax
import numpy as np

from .._analysis import INCONSISTENT
from .._model import PARAM_NAMES
from .._specs import AtlasSpec
from .._studies import open_atlas, run_atlas, splits_chunks
from ..plot import plot_lyapunov_map, plot_motion_map
from .logic import History, require_widgets, summary_text, widget_canvas
from .rotor import RotorState, show_rotor

#: The resolution of the maps (pixels per inch of the page): with their width (7.6 in each)
#: the two maps take 1,520 px, side by side in a 1,600 px window (MAP_ROW_PX).
MAP_DPI = 100
MAP_ROW_PX = 1600
#: The title of the lambda_1 map (the motion map carries the atlas's own title).
LYAPUNOV_TITLE = "λ1, the largest Lyapunov exponent"


def _refined(values: np.ndarray, lo: float, hi: float, refine: int) -> np.ndarray:
    """The grid values of ``[lo, hi]`` at ``refine`` times the resolution: each cell of the
    original ``values`` inside the range cut into ``refine`` (the original points kept
    exactly); a range holding fewer than two original points is cut into ``2 refine``."""
    lo, hi = min(lo, hi), max(lo, hi)
    span = max(abs(hi - lo), 1e-300)
    inside = np.sort(values[(values >= lo - 1e-9 * span) & (values <= hi + 1e-9 * span)])
    if inside.size < 2:
        return np.linspace(lo, hi, 2 * refine + 1)
    parts = [
        np.linspace(a, b, refine + 1)[:-1] for a, b in zip(inside[:-1], inside[1:], strict=True)
    ]
    return np.append(np.concatenate(parts), inside[-1])


class AtlasNavigator:
    """The state of an atlas explorer: the atlas shown, the two axes of its map, the values
    of the other axes, and the history of zoomed views.

    **Arguments:**

    - ``atlas``: the path of an atlas file or an :func:`rotorjax.open_atlas` Dataset;
    - ``x``, ``y``: the numeric grid axes of the map (default ``B1``, ``B0``: Fig. 4);
    - ``select``: ``{axis: value}`` for the other axes (default: each one's first value;
      a zipped axis by its label, e.g. ``"he=0.05,hi=0"``, the IC sets by name);
    - ``workdir``: where zoomed atlases are computed (default: a new temporary folder).

    **Raises:** ``ValueError`` for an axis the atlas lacks, a map axis that is not numeric,
    or a selection that matches no value.
    """

    def __init__(self, atlas, x: str = "B1", y: str = "B0", select=None, workdir=None):
        ds = open_atlas(os.fspath(atlas)) if isinstance(atlas, str | os.PathLike) else atlas
        dims = list(ds["motion"].dims)
        for name in (x, y):
            if name not in dims:
                raise ValueError(f"x/y {name}: not an axis of this atlas (axes: {', '.join(dims)})")
            if not np.issubdtype(ds[name].dtype, np.number):
                raise ValueError(f"x/y {name}: the map axes must be numeric (a zipped axis is not)")
        if x == y:
            raise ValueError(f"x and y are both {x}")
        self.x, self.y = x, y
        self.workdir = workdir or tempfile.mkdtemp(prefix="rotorjax-zoom-")
        self.history = History(ds)
        # the devices of every zoom: one when the atlas ran its chunks whole, one to a
        # worker, so that a zoom runs through the program those chunks compiled
        devices = jax.local_devices()
        whole = not splits_chunks(int(ds.attrs.get("num_chunks", 1)), len(devices))
        self.devices = devices[:1] if whole else devices
        self.select = {}
        for dim in self.other_axes():
            value = (select or {}).get(dim, self.other_axes()[dim][0])
            self.choose(dim, value)
        for name in select or {}:
            if name not in self.select:
                raise ValueError(
                    f"select {name}: not one of the other axes ({', '.join(self.select)})"
                )

    @property
    def ds(self):
        """The Dataset shown (the first atlas, or the current zoom)."""
        return self.history.current

    @property
    def spec(self) -> AtlasSpec:
        """The :class:`rotorjax.AtlasSpec` of the atlas shown (stored in its file)."""
        return AtlasSpec.from_dict(json.loads(self.ds.attrs["spec"]))

    def other_axes(self) -> dict:
        """``{axis: its values}`` for the axes not on the map (zipped axes by label, ic by name)."""
        return {
            d: [v.item() if hasattr(v, "item") else v for v in self.ds[d].values]
            for d in self.ds["motion"].dims
            if d not in (self.x, self.y)
        }

    def choose(self, axis: str, value) -> None:
        """Select the value of an axis not on the map (the map shows that slice)."""
        values = self.other_axes().get(axis)
        if values is None:
            raise ValueError(
                f"select {axis}: not one of the other axes ({', '.join(self.other_axes())})"
            )
        matches = [v for v in values if v == value or str(v) == str(value)]
        if not matches:
            raise ValueError(
                f"select {axis}={value}: no such value (have {', '.join(map(str, values))})"
            )
        self.select[axis] = matches[0]

    def index_at(self, xdata: float, ydata: float) -> dict:
        """The grid point nearest to a point of the map: ``{axis: index}`` over every axis."""
        index = {}
        for dim, value in ((self.x, xdata), (self.y, ydata)):
            coord = np.asarray(self.ds[dim].values, float)
            index[dim] = int(np.argmin(np.abs(coord - float(value))))
        for dim, value in self.select.items():
            index[dim] = self.other_axes()[dim].index(value)
        return index

    def point(self, index: dict) -> dict:
        """One rotor of the atlas, as stored in its file: ``params`` (``r, he, hi, B0, B1,
        mu``), ``y0`` (its initial state) and ``stored`` (label, period, lambda1, margin,
        consistent)."""
        ds = self.ds.isel(index)
        params = {k: float(ds[k].values) for k in PARAM_NAMES if k in ds}
        lyap = np.asarray(ds["lyapunov"].values).ravel() if "lyapunov" in ds else np.array([])
        flags = int(ds["flags"].values) if "flags" in ds else 0
        stored = {
            "label": str(ds["motion_label"].values),
            "period": int(ds["period"].values),
            "lambda1": float(lyap[0]) if lyap.size else float("nan"),
            "margin": float(ds["margin"].values) if "margin" in ds else float("nan"),
            "consistent": not flags & int(INCONSISTENT),
        }
        return {"params": params, "y0": np.asarray(ds["y0"].values, float), "stored": stored}

    def rotor(self, index: dict, samples_per_cycle: int = 32) -> RotorState:
        """A :class:`RotorState` of one rotor with the atlas's model, parameters, initial
        state, horizon, integrator and analysis settings (not yet run)."""
        spec, point = self.spec, self.point(index)
        kw = spec.analysis.kwargs()
        return RotorState(
            spec.model, point["params"], point["y0"],
            transient_cycles=spec.integration.transient_cycles,
            record_cycles=spec.integration.record_cycles, samples_per_cycle=samples_per_cycle,
            lyapunov=kw["lyapunov"], max_period=kw["max_period"],
            integrator=spec.integration.integrator(), settings=kw.get("settings"),
        )  # fmt: skip

    def zoom_spec(self, xrange, yrange, refine: int = 2) -> AtlasSpec:
        """The atlas of a region of the map at ``refine`` times its resolution: the map's
        slice (the selected values of the other axes), every other setting as stored.

        **Arguments:** ``xrange``, ``yrange``: ``(lo, hi)`` in the map's axes; ``refine``:
        cells per original cell (>= 1).

        **Returns:** the :class:`rotorjax.AtlasSpec`.
        """
        if isinstance(refine, bool) or not isinstance(refine, int | np.integer) or refine < 1:
            raise ValueError(f"refine must be a positive integer, got {refine!r}")
        spec = self.spec
        data = spec.to_dict()
        for name, (lo, hi) in ((self.x, xrange), (self.y, yrange)):
            values = np.asarray(self.ds[name].values, float)
            data["grid"][name] = [float(v) for v in _refined(values, float(lo), float(hi), refine)]
        for axis in spec.axes:
            if axis.name in self.select:
                i = self.other_axes()[axis.name].index(self.select[axis.name])
                if axis.zipped:
                    data["grid"][axis.name] = {
                        m: [v[i]] for m, v in zip(axis.members, axis.values, strict=True)
                    }
                else:
                    data["grid"][axis.name] = [axis.values[0][i]]
        ic = self.select["ic"]
        data["initial_conditions"] = {ic: data["initial_conditions"][ic]}
        xs, ys = data["grid"][self.x], data["grid"][self.y]
        data["title"] = (
            f"zoom of {spec.title or 'an atlas'}: {self.x} {xs[0]:g}-{xs[-1]:g}, "
            f"{self.y} {ys[0]:g}-{ys[-1]:g}"
        )
        return AtlasSpec.from_dict(data)

    def zoom(self, xrange, yrange, refine: int = 2, stream=None):
        """Compute a region afresh (:meth:`zoom_spec`) as one batched atlas run
        (:func:`rotorjax.run_atlas`, one chunk) into the work folder, and show it.

        **Arguments:** as :meth:`zoom_spec`; ``stream``: where the run's progress line goes
        (default: none).

        **Returns:** the new view's Dataset.
        """
        spec = self.zoom_spec(xrange, yrange, refine)
        out = os.path.join(self.workdir, f"zoom-{self.history.depth:03d}.h5")
        run_atlas(
            spec,
            out,
            force=True,
            chunk_size=spec.num_lanes,
            quiet=stream is None,
            stream=stream,
            devices=self.devices,
        )
        self.history.push(open_atlas(out))
        return self.ds

    def back(self):
        """Return to the previous view."""
        return self.history.back()

    def reset(self):
        """Return to the first atlas."""
        return self.history.reset()

    def save(self, path: str) -> str:
        """Save the view shown as an atlas file (the zoom's file, written by
        :func:`rotorjax.run_atlas`, copied whole and renamed into place).

        **Raises:** ``ValueError`` when the view is the first atlas (it is a file already),
        ``FileExistsError`` when ``path`` exists.
        """
        source = self.ds.attrs["source_file"]
        if self.history.depth == 1:
            raise ValueError(f"path: nothing to save, the atlas shown is {source} (zoom first)")
        path = os.fspath(path)
        if os.path.exists(path):
            raise FileExistsError(f"{path}: exists (choose another name)")
        tmp = f"{path}.part"
        shutil.copyfile(source, tmp)
        os.replace(tmp, path)
        return path

    def hover_text(self, xdata: float, ydata: float) -> str:
        """What the map says at a point: the nearest rotor's coordinates and stored verdict."""
        index = self.index_at(xdata, ydata)
        point = self.point(index)
        where = f"{self.x} = {self.ds[self.x].values[index[self.x]]:.4g}, "
        where += f"{self.y} = {self.ds[self.y].values[index[self.y]]:.4g}: "
        return where + summary_text(point["stored"], "stored ")


class _Line:
    """A file-like stream for run_atlas's progress: each line goes to a widget's value."""

    def __init__(self, widget):
        self.widget = widget

    def write(self, text: str) -> int:
        text = text.strip()
        if text:
            self.widget.value = text
        return len(text)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


class AtlasExplorer:
    """The widgets of :func:`explore_atlas` around an :class:`AtlasNavigator`: the maps
    (``map_canvas``, ``lyapunov_canvas``), a selector per other axis (``selectors``), the
    hover line, the zoom controls, and the single-rotor view of the clicked point (``rotor``,
    a :class:`RotorExplorer`, with ``compare``: the stored and recomputed labels)."""

    def __init__(self, nav: AtlasNavigator, refine: int = 2):
        widgets, _ = require_widgets()
        self.nav, self.rotor, self.pending = nav, None, None
        self._holding = False
        self.selectors = {
            d: widgets.Dropdown(
                options=[str(v) for v in vals], value=str(nav.select[d]), description=d
            )
            for d, vals in nav.other_axes().items()
        }
        for d, s in self.selectors.items():
            s.observe(lambda change, d=d: self._on_select(d, change["new"]), "value")
        self.hover = widgets.HTML("<i>hover over the map; click a point; drag to zoom</i>")
        self.compare = widgets.HTML()
        self.refine = widgets.BoundedIntText(value=refine, min=1, max=16, description="refine")
        self.zoom_button = widgets.Button(description="zoom: recompute", disabled=True)
        self.back_button = widgets.Button(description="back")
        self.reset_button = widgets.Button(description="reset")
        self.save_path = widgets.Text(value="zoom.h5", description="save as")
        self.save_button = widgets.Button(description="save as atlas")
        self.progress = widgets.IntProgress(value=0, min=0, max=1, description="zoom")
        self.status = widgets.Label("")
        self.zoom_button.on_click(lambda _: self.run_zoom())
        self.back_button.on_click(lambda _: self._show(self.nav.back()))
        self.reset_button.on_click(lambda _: self._show(self.nav.reset()))
        self.save_button.on_click(lambda _: self._save())
        # the maps side by side where the window is wide enough (MAP_ROW_PX), else wrapped
        # one under the other: never a row running off the page
        self.maps = widgets.Box(layout=widgets.Layout(display="flex", flex_flow="row wrap"))
        self.maps.add_class("rotorjax-maps")
        self._frame = widgets.Box
        self.rotor_box = widgets.VBox([self.compare])
        tools = widgets.HBox([self.refine, self.zoom_button, self.back_button, self.reset_button])
        saving = widgets.HBox([self.save_path, self.save_button, self.progress, self.status])
        selectors = widgets.HBox(list(self.selectors.values()))
        self.widget = widgets.VBox(
            [selectors, self.maps, self.hover, tools, saving, self.rotor_box]
        )
        self.widget.add_class("rotorjax-explore-atlas")  # a handle for pages and tests
        self.draw_maps()

    def draw_maps(self) -> None:
        """Draw the Fig. 4 map (and the lambda_1 map) of the view and slice shown."""
        nav = self.nav
        select = {d: v for d, v in nav.select.items() if nav.ds.sizes[d] > 1}
        fig = plot_motion_map(nav.ds, nav.x, nav.y, select=select, title=nav.ds.attrs.get("title"))
        fig.set_dpi(MAP_DPI)  # its size in the page, whatever the user's rcParams say
        self.map_canvas = widget_canvas(fig)
        self.map_axes = fig.axes[0]
        children = [self.map_canvas]
        self.lyapunov_canvas = None
        lyap = nav.ds["lyapunov"].values if "lyapunov" in nav.ds else np.array([np.nan])
        if np.isfinite(lyap).any():
            lfig = plot_lyapunov_map(nav.ds, nav.x, nav.y, select=select, title=LYAPUNOV_TITLE)
            lfig.set_dpi(MAP_DPI)
            self.lyapunov_canvas = widget_canvas(lfig)
            children.append(self.lyapunov_canvas)
        self._press = None
        self._box = None
        for event, handler in (
            ("button_press_event", self._on_press),
            ("button_release_event", self._on_release),
            ("motion_notify_event", self._on_motion),
        ):
            self.map_canvas.mpl_connect(event, handler)
        # each canvas in a box of its own: a new view replaces the boxes. ipympl's canvas view
        # (0.10) leaves its element in the page when removed from its parent, so replacing the
        # canvases themselves kept the old maps on the page, the new ones beside them
        self.maps.children = [self._frame([canvas]) for canvas in children]

    def _on_select(self, axis, value):
        if self._holding:
            return
        self.nav.choose(axis, value)
        self.draw_maps()

    def _show(self, _ds):
        self.pending = None
        self.zoom_button.disabled = True
        self._holding = True  # the selectors follow the view, drawn once below
        try:
            for d, s in self.selectors.items():
                options = [str(v) for v in self.nav.other_axes()[d]]
                wanted = str(self.nav.select[d])
                s.options = options
                s.value = wanted if wanted in options else options[0]
                self.nav.choose(d, s.value)
        finally:
            self._holding = False
        self.status.value = f"view {self.nav.history.depth}: {self.nav.ds.attrs.get('title', '')}"
        self.draw_maps()

    def _on_press(self, event):
        if event.inaxes is self.map_axes and event.button == 1:
            self._press = (event.x, event.y, event.xdata, event.ydata)

    def _on_motion(self, event):
        if event.inaxes is not self.map_axes or event.xdata is None:
            return
        if self._press is None:
            self.hover.value = self.nav.hover_text(event.xdata, event.ydata)
            return
        from matplotlib.patches import Rectangle

        x0, y0 = self._press[2], self._press[3]
        if self._box is None:
            self._box = Rectangle((x0, y0), 0, 0, fill=False, ec="tab:blue", ls="--")
            self.map_axes.add_patch(self._box)
        self._box.set_bounds(x0, y0, event.xdata - x0, event.ydata - y0)
        self.map_canvas.draw_idle()

    def _on_release(self, event):
        press, self._press = self._press, None
        if press is None:
            return
        if abs(event.x - press[0]) + abs(event.y - press[1]) < 6:
            if event.xdata is not None:
                self.click(event.xdata, event.ydata)
            return
        # a drag may end outside the axes: its corner in data coordinates all the same
        x, y = self.map_axes.transData.inverted().transform((event.x, event.y))
        self.pending = ((press[2], x), (press[3], y))
        if self._box is not None:  # the region as released
            self._box.set_bounds(press[2], press[3], x - press[2], y - press[3])
            self.map_canvas.draw_idle()
        self.zoom_button.disabled = False
        (x0, x1), (y0, y1) = self.pending
        self.status.value = (
            f"zoom {self.nav.x} {min(x0, x1):.4g}-{max(x0, x1):.4g}, "
            f"{self.nav.y} {min(y0, y1):.4g}-{max(y0, y1):.4g}"
        )

    def click(self, xdata: float, ydata: float) -> dict:
        """Load the rotor nearest to a point of the map into the single-rotor view,
        recomputed, beside its stored verdict; returns its :meth:`AtlasNavigator.point`."""
        index = self.nav.index_at(xdata, ydata)
        point = self.nav.point(index)
        state = self.nav.rotor(index)
        self.recomputed = show_rotor(self, state)
        self.compare.value = (
            f"<b>{self.nav.hover_text(xdata, ydata)}</b><br>"
            f"<b>{summary_text(self.recomputed, 'recomputed ')}</b>"
        )
        return point

    def run_zoom(self, xrange=None, yrange=None):
        """Compute the pending (or given) region afresh as one batched atlas run and show it."""
        if xrange is None:
            if self.pending is None:
                raise ValueError("no region to zoom: drag a rectangle on the map first")
            xrange, yrange = self.pending
        spec = self.nav.zoom_spec(xrange, yrange, int(self.refine.value))
        self.progress.max, self.progress.value = spec.num_lanes, 0
        self.progress.bar_style = "info"
        self.status.value = f"computing {spec.num_lanes} rotors in one batch…"
        self.nav.zoom(xrange, yrange, int(self.refine.value), stream=_Line(self.status))
        self.progress.value, self.progress.bar_style = spec.num_lanes, "success"
        self._show(self.nav.ds)

    def _save(self):
        try:
            self.status.value = f"saved {self.nav.save(self.save_path.value)}"
        except (ValueError, OSError) as err:
            self.status.value = str(err)

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def explore_atlas(
    atlas, x: str = "B1", y: str = "B0", *, select=None, refine: int = 2, workdir=None
):
    """Explore an atlas in Jupyter: the seed paper's Fig. 4 map and its lambda_1 map, a click
    loading that rotor, and a zoom that recomputes.

    Hovering shows a point's stored label, period, lambda_1 and margin; a click loads that
    rotor (its parameters and initial state read from the file) into the single-rotor view
    of :func:`explore`, recomputed with the atlas's settings, its stored label beside the
    recomputed one. Dragging a rectangle and pressing *zoom* computes that region afresh at
    ``refine`` times the resolution as one batched :func:`rotorjax.run_atlas` (a genuine
    atlas file, which *save as atlas* copies out), with *back* / *reset* through the views.
    The axes not on the map (a zipped damping axis, the IC sets, ...) get a selector.

    **Arguments:**

    - ``atlas``: the path of an atlas file or an :func:`rotorjax.open_atlas` Dataset;
    - ``x``, ``y``, ``select``, ``workdir``: as :class:`AtlasNavigator`;
    - ``refine``: the zoom's cells per original cell.

    **Returns:** an :class:`AtlasExplorer` (shown by Jupyter; ``.widget`` is the ipywidget).

    **Raises:** ``ImportError`` without the ``[jupyter]`` extra; ``ValueError`` as
    :class:`AtlasNavigator`; ``FileNotFoundError`` for a missing file.
    """
    require_widgets()
    return AtlasExplorer(AtlasNavigator(atlas, x, y, select, workdir), refine=refine)

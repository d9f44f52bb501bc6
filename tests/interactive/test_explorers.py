"""The explorers' logic, headless: widgets set by value and clicks sent through matplotlib's
event machinery, checked against the atlas and sweep files (read with h5py) and against
independent runs of the library; compilations counted by jax.monitoring."""

import json
import sys

import h5py
import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import rotorjax as rj
from rotorjax.interactive import AtlasNavigator, RotorState, SectionRuns, compilations
from rotorjax.interactive.rotor import RotorFigure

pytest.importorskip("ipywidgets")
pytest.importorskip("ipympl")

from matplotlib.backend_bases import MouseEvent  # noqa: E402

#: One horizon for every run here, so the single-rotor runs share one compilation.
CYCLES = dict(transient_cycles=200, record_cycles=100)
SPEC = {
    "model": "coupled",
    "title": "explorer test atlas: r = 3.5, two damping sets, two initial states",
    "grid": {
        "r": 3.5,
        "damping": {"he": [0.05, 0.02], "hi": [0.0, 0.01]},
        "B0": [0.02, 0.04, 0.06],
        "B1": [0.1, 0.15, 0.2],
    },
    "initial_conditions": {"rest": [0.0, 0.0, 0.0, 0.0], "kick": [0.5, 0.0, 0.0, 0.5]},
    "integration": CYCLES,
    "analysis": {"lyapunov": "largest", "max_period": 8},
}


@pytest.fixture(scope="module")
def atlas(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("atlas") / "small.h5")
    # chunks of 25 lanes: the zoom of 2 x 2 cells (5 x 5 rotors) reuses their compilation
    rj.run_atlas(SPEC, path, chunk_size=25, quiet=True)
    return path


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("sweep") / "sweep.h5")
    spec = {
        "model": "coupled",
        "sweep": {"parameter": "r", "values": [2.5, 3.0, 3.5], "mode": "independent"},
        "path": {"law": "fixed_rotor", "reference": rj.paper.CASE_26},
        "initial_conditions": {"S1": [0.0, 0.0, 0.0, 0.0], "S3": [1.0, 0.0, 0.0, 1.0]},
        "integration": CYCLES,
        "analysis": {"lyapunov": "largest", "max_period": 8},
    }
    rj.run_sweep(spec, path)
    return path


def _event(canvas, name, ax, x, y, button=1):
    """A mouse event at data point (x, y) of ``ax``, processed as the browser's would be."""
    canvas.figure.canvas.draw()
    px, py = ax.transData.transform((x, y))
    canvas.callbacks.process(name, MouseEvent(name, canvas, px, py, button=button))


def _click(canvas, ax, x, y):
    _event(canvas, "button_press_event", ax, x, y)
    _event(canvas, "button_release_event", ax, x, y)


def _label(**params):
    """The label rotorjax.analyse gives case (26) with ``params`` changed (the explorer's
    settings, so its compilation is shared)."""
    p = rj.Params(**{**rj.paper.CASE_26, **params})
    kw = dict(spectrum=True, keep_trajectory=True, samples_per_cycle=32, **CYCLES)
    return str(rj.analyse("coupled", p, None, lyapunov="largest", **kw).labels)


#: The window the explorers must fit (CSS pixels), and a user's high figure.dpi setting (at
#: which the maps' row used to run to 2,614 px).
WINDOW_PX = 1600
USER_DPI = 172


def _drawn(fig):
    """Draw a figure with Agg; its renderer."""
    FigureCanvasAgg(fig).draw()
    return fig.canvas.get_renderer()


def _spans_and_offsets(fig, ax):
    _drawn(fig)
    spans = np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim())
    return spans, (ax.xaxis.get_offset_text().get_text(), ax.yaxis.get_offset_text().get_text())


def _width_px(fig) -> float:
    """A figure's width in the page (ipympl: inches x the figure's dpi, in CSS pixels)."""
    return fig.get_figwidth() * fig.dpi


def test_without_ipywidgets_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ipywidgets", None)
    with pytest.raises(ImportError, match=r"rotorjax\[jupyter\]"):
        rj.explore()
    # the logic still imports and validates without the widgets
    with pytest.raises(ValueError, match="B7: not a parameter"):
        RotorState().set(B7=1.0)


def test_a_slider_recomputes_without_compiling():
    app = rj.explore(**CYCLES)
    before = app.state.summary()["label"]
    section = np.asarray(app.state.analysis.trajectory.section).copy()
    expected_label = _label(B1=0.12)  # the direct run compiles its own programs: before counting
    n = compilations()
    app.sliders["B1"].value = 0.12
    assert compilations() == n, "a new slider value compiled again"
    after = app.state.summary()
    assert after["label"] == expected_label != before
    assert after["label"] in app.label.value and before not in app.label.value
    new_section = app.figure.lines["section_u"].get_xdata()
    assert not np.allclose(new_section[: len(section)], section[:, 0])
    app.sliders["u"].value = 0.3  # the initial state
    app.mode.value = "physical rig"  # the rig of section 7 through PhysicalRotor
    app.rig_sliders["omega"].value = 120.0
    assert compilations() == n
    p = app.state.params()
    expected = rj.PhysicalRotor(**{k: v for k, v in app.state.rig.items() if k != "omega"})
    assert float(p.r) == pytest.approx(float(expected.params(120.0).r))
    assert f"r = {float(p.r):.4g}" in app.label.value


def test_a_synchronous_rotor_is_drawn_as_one_point_then_a_chaotic_one_in_full():
    sync = RotorState(params={**rj.paper.CASE_26, "he": 0.2, "B0": 0.02, "B1": 0.1}, **CYCLES)
    sync.compute()
    assert sync.summary()["label"] == "synchronous"
    chaotic = RotorState(**CYCLES)
    chaotic.compute()
    section = np.asarray(sync.analysis.trajectory.section)
    assert np.ptp(section, axis=0).max() < 1e-8  # one point (settled to ~1e-9)
    scale = np.abs(np.asarray(sync.analysis.trajectory.samples)).max()
    view = RotorFigure()
    for run in (sync, chaotic, sync):  # the limits follow each run (none kept from the last)
        view.update(run.analysis)
        for key in ("section_u", "section_v", "uv_section", "orbit", "phase_u", "time_v"):
            spans, offsets = _spans_and_offsets(view.figure, view.axes[key])
            assert offsets == ("", ""), (key, offsets)  # matplotlib's: '+1.1298e-1'
            assert spans[1] > 0.04 * scale, (key, spans)  # matplotlib's: ~1e-13
        if run is chaotic:
            points = np.asarray(run.analysis.trajectory.section)[:, 0]
            lo, hi = view.axes["section_u"].get_xlim()
            assert lo <= points.min() and points.max() <= hi  # the whole cloud, autoscaled
            assert hi - lo < 1.2 * np.ptp(points)
    # every panel says what it shows; the orbit's legend names the line and the dots
    assert view.axes["section_u"].get_title(loc="left") == "Poincaré section, 100 points"
    legend = view.axes["orbit"].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["orbit", "its Poincaré section points"]


def test_a_click_on_the_map_loads_that_grid_point_with_a_zipped_axis_and_ic_sets(atlas):
    app = rj.explore_atlas(atlas)
    assert set(app.selectors) == {"damping", "ic"}
    app.selectors["damping"].value = "he=0.02,hi=0.01"
    app.selectors["ic"].value = "kick"
    _click(app.map_canvas, app.map_axes, 0.152, 0.059)  # near B1 = 0.15, B0 = 0.06
    state = app.rotor.state
    with h5py.File(atlas) as f:  # lane (damping 1, B0 2, B1 1), the grid without ic
        for k in ("r", "he", "hi", "B0", "B1", "mu"):
            assert state.values[k] == f["params"][k][1, 2, 1], k
        np.testing.assert_array_equal(state.state, f["coords"]["y0"][1])
        lane = np.ravel_multi_index((1, 2, 1, 1), json.loads(f.attrs["shape"]))
        stored_motion = int(f["results"]["motion"][lane])
    assert (state.values["B0"], state.values["B1"], state.values["he"]) == (0.06, 0.15, 0.02)
    stored = app.nav.point(app.nav.index_at(0.15, 0.06))["stored"]
    assert stored["label"] == rj.motion_label(stored_motion, stored["period"])
    assert app.recomputed["label"] == stored["label"]  # the same run, recomputed
    assert "stored " + stored["label"] in app.compare.value
    assert "recomputed " + stored["label"] in app.compare.value
    _event(app.map_canvas, "motion_notify_event", app.map_axes, 0.1, 0.02)
    assert "B1 = 0.1, B0 = 0.02: stored" in app.hover.value


def test_a_zoom_of_two_by_two_cells_recomputes_the_finer_grid(atlas, tmp_path, monkeypatch):
    monkeypatch.setitem(matplotlib.rcParams, "figure.dpi", USER_DPI)
    app = rj.explore_atlas(atlas, select={"damping": "he=0.05,hi=0", "ic": "rest"})
    ax, canvas = app.map_axes, app.map_canvas
    _event(canvas, "button_press_event", ax, 0.099, 0.019)  # drag over 2 x 2 cells
    _event(canvas, "motion_notify_event", ax, 0.15, 0.04)
    _event(canvas, "button_release_event", ax, 0.201, 0.061)
    assert app.pending is not None and not app.zoom_button.disabled
    n = compilations()
    app.run_zoom()
    assert compilations() == n  # one batch, of the atlas's chunk size
    zoom = app.nav.ds
    np.testing.assert_allclose(zoom["B1"].values, [0.1, 0.125, 0.15, 0.175, 0.2])
    np.testing.assert_allclose(zoom["B0"].values, [0.02, 0.03, 0.04, 0.05, 0.06])
    assert zoom.attrs["complete"] and zoom.attrs["num_chunks"] == 1
    assert app.progress.value == app.progress.max == 25
    # the maps fit a 1,600 px window whatever the user's dpi (wrapped in a narrower one), and
    # the zoom's long title stays over its map, clear of the legend
    assert app.maps.layout.flex_flow == "row wrap"
    # each map in a box of its own, replaced whole by a new view (ipympl's canvas view leaves
    # its element in the page when a parent drops it: the zoom's maps were shown beside the
    # first ones, a row of four maps)
    frames = app.maps.children
    assert all(len(f.children) == 1 for f in frames)
    assert [f.children[0] for f in frames] == [app.map_canvas, app.lyapunov_canvas]
    figures = [f.children[0].figure for f in frames]
    assert len(figures) == 2 and sum(_width_px(f) for f in figures) <= WINDOW_PX
    renderer = _drawn(figures[0])
    title = figures[0].axes[0].title
    assert title.get_text().replace("\n", " ") == zoom.attrs["title"]
    box = title.get_window_extent(renderer)
    assert not box.overlaps(figures[0].legends[0].get_window_extent(renderer))
    assert 0 <= box.x0 and box.x1 <= _width_px(figures[0])
    first = rj.open_atlas(atlas).sel(damping="he=0.05,hi=0", ic="rest")["motion_label"]
    again = zoom.isel(damping=0, ic=0).sel(B0=[0.02, 0.04, 0.06], B1=[0.1, 0.15, 0.2])
    np.testing.assert_array_equal(again["motion_label"].values, first.values)
    saved = app.nav.save(str(tmp_path / "zoom.h5"))
    assert rj.atlas_info(saved)["complete"]
    np.testing.assert_array_equal(rj.open_atlas(saved)["motion"].values, zoom["motion"].values)
    with pytest.raises(FileExistsError):
        app.nav.save(saved)
    app.back_button.click()
    assert app.nav.history.depth == 1 and app.nav.ds["B1"].size == 3
    assert app.selectors["damping"].options == ("he=0.05,hi=0", "he=0.02,hi=0.01")
    app.selectors["damping"].value = "he=0.02,hi=0.01"  # the selectors still work
    assert app.nav.select["damping"] == "he=0.02,hi=0.01"
    assert app.nav.point(app.nav.index_at(0.1, 0.02))["params"]["he"] == 0.02
    with pytest.raises(ValueError, match="nothing to save"):
        app.nav.save(str(tmp_path / "again.h5"))


def test_the_atlas_navigator_refuses_bad_axes(atlas):
    with pytest.raises(ValueError, match="map axes must be numeric"):
        AtlasNavigator(atlas, x="damping")
    with pytest.raises(ValueError, match="x/y B7"):
        AtlasNavigator(atlas, x="B7")
    with pytest.raises(ValueError, match="select ic=S9: no such value"):
        AtlasNavigator(atlas, select={"ic": "S9"})
    with pytest.raises(ValueError, match="refine must be a positive integer"):
        AtlasNavigator(atlas).zoom_spec((0.1, 0.2), (0.02, 0.04), refine=0)


def test_clicks_on_the_section_add_trajectories_one_batch_each():
    app = rj.explore_section(**CYCLES, auto=False)
    ax_u, ax_v = app.axes["u"], app.axes["v"]
    _click(app.canvas, ax_u, 0.4, 0.0)
    _click(app.canvas, ax_u, -0.8, 0.2)
    _click(app.canvas, ax_v, 0.5, -0.5)
    assert len(app.runs.pending) == 3 and not app.runs.runs
    _drawn(app.figure)
    planes = [a.get_position().bounds for a in app.axes.values()]
    app.run_button.click()
    assert app.runs.batches == 1 and len(app.runs.runs) == 3
    y0s = np.array([y for y, _ in app.runs.runs])
    np.testing.assert_allclose(y0s[0], [0.4, 0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(y0s[2], [0.0, 0.0, 0.5, -0.5], atol=1e-9)
    # the same states in another order and padding: each lane's section is its own
    order = [2, 1, 0, 0, 0, 0, 0, 0]
    direct = rj.analyse("coupled", rj.Params(**rj.paper.CASE_26), y0s[order], **CYCLES,
                        lyapunov="largest", keep_trajectory=True)  # fmt: skip
    for lane, k in enumerate(order[:3]):
        section = np.asarray(direct.trajectory.section)[lane]
        np.testing.assert_allclose(app.runs.runs[k][1], section, atol=1e-9)
        assert app.runs.labels[k] == str(np.asarray(direct.labels)[lane])  # its verdict
    colours = {line.get_color() for line in ax_u.lines if line.get_marker() == "o"}
    assert colours == {"C0", "C1", "C2"}
    # the legend names the clicked starts' marker and each rotor's colour, start and period
    legend = app.legend_axes.get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts[0] == "a clicked start" and len(texts) == 4
    assert texts[1] == f"rotor 1 (0.4, 0, 0, 0): {app.runs.labels[0]}"
    assert texts[3] == f"rotor 3 (0, 0, 0.5, -0.5): {app.runs.labels[2]}"
    assert [h.get_color() for h in legend.legend_handles[1:]] == ["C0", "C1", "C2"]
    assert legend.get_title().get_text().startswith("Poincaré sections, one colour per rotor")
    words = set(rj.MOTION_LABELS.values())  # the classifier's verdicts
    assert all(w in words or w.startswith("period-") for w in app.runs.labels)
    renderer = _drawn(app.figure)
    box = legend.get_window_extent(renderer)
    assert not any(box.overlaps(a.get_window_extent(renderer)) for a in app.axes.values())
    assert box.x1 <= _width_px(app.figure)
    # the planes stay where they were as the legend grows: the next click lands where aimed
    assert [a.get_position().bounds for a in app.axes.values()] == planes
    assert _width_px(app.figure) <= WINDOW_PX
    n = compilations()
    app.auto.value = True
    _click(app.canvas, ax_v, -0.2, 0.3)  # run at once: a batch of one, padded, not compiled
    assert compilations() == n and app.runs.batches == 2 and len(app.runs.runs) == 4
    # a start on the large synchronous whirl of case (26): the legend says so
    app.click("u", 0.676, 0.271)
    assert (app.runs.labels[-1], app.runs.periods[-1]) == ("synchronous", 1)
    assert app.legend_axes.get_legend().get_texts()[-1].get_text() == (
        "rotor 5 (0.676, 0.271, 0, 0): synchronous"
    )
    with pytest.raises(ValueError, match="plane must be one of"):
        SectionRuns().click("w", 0, 0)


def test_a_click_on_the_sweep_diagram_loads_that_r(sweep, monkeypatch):
    monkeypatch.setitem(matplotlib.rcParams, "figure.dpi", USER_DPI)
    app = rj.explore_sweep(sweep)
    assert _width_px(app.canvas.figure) <= WINDOW_PX
    app.ic.value = "S3"
    _click(app.canvas, app.axes[0], 3.05, 0.0)
    state = app.rotor.state
    with h5py.File(sweep) as f:
        r = list(f["values"][:])
        step = r.index(3.0)
        for k in ("r", "he", "hi", "B0", "B1"):
            assert state.values[k] == pytest.approx(f["params"][k][step], rel=1e-15), k
    np.testing.assert_array_equal(state.state, [1.0, 0.0, 0.0, 1.0])
    ref = rj.fixed_rotor_path(3.0, rj.Params(**rj.paper.CASE_26))
    assert state.values["B1"] == pytest.approx(float(ref.B1))
    assert "r = 3" in app.compare.value and "recomputed" in app.compare.value
    assert "nan" not in app.compare.value and "period 0" not in app.compare.value


def test_a_sweep_of_synchronous_steps_is_drawn_as_points(sweep):
    ds = rj.open_sweep(sweep)
    noise = 1e-12 * np.sin(np.arange(ds["section"].size)).reshape(ds["section"].shape)
    flat = ds.assign(section=0 * ds["section"] + 0.2 + noise)  # every step one point
    app = rj.explore_sweep(flat)
    for ax in app.axes:
        spans, offsets = _spans_and_offsets(app.canvas.figure, ax)
        assert spans[1] > 0.005 and offsets == ("", ""), (ax.get_ylabel(), spans, offsets)

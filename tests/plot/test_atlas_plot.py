"""The Fig. 4 maps: the paper's symbols, the legend, the panels, the Lyapunov colour map."""

import numpy as np
import pytest
from helpers import SPEC, fake_analyse

from rotorjax._studies.atlas import open_atlas, run_atlas
from rotorjax.plot._atlas import (
    INCONSISTENT_LABEL,
    plot_lyapunov_map,
    plot_motion_map,
    symbol,
)


@pytest.fixture(scope="module")
def atlas(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "a.h5"
    run_atlas(SPEC, str(path), chunk_size=64, quiet=True, analyse_fn=fake_analyse)
    return str(path)


def test_symbols_are_the_papers():
    assert symbol(1, 1)[1]["marker"] == "o" and symbol(1, 1)[1]["s"] < symbol(5, 0)[1]["s"]
    assert symbol(2, 2)[1]["marker"] == "x"
    assert symbol(2, 4)[1]["marker"] == "$\\ast$"
    assert symbol(2, 8)[1]["marker"] == "$\\dagger$"
    assert symbol(3, 1)[1]["marker"] == "$\\odot$"
    assert symbol(4, 0)[1]["facecolors"] == "none"  # O: hollow
    assert symbol(5, 0)[1]["facecolors"] == "k"  # filled disc
    key, style = symbol(2, 6)
    assert key == "period-6" and style["marker"] == "$6$"  # any other n: the number itself
    keys = {
        symbol(c, p)[0]
        for c, p in [(1, 1), (2, 2), (2, 4), (2, 8), (3, 1), (4, 0), (5, 0), (6, 0), (7, 0), (0, 0)]
    }
    assert len(keys) == 10


def test_motion_map_panels_and_legend(atlas):
    fig = plot_motion_map(atlas, "B1", "B0")
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 4  # damping (2) x ic (2)
    assert axes[0].get_title() == "he=0.05,hi=0, S1"
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "chaotic" in texts and "quasi-periodic" in texts and "period $2T_s$" in texts
    assert "period $6T_s$" in texts
    # every grid point is drawn once per panel; the inconsistent ones (the fake analysis
    # flags B1 < B0) are ringed besides
    symbols = [c for c in axes[0].collections if c.get_label() != INCONSISTENT_LABEL]
    assert sum(len(c.get_offsets()) for c in symbols) == 4 * 12
    rings = [c for c in axes[0].collections if c.get_label() == INCONSISTENT_LABEL]
    sub = open_atlas(atlas).isel(damping=0, ic=0)
    bad = {(float(x), float(y)) for y in sub.B0.values for x in sub.B1.values if x < y}
    assert len(bad) == 6  # B1 = 0.02, 0.04, 0.06 below B0 = 0.04, 0.06, 0.08
    assert {tuple(map(float, p)) for c in rings for p in c.get_offsets()} == bad
    assert INCONSISTENT_LABEL in texts
    assert axes[0].get_xlabel() == "B1" and axes[0].get_ylabel() == "B0"


def test_selection_by_zipped_member_and_dim(atlas):
    ds = open_atlas(atlas)
    fig = plot_motion_map(ds, "B1", "B0", select={"he": 0.0, "ic": "S2"}, title="t")
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 1 and axes[0].get_title() == "t"
    # the points drawn as chaotic are those the data say
    sub = ds.isel(damping=1, ic=1)
    want = {
        (x, y)
        for y, row in zip(sub.B0.values, sub.motion.values, strict=True)
        for x, c in zip(sub.B1.values, row, strict=True)
        if c == 5
    }
    chaotic = [c for c in axes[0].collections if c.get_label() == "chaotic"][0]
    assert {tuple(p) for p in np.asarray(chaotic.get_offsets())} == want
    fig = plot_motion_map(ds, "B0", "damping", select={"B1": 0.1})
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 2
    with pytest.raises(ValueError, match="select zz: not an axis"):
        plot_motion_map(ds, "B1", "B0", select={"zz": 1})
    with pytest.raises(ValueError, match="select ic=S9: no such value"):
        plot_motion_map(ds, "B1", "B0", select={"ic": "S9"})
    with pytest.raises(ValueError, match="x and y are both B0"):
        plot_motion_map(ds, "B0", "B0")


def test_lyapunov_map(atlas, tmp_path):
    ds = open_atlas(atlas)
    fig = plot_lyapunov_map(ds, "B1", "B0", select={"he": 0.05, "ic": "S1"})
    ax = fig.axes[0]
    mesh = ax.collections[0]
    z = np.asarray(mesh.get_array()).reshape(4, 12)
    np.testing.assert_array_equal(z, ds["lyapunov"].isel(damping=0, ic=0, exponent=0).values)
    assert mesh.norm.vcenter == 0.0 and mesh.norm.vmin == -mesh.norm.vmax
    assert len(fig.axes) == 2  # the map and its colour bar
    out = tmp_path / "l.png"
    fig.savefig(out, dpi=50)
    assert out.stat().st_size > 1000


def _extents(fig):
    """The drawn boxes (pixels) of the panels' titles, the figure's title and its legends."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    texts = [ax.title for ax in fig.axes if ax.get_visible()] + [fig._suptitle]
    titles = [t.get_window_extent(renderer) for t in texts if t is not None and t.get_text()]
    return titles, [legend.get_window_extent(renderer) for legend in fig.legends]


#: The title of a zoom of the README's main job, as the atlas explorer gives it.
ZOOM_TITLE = "zoom of Fig. 4 (reduced): r = 3.5, three damping sets: B1 0.1-0.2, B0 0.02-0.06"


@pytest.mark.parametrize("select", [{"he": 0.05, "ic": "S1"}, {"ic": "S1"}, None])
def test_a_long_title_stays_over_its_panels_clear_of_the_legend(atlas, select):
    for plot in (plot_motion_map, plot_lyapunov_map):
        fig = plot(atlas, "B1", "B0", select=select, title=ZOOM_TITLE)
        titles, legends = _extents(fig)
        assert titles and (plot is plot_lyapunov_map or legends)
        width = fig.get_figwidth() * fig.dpi
        for box in titles:
            assert 0 <= box.x0 and box.x1 <= width, (plot.__name__, box)
            assert not any(box.overlaps(legend) for legend in legends), (plot.__name__, box)
        # every title word is drawn (wrapped, not cut)
        drawn = " ".join(t.get_text() for t in [*(ax.title for ax in fig.axes), fig._suptitle]
                         if t is not None)  # fmt: skip
        assert drawn.split() and set(ZOOM_TITLE.split()) <= set(drawn.split())


def test_the_lyapunov_colours_span_at_least_the_chaos_threshold(atlas):
    from rotorjax._analysis import ClassifierSettings

    ds = open_atlas(atlas)
    quiet = ds.assign(lyapunov=ds["lyapunov"] * 1e-6)  # |lambda_1| ~ 1e-8: no chaos anywhere
    fig = plot_lyapunov_map(quiet, "B1", "B0", select={"he": 0.05, "ic": "S1"})
    norm = fig.axes[0].collections[0].norm
    assert norm.vmax == pytest.approx(ClassifierSettings().chaos_threshold)  # pale, not red
    fig = plot_lyapunov_map(ds, "B1", "B0", select={"he": 0.05, "ic": "S1"})
    mesh = fig.axes[0].collections[0]
    big = float(np.nanmax(np.abs(mesh.get_array())))
    assert big > 0.01 and mesh.norm.vmax == pytest.approx(big)  # a chaotic atlas: as it is
    # the ring's legend sits under the maps, over no cell
    titles, legends = _extents(fig)
    cells = fig.axes[0].get_window_extent()
    assert legends and not any(legend.overlaps(cells) for legend in legends)

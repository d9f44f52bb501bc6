"""The explorers in a real browser: notebooks/04_interactive.ipynb (its reduced sizes, from
``metadata["rotorjax"]["reduced"]``) served by Voilà on 127.0.0.1 and driven in Debian's
chromium with Playwright: a slider moved, the atlas map hovered and clicked, a section and
the sweep diagram clicked, a zoom of the atlas computed; each time the page must change (the
canvas's pixels, the label's text), and every explorer must fit a 1,600 px window.
Screenshots go to a temporary folder, or to docs/figures/explore_*.png with
``ROTORJAX_SAVE_SCREENSHOTS=1``.

Voilà rather than JupyterLab: it executes the notebook and shows only its widgets, so the
page holds nothing but the explorers (no editor state, no kernel dialog to click through),
and it is the way such a notebook is served as an app.
"""

import os
import pathlib
import re
import shutil
import socket
import subprocess
import sys
import time

import pytest

nbformat = pytest.importorskip("nbformat")
pytest.importorskip("voila", reason="Voilà is not installed (pip install -e '.[test]')")
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")

ROOT = pathlib.Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "notebooks" / "04_interactive.ipynb"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: How long the page may take to run the notebook (compilations included) and each action.
PAGE_TIMEOUT_MS = 240_000
ACTION_TIMEOUT_MS = 90_000
#: The browser window's width (CSS pixels).
WINDOW_PX = 1600


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _screenshots() -> pathlib.Path | None:
    if os.environ.get("ROTORJAX_SAVE_SCREENSHOTS") == "1":
        return ROOT / "docs" / "figures"
    return None


def _reduced_notebook(folder: pathlib.Path) -> pathlib.Path:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(c.get("outputs", []) == [] for c in nb.cells if c.cell_type == "code"), (
        "04_interactive.ipynb: outputs must be cleared in git"
    )
    i = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
    nb.cells.insert(i + 1, nbformat.v4.new_code_cell(nb.metadata["rotorjax"]["reduced"]))
    path = folder / "04_interactive.ipynb"
    nbformat.write(nb, path)
    return path


@pytest.fixture(scope="module")
def voila(tmp_path_factory):
    if CHROMIUM is None:
        pytest.skip("no chromium executable (apt-get install chromium; .ci/run installs it)")
    folder = tmp_path_factory.mktemp("voila")
    notebook = _reduced_notebook(folder)
    port = _free_port()
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    log = open(folder / "voila.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "voila", str(notebook), "--no-browser", f"--port={port}",
         "--Voila.ip=127.0.0.1", "--show_tracebacks=True",
         "--VoilaConfiguration.http_keep_alive_timeout=600"],
        cwd=folder, env=env, stdout=log, stderr=subprocess.STDOUT,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}/"
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.3)
    else:
        proc.kill()
        pytest.fail("Voilà did not start:\n" + (folder / "voila.log").read_text())
    yield url, folder
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
    log.close()


def _canvas_png(locator) -> bytes:
    return locator.locator("canvas").first.screenshot()


def _wait_text_change(locator, old: str, timeout_ms=ACTION_TIMEOUT_MS) -> str:
    deadline = time.time() + timeout_ms / 1000
    while time.time() < deadline:
        text = locator.inner_text()
        if text != old and "computing" not in text:
            return text
        time.sleep(0.2)
    raise AssertionError(f"the text did not change from {old!r}")


def _at(canvas_box, fx: float, fy: float):
    """A page point from figure fractions (matplotlib's origin: bottom left)."""
    return canvas_box["x"] + fx * canvas_box["width"], canvas_box["y"] + (1 - fy) * canvas_box[
        "height"
    ]


def _map_point(folder: pathlib.Path, b1: float, b0: float):
    """Where the grid point (B1, B0) is on the atlas explorer's map, in figure fractions: the
    same figure drawn here (plot_motion_map of the notebook's atlas and first slice)."""
    import rotorjax as rj

    ds = rj.open_atlas(str(folder / "fig4_small.h5"))
    fig = rj.plot_motion_map(ds, "B1", "B0", select={"damping": str(ds["damping"].values[0])},
                             title=ds.attrs.get("title"))  # fmt: skip
    fig.draw_without_rendering()  # the constrained layout, as the kernel's canvas draws it
    ax = fig.axes[0]
    px = ax.transData.transform((b1, b0))
    return tuple(fig.transFigure.inverted().transform(px))


def _fits(page, locator, name: str):
    """The explorer lies inside the window, and the page scrolls only down."""
    box = locator.bounding_box()
    assert box["x"] >= 0 and box["x"] + box["width"] <= WINDOW_PX, (name, box)
    for canvas in locator.locator("canvas").all():
        c = canvas.bounding_box()
        assert c["x"] + c["width"] <= WINDOW_PX + 1, (name, c)
    assert page.evaluate("document.documentElement.scrollWidth") <= WINDOW_PX, name


def _plane_point(u: float, up: float):
    """Where the state (u, u') is on the section explorer's first plane, in figure fractions:
    the same figure drawn here."""
    import rotorjax as rj

    fig = rj.explore_section(auto=False).figure
    fig.draw_without_rendering()
    ax = fig.axes[0]
    return tuple(fig.transFigure.inverted().transform(ax.transData.transform((u, up))))


#: Whether a canvas holds a drawn image (any pixel not transparent).
_DRAWN_JS = """c => { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  for (let i = 3; i < d.length; i += 4) { if (d[i]) return true; } return false; }"""


def _wait_drawn(locator, timeout_s: float = ACTION_TIMEOUT_MS / 1000):
    """Wait until every figure's canvas in ``locator`` has its image (on a loaded machine the
    image of a new figure arrives seconds after its layout)."""
    deadline = time.time() + timeout_s
    canvases = locator.locator(".jupyter-matplotlib-figure canvas:first-child")
    assert canvases.count() > 0, "no figure canvas found"
    while not all(c.evaluate(_DRAWN_JS) for c in canvases.all()):
        assert time.time() < deadline, "a canvas was never drawn"
        time.sleep(0.5)


def _save(page_locator, name: str, tmp: pathlib.Path):
    time.sleep(3.0 if _screenshots() else 1.0)  # the canvases' images, sent after the layout
    _wait_drawn(page_locator)
    _fits(page_locator.page, page_locator, name)
    target = _screenshots() or tmp
    page_locator.screenshot(path=str(target / f"explore_{name}.png"))


@pytest.mark.slow
def test_the_explorers_respond_in_a_real_browser(voila):
    url, folder = voila
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            # a 1,600 px window: every explorer must fit it (no row running off the page)
            page = browser.new_page(viewport={"width": WINDOW_PX, "height": 1800})
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.goto(url, timeout=PAGE_TIMEOUT_MS)
            sweep = page.locator(".rotorjax-explore-sweep")
            sweep.wait_for(timeout=PAGE_TIMEOUT_MS)
            _rotor(page, folder)
            _atlas(page, folder)
            _section(page, folder)
            _sweep(page, folder)
        finally:
            browser.close()


def _rotor(page, folder):
    rotor = page.locator(".rotorjax-explore").first
    label = rotor.locator(".widget-html").last
    before_text, before_png = label.inner_text(), _canvas_png(rotor)
    assert "B1 = 0.179" in before_text
    slider = rotor.locator(".widget-slider").filter(has_text="B1").first
    handle = slider.locator(".noUi-handle").first
    box = handle.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] - 5, box["y"] + box["height"] / 2, steps=5)
    page.mouse.up()
    after_text = _wait_text_change(label, before_text)
    assert "B1 = 0.179" not in after_text, after_text
    assert "λ1 = " in after_text and "margin" in after_text, after_text  # a new verdict
    time.sleep(1.0)  # the canvas's new image
    assert _canvas_png(rotor) != before_png, "the plot did not change"
    _save(rotor, "rotor", folder)


def _atlas(page, folder):
    atlas = page.locator(".rotorjax-explore-atlas")
    atlas.scroll_into_view_if_needed()
    canvas = atlas.locator(".jupyter-matplotlib-figure canvas").first
    box = canvas.bounding_box()
    # the synchronous rotor of the map's corner: its section one point in the rotor view
    x, y = _at(box, *_map_point(folder, 0.1, 0.02))
    hover = atlas.locator(".widget-html").first
    old = hover.inner_text()
    page.mouse.move(x, y)
    assert "B1 = 0.1, B0 = 0.02: stored synchronous" in _wait_text_change(hover, old)
    page.mouse.down()
    page.mouse.up()
    embedded = atlas.locator(".rotorjax-explore")
    embedded.wait_for()
    compare = atlas.locator(".widget-html").nth(1)
    deadline = time.time() + ACTION_TIMEOUT_MS / 1000
    while "recomputed" not in compare.inner_text() and time.time() < deadline:
        time.sleep(0.2)
    text = compare.inner_text()
    assert "B1 = 0.1, B0 = 0.02: stored synchronous" in text and "recomputed" in text
    # a drag over 2 x 2 cells: the region to zoom is taken, the button enabled
    x0, y0 = _at(box, *_map_point(folder, 0.1, 0.02))
    x1, y1 = _at(box, *_map_point(folder, 0.2, 0.06))
    page.mouse.move(x0 - 3, y0 + 3)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=3)
    page.mouse.move(x1 + 3, y1 - 3, steps=3)
    page.mouse.up()
    status = atlas.get_by_text(re.compile(r"^zoom B1 "))
    status.wait_for()
    assert re.match(r"zoom B1 0\.09\d+-0\.20\d+, B0 0\.019\d+-0\.060\d+", status.inner_text())
    zoom = atlas.locator("button", has_text="zoom: recompute")
    assert zoom.is_enabled()
    # the zoom computed: its maps (a long title, wrapped over the map) replace the first ones
    zoom.click()
    atlas.get_by_text(re.compile(r"^view 2: zoom of ")).wait_for(timeout=PAGE_TIMEOUT_MS)
    time.sleep(1.0)
    maps = atlas.locator(".rotorjax-maps .jupyter-matplotlib-figure")
    assert maps.count() == 2, "the first view's maps are still on the page"
    _save(atlas, "atlas", folder)


def _section(page, folder):
    section = page.locator(".rotorjax-explore-section")
    section.scroll_into_view_if_needed()
    label = section.locator(".widget-html").last
    old, png = label.inner_text(), _canvas_png(section)
    box = section.locator(".jupyter-matplotlib-figure canvas").first.bounding_box()
    # two starts on the (u, u') plane: the large synchronous whirl of case (26), and its
    # chaotic set (the planes keep their place as the legend grows)
    for u, up in ((0.17, 0.27), (0.4, 0.0)):
        page.mouse.click(*_at(box, *_plane_point(u, up)))
        old = _wait_text_change(label, old)
    assert old.startswith("2 rotors in 2 batches")
    time.sleep(1.0)
    assert _canvas_png(section) != png, "the sections were not drawn"
    _save(section, "section", folder)


def _sweep(page, folder):
    sweep = page.locator(".rotorjax-explore-sweep")
    sweep.scroll_into_view_if_needed()
    box = sweep.locator(".jupyter-matplotlib-figure canvas").first.bounding_box()
    compare = sweep.locator(".widget-html").first
    old = compare.inner_text()
    page.mouse.click(*_at(box, 0.75, 0.75))  # right of the middle of the upper panel: r = 3.5
    deadline = time.time() + ACTION_TIMEOUT_MS / 1000
    while "recomputed" not in compare.inner_text() and time.time() < deadline:
        time.sleep(0.2)
    text = compare.inner_text()
    assert text != old and "r = 3.5" in text and "recomputed" in text
    time.sleep(1.0)
    _save(sweep, "sweep", folder)

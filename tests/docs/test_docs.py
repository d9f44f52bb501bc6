"""The documentation site is a test: ``mkdocs build --strict`` into a temporary folder (no
warning, no broken link), every public name documented on the API reference pages, every
command in the CLI reference, nothing loaded from the network, and screenshots of the home
page, of a guide and of an executed notebook in headless Chromium
(``ROTORJAX_UPDATE_SCREENSHOTS=1`` also writes them to docs/figures/site_home.png,
site_guide.png and site_notebook.png for the README). The notebook pages are the notebooks
executed at reduced size, from the session's notebook cache (docs/notebook_cache.py), which the
notebook tests read too: the build executes those not yet there.

Every fenced code block of the hand-written pages is checked: ``python`` blocks run, page by
page, in a fresh float64 process (test_python_blocks.py: slow, and a file of its own so that
pytest-xdist can run it beside the build here); ``bash`` blocks' ``rotorjax`` commands must
parse with the real argument parser and name files that exist; ``toml`` atlas specs must
validate; ``text`` blocks are output. A block of any other kind fails, so every block is one
of these.
"""

from __future__ import annotations

import html
import importlib.util
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
import types

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
for module in ("mkdocs", "material", "mkdocstrings_handlers.python", "mkdocs_jupyter"):
    try:
        importlib.import_module(module)
    except ImportError:
        pytest.skip(
            f"{module} is not installed: the docs tests need the docs extra "
            "(pip install -e '.[docs]', included in '.[test]')",
            allow_module_level=True,
        )

import rotorjax as rj  # noqa: E402


def _load_gen_pages():
    spec = importlib.util.spec_from_file_location("gen_pages", DOCS / "gen_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


gen_pages = _load_gen_pages()


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["NO_MKDOCS_2_WARNING"] = "1"
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture(scope="module")
def site(tmp_path_factory, notebook_cache):
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        env={**_env(), "ROTORJAX_NOTEBOOK_CACHE": str(notebook_cache)},
        capture_output=True,
        text=True,
        timeout=1500,  # it may execute every notebook (at reduced size)
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{log[-5000:]}"
    warnings = [line for line in log.splitlines() if "WARNING" in line]
    assert not warnings, "\n".join(warnings)
    return out


def test_build_has_every_page(site):
    for page in [
        "index.html",
        "getting-started/index.html",
        "models/index.html",
        "reproducing/index.html",
        "REPRODUCTION/index.html",
        "cli/index.html",
        "guides/spec-reference/index.html",
        "api/index.html",
        *[f"guides/{p.stem}/index.html" for p in (DOCS / "guides").glob("*.md")],
        *[f"notebooks/{p.stem}/index.html" for p in (ROOT / "notebooks").glob("*.ipynb")],
        *[f"api/{page}/index.html" for page, *_ in gen_pages.GROUPS],
    ]:
        assert (site / page).is_file(), page


def test_notebook_pages_are_executed_at_reduced_size(site, nbcache):
    """Every notebook's page is its executed copy: the note on the reduced size, the reduced
    cell, no error, its figures and printed outputs."""
    for source in nbcache.notebooks():
        text = (site / "notebooks" / source.stem / "index.html").read_text()
        assert "Executed at reduced size" in text, source.name
        assert f"jupyter nbconvert --to notebook --execute notebooks/{source.name}" in text
        assert "rotorjax.reduced), inserted" in text, source.name
        assert "Traceback" not in text, source.name  # no cell failed
        if "rj.explore" in source.read_text():  # the explorers: live widgets, one per cell
            assert text.count("application/vnd.jupyter.widget-view+json") >= 4, source.name
        else:
            assert text.count('src="data:image/png;base64,') >= 2, source.name  # figures
        assert text.count('class="output_') >= 4 or text.count("jp-OutputArea-output") >= 4


def test_public_names_match_the_package():
    """The names the reference documents are the package's public names."""
    names = set(gen_pages.public_names())
    if hasattr(rj, "__all__"):
        runtime = set(rj.__all__)
    else:
        runtime = {
            n
            for n in dir(rj)
            if not n.startswith("_") and not isinstance(getattr(rj, n), types.ModuleType)
        } | {"__version__"}
    assert names == runtime
    grouped = [n for names in gen_pages.api_groups().values() for n in names]
    assert sorted(grouped) == sorted(names)  # each name on exactly one page


def test_every_public_name_is_documented(site):
    """Each public name has its heading on its group's reference page."""
    documented: dict[str, str] = {}
    for page, *_ in gen_pages.GROUPS:
        text = (site / "api" / page / "index.html").read_text()
        for name in re.findall(r'<h2 id="rotorjax\.([A-Za-z_][A-Za-z0-9_]*)"', text):
            documented[name] = page
    assert set(documented) == set(gen_pages.public_names())
    for page, names in gen_pages.api_groups().items():
        assert all(documented[n] == page for n in names)


def test_cli_reference_has_every_command(site):
    from rotorjax._cli import build_parser

    text = html.unescape((site / "cli" / "index.html").read_text())
    for parser in gen_pages._commands(build_parser()):
        assert f"usage: {parser.prog}" in text, parser.prog
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in text, (parser.prog, flag)


def test_spec_reference_has_every_key(site):
    """The spec reference (committed, generated by scripts/spec_reference.py) shows every key
    of every table of every kind of spec (tests/specs/test_reference.py checks these tables
    against the parsers, and the committed page against the tables)."""
    text = html.unescape((site / "guides" / "spec-reference" / "index.html").read_text())
    for kind in gen_pages.spec_references():
        assert kind.title in text
        for section in kind.sections:
            for key in section.keys:
                assert f"<code>{key.name}</code>" in text, (kind.title, section.name, key.name)


def test_site_loads_nothing_from_the_network(site):
    """No script, style sheet, font, image or frame from outside the site."""
    external = re.compile(
        r"<(?:script|link|img|iframe|source)\b[^>]*\b(?:src|href)=[\"']?(?:https?:)?//", re.I
    )
    css_external = re.compile(r"(?:url\(|@import\s)[\"']?(?:https?:)?//", re.I)
    for path in site.rglob("*.html"):
        hits = external.findall(path.read_text())
        assert not hits, (path.relative_to(site), hits[:3])
    for path in site.rglob("*.css"):
        assert not css_external.findall(path.read_text()), path.relative_to(site)
    assert (site / "javascripts/katex/katex.min.js").is_file()
    models = (site / "models" / "index.html").read_text()
    assert models.count('class="arithmatex"') >= 10  # the equations, for KaTeX


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: The notebook page of the screenshot.
NOTEBOOK_SHOT = "03_identification"


def _screenshot(url: str, out: pathlib.Path, size=(1280, 900)) -> None:
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            f"--window-size={size[0]},{size[1]}",
            "--virtual-time-budget=5000",  # let KaTeX render before the shot
            f"--screenshot={out}",
            url,
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )


@pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not installed (apt-get install -y chromium): no screenshots",
)
def test_screenshots_of_the_site(site, tmp_path):
    import matplotlib.image as mpimg
    import numpy as np

    shots = {  # the home page, the models guide with its first equations, a notebook
        "site_home.png": (site / "index.html", (1280, 900)),
        "site_guide.png": (site / "models" / "index.html", (1280, 1250)),
        # its note on the reduced size, the sizes, printed outputs, the first figure
        "site_notebook.png": (site / "notebooks" / NOTEBOOK_SHOT / "index.html", (1280, 2600)),
    }
    for name, (page, size) in shots.items():
        out = tmp_path / name
        _screenshot(page.as_uri(), out, size)
        image = mpimg.imread(out)
        assert image.shape[:2] == (size[1], size[0])
        assert float(np.std(image[..., :3])) > 0.05, f"{name} is blank"
        if os.environ.get("ROTORJAX_UPDATE_SCREENSHOTS") == "1":
            shutil.copyfile(out, DOCS / "figures" / name)


# --- the code blocks of the hand-written pages ------------------------------------------

PAGES = sorted(
    p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if p.name != "REPRODUCTION.md"
)
FENCE = re.compile(r"^```(\S*)[^\n]*\n(.*?)^```\s*$", re.M | re.S)
KINDS = {"python", "bash", "toml", "text"}


SHOWN_FILE = re.compile(r"`([\w./-]+\.toml)`:\s*\n\s*\n```toml")


def _blocks(page: str) -> list[tuple[str, str]]:
    return FENCE.findall((DOCS / page).read_text())


@pytest.mark.parametrize("page", PAGES)
def test_code_blocks_are_classified(page):
    for kind, _ in _blocks(page):
        assert kind in KINDS, f"{page}: a ```{kind} block (use one of {sorted(KINDS)})"


def _shell_commands(block: str):
    for line in block.replace("\\\n", " ").splitlines():
        for command in line.split("&&"):
            words = shlex.split(command, comments=True)
            if ">" in words:  # `rotorjax example fig4a > fig4a.toml`: the command, then the file
                words, written = words[: words.index(">")], words[words.index(">") + 1 :]
                yield words + [">", *written]
            elif words:
                yield words


@pytest.mark.parametrize("page", PAGES)
def test_shell_blocks_parse(page):
    """Each ``rotorjax`` command of a bash block parses, and the files it reads exist."""
    from rotorjax._cli import _join_negative_values, build_parser

    parser = build_parser()
    # a file the page itself shows (a caption "`slurm.toml`:" over a ```toml block)
    shown = set(SHOWN_FILE.findall((DOCS / page).read_text()))
    for kind, block in _blocks(page):
        if kind != "bash":
            continue
        written = set(shown)  # files an earlier command of the block writes (`> fig4a.toml`)
        for words in _shell_commands(block):
            if ">" in words:
                written.update(words[words.index(">") + 1 :])
                words = words[: words.index(">")]
            if words[0] == "rotorjax":
                try:
                    parser.parse_args(_join_negative_values(words[1:]))
                except SystemExit:
                    pytest.fail(f"{page}: `{shlex.join(words)}` does not parse")
                for word in words[1:]:
                    if word.endswith(".toml") and word not in written:
                        assert (ROOT / word).is_file(), f"{page}: {word} is missing"
            elif words[0] == "python" and words[1] != "-m":
                assert (ROOT / words[1]).is_file(), f"{page}: {words[1]} is missing"
            else:
                assert words[0] in {"pip", "mkdocs", "python"}, (
                    f"{page}: unknown command {words[0]}"
                )


@pytest.mark.parametrize("page", PAGES)
def test_toml_blocks_validate(page):
    for kind, block in _blocks(page):
        if kind == "toml":
            data = tomllib.loads(block)
            if "grid" in data and "basins" not in data:
                rj.parse_spec(data)  # raises, naming the key, if the example is stale

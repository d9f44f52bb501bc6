"""The generated pages of the documentation site, as an MkDocs hook (``hooks:`` in mkdocs.yml).

At every build, before any page is read:

- the API reference, ``api/<group>.md``: one ``::: rotorjax.NAME`` block for every public name
  of rotorjax (``rotorjax.__all__`` where it exists, else every ``from .x import NAME as
  NAME`` re-export of ``rotorjax/__init__.py``), grouped by the subpackage it comes from, so a
  new public name is documented without anyone remembering to add it (and a name from a
  subpackage that no group claims stops the build);
- the command-line reference, ``cli.md``: the ``--help`` text of every ``rotorjax`` command,
  from the argument parser itself (``rotorjax._cli.build_parser``);
- not the spec reference, ``guides/spec-reference.md``: it is committed (written by
  scripts/spec_reference.py from the key tables the parsers check against), and the build only
  checks that it is up to date (a warning, so a strict build fails, when it is not);
- the notebooks, ``notebooks/*.ipynb``: every notebook of the repository's ``notebooks/``
  folder executed at the reduced sizes of its metadata, with a note saying so, from the cache
  of docs/notebook_cache.py (executed there first if it is not cached: a plain ``mkdocs build``
  runs them; the test suite shares that cache with the notebook tests); mkdocs-jupyter renders
  the executed copies, figures and printed outputs included.

Nothing generated is written into ``docs/`` (the spec reference is written there by its script,
not by the build). The functions are importable (tests/docs/test_docs.py
compares :func:`public_names` with the names the built reference pages document).
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.util
import logging
import os
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "rotorjax"
LOG = logging.getLogger("mkdocs.hooks.gen_pages")


def notebook_cache():
    """The module docs/notebook_cache.py (loaded by its path: docs/ is not a package)."""
    import sys

    name = "rotorjax_notebook_cache"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / "notebook_cache.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # (its dataclass looks its module up)
        spec.loader.exec_module(module)
    return sys.modules[name]


#: API groups, in the order of the site: (page, title, the subpackages it documents, intro).
GROUPS = (
    (
        "models",
        "Models",
        ("_model",),
        "Parameters, the four models of the seed paper (eqs. (11), (18)-(22)) and the physical "
        "rig (eqs. (7), (14), (17), (27)). See [Models and equations](../models.md).",
    ),
    (
        "engine",
        "Engine",
        ("_engine",),
        "The stroboscopic integrator: one adaptive Runge-Kutta loop over batches of rotors, "
        "per-lane status, single runs on disk.",
    ),
    (
        "analysis",
        "Analysis",
        ("_analysis",),
        "Poincaré sections and periods, Lyapunov spectra, RMS spectra, the Fig. 4 "
        "classification with its margins and flags, the log-decrement of eq. (30).",
    ),
    (
        "orbits",
        "Orbits",
        ("_orbits",),
        "Periodic orbits by shooting, Floquet multipliers, pseudo-arclength continuation and "
        "the bifurcations located on a branch.",
    ),
    (
        "studies",
        "Studies",
        ("_specs", "_studies"),
        "TOML specs, atlases over parameter grids, bifurcation sweeps, frequency responses, "
        "basins of attraction and run-ups.",
    ),
    (
        "identification",
        "Identification",
        ("_identify",),
        "Fitting the model to measured records: least squares through the solver, "
        "identifiability, adequacy, synthetic records.",
    ),
    (
        "io",
        "Input and output",
        ("_io", "_setup", "_version"),
        "Measured records, durable file writes, the JAX set-up of the entry points, the version.",
    ),
    (
        "paper",
        "The seed paper",
        ("paper",),
        "The seed paper's cases, rig and laws as named constants (module `rotorjax.paper`: "
        "`CASE_26`, `CASE_28`, `RIG`, `RIG_OMEGA`, `FIG4_DAMPING`, `EQ27_REFERENCE`, ...), "
        "and the rig as the identification's defaults.",
    ),
    (
        "plot",
        "Plots",
        ("plot",),
        "matplotlib figures: the paper's Figs. 4-10, sweeps, basins, run-ups, branches.",
    ),
    (
        "interactive",
        "Interactive exploration",
        ("interactive",),
        "Explorers for Jupyter (the `[jupyter]` extra: ipywidgets and ipympl): one rotor on "
        "sliders (Figs. 5 and 7), an atlas's Fig. 4 maps with click-to-load and a zoom that "
        "recomputes, sections started by clicks, a Fig. 6 sweep with click-to-load. Their "
        "logic is in `rotorjax.interactive` (`RotorState`, `AtlasNavigator`, `SectionRuns`, "
        "`SweepNavigator`) and runs without widgets.",
    ),
)


def _reexports() -> dict[str, str]:
    """``{public name: the subpackage it is imported from}``, from rotorjax/__init__.py."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    names: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            for alias in node.names:
                name = alias.asname or alias.name
                names[name] = node.module.split(".")[0]
    return names


def _declared_all() -> list[str] | None:
    """The literal ``__all__`` of rotorjax/__init__.py, or None if it has none."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return list(ast.literal_eval(node.value))
    return None


def public_names() -> list[str]:
    """Every public name of rotorjax: ``__all__``, or the redundant-alias re-exports."""
    declared = _declared_all()
    if declared is not None:
        return declared
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    return [
        alias.asname
        for node in tree.body
        if isinstance(node, ast.ImportFrom) and node.module  # not `from . import paper`
        for alias in node.names
        if alias.asname == alias.name
    ]


def api_groups() -> dict[str, list[str]]:
    """``{page: [public names]}``; raises if a name comes from a subpackage no group claims."""
    origin = _reexports()
    owner = {sub: page for page, _, subs, _ in GROUPS for sub in subs}
    groups: dict[str, list[str]] = {page: [] for page, *_ in GROUPS}
    for name in public_names():
        sub = origin.get(name)
        if sub not in owner:
            raise RuntimeError(
                f"docs/gen_pages.py: the public name rotorjax.{name} comes from "
                f"{sub!r}, which no API group in GROUPS documents: add it to one"
            )
        groups[owner[sub]].append(name)
    return groups


def api_page(page: str, names: list[str]) -> str:
    """The markdown of one API reference page."""
    title, intro = next((t, i) for p, t, _, i in GROUPS if p == page)
    blocks = [f"# {title}\n\n{intro}\n"]
    blocks += [f"::: rotorjax.{name}\n" for name in names]
    return "\n".join(blocks)


def api_index(groups: dict[str, list[str]]) -> str:
    """The API overview: every group and its names, linked."""
    lines = [
        "# API reference",
        "",
        "Every public name of `rotorjax`, one page per group (generated from the package at "
        "build time). Use them as `import rotorjax as rj; rj.NAME`; switch JAX to float64 "
        "first ([Getting started](../getting-started.md)).",
        "",
    ]
    for page, title, _, intro in GROUPS:
        links = ", ".join(f"[`{n}`]({page}.md#rotorjax.{n})" for n in groups[page])
        lines += [f"## [{title}]({page}.md)", "", intro, "", links, ""]
    return "\n".join(lines)


def _commands(parser: argparse.ArgumentParser):
    """``parser`` and every sub-command's parser below it, depth first, in help order."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                yield from _commands(child)


def cli_page() -> str:
    """The command-line reference: ``--help`` of every command, at 88 columns."""
    cli = importlib.import_module("rotorjax._cli")
    before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "88"
    try:
        parser = cli.build_parser()
        sections = [(p.prog, p.format_help()) for p in _commands(parser)]
    finally:
        if before is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = before
    lines = [
        "# Command line",
        "",
        "The `rotorjax` command, installed with the package (`python -m rotorjax` is the "
        "same). Generated at build time from its argument parser, so it is what "
        "`rotorjax COMMAND --help` prints. Usage errors and bad inputs exit with status 2 "
        "and a one-line message, a busy output with status 3.",
        "",
    ]
    for prog, text in sections:
        lines += [f"## `{prog}`", "", "```text", text.rstrip(), "```", ""]
    return "\n".join(lines)


#: The page of the spec reference (committed; scripts/spec_reference.py writes it).
SPEC_REFERENCE_PAGE = "guides/spec-reference.md"


def spec_reference_script():
    """The module scripts/spec_reference.py (loaded by its path: scripts/ is not a package)."""
    import sys

    name = "rotorjax_spec_reference"
    if name not in sys.modules:
        path = ROOT / "scripts" / "spec_reference.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def spec_references() -> list:
    """The :class:`~rotorjax._specs.SpecReference` of every kind of spec, in page order."""
    return spec_reference_script().spec_references()


def spec_reference_page() -> str:
    """The markdown of the spec reference, as it should be committed."""
    return spec_reference_script().page_text()


def check_spec_reference() -> None:
    """Warn (which fails a strict build) when the committed spec reference is stale."""
    script = spec_reference_script()
    if script.PAGE.read_text(encoding="utf-8") != script.page_text():
        LOG.warning(
            "docs/%s is not the page the key tables give: run `%s`",
            SPEC_REFERENCE_PAGE,
            script.REGENERATE,
        )


def _generated(config, files, uri: str, content: str) -> None:
    from mkdocs.structure.files import File

    files.append(File.generated(config, uri, content=content))


try:
    from mkdocs.plugins import event_priority
except ImportError:  # imported by a test without mkdocs: the hook events are not needed

    def event_priority(_):
        return lambda f: f


@event_priority(100)  # before mkdocs-jupyter's on_files, which must see the notebooks
def on_files(files, config):
    """MkDocs hook: add the generated pages and the repository's notebooks, executed."""
    from mkdocs.structure.files import File

    groups = api_groups()
    _generated(config, files, "api/index.md", api_index(groups))
    for page, names in groups.items():
        _generated(config, files, f"api/{page}.md", api_page(page, names))
    _generated(config, files, "cli.md", cli_page())
    check_spec_reference()
    cache = notebook_cache()
    LOG.info("Notebooks: executed at reduced size, cached in %s", cache.cache_root())
    for done in cache.execute_all():
        how = "from the cache" if done.cached else f"executed in {done.seconds:.0f} s"
        LOG.info("notebooks/%s: %s (%s)", done.source.name, how, done.path.parent.parent.name)
        # a real File, under notebooks/ of the entry (mkdocs-jupyter reads it from src_dir)
        src_dir = str(done.path.parent.parent)
        uri = f"notebooks/{done.source.name}"
        files.append(File(uri, src_dir, config.site_dir, config.use_directory_urls))
    return files


_ROLE = re.compile(r":(?:class|func|meth|attr|mod|data|obj|exc|py:\w+):(?=<code>)")


def on_page_content(html, page, config, files):
    """MkDocs hook: drop Sphinx roles (``:class:`X```) from rendered docstrings."""
    return _ROLE.sub("", html)

"""The example specs shipped inside the package (``rotorjax/examples/*.toml``), so an installed
wheel runs them without the repository: the paper's Fig. 4a-c atlases and their reduced
version, the Fig. 6 sweep, a frequency response, a basin map, four continuations and a
bifurcation curve.

They are package data read through :mod:`importlib.resources`; each is one of the kinds of
spec of :data:`EXAMPLE_KINDS` (atlas, sweep, basins, continuation, curve), told apart by its
tables.
"""

from __future__ import annotations

import contextlib
import tomllib
from collections.abc import Iterator
from importlib import resources
from typing import NamedTuple

from .spec import spec_error

#: The kinds of spec, and the table that marks each (an atlas spec has none of them).
EXAMPLE_KINDS = ("atlas", "sweep", "basins", "continuation", "curve")
_MARKS = (
    ("continuation", "continuation"),
    ("curve", "curve"),
    ("sweep", "sweep"),
    ("basins", "basins"),
)


class Example(NamedTuple):
    """One shipped example spec: its ``name`` (the file name without ``.toml``), its
    ``kind`` (one of :data:`EXAMPLE_KINDS`) and a one-line ``description`` (the spec's
    ``title``, or else the first line of its leading comment)."""

    name: str
    kind: str
    description: str


def _folder():
    return resources.files("rotorjax").joinpath("examples")


def _names() -> tuple[str, ...]:
    return tuple(
        sorted(p.name[: -len(".toml")] for p in _folder().iterdir() if p.name.endswith(".toml"))
    )


def _resource(name: str):
    names = _names()
    if name not in names:
        raise ValueError(f"unknown example {name!r}; the examples are: {', '.join(names)}")
    return _folder().joinpath(f"{name}.toml")


def example_text(name: str) -> str:
    """The TOML text of a shipped example spec, comments included (what ``rotorjax example
    NAME`` prints, to copy and edit).

    **Arguments:**

    - `name`: the example's name, e.g. ``"fig4a"`` (:func:`list_examples` lists them).

    **Returns:**

    The file's text.

    **Raises:**

    ``ValueError`` for an unknown name, naming the known examples.
    """
    return _resource(name).read_text(encoding="utf-8")


def load_example(name: str) -> dict:
    """A shipped example spec as a plain dict (the parsed TOML), to edit before running it
    (:func:`rotorjax.run_atlas` for the Fig. 4 atlases of the seed paper,
    :func:`rotorjax.run_sweep` for the Fig. 6 sweep: both take a dict).

    **Arguments:**

    - `name`: the example's name (:func:`list_examples`).

    **Returns:**

    The dict of the TOML file.

    **Raises:**

    ``ValueError`` for an unknown name, naming the known examples.
    """
    return tomllib.loads(example_text(name))


def _a(kind: str) -> str:
    return f"an {kind}" if kind[0] in "aeiou" else f"a {kind}"


def _kind(data: dict) -> str:
    return next((kind for table, kind in _MARKS if table in data), "atlas")


def _description(text: str, data: dict) -> str:
    title = data.get("title")
    if isinstance(title, str) and title:
        return title
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        if line.strip("# "):
            return line.lstrip("#").strip().rstrip(".")
    return ""


def list_examples() -> tuple[Example, ...]:
    """The example specs shipped with rotorjax, by name (what ``rotorjax example`` lists).

    **Returns:**

    A tuple of :class:`Example` (name, kind, one-line description), sorted by name.
    """
    out = []
    for name in _names():
        text = example_text(name)
        data = tomllib.loads(text)
        out.append(Example(name, _kind(data), _description(text, data)))
    return tuple(out)


@contextlib.contextmanager
def example_file(name: str, kind: str | None = None) -> Iterator[str]:
    """example_file(name, kind=None) -> context manager giving the path of a shipped example

    The example's TOML file as a path on disk, for the functions that read a spec file
    (:func:`rotorjax.run_atlas`, :func:`rotorjax.load_sweep_spec`, ...). An installed package
    gives its own file; a zipped one a temporary copy, removed when the block ends.

    **Arguments:**

    - `name`: the example's name (:func:`list_examples`).
    - `kind`: if given, the kind of spec the caller reads (one of :data:`EXAMPLE_KINDS`);
      an example of another kind is refused.

    **Returns:**

    A context manager; ``with example_file("fig4a") as path:`` gives the path (a ``str``).

    **Raises:**

    ``ValueError`` for an unknown name (naming the known examples), an unknown ``kind``, or
    an example of another kind than ``kind``.
    """
    resource = _resource(name)
    if kind is not None:
        if kind not in EXAMPLE_KINDS:
            spec_error("kind", f"must be one of {EXAMPLE_KINDS}, got {kind!r}")
        found = _kind(tomllib.loads(resource.read_text(encoding="utf-8")))
        if found != kind:
            raise ValueError(f"example {name!r} is {_a(found)} spec, not {_a(kind)} spec")
    with resources.as_file(resource) as path:
        yield str(path)

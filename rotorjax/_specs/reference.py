"""The key tables of the specs: what each table of a TOML spec may hold, as data that the
parsers check against (``reject_unknown(where, table, names(KEYS))``) and that the spec
reference of the documentation is generated from (:func:`reference_markdown`), so the two
cannot drift.

A :class:`Key` is one key (its name, type, default and meaning); a :class:`Section` one table
of a spec; a :class:`SpecReference` one kind of spec (atlas, sweep, basins, continuation)
with its tables. Keys that are the fields of a settings class (the ``[integration]`` table's
:class:`rotorjax.Integrator` fields, the ``[analysis.classifier]`` table's
:class:`rotorjax.ClassifierSettings` fields) are read from the class itself
(:func:`field_keys`): its fields, their defaults, and the meanings its docstring lists.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any, NamedTuple


class _Required:
    def __repr__(self) -> str:
        return "required"


#: The default of a key that must be given.
REQUIRED: Any = _Required()
#: The default of an optional key whose absence means something else than a value.
NO_DEFAULT: Any = None


class Key(NamedTuple):
    """One key of a spec table: ``name``, ``type`` (as TOML writes it), ``default``
    (:data:`REQUIRED`, :data:`NO_DEFAULT` or the value) and ``meaning`` (one line)."""

    name: str
    type: str
    default: Any
    meaning: str


class Section(NamedTuple):
    """One table of a spec: ``name`` (as written in TOML, ``""`` for the top level),
    ``meaning``, its ``keys`` and an optional ``title`` (default: ``[name]``)."""

    name: str
    meaning: str
    keys: tuple[Key, ...]
    title: str = ""

    @property
    def heading(self) -> str:
        if self.title:
            return self.title
        return f"`[{self.name}]`" if self.name else "Top level"


class SpecReference(NamedTuple):
    """One kind of spec: its ``title``, the ``command`` that runs it, an ``intro`` and its
    ``sections`` (a section shared with another kind is the same object)."""

    title: str
    command: str
    intro: str
    sections: tuple[Section, ...]


def names(keys) -> tuple[str, ...]:
    """The names of a key table, in order (what the parser accepts)."""
    return tuple(k.name for k in keys)


_BULLET = re.compile(r"^\s*- ((?:``\w+``(?:, | and )?)+):\s*(.*)$")


def docstring_meanings(doc: str | None) -> dict[str, str]:
    """The ``- ``name``: meaning`` bullets of a docstring (several names may share one
    bullet), each meaning cut to its first sentence and its reST markup made plain."""
    out: dict[str, str] = {}
    current: list[str] = []
    text: list[str] = []

    def close():
        if current:
            for name in current:
                out[name] = _first_sentence(" ".join(text))

    for line in (doc or "").splitlines():
        m = _BULLET.match(line)
        if m:
            close()
            current, text = re.findall(r"``(\w+)``", m.group(1)), [m.group(2)]
        elif current and line.strip() and not line.strip().startswith(("- ", "**")):
            text.append(line.strip())
        else:
            close()
            current, text = [], []
    close()
    return out


def _first_sentence(text: str) -> str:
    text = re.sub(r":\w+:`~?(?:[\w.]+\.)?([\w]+)`", r"`\1`", text)  # :func:`rotorjax.x` -> `x`
    text = text.replace("``", "`")
    depth = 0
    for i, ch in enumerate(text):
        depth += ch in "(["
        depth -= ch in ")]"
        if depth == 0 and ch in ".;" and (i + 1 == len(text) or text[i + 1] == " "):
            if not text[max(0, i - 3) : i + 1].endswith(("e.g.", "i.e.", "eq.", "eqs.")):
                return text[:i]
    return text.rstrip(".;")


def _toml_type(annotation) -> str:
    text = str(annotation)
    for word, kind in (("bool", "boolean"), ("int", "integer"), ("float", "number")):
        if re.search(rf"\b{word}\b", text):
            return kind
    return "string" if "str" in text else text


def field_keys(cls, skip=()) -> tuple[Key, ...]:
    """The keys of a settings class: one per field (but ``skip``), its type and default from
    the field, its meaning from the class docstring (:func:`docstring_meanings`)."""
    meanings = docstring_meanings(cls.__doc__)
    return tuple(
        Key(f.name, _toml_type(f.type), f.default, meanings.get(f.name, ""))
        for f in dataclasses.fields(cls)
        if f.name not in skip
    )


def _default(value) -> str:
    if value is REQUIRED:
        return "required"
    if value is NO_DEFAULT or (isinstance(value, tuple | dict) and not value):
        return "—"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{value!r}`"


def _anchor(*parts: str) -> str:
    return "-".join(re.sub(r"[^a-z0-9]+", "-", p.lower()).strip("-") or "top" for p in parts)


def section_markdown(section: Section, anchor: str = "") -> str:
    """One table of the reference: a heading (after an HTML anchor ``anchor``, if given), its
    meaning and a row per key."""
    lines = [f'<a id="{anchor}"></a>', ""] if anchor else []
    lines += [f"### {section.heading}", "", section.meaning, ""]
    lines += ["| key | type | default | meaning |", "|---|---|---|---|"]
    for k in section.keys:
        meaning = k.meaning.replace("|", "\\|")
        lines.append(f"| `{k.name}` | {k.type} | {_default(k.default)} | {meaning} |")
    return "\n".join(lines) + "\n"


def reference_markdown(kinds, intro: str = "") -> str:
    """The spec reference page: every kind of spec, every table, every key.

    **Arguments:**

    - `kinds`: the :class:`SpecReference` of each kind of spec, in page order.
    - `intro`: markdown put under the page title.

    **Returns:**

    The markdown page; a table shared by several kinds is written once, where it first
    appears, and linked from the others.
    """
    lines = ["# Spec reference", "", intro, ""]
    written: dict[int, str] = {}
    anchors: set[str] = set()
    for kind in kinds:
        lines += [f"## {kind.title}", "", f"Run with `{kind.command}`. {kind.intro}", ""]
        for section in kind.sections:
            if id(section) in written:
                lines += [f"### {section.heading}", "", f"As in {written[id(section)]}.", ""]
                continue
            anchor = _anchor(kind.title, section.name or section.title)
            while anchor in anchors:
                anchor += "-"
            anchors.add(anchor)
            lines.append(section_markdown(section, anchor))
            written[id(section)] = f"[{kind.title.lower()}, {section.heading}](#{anchor})"
    return "\n".join(lines)

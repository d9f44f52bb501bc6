"""The README's module table names every module of every subpackage, and no other: it is
checked against the tree, so it cannot drift."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "rotorjax"


def _table() -> dict[str, set[str]]:
    """``{subpackage: {module, ...}}`` as the README's table lists them (folders ``atlas/``
    as ``atlas/lanes`` ...)."""
    rows = {}
    for line in (ROOT / "README.md").read_text().splitlines():
        m = re.match(r"\| `([\w]+)`(?: \(public\))? \| (.*?) \| .* \|$", line)
        if not m:
            continue
        mods, text = set(), m.group(2)
        for folder, inner in re.findall(r"`(\w+)/` \(([^)]*)\)", text):
            mods |= {f"{folder}/{x}" for x in re.findall(r"`(\w+)`", inner)}
        text = re.sub(r"`\w+/` \([^)]*\)", "", text)
        mods |= set(re.findall(r"`(\w+)`", text))
        rows[m.group(1)] = mods
    return rows


def _tree(sub: pathlib.Path) -> set[str]:
    mods = {p.stem for p in sub.glob("*.py") if p.stem != "__init__"}
    for folder in sub.iterdir():
        if (folder / "__init__.py").exists():
            mods |= {f"{folder.name}/{p.stem}" for p in folder.glob("*.py") if p.stem != "__init__"}
    return mods


def test_the_module_table_lists_every_module_and_no_other():
    table = _table()
    subpackages = sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists())
    subpackages = [s for s in subpackages if s != "examples"]
    assert set(table) >= set(subpackages), set(subpackages) - set(table)
    for sub in subpackages:
        listed, there = table[sub], _tree(PACKAGE / sub)
        assert listed == there, (sub, "missing:", there - listed, "not there:", listed - there)

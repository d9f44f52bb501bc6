"""The ``python`` code blocks of the hand-written documentation pages run, page by page, as
one script in a fresh float64 process (test_docs.py checks the other kinds of block, and that
every block is of a known kind). A file of its own, so that pytest-xdist (``--dist loadfile``)
can run it on one worker while the site is built on the other."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(
    p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if p.name != "REPRODUCTION.md"
)
FENCE = re.compile(r"^```(\S*)[^\n]*\n(.*?)^```\s*$", re.M | re.S)  # as in test_docs.py


def _blocks(page: str) -> list[tuple[str, str]]:
    return FENCE.findall((DOCS / page).read_text())


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["MPLBACKEND"] = "Agg"
    return env


PYTHON_PAGES = [p for p in PAGES if any(kind == "python" for kind, _ in _blocks(p))]
PRELUDE = 'import jax\njax.config.update("jax_enable_x64", True)\n'


@pytest.mark.slow
@pytest.mark.parametrize("page", PYTHON_PAGES)
def test_python_blocks_run(page, tmp_path):
    """The python blocks of one page run in order, as one script, in a fresh process (in a
    temporary folder that sees the repository's ``scripts/``)."""
    (tmp_path / "scripts").symlink_to(ROOT / "scripts")
    code = [block for kind, block in _blocks(page) if kind == "python"]
    script = tmp_path / "page.py"
    script.write_text(PRELUDE + "\n".join(code))
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, f"{page}:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"

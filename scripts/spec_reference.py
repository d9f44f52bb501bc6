"""The spec reference, docs/guides/spec-reference.md: every table and key of every kind of
TOML spec, generated from the key tables the parsers check against
(:mod:`rotorjax._specs.reference`), and committed, so that the page can be read in the
repository as well as on the site.

    python scripts/spec_reference.py            # (re)write docs/guides/spec-reference.md
    python scripts/spec_reference.py --check    # exit status 1 if the committed page is stale

tests/specs/test_reference.py regenerates the page in memory and fails when the committed
file differs; the documentation build (docs/gen_pages.py) warns, which fails a strict build.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: The committed page.
PAGE = ROOT / "docs" / "guides" / "spec-reference.md"
#: How to bring it up to date (said by the drift test and the documentation build).
REGENERATE = "python scripts/spec_reference.py"
#: The introduction of the page.
INTRO = (
    "Every table and key of the TOML specs, kind by kind: atlases, sweeps, basin maps, "
    "continuations, bifurcation curves and cluster tables, with each key's type, default "
    "and meaning. The identification (`rotorjax identify`) takes its settings as "
    "command-line options, not as a spec. A table shared by several kinds (such as "
    "`[integration]`) is described once and linked from the others.\n\n"
    "Every problem of a spec is reported at once, before any work, each naming its key "
    "(`spec.toml: 2 errors:` then a line per problem, such as `grid.B0: must be a number, "
    "got '0.05'`); an unknown key is one of them.\n\n"
    "The page is generated from the key tables the spec parsers check against "
    "(`rotorjax/_specs/reference.py`), so it lists exactly the keys they accept; after a "
    f"change to a table, `{REGENERATE}` rewrites it (a test fails until it does). The "
    "shipped examples (`rotorjax example`) are specs of each kind to start from."
)


def spec_references() -> list:
    """The :class:`~rotorjax._specs.SpecReference` of every kind of spec, in page order."""
    from rotorjax import _specs as specs
    from rotorjax import _studies as studies

    return [
        specs.ATLAS_REFERENCE,
        studies.SWEEP_REFERENCE,
        studies.BASINS_REFERENCE,
        specs.CONTINUATION_REFERENCE,
        specs.CURVE_REFERENCE,
        specs.CLUSTER_REFERENCE,
    ]


def page_text() -> str:
    """The markdown of the spec reference, as it should be committed."""
    from rotorjax._specs import reference_markdown

    return reference_markdown(spec_references(), INTRO).rstrip("\n") + "\n"


def _shown(path: pathlib.Path) -> str:
    """``path`` relative to the repository when it is in it."""
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv: list[str] | None = None) -> int:
    """Write the page (or, with ``--check``, compare it); the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only compare; 1 if stale")
    args = parser.parse_args(argv)
    text = page_text()
    if args.check:
        if not PAGE.exists() or PAGE.read_text(encoding="utf-8") != text:
            print(f"{_shown(PAGE)} is stale: run `{REGENERATE}`", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text, encoding="utf-8")
    print(f"wrote {_shown(PAGE)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

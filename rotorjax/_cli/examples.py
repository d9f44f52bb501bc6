"""``rotorjax example [NAME]``: the example specs shipped with rotorjax, listed or printed."""

from __future__ import annotations

import sys

from .._specs import example_text, list_examples

#: The command that runs each kind of spec.
RUNS = {
    "atlas": "atlas run",
    "sweep": "bifurcation",
    "basins": "basins",
    "continuation": "orbits continue",
    "curve": "orbits curve",
}


def register(sub) -> None:
    p = sub.add_parser(
        "example",
        help="list the example specs shipped with rotorjax, or print one",
        description="Without NAME, list the example specs shipped inside the package (name, "
        "the command that runs it, description); with NAME, print that spec's TOML "
        "(rotorjax example fig4a > fig4a.toml gives a copy to edit). Run one as it is with "
        "--example NAME, e.g. rotorjax atlas run --example fig4_quick --out q.h5.",
    )
    p.add_argument("name", nargs="?", default=None, help="the example to print")
    p.set_defaults(func=cmd_example)


def format_list() -> str:
    """The listing: one example a line, its name, the command that runs it, its description."""
    examples = list_examples()
    width = max(len(e.name) for e in examples)
    run = max(len(c) for c in RUNS.values())
    lines = [f"{'NAME':<{width}}  {'RUN WITH':<{run}}  DESCRIPTION"]
    lines += [f"{e.name:<{width}}  {RUNS[e.kind]:<{run}}  {e.description}" for e in examples]
    return "\n".join(lines)


def cmd_example(args) -> int:
    if args.name is None:
        print(format_list())
    else:
        sys.stdout.write(example_text(args.name))
    return 0

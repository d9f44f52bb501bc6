"""The ``rotorjax`` command line: one module per command, dispatched from :func:`main`."""

from __future__ import annotations

import argparse
import sys

from .._setup import setup_jax
from ._common import CLIError


def build_parser() -> argparse.ArgumentParser:
    from . import atlas, convert, identify, orbits, simulate, sweeps

    parser = argparse.ArgumentParser(
        prog="rotorjax",
        description="Batched nonlinear dynamics of a Jeffcott rotor on a taut elastic wire.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in (simulate, convert, atlas, sweeps, orbits, identify):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .._io import WriterBusy

    parser = build_parser()
    args = parser.parse_args(argv)
    setup_jax()
    try:
        return int(args.func(args) or 0)
    except (CLIError, ValueError, FileNotFoundError, FileExistsError) as err:
        print(f"rotorjax {args.command}: error: {err}", file=sys.stderr)
        return 2
    except WriterBusy as err:  # another process writes the same output
        print(f"rotorjax {args.command}: error: {err}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"rotorjax {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``rotorjax`` command line: one module per command, dispatched from :func:`main`.

Each command module parses its flags, calls the library and prints the result; it checks and
converts nothing the library does. The library's ``ValueError`` (a value it refuses, named in
its own terms) becomes one line ``rotorjax <command>: error: ...`` with exit status 2, its
remedies said as flags (:func:`~rotorjax._cli._common.in_flags`: ``force=True`` reads
``--force``); so does a ``rotorjax.ClusterError`` (a Dask worker that cannot run rotorjax,
a lost scheduler); another process writing the same output is exit status 3.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from .._io import WriterBusy
from .._setup import freeze_imports, setup_jax
from .._studies import ClusterError
from . import atlas, convert, examples, identify, orbits, simulate, sweeps
from ._common import CLIError, in_flags


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, ``rotorjax <command>: error: ...`` (exit status 2); the
    usage itself is one ``--help`` away."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (each module registers its own), each with
    ``--allow-large``."""
    parser = _Parser(
        prog="rotorjax",
        description="Batched nonlinear dynamics of a Jeffcott rotor on a taut elastic wire.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in (simulate, convert, atlas, sweeps, orbits, identify, examples):
        module.register(sub)
    for leaf in _leaves(parser):
        leaf.add_argument(
            "--allow-large",
            action="store_true",
            help="run even where the estimated memory or disk exceeds the limits "
            "(ROTORJAX_ALLOW_LARGE=1)",
        )
    return parser


def _leaves(parser: argparse.ArgumentParser):
    """The parsers of the commands that run something (those without subcommands)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield parser
        return
    for action in subs:
        for child in dict.fromkeys(action.choices.values()):
            yield from _leaves(child)


_NUMBERS = re.compile(r"^-(\d|\.\d)[\d.eE+\-,]*$")


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--rtol -1e-8`` and ``--y0 -1,0,0,0`` as users type them: argparse takes a token
    starting with ``-`` that is not a plain negative integer or decimal for an option, so a
    negative number in scientific notation, or a list starting with a minus, is joined to
    the option before it (``--rtol=-1e-8``)."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        if _NUMBERS.match(tok) and prev.startswith("--") and "=" not in prev:
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``).

    **Arguments:**

    - `argv`: the arguments after ``rotorjax``, e.g. ``["simulate", "--r", "3.5"]``.

    **Returns:**

    The exit status: 0 (done), 1 (a fit or a shooting that did not converge), 2 (a usage
    error, or a value the library refuses: one line on stderr), 3 (another process writes the
    same output), 130 (interrupted).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(_join_negative_values(sys.argv[1:] if argv is None else argv))
    except SystemExit as stop:  # --help, or a usage error already printed
        return int(stop.code or 0)
    if getattr(args, "allow_large", False):
        os.environ["ROTORJAX_ALLOW_LARGE"] = "1"
    setup_jax()
    freeze_imports()
    try:
        return int(args.func(args) or 0)
    except (CLIError, ValueError, FileNotFoundError, FileExistsError, ClusterError) as err:
        print(f"rotorjax {args.command}: error: {in_flags(str(err))}", file=sys.stderr)
        return 2
    except WriterBusy as err:  # another process writes the same output
        print(f"rotorjax {args.command}: error: {in_flags(str(err))}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt as stop:  # a command may say what is kept and how to go on
        print(f"rotorjax {args.command}: interrupted" + (f": {stop}" if str(stop) else ""),
              file=sys.stderr)  # fmt: skip
        return 130


def entry() -> None:
    """The ``rotorjax`` console command (and ``python -m rotorjax``): :func:`main`, then the
    process ends at once with its exit status.

    Every file a command writes is closed, and its output flushed, before :func:`main`
    returns; what the interpreter would do after that (freeing XLA's programs, buffers and
    thread pools) only delays the prompt, by about half a second measured on the README's
    machine. So the process exits without it (``os._exit``), once the standard streams and
    the logging handlers are flushed.
    """
    import logging

    code = main()
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing left to show
            pass
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()

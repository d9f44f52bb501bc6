"""What the commands share: parsing of numbers and vectors, the rotor and integration flags,
the translation of the library's terms into flags, and JSON output.

The command line parses and prints; the library checks. A flag's value goes to the library
as typed (``--r 0`` reaches :class:`~rotorjax.Params`, which refuses it), and the library's
``ValueError`` becomes the one-line error of :func:`rotorjax._cli.main`, after
:func:`in_flags` has put the library's remedies (``force=True``) in the command line's words
(``--force``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math

import numpy as np

from .._engine import SOLVERS, Integrator
from .._io import Progress, check_figure, same_path
from .._model import DEFAULT_MU, MODELS, Params
from .._specs import example_file


class CLIError(Exception):
    """A bad combination of command-line arguments: reported as one line, exit status 2."""


#: The library's words for a remedy in its error messages, and the command line's.
FLAG_TERMS = {
    "resume=True": "--resume",
    "force=True": "--force",
    "shoot=True": "--shoot",
    'cluster="spec"': "--cluster spec",
    "set ROTORJAX_ALLOW_LARGE=1": "use --allow-large or set ROTORJAX_ALLOW_LARGE=1",
}


def in_flags(message: str) -> str:
    """A library message with its remedies said as flags (:data:`FLAG_TERMS`)."""
    for term, flag in FLAG_TERMS.items():
        message = message.replace(term, flag)
    return message


def number(name: str):
    """An argparse type: a float (whether its value is allowed is the library's to say)."""

    def parse(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None

    return parse


def vector(name: str, size: int):
    """An argparse type: ``size`` comma-separated finite numbers (a state such as ``--y0``)."""

    def parse(text: str) -> list[float]:
        parts = [p.strip() for p in text.split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be {size} comma-separated numbers, got {text!r}"
            ) from None
        if len(values) != size or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(
                f"{name} must be {size} comma-separated finite numbers, got {text!r}"
            )
        return values

    return parse


def add_spec(parser: argparse.ArgumentParser, help: str) -> None:
    """The spec a command runs: a TOML file ``SPEC``, or ``--example NAME`` (a spec shipped
    with rotorjax, ``rotorjax example`` lists them); exactly one of them (:func:`spec_path`)."""
    parser.add_argument("spec", nargs="?", default=None, help=f"{help} (or --example NAME)")
    parser.add_argument(
        "--example",
        default=None,
        metavar="NAME",
        help="run a spec shipped with rotorjax instead of a file (rotorjax example lists them)",
    )


def add_outputs(
    parser: argparse.ArgumentParser,
    out: str,
    *,
    resume: str = "finish an unfinished file",
    progress: str = "no progress output",
) -> None:
    """The output flags of a command that writes a resumable file: ``--out`` (the file,
    described by ``out``), ``--resume`` or ``--force`` (one of them), ``--quiet`` and
    ``--json``."""
    parser.add_argument("--out", required=True, help=out)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help=resume)
    mode.add_argument("--force", action="store_true", help="overwrite an existing file")
    parser.add_argument("--quiet", action="store_true", help=progress)
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")


def distinct_outputs(*flags: tuple[str, str | None]) -> None:
    """Refuse two of a command's files that are one file: ``(flag, path)`` pairs, e.g.
    ``("--out", args.out), ("--plot", args.plot)`` (a figure written over the result, or
    over the file it is drawn from), compared resolved (:func:`rotorjax._io.same_path`:
    symbolic links, relative parts, hard links)."""
    given = [(flag, path) for flag, path in flags if path]
    for i, (flag, path) in enumerate(given):
        for other, other_path in given[:i]:
            if same_path(path, other_path):
                raise CLIError(
                    f"{other} {other_path} and {flag} {path} are the same file; give each "
                    "its own file"
                )


def check_figures(args, *flags: str, inputs=()) -> None:
    """Check the figure files of ``flags`` (``"--plot"``) before any work
    (:func:`rotorjax._io.check_figure`): an existing image is replaced only with
    ``--force``, any other file never."""
    for flag in flags:
        path = getattr(args, flag.lstrip("-").replace("-", "_"), None)
        if path:
            check_figure(path, inputs=inputs, replace=bool(getattr(args, "force", False)))


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress output (:func:`progress`), for a command without
    :func:`add_outputs`."""
    parser.add_argument(
        "--quiet", action="store_true", help="no progress output (on stderr otherwise)"
    )


def progress(args, desc: str, total: int | None, unit: str, **options) -> Progress:
    """The progress of a command's long job on stderr (:class:`rotorjax._io.Progress`: a
    bar on a terminal, plain lines in a pipe), silent with ``--quiet``; ``desc`` names
    the job (``"simulate"``), ``total`` and ``unit`` its work, ``options`` those of
    :class:`~rotorjax._io.Progress`."""
    return Progress(desc, total, unit, quiet=bool(getattr(args, "quiet", False)), **options)


@contextlib.contextmanager
def resumable(out: str):
    """Run a command's crash-safe job: an interrupt (Ctrl-C) says, in the command's one
    line, that what was committed is kept and that ``--resume`` finishes ``out``."""
    try:
        yield
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"the work committed is kept; the same command with --resume finishes {out}"
        ) from None


@contextlib.contextmanager
def spec_path(args, kind: str):
    """The path of the spec of :func:`add_spec`'s arguments: ``SPEC`` as given, or the
    shipped example's file (a ``kind`` spec) for the duration of the block."""
    if (args.spec is None) == (args.example is None):
        both = "not both" if args.spec is not None else "one of them"
        raise CLIError(f"give a spec file SPEC or --example NAME ({both})")
    if args.example is None:
        yield args.spec
        return
    with example_file(args.example, kind) as path:
        yield path


def add_model(parser, help: str) -> None:
    """``--model``, one of the library's models (:data:`rotorjax._model.MODELS`)."""
    parser.add_argument(
        "--model", default="coupled", choices=list(MODELS), metavar="MODEL", help=help
    )


def add_params(parser: argparse.ArgumentParser) -> None:
    """The dimensionless rotor parameters, damping as he/hi or as zeta-e/zeta-i."""
    g = parser.add_argument_group("rotor parameters (dimensionless, eq. 17)")
    add_model(g, "coupled (eq. 18, default), exact (eq. 11), uncoupled (19-20), high_speed (21-22)")
    g.add_argument("--r", type=number("--r"), default=3.5, help="speed ratio omega/omega0")
    external = g.add_mutually_exclusive_group()
    internal = g.add_mutually_exclusive_group()
    external.add_argument("--he", type=number("--he"), default=None, help="external damping")
    internal.add_argument("--hi", type=number("--hi"), default=None, help="internal damping")
    external.add_argument(
        "--zeta-e",
        type=number("--zeta-e"),
        default=None,
        help="external damping as a fraction of critical (he = 2 zeta_e / r)",
    )
    internal.add_argument(
        "--zeta-i",
        type=number("--zeta-i"),
        default=None,
        help="internal damping as a fraction of critical (hi = 2 zeta_i / r)",
    )
    g.add_argument("--B0", type=number("--B0"), default=0.0, help="weight term")
    g.add_argument("--B1", type=number("--B1"), default=0.0, help="unbalance term")
    g.add_argument(
        "--mu", type=number("--mu"), default=None, help="EA/(2 T0), used by the exact model"
    )


def params_from_args(args):
    """The :class:`~rotorjax.Params` of the rotor flags: damping given as ``--zeta-e`` /
    ``--zeta-i`` converted by :meth:`Params.from_zeta` (eq. 17), as ``--he`` / ``--hi``
    taken as it is. The library checks every value."""
    params = Params.from_zeta(
        args.r,
        zeta_e=args.zeta_e or 0.0,
        zeta_i=args.zeta_i or 0.0,
        B0=args.B0,
        B1=args.B1,
        mu=DEFAULT_MU if args.mu is None else args.mu,
    )
    given = {name: v for name, v in (("he", args.he), ("hi", args.hi)) if v is not None}
    return dataclasses.replace(params, **given) if given else params


def add_integration(
    parser: argparse.ArgumentParser, transient: int = 2000, cycles: int = 2000
) -> None:
    """The cycle counts and the :class:`~rotorjax.Integrator` settings."""
    g = parser.add_argument_group("integration")
    g.add_argument(
        "--transient",
        type=int,
        default=transient,
        help=f"transient cycles, not stored (default {transient})",
    )
    g.add_argument("--cycles", type=int, default=cycles, help=f"recorded cycles (default {cycles})")
    g.add_argument("--solver", default="tsit5", choices=list(SOLVERS))
    g.add_argument("--rtol", type=number("--rtol"), default=1e-8)
    g.add_argument("--atol", type=number("--atol"), default=1e-10)


def integrator_from_args(args):
    """The :class:`~rotorjax.Integrator` of ``--solver``, ``--rtol``, ``--atol``."""
    return Integrator(solver=args.solver, rtol=args.rtol, atol=args.atol)


def to_jsonable(obj):
    """Numpy/JAX values to plain JSON types (NaN becomes null)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "shape") or isinstance(obj, np.generic):
        return to_jsonable(np.asarray(obj).tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dump_json(obj) -> str:
    """One JSON line of ``obj`` (:func:`to_jsonable`; no NaN)."""
    return json.dumps(to_jsonable(obj), allow_nan=False)

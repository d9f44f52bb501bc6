"""Argument parsing helpers shared by the commands."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np


class CLIError(Exception):
    """A bad command-line argument: reported as one line, exit status 2."""


def finite_float(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return value

    return parse


def vector(name: str, size: int):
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


def nonneg_int(name: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"{name} must be >= 0, got {text!r}")
        from .._io import MAX_CYCLES

        if value > MAX_CYCLES:
            raise argparse.ArgumentTypeError(f"{name} must be at most {MAX_CYCLES}, got {text}")
        return value

    return parse


def add_params(parser: argparse.ArgumentParser) -> None:
    """The dimensionless rotor parameters, damping as he/hi or as zeta-e/zeta-i."""
    g = parser.add_argument_group("rotor parameters (dimensionless, eq. 17)")
    g.add_argument(
        "--model",
        default="coupled",
        help="coupled (eq. 18, default), exact (eq. 11), uncoupled (19-20), high_speed (21-22)",
    )
    g.add_argument("--r", type=finite_float("--r"), default=3.5, help="speed ratio omega/omega0")
    g.add_argument("--he", type=finite_float("--he"), default=None, help="external damping")
    g.add_argument("--hi", type=finite_float("--hi"), default=None, help="internal damping")
    g.add_argument(
        "--zeta-e",
        type=finite_float("--zeta-e"),
        default=None,
        help="external damping as a fraction of critical (he = 2 zeta_e / r)",
    )
    g.add_argument(
        "--zeta-i",
        type=finite_float("--zeta-i"),
        default=None,
        help="internal damping as a fraction of critical (hi = 2 zeta_i / r)",
    )
    g.add_argument("--B0", type=finite_float("--B0"), default=0.0, help="weight term")
    g.add_argument("--B1", type=finite_float("--B1"), default=0.0, help="unbalance term")
    g.add_argument(
        "--mu", type=finite_float("--mu"), default=None, help="EA/(2 T0), used by the exact model"
    )


def params_from_args(args):
    from .._model import DEFAULT_MU, MODELS, Params

    if args.model not in MODELS:
        raise CLIError(f"--model: unknown model {args.model!r}, choose one of {', '.join(MODELS)}")
    if args.he is not None and args.zeta_e is not None:
        raise CLIError("give either --he or --zeta-e, not both")
    if args.hi is not None and args.zeta_i is not None:
        raise CLIError("give either --hi or --zeta-i, not both")
    for flag, value in (
        ("--he", args.he),
        ("--hi", args.hi),
        ("--zeta-e", args.zeta_e),
        ("--zeta-i", args.zeta_i),
    ):
        if value is not None and value < 0:
            raise CLIError(f"{flag} must be >= 0, got {value}")
    if args.r <= 0:
        raise CLIError(f"--r must be > 0, got {args.r}")
    if args.mu is not None and args.mu <= 0:
        raise CLIError(f"--mu must be > 0, got {args.mu}")
    he = args.he if args.he is not None else 2 * (args.zeta_e or 0.0) / args.r
    hi = args.hi if args.hi is not None else 2 * (args.zeta_i or 0.0) / args.r
    mu = DEFAULT_MU if args.mu is None else args.mu
    return Params(r=args.r, he=he, hi=hi, B0=args.B0, B1=args.B1, mu=mu)


def add_integration(
    parser: argparse.ArgumentParser, transient: int = 2000, cycles: int = 2000
) -> None:
    g = parser.add_argument_group("integration")
    g.add_argument(
        "--transient",
        type=nonneg_int("--transient"),
        default=transient,
        help=f"transient cycles, not stored (default {transient})",
    )
    g.add_argument(
        "--cycles",
        type=nonneg_int("--cycles"),
        default=cycles,
        help=f"recorded cycles (default {cycles})",
    )
    g.add_argument("--solver", default="tsit5", choices=["tsit5", "dopri5", "dopri8"])
    g.add_argument("--rtol", type=finite_float("--rtol"), default=1e-8)
    g.add_argument("--atol", type=finite_float("--atol"), default=1e-10)


def integrator_from_args(args):
    from .._engine import Integrator

    if args.cycles < 1:
        raise CLIError(f"--cycles must be >= 1, got {args.cycles}")
    for flag, v in (("--rtol", args.rtol), ("--atol", args.atol)):
        if v <= 0:
            raise CLIError(f"{flag} must be > 0, got {v}")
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
    return json.dumps(to_jsonable(obj), allow_nan=False)

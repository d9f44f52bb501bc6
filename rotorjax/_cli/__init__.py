"""The ``rotorjax`` command line: one module per command, dispatched from :func:`main`."""

from __future__ import annotations

import argparse
import os
import sys

from ._common import CLIError


def _setup_jax() -> None:
    """Entry-point configuration: float64, all host cores as devices, a compilation cache."""
    import jax

    jax.config.update("jax_enable_x64", True)
    try:
        jax.config.update("jax_num_cpu_devices", os.cpu_count() or 1)
    except Exception:  # noqa: BLE001 - older jax, or the backend already started
        pass
    cache = os.environ.get("ROTORJAX_CACHE", os.path.expanduser("~/.cache/rotorjax/jax"))
    if cache and cache != "0":
        try:
            jax.config.update("jax_compilation_cache_dir", cache)
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
        except Exception:  # noqa: BLE001
            pass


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
    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_jax()
    try:
        return int(args.func(args) or 0)
    except (CLIError, ValueError, FileNotFoundError, FileExistsError) as err:
        print(f"rotorjax {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rotorjax {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``rotorjax atlas run|info|plot``: parameter grids as batch jobs (section 5, Fig. 4)."""

from __future__ import annotations

import argparse
import sys

from .._io import format_profile, process_start_time
from .._studies import atlas_info, open_atlas, run_atlas
from ..plot import plot_lyapunov_map, plot_motion_map
from ._common import (
    CLIError,
    add_outputs,
    add_spec,
    check_figures,
    distinct_outputs,
    dump_json,
    resumable,
    spec_path,
)


def _selection(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--select wants NAME=VALUE, got {text!r}")
    name, value = text.split("=", 1)
    return name.strip(), value.strip()


def register(sub) -> None:
    p = sub.add_parser(
        "atlas",
        help="run, inspect and plot atlases (parameter grids, Fig. 4)",
        description="Atlases: every point of a parameter grid integrated, analysed, "
        "classified and stored in one resumable HDF5 file.",
    )
    asub = p.add_subparsers(dest="atlas_command", metavar="ACTION")
    asub.required = True

    run = asub.add_parser("run", help="compute an atlas from a TOML spec")
    add_spec(run, "the TOML atlas specification")
    add_outputs(run, "the atlas HDF5 file", progress="no progress output")
    run.add_argument(
        "--scheduler",
        default=None,
        help="run on Dask: 'local' (a LocalCluster) or a scheduler address tcp://HOST:PORT",
    )
    run.add_argument(
        "--cluster",
        default=None,
        metavar="FILE",
        help="build a Dask cluster (SLURM, PBS, SGE, LSF via dask-jobqueue, or local) from "
        "the [cluster] table of this TOML file, or 'spec': the spec's own [cluster] table "
        "(used only when asked)",
    )
    run.add_argument("--chunk-size", type=int, default=None, help="rotors per chunk")
    run.add_argument(
        "--profile",
        action="store_true",
        help="print where the wall time went (start-up, trace, compile, loop, analysis, "
        "write); it is stored in the file either way (rotorjax atlas info shows it)",
    )
    run.set_defaults(func=cmd_run)

    info = asub.add_parser("info", help="spec summary, progress and motion counts")
    info.add_argument("atlas", help="an atlas HDF5 file")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(func=cmd_info)

    plot = asub.add_parser("plot", help="the Fig. 4 symbol map (and the Lyapunov colour map)")
    plot.add_argument("atlas", help="an atlas HDF5 file")
    plot.add_argument("--x", default="B1", help="axis along x (default B1)")
    plot.add_argument("--y", default="B0", help="axis along y (default B0)")
    plot.add_argument(
        "--select",
        type=_selection,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="fix another axis (nearest value; repeatable), e.g. --select he=0.05",
    )
    plot.add_argument("--out", required=True, help="the figure file (png, pdf, svg)")
    plot.add_argument(
        "--lyapunov",
        action="store_true",
        help="draw the colour map of the largest Lyapunov exponent instead of the symbols",
    )
    plot.add_argument("--lyapunov-out", default=None, help="also write the Lyapunov map here")
    plot.add_argument("--title", default=None, help="figure title (default: the spec's)")
    plot.add_argument(
        "--curves",
        default=None,
        metavar="C1.h5,C2.h5",
        help="draw these bifurcation curves (rotorjax orbits curve) over the map(s)",
    )
    plot.add_argument("--dpi", type=int, default=150)
    plot.add_argument("--force", action="store_true", help="overwrite existing figure files")
    plot.set_defaults(func=cmd_plot)


def cmd_run(args) -> int:
    # the command line takes the two forms it documents (Dask itself also takes host:port)
    if args.scheduler is not None and not (args.scheduler == "local" or "://" in args.scheduler):
        raise CLIError(f"--scheduler must be 'local' or tcp://HOST:PORT, got {args.scheduler!r}")
    with spec_path(args, "atlas") as spec, resumable(args.out):
        report = run_atlas(
            spec,
            args.out,
            resume=args.resume,
            force=args.force,
            chunk_size=args.chunk_size,
            scheduler=args.scheduler,
            quiet=args.quiet,
            cluster=args.cluster,
            started=process_start_time(),
        )
    summary = {
        "path": report.path,
        "rotors": report.num_lanes,
        "computed": report.computed,
        "chunks": report.num_chunks,
        "chunk_size": report.chunk_size,
        "seconds": round(report.seconds, 3),
        "complete": report.complete,
    }
    if args.profile:
        summary["profile"] = report.profile
    if args.json:
        print(dump_json(summary))
        return 0
    if not args.quiet:
        print(
            f"{report.path}: {report.computed} rotors computed in {report.seconds:.1f} s "
            f"({report.num_lanes} in all, {report.num_chunks} chunks of {report.chunk_size})"
        )
    if args.profile and report.profile is not None:
        print("profile (wall time of this process):\n" + format_profile(report.profile))
    return 0


def format_info(info: dict) -> str:
    """The ``atlas info`` text."""
    lines = [
        f"{info['path']}: {info['title'] or '(untitled)'}",
        f"  model: {info['model']}",
        "  grid: " + " x ".join(f"{d}={n}" for d, n in info["dims"].items()),
        f"  progress: {info['chunks_done']}/{info['num_chunks']} chunks, "
        f"{info['rotors_done']}/{info['num_rotors']} rotors, "
        + ("complete" if info["complete"] else "UNFINISHED (rotorjax atlas run ... --resume)"),
        f"  written by rotorjax {info['rotorjax_version']} on {info['device']}, {info['created']}",
    ]
    if info.get("new_run_chunks") is not None:
        lines.append(
            f"  a new run of this file is unfinished ({info['new_run_chunks']} chunks committed "
            f"in {info['path']}.parts): --resume to finish it; this file stays until then"
        )
    lines += [
        "  motion counts:",
    ]
    for label, count in info["motion_counts"].items():
        lines.append(f"    {label:<40s} {count}")
    if info.get("profile"):
        lines.append("  profile of the run that finished it:")
        lines += ["  " + line for line in format_profile(info["profile"]).splitlines()]
    if info.get("inconsistent") is not None:
        lines.append(
            f"  inconsistent verdicts: {info['inconsistent']} (their tests disagree, or the "
            "exponents miss the sum rule; circled on the maps)"
        )
        for name, count in info.get("flag_counts", {}).items():
            lines.append(f"    flag {name:<35s} {count}")
    return "\n".join(lines)


def cmd_info(args) -> int:
    info = atlas_info(args.atlas)
    print(dump_json(info) if args.json else format_info(info))
    return 0


def _parse_select(pairs) -> dict:
    out = {}
    for name, value in pairs:
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value
    return out


def cmd_plot(args) -> int:
    distinct_outputs(
        ("ATLAS", args.atlas), ("--out", args.out), ("--lyapunov-out", args.lyapunov_out)
    )
    check_figures(args, "--out", "--lyapunov-out", inputs=[args.atlas])
    ds = open_atlas(args.atlas)
    select = _parse_select(args.select)
    title = args.title if args.title is not None else ds.attrs.get("title", "")
    curves = [c for c in args.curves.split(",") if c] if args.curves else None
    draw = plot_lyapunov_map if args.lyapunov else plot_motion_map
    fig = draw(ds, args.x, args.y, select=select, title=title, curves=curves)
    fig.savefig(args.out, dpi=args.dpi)
    written = [args.out]
    if args.lyapunov_out:
        plot_lyapunov_map(ds, args.x, args.y, select=select, title=title, curves=curves).savefig(
            args.lyapunov_out, dpi=args.dpi
        )
        written.append(args.lyapunov_out)
    print("wrote " + ", ".join(written), file=sys.stderr)
    return 0

"""``rotorjax bifurcation`` and ``rotorjax basins``: sweeps (Fig. 6) and basin maps from specs."""

from __future__ import annotations

import json
import os

from .._io import WriterLock, check_output, load_toml
from .._studies import (
    BASINS_FORMAT,
    basins,
    directions_of,
    load_sweep_spec,
    open_sweep,
    parse_basins_spec,
    read_basins,
    run_sweep,
    write_basins,
)
from ..plot import plot_basins, plot_bifurcation, plot_frequency_response
from ._common import (
    add_outputs,
    add_spec,
    check_figures,
    distinct_outputs,
    dump_json,
    progress,
    resumable,
    spec_path,
)


def register(sub) -> None:
    p = sub.add_parser(
        "bifurcation",
        help="bifurcation sweep / frequency response from a TOML spec (Fig. 6)",
        description="Sweep one parameter (or a path, e.g. eq. (27)) for named initial-"
        "condition sets; write a resumable HDF5 file and optionally the Fig. 6 diagrams.",
    )
    add_spec(p, "the TOML sweep specification")
    add_outputs(p, "the sweep HDF5 file")
    p.add_argument("--plot", default=None, help="write the bifurcation diagrams to this PNG")
    p.add_argument("--response", default=None, help="write the frequency response (amplitude) PNG")
    p.set_defaults(func=cmd_bifurcation)

    b = sub.add_parser(
        "basins",
        help="basin-of-attraction map from a TOML spec",
        description="A grid of initial states in two state components, each labelled by the "
        "attractor it reaches; write HDF5 and optionally the map.",
    )
    add_spec(b, "the TOML basins specification")
    add_outputs(b, "the basins HDF5 file", resume="keep a complete existing file")
    b.add_argument("--plot", default=None, help="write the basin map to this PNG")
    b.set_defaults(func=cmd_basins)


def cmd_bifurcation(args) -> int:
    with spec_path(args, "sweep") as path:
        outputs = (("--out", args.out), ("--plot", args.plot), ("--response", args.response))
        distinct_outputs(("SPEC", path), *outputs)
        check_figures(args, "--plot", "--response", inputs=[path])
        spec = load_sweep_spec(path)
    total = len(directions_of(spec.mode)) * len(spec.values) * len(spec.initial_conditions)
    with progress(args, "bifurcation", total, "rotor") as bar, resumable(args.out):
        run_sweep(spec, args.out, resume=args.resume, force=args.force, progress=bar)
    ds = open_sweep(args.out)
    if args.plot:
        plot_bifurcation(ds, path=args.plot)
    if args.response:
        plot_frequency_response(ds, path=args.response)
    summary = {
        "out": args.out,
        "parameter": ds.attrs["parameter"],
        "mode": ds.attrs["mode"],
        "values": int(ds.sizes[ds.attrs["parameter"]]),
        "ic": [str(i) for i in ds["ic"].values],
        "complete": bool(ds.attrs["complete"]),
        "motions": _counts(ds["motion_label"].values.ravel()),
    }
    if args.json:
        print(dump_json(summary))
    else:
        print(f"wrote {args.out}: {summary['values']} values x {len(summary['ic'])} IC sets")
    return 0


def _counts(labels) -> dict:
    out: dict[str, int] = {}
    for lab in labels:
        out[str(lab)] = out.get(str(lab), 0) + 1
    return out


def cmd_basins(args) -> int:
    with spec_path(args, "basins") as path:
        distinct_outputs(("SPEC", path), ("--out", args.out), ("--plot", args.plot))
        replace = None if args.resume else args.force
        check_output(args.out, inputs=[path], fmt=BASINS_FORMAT, what="basin map", replace=replace)
        check_figures(args, "--plot", inputs=[path])
        kw, data = load_toml(path, lambda d: (parse_basins_spec(d), d))
    title = kw.pop("title")
    if os.path.exists(args.out) and args.resume:
        b = read_basins(args.out, spec=json.loads(json.dumps(data, default=str)))
    else:
        n = len(kw["x"]) * len(kw["y"])
        with WriterLock(args.out):  # one basin map per output at a time
            with progress(args, "basins", n, "rotor") as bar:
                b = basins(progress=bar, **kw)
            write_basins(args.out, b, title=title, spec_json=json.dumps(data, default=str))
    if args.plot:
        plot_basins(b, path=args.plot)
    summary = {
        "out": args.out,
        "attractors": [
            {"kind": a.kind, "period": a.period, "fraction": float(f)}
            for a, f in zip(b.attractors, b.fractions, strict=True)
        ],
        "failed_fraction": b.failed_fraction,
    }
    if args.json:
        print(dump_json(summary))
    else:
        for a in summary["attractors"]:
            print(f"{a['kind']}: {100 * a['fraction']:.1f}% of the grid")
    return 0

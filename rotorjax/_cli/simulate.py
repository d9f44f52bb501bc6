"""``rotorjax simulate``: one rotor, its section, and (optionally) its analyses and figures."""

from __future__ import annotations

import sys

import numpy as np

from ._common import (
    CLIError,
    add_integration,
    add_params,
    dump_json,
    integrator_from_args,
    params_from_args,
    vector,
)

SECTION_JSON_LIMIT = 200


def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="integrate one rotor and report its Poincare section",
        description="Integrate one rotor (eq. 18 by default) from y0 and report "
        "its stroboscopic section after the transient.",
    )
    add_params(p)
    p.add_argument(
        "--y0",
        type=vector("--y0", 4),
        default=[0.0, 0.0, 0.0, 0.0],
        help="initial state u,u',v,v' (default: rest)",
    )
    add_integration(p)
    p.add_argument(
        "--samples-per-cycle",
        type=int,
        default=None,
        help="also record N states per cycle (default: 64 when plotting)",
    )
    p.add_argument("--out", default=None, help="write the run to this HDF5 file")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    import rotorjax as rj

    params = params_from_args(args)
    integrator = integrator_from_args(args)
    spc = args.samples_per_cycle
    if spc is not None and spc < 0:
        raise CLIError(f"--samples-per-cycle must be >= 0, got {spc}")
    spc = spc or 0
    traj = rj.simulate(
        args.model,
        params,
        np.asarray(args.y0),
        transient_cycles=args.transient,
        record_cycles=args.cycles,
        samples_per_cycle=spc,
        integrator=integrator,
    )
    result = {
        "model": args.model,
        "params": {k: float(v) for k, v in params.as_dict().items()},
        "y0": list(args.y0),
        "transient_cycles": args.transient,
        "record_cycles": args.cycles,
        "final_state": np.asarray(traj.final_state),
        "status": rj.STATUS_LABELS[int(traj.status)],
        "num_steps": int(traj.num_steps),
        "num_rejected": int(traj.num_rejected),
    }
    section = np.asarray(traj.section)
    result["section"] = section[-SECTION_JSON_LIMIT:]
    if args.out:
        from .._storage import write_run

        write_run(args.out, traj, params, model=args.model, extra={"status": result["status"]})
    if args.json:
        print(dump_json(result))
    else:
        _summary(result, section, sys.stdout)
    return 0


def _summary(result, section, out) -> None:
    p = result["params"]
    print(
        f"model {result['model']}: r={p['r']:g} he={p['he']:g} hi={p['hi']:g} "
        f"B0={p['B0']:g} B1={p['B1']:g}"
        + (f" mu={p['mu']:g}" if result["model"] == "exact" else ""),
        file=out,
    )
    print(
        f"status {result['status']}, {result['num_steps']} steps "
        f"({result['num_rejected']} rejected), {result['transient_cycles']} transient + "
        f"{result['record_cycles']} recorded cycles",
        file=out,
    )
    fs = ", ".join(f"{x:.6g}" for x in result["final_state"])
    print(f"final state (u, u', v, v') = ({fs})", file=out)
    if np.all(np.isfinite(section)):
        lo, hi = section.min(axis=0), section.max(axis=0)
        for i, name in enumerate(("u", "u'", "v", "v'")):
            print(f"section {name:>2}: [{lo[i]: .6g}, {hi[i]: .6g}]", file=out)

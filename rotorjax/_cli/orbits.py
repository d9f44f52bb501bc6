"""``rotorjax orbits``: periodic orbits by shooting, and their continuation."""

from __future__ import annotations

import sys

import numpy as np

from .._engine import simulate
from .._io import WriterLock, check_output
from .._orbits import (
    BRANCH_FORMAT,
    CURVE_FORMAT,
    SHOOT_STATUS_LABELS,
    shoot,
    write_branch,
    write_curve,
)
from .._specs import continue_spec, curve_spec, load_curve_spec
from .._specs import load_continuation_spec as load_spec
from ..plot import plot_branches, plot_curves
from ._common import (
    CLIError,
    add_params,
    add_quiet,
    add_spec,
    check_figures,
    distinct_outputs,
    dump_json,
    number,
    params_from_args,
    progress,
    spec_path,
    vector,
)


def register(sub) -> None:
    p = sub.add_parser(
        "orbits",
        help="periodic orbits: Newton shooting and continuation",
        description="Periodic orbits of the stroboscopic Poincare map: find one by Newton "
        "shooting, or continue a branch in one parameter (pseudo-arclength).",
    )
    osub = p.add_subparsers(dest="orbits_command", metavar="SUBCOMMAND")
    osub.required = True

    f = osub.add_parser(
        "find",
        help="find a period-N orbit by shooting from a guess",
        description="Newton shooting on P^N(y) = y from a guess on the section tau = 0. "
        "Exit status 0 when Newton converged (the orbit, its Floquet multipliers and "
        "stability), 1 when it did not (the residual of its last iterate, which is no orbit: "
        "no multipliers; with --json they are null).",
    )
    add_params(f)
    f.add_argument("--period", type=int, default=1, help="period N in forcing cycles")
    f.add_argument(
        "--guess",
        type=vector("--guess", 4),
        default=[0.0, 0.0, 0.0, 0.0],
        help="u,u',v,v' on the section (default: rest)",
    )
    f.add_argument("--settle", type=int, default=0, help="integrate N cycles from the guess first")
    f.add_argument("--tol", type=number("--tol"), default=1e-10)
    f.add_argument("--max-iter", type=int, default=30)
    f.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_quiet(f)
    f.set_defaults(func=run_find)

    c = osub.add_parser(
        "continue",
        help="continue a periodic orbit from a spec (TOML)",
        description="Pseudo-arclength continuation of a periodic orbit, with its Floquet "
        "multipliers and located bifurcations; writes the branch to HDF5.",
    )
    add_spec(c, "continuation spec (TOML)")
    c.add_argument("--out", required=True, help="HDF5 file for the branch")
    c.add_argument("--plot", default=None, help="also save a figure of the branch (PNG)")
    c.add_argument("--component", default="amplitude", help="plotted quantity")
    c.add_argument("--force", action="store_true", help="overwrite existing --out/--plot files")
    c.add_argument("--json", action="store_true", help="print one JSON summary on stdout")
    add_quiet(c)
    c.set_defaults(func=run_continue)

    k = osub.add_parser(
        "curve",
        help="continue a fold / period-doubling / Neimark-Sacker point in two parameters",
        description="Two-parameter continuation of a bifurcation of a periodic orbit "
        "(minimally augmented shooting system), with its codimension-two points; writes the "
        "curve to HDF5.",
    )
    add_spec(k, "curve spec (TOML)")
    k.add_argument("--out", required=True, help="HDF5 file for the curve")
    k.add_argument("--plot", default=None, help="also save a figure of the curve (PNG)")
    k.add_argument("--force", action="store_true", help="overwrite existing --out/--plot files")
    k.add_argument("--json", action="store_true", help="print one JSON summary on stdout")
    add_quiet(k)
    k.set_defaults(func=run_curve)


def run_find(args) -> int:
    params = params_from_args(args)
    # the command's own bounds: shoot takes max_iter = 0 (the residual of the guess alone),
    # and --settle is this command's step before shooting
    if not 1 <= args.max_iter <= 10_000:  # 0 iterations would "find" nothing
        raise CLIError(f"--max-iter must be an integer in 1..10000, got {args.max_iter}")
    if args.settle < 0:
        raise CLIError(f"--settle must be >= 0, got {args.settle}")
    guess = np.asarray(args.guess, float)
    if args.settle:
        with progress(args, "orbits find: settle", args.settle, "cycle") as bar:
            report = None if args.quiet else bar  # quiet: the run in one call
            traj = simulate(
                args.model, params, guess, record_cycles=args.settle, cycle_progress=report
            )
        guess = np.asarray(traj.final_state)
    res = shoot(args.model, params, guess, args.period, tol=args.tol, max_iter=args.max_iter)
    result = find_summary(res, args.period)
    if args.json:
        print(dump_json(result))
    else:
        for line in find_lines(result, args.period):
            print(line)
    return 0 if result["converged"] else 1


def find_summary(res, period: int) -> dict:
    """The ``orbits find --json`` object: the orbit's multipliers, stability, bifurcation hint
    and minimal period only when Newton converged (else ``null``: the last iterate is no
    orbit, and its Jacobian's eigenvalues are no orbit's multipliers)."""
    converged = bool(res.converged)
    mult = np.asarray(res.multipliers)
    return {
        "state": np.asarray(res.state),
        "period": period,
        "converged": converged,
        "status": SHOOT_STATUS_LABELS[int(res.status)],
        "iterations": int(res.iterations),
        "residual": float(res.residual),
        "multipliers": [[float(m.real), float(m.imag)] for m in mult] if converged else None,
        "stable": bool(res.stable) if converged else None,
        "bifurcation_hint": str(res.bifurcation_hint) if converged else None,
        "minimal_period": int(res.minimal_period) if converged else None,
    }


def find_lines(result: dict, period: int) -> list[str]:
    """The lines ``orbits find`` prints for a :func:`find_summary`."""
    s = ", ".join(f"{x:.10g}" for x in result["state"])
    if not result["converged"]:
        return [
            f"period {period}: no orbit found: Newton did not converge ({result['status']}) "
            f"after {result['iterations']} iterations, residual {result['residual']:.3g}",
            f"last iterate (u, u', v, v') = ({s}) is not an orbit: no multipliers or "
            "stability; try another --guess, --settle N or a larger --max-iter",
        ]
    mult = ", ".join(f"{complex(re, im):.6g}" for re, im in result["multipliers"])
    return [
        f"period {period}: {result['status']} after {result['iterations']} iterations, "
        f"residual {result['residual']:.3g}",
        f"state (u, u', v, v') = ({s}), minimal period {result['minimal_period']}",
        f"multipliers: {mult}",
        f"stable: {result['stable']}, bifurcation hint: {result['bifurcation_hint']}",
    ]


def _check_outputs(args, spec: str, fmt: str, what: str) -> None:
    """``--out`` (a ``what`` file of format ``fmt``) and ``--plot``, before any work: not
    the spec, not each other, an existing one replaced only with ``--force`` and only by
    a file of its kind."""
    distinct_outputs(("SPEC", spec), ("--out", args.out), ("--plot", args.plot))
    check_output(args.out, inputs=[spec], fmt=fmt, what=what, replace=args.force)
    check_figures(args, "--plot", inputs=[spec])


def run_continue(args) -> int:
    with spec_path(args, "continuation") as path:
        _check_outputs(args, path, BRANCH_FORMAT, "branch")
        spec = load_spec(path)
    with WriterLock(args.out):  # one continuation per output at a time
        with progress(args, "orbits continue", None, "point", every=True) as bar:
            name = spec.path.parameter
            branch = continue_spec(spec, lambda i, lam: bar.update(1, f"{name} = {lam:.6g}"))
        write_branch(args.out, branch, extra={"spec": args.spec or f"example {args.example}"})
    if args.plot:
        fig = plot_branches(branch, component=args.component)
        fig.savefig(args.plot, dpi=120)
    summary = {
        "out": args.out,
        "points": int(len(branch.values)),
        "period": branch.period,
        "parameter": branch.parameter,
        "range": [float(np.min(branch.values)), float(np.max(branch.values))],
        "end": branch.end,
        "bifurcations": [
            {
                "kind": b.kind,
                "value": float(b.value),
                "period": b.period,
                "state": np.asarray(b.state),
                "multipliers": [[float(m.real), float(m.imag)] for m in np.asarray(b.multipliers)],
            }
            for b in branch.bifurcations
        ],
    }
    if args.json:
        print(dump_json(summary))
    else:
        print(
            f"{summary['points']} points, {branch.parameter} in "
            f"[{summary['range'][0]:.6g}, {summary['range'][1]:.6g}], end: {branch.end}",
            file=sys.stdout,
        )
        for b in summary["bifurcations"]:
            print(f"  {b['kind']} at {branch.parameter} = {b['value']:.8g} (period {b['period']})")
    return 0


def curve_summary(curve, out: str) -> dict:
    """The ``orbits curve --json`` object."""
    return {
        "out": out,
        "kind": curve.kind,
        "parameters": list(curve.parameters),
        "period": curve.period,
        "points": np.asarray(curve.points),
        "states": np.asarray(curve.states),
        "neutral": [bool(x) for x in np.asarray(curve.neutral)],
        "codim2": [{"type": c.type, "p1": float(c.p1), "p2": float(c.p2)} for c in curve.codim2],
        "ends": list(curve.ends),
        "status": curve.status,
    }


def run_curve(args) -> int:
    with spec_path(args, "curve") as path:
        _check_outputs(args, path, CURVE_FORMAT, "curve")
        spec = load_curve_spec(path)
    with WriterLock(args.out):  # one curve per output at a time
        with progress(args, "orbits curve", None, "point", every=True) as bar:
            p1, p2 = spec.parameters
            say = lambda i, p: bar.update(1, f"{p1} = {p[0]:.6g}, {p2} = {p[1]:.6g}")
            curve = curve_spec(spec, say)
        write_curve(args.out, curve, extra={"spec": args.spec or f"example {args.example}"})
    if args.plot:
        plot_curves(curve).savefig(args.plot, dpi=120)
    summary = curve_summary(curve, args.out)
    if args.json:
        print(dump_json(summary))
        return 0
    p1, p2 = curve.parameters
    print(f"{curve.kind} curve of period {curve.period}: {len(curve.points)} points in "
          f"({p1}, {p2}), ends: {curve.status}")  # fmt: skip
    for c in summary["codim2"]:
        print(f"  {c['type']} at {p1} = {c['p1']:.8g}, {p2} = {c['p2']:.8g}")
    return 0

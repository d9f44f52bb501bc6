"""``rotorjax simulate``: one rotor, its section, and (optionally) its analyses and figures."""

from __future__ import annotations

import sys

import numpy as np

from .._analysis import Flag, analyse
from .._engine import RUN_FORMAT, STATUS_LABELS, check_cycles, simulate, write_run
from .._io import check_output
from .._model import STATE_LABELS
from ..plot import eight_panel, lyapunov_plot, orbit_plot
from ._common import (
    CLIError,
    add_integration,
    add_params,
    add_quiet,
    check_figures,
    distinct_outputs,
    dump_json,
    in_flags,
    integrator_from_args,
    params_from_args,
    progress,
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
    a = p.add_argument_group("analyses")
    a.add_argument(
        "--lyapunov",
        action="store_true",
        help="all four Lyapunov exponents (tangents by jax.linearize, QR per cycle)",
    )
    a.add_argument(
        "--classify",
        action="store_true",
        help="the kind of motion (Fig. 4 symbols), its period and margin",
    )
    a.add_argument("--max-period", type=int, default=32, help="largest period searched")
    a.add_argument(
        "--shoot",
        action="store_true",
        help="confirm a periodic label by Newton shooting; report Floquet multipliers",
    )
    a.add_argument(
        "--plot", default=None, metavar="FILE.png", help="the eight-panel figure (Figs. 5, 9)"
    )
    a.add_argument(
        "--plot-orbit", default=None, metavar="FILE.png", help="uv orbits and section (Figs. 7, 10)"
    )
    a.add_argument(
        "--plot-lyapunov",
        default=None,
        metavar="FILE.png",
        help="running Lyapunov exponents (Fig. 8); implies --lyapunov",
    )
    p.add_argument("--out", default=None, help="write the run to this HDF5 file")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_quiet(p)
    p.set_defaults(func=run)


def run(args) -> int:
    figures = ("--plot", "--plot-orbit", "--plot-lyapunov")
    distinct_outputs(
        ("--out", args.out), *((f, getattr(args, f[2:].replace("-", "_"))) for f in figures)
    )
    if args.out:
        check_output(args.out, fmt=RUN_FORMAT, what="run", replace=args.force)
    check_figures(args, *figures)
    params = params_from_args(args)
    integrator = integrator_from_args(args)
    plotting = bool(args.plot or args.plot_orbit)
    spc = args.samples_per_cycle
    if spc is None:
        spc = 64 if plotting else 0
    check_cycles(args.transient, args.cycles, spc)  # before the analyses adjust the samples
    if plotting and spc < 2:
        raise CLIError("--plot and --plot-orbit need --samples-per-cycle >= 2")
    want_lyap = args.lyapunov or bool(args.plot_lyapunov)
    y0 = np.asarray(args.y0)
    common = dict(transient_cycles=args.transient, record_cycles=args.cycles, integrator=integrator)
    with progress(args, "simulate", args.transient + args.cycles, "cycle") as bar:
        common["cycle_progress"] = None if args.quiet else bar  # quiet: run in one call
        analysis, traj = _integrate(args, params, y0, common, want_lyap, plotting, spc)
    result = {
        "model": args.model,
        "params": {k: float(v) for k, v in params.as_dict().items()},
        "y0": list(args.y0),
        "transient_cycles": args.transient,
        "record_cycles": args.cycles,
        "final_state": np.asarray(traj.final_state),
        "status": STATUS_LABELS[int(traj.status)],
        "num_steps": int(traj.num_steps),
        "num_rejected": int(traj.num_rejected),
    }
    section = np.asarray(traj.section)
    result["section"] = section[-SECTION_JSON_LIMIT:]
    if analysis is not None:
        result.update(_analysis_json(analysis, want_lyap))
    if args.plot:
        eight_panel(traj).savefig(args.plot, dpi=110)
    if args.plot_orbit:
        orbit_plot(traj).savefig(args.plot_orbit, dpi=110)
    if args.plot_lyapunov:
        lyapunov_plot(analysis.lyapunov_result).savefig(args.plot_lyapunov, dpi=110)
    if args.out:
        write_run(args.out, traj, params, model=args.model, extra={"status": result["status"]})
    if args.json:
        print(dump_json(result))
    else:
        _summary(result, section, sys.stdout)
    return 0


def _integrate(args, params, y0, common: dict, want_lyap: bool, plotting: bool, spc: int):
    """The run of ``simulate``: :func:`rotorjax.analyse` when an analysis or a figure is
    asked for, else :func:`rotorjax.simulate`. Returns the analysis (or ``None``) and the
    trajectory."""
    if not (want_lyap or args.classify or plotting or args.shoot):
        return None, simulate(args.model, params, y0, samples_per_cycle=spc, **common)
    analysis = analyse(
        args.model,
        params,
        y0,
        lyapunov="spectrum" if want_lyap else "largest",
        max_period=args.max_period,
        section_points_kept=args.cycles,
        spectrum=spc >= 2,
        samples_per_cycle=max(spc, 2),
        keep_trajectory=True,
        shoot=args.shoot,
        **common,
    )
    return analysis, analysis.trajectory


def _analysis_json(a, with_spectrum: bool) -> dict:
    """The analysis keys of the ``--json`` object."""
    period = int(a.period)
    out = {
        "motion": str(a.labels),
        "period": period if period > 0 else None,
        "margin": float(a.margin),
        "consistent": bool(a.consistent),
        "flags": [f.name for f in Flag if int(a.flags) & f],
        "reasons": [in_flags(reason) for reason in a.reasons()],
        "settling_rate": float(a.settling_rate),
        "period_tolerance": float(a.period_tolerance),
        "lyapunov_largest": float(np.asarray(a.lyapunov)[0]),
        "lyapunov_largest_stderr": float(np.asarray(a.lyapunov_stderr)[0]),
        "lyapunov_transient_max": float(a.lyapunov_transient_max),
    }
    if with_spectrum:
        out["lyapunov"] = np.asarray(a.lyapunov)
        out["lyapunov_stderr"] = np.asarray(a.lyapunov_stderr)
        out["lyapunov_sum_residual"] = float(a.sum_residual)
    if a.multipliers is not None:
        m = np.asarray(a.multipliers)
        out["multipliers"] = (
            [[float(z.real), float(z.imag)] for z in m] if np.all(np.isfinite(m)) else None
        )
        out["period_confirmed"] = bool(a.period_confirmed)
    peaks = []
    if a.spectrum_peaks is not None:
        for order, axis, rms in np.asarray(a.spectrum_peaks):
            if np.isfinite(order):
                peaks.append({"order": float(order), "axis": "uv"[int(axis)], "rms": float(rms)})
    out["spectrum_peaks"] = peaks
    return out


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
    if "motion" in result:
        period = result["period"]
        print(
            f"motion {result['motion']} (period {period if period else '-'}, margin "
            f"{result['margin']:.3g})"
            + ("" if result["consistent"] else "  ** INCONSISTENT: the tests disagree **"),
            file=out,
        )
        for reason in result["reasons"]:
            print(f"  - {reason}", file=out)
    if "lyapunov" in result:
        lam = ", ".join(
            f"{x:+.4f} +- {e:.1e}"
            for x, e in zip(result["lyapunov"], result["lyapunov_stderr"], strict=True)
        )
        print(
            f"Lyapunov exponents [1/tau]: {lam} (sum-rule residual "
            f"{result['lyapunov_sum_residual']:.2e})",
            file=out,
        )
    elif "lyapunov_largest" in result:
        print(
            f"largest Lyapunov exponent [1/tau]: {result['lyapunov_largest']:+.4f} +- "
            f"{result['lyapunov_largest_stderr']:.1e}",
            file=out,
        )
    for peak in result.get("spectrum_peaks", [])[:6]:
        print(
            f"spectrum: order {peak['order']:.3f} of {peak['axis']}, rms {peak['rms']:.4g}",
            file=out,
        )
    if np.all(np.isfinite(section)):
        lo, hi = section.min(axis=0), section.max(axis=0)
        for i, name in enumerate(STATE_LABELS):
            print(f"section {name:>2}: [{lo[i]: .6g}, {hi[i]: .6g}]", file=out)

"""``rotorjax identify``: fit a model's parameters to a measured record (CSV or HDF5)."""

from __future__ import annotations

import argparse
import re
import sys

from .._identify import FitSettings, identify
from .._io import read_record
from ._common import add_model, add_quiet, dump_json, progress


def _names(flag: str):
    """An argparse type: comma-separated parameter names (``--free he,hi``)."""

    def parse(text: str) -> list[str]:
        names = [p.strip() for p in text.split(",") if p.strip()]
        if not names:
            raise argparse.ArgumentTypeError(f"give comma-separated parameter names, got {text!r}")
        return names

    return parse


def _assignments(flag: str):
    """An argparse type: ``name=value`` pairs (``--fixed r=0.8,B0=0.01``); which names and
    values a fit takes is :func:`rotorjax.identify`'s to check."""

    def parse(text: str) -> dict[str, float]:
        out = {}
        for part in (p.strip() for p in text.split(",")):
            if not part:
                continue
            key, eq, value = part.partition("=")
            key = key.strip()
            if not eq or not key:
                raise argparse.ArgumentTypeError(f"expected name=value pairs, got {part!r}")
            try:
                v = float(value)
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"{key} must be a number, got {value.strip()!r}"
                ) from None
            if key in out:
                raise argparse.ArgumentTypeError(f"{key} given twice")
            out[key] = v
        return out

    return parse


def _flags(message: str) -> str:
    """A library message with ``init['he']`` / ``fixed['r']`` said as the flags that set
    them (``--init he=VALUE``)."""
    return re.sub(r"\b(init|fixed)\['(\w+)'\]", r"--\1 \2=VALUE", message)


def register(sub) -> None:
    p = sub.add_parser(
        "identify",
        help="fit model parameters to a measured record",
        description="Fit the model's parameters to a record by least squares (Levenberg-"
        "Marquardt through the diffrax solve). A CSV has a header row: 'tau,u,v' for a "
        "dimensionless record (tau = omega t), 't,x,y' (s, m) for a physical one, whose rotor "
        "L, d, m, E, T0, e, zeta_e, zeta_i, g, phase is given by --fixed/--init (defaults: the "
        "rig of section 7 of the paper) and whose speed by --omega (0: free oscillation). The "
        "initial state u0,up0,v0,vp0 (the record's units) is fitted with the parameters unless "
        "--fixed (it starts at the first samples and finite-difference velocities); a free "
        "damping starts at 0.01 (he, hi) or 1e-3 (zeta_e, zeta_i) unless --init. The standard "
        "errors allow for correlated noise (an autoregressive model of the residual). Exit "
        "status 1 when the fit did not converge.",
    )
    p.add_argument("data", metavar="DATA", help="record file (.csv or .h5)")
    add_model(p, "coupled (eq. 18, default) or exact (11)")
    p.add_argument(
        "--free", required=True, type=_names("--free"), help="parameters to fit, e.g. he,hi,B1"
    )
    p.add_argument(
        "--fixed",
        type=_assignments("--fixed"),
        default={},
        help="fixed values, e.g. r=0.8,B0=0.01",
    )
    p.add_argument(
        "--init", type=_assignments("--init"), default={}, help="starting values, e.g. he=0.05"
    )
    p.add_argument(
        "--omega",
        type=float,
        default=None,
        help="spin speed [rad/s] of a physical (t,x,y) record; 0 for a free oscillation",
    )
    p.add_argument(
        "--units",
        choices=["physical", "scaled"],
        default=None,
        help="the record's unit system (default: from its time column, t or tau)",
    )
    p.add_argument("--group", default="/", help="HDF5 group holding the record (default /)")
    p.add_argument("--segments", type=int, default=1, help="multiple-shooting segments (1)")
    p.add_argument(
        "--continuity-weight",
        type=float,
        default=10.0,
        help="weight of the segment joins (default 10)",
    )
    p.add_argument("--starts", type=int, default=1, help="random starting points (1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (0)")
    p.add_argument("--max-iterations", type=int, default=200, help="Levenberg-Marquardt budget")
    p.add_argument("--rtol", type=float, default=1e-8, help="ODE relative tolerance (1e-8)")
    p.add_argument("--atol", type=float, default=1e-10, help="ODE absolute tolerance (1e-10)")
    p.add_argument(
        "--bootstrap",
        type=int,
        default=0,
        metavar="N",
        help="add 95%% intervals from N parametric-bootstrap refits (0: none)",
    )
    p.add_argument(
        "--check-model",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="also fit the exact model (eq. 11) and flag estimates it moves by more than 2 "
        "standard errors (default: on for a physical record fitted with an approximate model)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (estimates, stderr, residual, iterations, converged, ...)",
    )
    add_quiet(p)
    p.set_defaults(func=run)


def run(args) -> int:
    kwargs = {"group": args.group} if args.data.lower().endswith((".h5", ".hdf5")) else {}
    record = read_record(args.data, units=args.units, **kwargs)
    settings = FitSettings(max_iterations=args.max_iterations, rtol=args.rtol, atol=args.atol)
    bar = progress(args, "identify", None, "fit", every=True)
    try:
        fit = identify(
            args.model,
            record,
            args.free,
            fixed=args.fixed,
            init=args.init,
            omega=args.omega if record.units == "physical" else None,
            segments=args.segments,
            continuity_weight=args.continuity_weight,
            starts=args.starts,
            seed=args.seed,
            settings=settings,
            check_model=args.check_model,
            bootstrap=args.bootstrap,
            progress=lambda n, total: (bar.set_total(total), bar.update(n)),
        )
    except ValueError as err:  # the library names the parameter; say it as the flag
        raise ValueError(_flags(str(err))) from None
    finally:
        bar.close()
    result = {
        "data": args.data,
        "model": args.model,
        "units": record.units,
        "omega": args.omega,
        "samples": len(record),
        "segments": args.segments,
        **fit.as_dict(),
    }
    if args.json:
        print(dump_json(result))
    else:
        out = sys.stdout
        print(
            f"{args.data}: {len(record)} samples ({record.units}), model {args.model}, "
            f"{args.segments} segment(s)",
            file=out,
        )
        for name in fit.names:
            err = fit.stderr[name]
            tail = "  (not identifiable)" if not fit.identifiable.get(name, True) else ""
            if name in fit.intervals:
                lo, hi = fit.intervals[name]
                tail += f"  95% bootstrap [{lo:.8g}, {hi:.8g}]"
            print(f"  {name:>7} = {fit.estimates[name]: .8g} +- {err:.3g}{tail}", file=out)
        for warning in fit.warnings:
            print(f"warning: {warning}", file=out)
        print(
            f"residual {fit.residual:.4g} (RMS, record units), {fit.iterations} iterations, "
            f"{'converged' if fit.converged else 'NOT converged'}",
            file=out,
        )
    return 0 if fit.converged else 1

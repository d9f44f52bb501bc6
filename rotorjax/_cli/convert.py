"""``rotorjax convert``: a physical rotor (SI units) to the dimensionless parameters."""

from __future__ import annotations

from .._model import G_STANDARD, PhysicalRotor
from ._common import dump_json, number


def register(sub) -> None:
    p = sub.add_parser(
        "convert",
        help="physical rotor (SI) -> dimensionless parameters",
        description="Convert a disk on a taut wire (SI units) to the "
        "dimensionless parameters of eqs. (14), (17) and the scale "
        "factors of section 7 of the seed paper.",
    )
    for name, help_ in (
        ("--L", "half span between the supports [m]"),
        ("--d", "wire diameter [m]"),
        ("--m", "disk mass [kg]"),
        ("--E", "Young's modulus of the wire [Pa]"),
        ("--T0", "reference tension [N]"),
        ("--omega", "rotation speed [rad/s]"),
    ):
        p.add_argument(name, type=number(name), required=True, help=help_)
    p.add_argument("--e", type=number("--e"), default=0.0, help="eccentricity [m]")
    p.add_argument("--zeta-e", type=number("--zeta-e"), default=0.0)
    p.add_argument("--zeta-i", type=number("--zeta-i"), default=0.0)
    p.add_argument("--g", type=number("--g"), default=G_STANDARD, help="gravity [m/s^2]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    rotor = PhysicalRotor(
        L=args.L,
        d=args.d,
        m=args.m,
        E=args.E,
        T0=args.T0,
        e=args.e,
        zeta_e=args.zeta_e,
        zeta_i=args.zeta_i,
        g=args.g,
    )
    p = rotor.params(args.omega)
    s = rotor.scales(args.omega)
    out = {
        "omega0": float(rotor.omega0),
        "r": float(p.r),
        "mu": float(p.mu),
        "B0": float(p.B0),
        "B1": float(p.B1),
        "he": float(p.he),
        "hi": float(p.hi),
        "u_per_x": float(s.u_per_x),
        "uprime_per_xdot": float(s.uprime_per_xdot),
    }
    if args.json:
        print(dump_json(out))
    else:
        print(
            f"omega0 = {out['omega0']:.4g} rad/s, r = {out['r']:.4g}, mu = {out['mu']:.6g} "
            f"(sqrt(mu) = {out['mu'] ** 0.5:.5g})"
        )
        print(
            f"B0 = {out['B0']:.4g}, B1 = {out['B1']:.4g}, he = {out['he']:.4g}, "
            f"hi = {out['hi']:.4g}"
        )
        print(f"u/x = {out['u_per_x']:.4g} 1/m, u'/xdot = {out['uprime_per_xdot']:.4g} s/m")
    return 0

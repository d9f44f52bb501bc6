"""The conversion of eqs. (29)-(32) and section 7: the rig in dimensionless form, and the
dimensional axes of Fig. 9."""

from __future__ import annotations

import json
import math
from pathlib import Path

from rotorjax import paper
from rotorjax.paper import PAPER_CONVERSION, RIG, RIG_OMEGA

from .verdicts import verdict_of


def stage_conversion(out: Path, size: dict) -> dict:
    """Eqs. (14), (17) and section 7: the rig of (29), (31) in dimensionless form."""
    rotor = paper.rig()
    p = rotor.params(RIG_OMEGA)
    s = rotor.scales(RIG_OMEGA)
    values = {
        "r": float(p.r),
        "B0": float(p.B0),
        "B1": float(p.B1),
        "omega0": float(rotor.omega0),
        "sqrt_mu": math.sqrt(float(rotor.mu)),
        "u_per_x": float(s.u_per_x),
        "uprime_per_xdot": float(s.uprime_per_xdot),
    }
    rows = []
    for k, v in values.items():
        printed, unit = PAPER_CONVERSION[k]
        rows.append(
            dict(
                quantity=k,
                rotorjax=v,
                paper=printed,
                last_digit=unit,
                agrees=abs(v - printed) <= 1.5 * unit,
            )
        )
    data = dict(rig=RIG, omega=RIG_OMEGA, rows=rows)
    (out / "conversion.json").write_text(json.dumps(data, indent=2) + "\n")
    lines = [
        "| quantity | rotorjax | paper (32) / section 7 | within 1.5 units of its last digit |",
        "|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['quantity']} | {row['rotorjax']:.5g} | {row['paper']:g} | "
            f"{'yes' if row['agrees'] else 'no'} |"
        )
    (out / "conversion.md").write_text("\n".join(lines) + "\n")
    return dict(values=values, rows=rows, files=["conversion.json", "conversion.md"])


def c_conversion(R, ctx):
    """The seven converted quantities, each within 1.5 units of the paper's last digit."""
    rows = R["conversion"]["rows"]
    bad = [r["quantity"] for r in rows if not r["agrees"]]
    text = ", ".join(f"{r['quantity']} = {r['rotorjax']:.5g} (paper {r['paper']:g})" for r in rows)
    v = verdict_of(not bad, ctx)
    return text, v[0], v[1] or ("" if not bad else f"outside the last digit: {bad}")


def c_scales(R, ctx):
    """Fig. 9's axes: the rig's scales u/x and u'/xdot against section 7's printed ones."""
    s = R["cases"]["scales"]
    u_per_x, uprime_per_xdot = (
        PAPER_CONVERSION["u_per_x"][0],
        PAPER_CONVERSION["uprime_per_xdot"][0],
    )
    ok = (
        abs(s["u_per_x"] - u_per_x) <= 0.15
        and abs(s["uprime_per_xdot"] - uprime_per_xdot) <= 0.0015
    )
    text = f"Fig. 9 axes: u/x = {s['u_per_x']:.4g} 1/m, u'/xdot = {s['uprime_per_xdot']:.4g} s/m"
    return (text, *verdict_of(ok, ctx))

"""Which Fig. 4 labels are a property of the tolerance: the three panels at rtol 1e-8 and 1e-10.

    python scripts/tolerance_labels.py [--cycles T R] [--out labels.json]

Runs the seed paper's three Fig. 4 grids (3 x 84 rotors from rest, r = 3.5, 2000 + 2000
cycles, largest exponent) through :func:`rotorjax.analyse` at ``rtol = 1e-8, atol = 1e-10``
(the default) and at ``rtol = 1e-10, atol = 1e-12``, each without the tolerance check
(``tolerance_check=None``) and with its default (:class:`rotorjax.ToleranceCheck`), and
counts the rotors whose label differs between the two tolerances, and among them those whose
verdict carries no flag that says so (``consistent`` True at both). It prints the time of
each run, so the cost of the check is read side by side. Benchmarks are not tests.
"""

from __future__ import annotations

import argparse
import json
import time

from rotorjax._setup import setup_jax

setup_jax()

import numpy as np  # noqa: E402

import rotorjax as rj  # noqa: E402
from rotorjax.paper import CASE_26, FIG4_B0, FIG4_B1, FIG4_DAMPING, grid_axis  # noqa: E402

TIGHT = rj.Integrator(rtol=1e-10, atol=1e-12)


def grid() -> rj.Params:
    """The three panels as one batch: ``(3, 7, 12)`` (panel, B0, B1)."""
    he = np.array([d[0] for d in FIG4_DAMPING.values()])[:, None, None]
    hi = np.array([d[1] for d in FIG4_DAMPING.values()])[:, None, None]
    b0 = np.array(grid_axis(FIG4_B0))[None, :, None]
    b1 = np.array(grid_axis(FIG4_B1))[None, None, :]
    return rj.Params(r=CASE_26["r"], he=he, hi=hi, B0=b0, B1=b1).broadcast((3, 7, 12))


def run(p, cycles, integrator, check):
    """One analysis of the grid; its labels, consistency, flags and wall time."""
    t = time.perf_counter()
    a = rj.analyse(
        "coupled", p, transient_cycles=cycles[0], record_cycles=cycles[1],
        integrator=integrator, tolerance_check=check,
    )  # fmt: skip
    return dict(
        labels=np.asarray(a.labels), consistent=np.asarray(a.consistent),
        flags=np.asarray(a.flags), seconds=time.perf_counter() - t,
    )  # fmt: skip


def compare(loose: dict, tight: dict) -> dict:
    """Rotors whose label moved between the two tolerances, and those of them unflagged."""
    moved = loose["labels"] != tight["labels"]
    unflagged = moved & loose["consistent"] & tight["consistent"]
    panels = {}
    for i, name in enumerate(FIG4_DAMPING):
        panels[name] = dict(moved=int(moved[i].sum()), unflagged=int(unflagged[i].sum()))
    where = [
        dict(panel=list(FIG4_DAMPING)[i], B0=grid_axis(FIG4_B0)[j], B1=grid_axis(FIG4_B1)[k],
             loose=str(loose["labels"][i, j, k]), tight=str(tight["labels"][i, j, k]),
             flagged=not bool(unflagged[i, j, k]))
        for i, j, k in zip(*np.nonzero(moved), strict=True)
    ]  # fmt: skip
    return dict(moved=int(moved.sum()), unflagged=int(unflagged.sum()), panels=panels, where=where)


def main() -> None:
    """Run the four analyses and print the comparison."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, nargs=2, default=(2000, 2000), metavar=("T", "R"))
    ap.add_argument("--out", help="write the numbers as JSON here")
    args = ap.parse_args()
    p = grid()
    out = {}
    for name, check in (("without check", None), ("default check", rj.ToleranceCheck())):
        loose = run(p, args.cycles, None, check)
        tight = run(p, args.cycles, TIGHT, check)
        c = compare(loose, tight)
        c["seconds"] = dict(rtol_1e8=loose["seconds"], rtol_1e10=tight["seconds"])
        out[name] = c
        print(
            f"{name}: {c['moved']} of 252 labels differ between rtol 1e-8 and 1e-10, "
            f"{c['unflagged']} of them unflagged; per panel {c['panels']}; "
            f"{loose['seconds']:.1f} s at 1e-8, {tight['seconds']:.1f} s at 1e-10",
            flush=True,
        )
        for w in c["where"]:
            print("   ", w)
    secs = {k: v["seconds"]["rtol_1e8"] for k, v in out.items()}
    ratio = secs["default check"] / secs["without check"]
    print(f"the default check costs {ratio:.2f}x the run without it (rtol 1e-8, this run)")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

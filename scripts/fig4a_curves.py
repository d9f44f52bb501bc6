"""The bifurcation curves that bound the synchronous and period-2 regions of Fig. 4a of the
seed paper (r = 3.5, he = 0.05, hi = 0), drawn over its atlas, with a table of how many grid
points lie on the side of the curves their label implies (issue 19).

1. an atlas of Fig. 4a over (B1, B0) (`--b1-step`, `--b0-step`, `--transient`: the size);
2. the synchronous orbit continued in B1 at B0 = `--b0` and the period-2 orbit of an atlas
   point labelled period 2: their located bifurcations (NS, PD, folds);
3. each of them continued in (B1, B0) (:func:`rotorjax.continue_curve`) inside the atlas box;
4. the table: a synchronous point should lie where the synchronous orbit is stable (an even
   number of its period-doubling / Neimark-Sacker curves crossed along its B0 row from
   B1 = 0); a period-2 point where it is not, before the period-2 orbit's own first
   period-doubling / Neimark-Sacker curve (see :func:`side_table`).

Run:  python scripts/fig4a_curves.py --out /tmp/fig4a_curves   (about 5 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import rotorjax as rj

BASE = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.05, B1=0.02)
KINDS = ("fold", "period_doubling", "neimark_sacker")


def atlas(out: str, args) -> str:
    spec = {
        "model": "coupled",
        "title": "Fig. 4a (r = 3.5, he = 0.05, hi = 0)",
        "grid": {
            "r": 3.5, "he": 0.05, "hi": 0.0,
            "B0": {"start": 0.02, "stop": 0.08, "step": args.b0_step},
            "B1": {"start": 0.02, "stop": 0.24, "step": args.b1_step},
        },
        "initial_conditions": {"S1": [0.0, 0.0, 0.0, 0.0]},
        "integration": {"transient_cycles": args.transient, "record_cycles": 300},
        "analysis": {"lyapunov": "largest", "max_period": 16},
    }  # fmt: skip
    path = os.path.join(out, "fig4a.h5")
    rj.run_atlas(spec, path, force=True, quiet=True)
    return path


def on_curve(point, curve, tol=1e-3) -> bool:
    """Whether the parameter point lies on the curve (distance to its polyline below tol)."""
    pts, q = np.asarray(curve.points), np.asarray(point, float)
    a, b = pts[:-1], pts[1:]
    t = np.clip(np.einsum("ij,ij->i", q - a, b - a) / np.maximum(
        np.einsum("ij,ij->i", b - a, b - a), 1e-300), 0, 1)  # fmt: skip
    return bool(np.min(np.linalg.norm(a + t[:, None] * (b - a) - q, axis=1)) < tol)


def branch_curves(path, guess, period, box, known=()):
    """The bifurcations of one branch in B1 at fixed B0, each continued in (B1, B0) and
    labelled by the period of the orbit that bifurcates (``"period-1"``, ``"period-2"``); a
    bifurcation on a curve already continued (from another row, or another fold of the same
    curve: `known`) is not continued again."""
    line = rj.ParameterPath.single(path, "B1")
    start = float(path.B1)
    br = rj.continue_orbit(
        "coupled",
        line,
        guess,
        start,
        0.3,
        period,
        ds=0.01,
        ds_max=0.03,
        bounds=(0.0, 0.3),
        max_points=150,
    )
    curves = []
    for i, b in enumerate(br.bifurcations):
        label, here = f"period-{b.period}", (float(b.value), float(path.B0))
        done = [c for lab, c in (*known, *curves) if lab == label and c.kind == b.kind]
        if b.kind in KINDS and not any(on_curve(here, c) for c in done):
            c = rj.curve_from_branch(br, i, "B0", bounds=box, ds=0.005, ds_max=0.02)
            curves.append((label, c))
            marks = [(x.type, round(x.p1, 4), round(x.p2, 4)) for x in c.codim2]
            print(f"  {label}: {b.kind} at B1 = {b.value:.5f} -> {len(c.points)} points, "
                  f"ends {c.status}, codim2 {marks}")  # fmt: skip
    return br, curves


def row_crossings(curve, b0):
    """The B1 values where a curve crosses the row B0 = b0 (linear between its points)."""
    pts = np.asarray(curve.points)
    out = []
    for k in range(len(pts) - 1):
        (x0, y0), (x1, y1) = pts[k], pts[k + 1]
        if (y0 - b0) * (y1 - b0) <= 0 and y0 != y1:
            out.append(x0 + (b0 - y0) * (x1 - x0) / (y1 - y0))
    return out


def side_table(ds, curves) -> dict:
    """How many synchronous / period-2 grid points lie on the side their label implies.

    Along each B0 row from B1 = 0 (where the synchronous orbit is stable), every crossing of
    a period-1 period-doubling or Neimark-Sacker curve changes the synchronous orbit's
    stability: a synchronous point should lie after an even number of them; a period-2 point
    after an odd number (the period-1 orbit unstable, the period-2 one born) and before the
    next period-doubling or Neimark-Sacker curve of the period-2 orbit (where it loses its
    stability). Folds do not bound the regions (another orbit of the same period lives on
    past a fold), and a point that settled on a coexisting attractor counts against the rule.
    """
    table = {"synchronous": [0, 0], "period-2": [0, 0]}
    motion = ds["motion"].isel(ic=0).transpose("B0", "B1").values
    period = ds["period"].isel(ic=0).transpose("B0", "B1").values

    def edges(label, b0):
        kinds = ("period_doubling", "neimark_sacker")
        found = [row_crossings(c, b0) for lab, c in curves if lab == label and c.kind in kinds]
        return np.sort(np.concatenate([[], *found]))

    for i, b0 in enumerate(ds["B0"].values):
        one, two = edges("period-1", b0), edges("period-2", b0)
        for j, b1 in enumerate(ds["B1"].values):
            if motion[i, j] == rj.Motion.synchronous:
                key, ok = "synchronous", np.sum(one < b1) % 2 == 0
            elif motion[i, j] == rj.Motion.periodic and period[i, j] == 2:
                born = one[one < b1].max() if np.sum(one < b1) % 2 == 1 else None
                ok = born is not None and not np.any((two > born) & (two < b1))
                key = "period-2"
            else:
                continue
            table[key][0] += 1
            table[key][1] += int(ok)
    return {k: {"points": v[0], "on_implied_side": v[1]} for k, v in table.items()}


def row_curves(ds, b0, box, args, known) -> list:
    """The curves of the synchronous orbit (from B1 = 0.02) and of the period-2 orbit of the
    first atlas point of the nearest row labelled period 2, branches taken at ``B0 = b0``,
    that are not among the `known` ones."""
    base = rj.Params(r=3.5, he=0.05, hi=0.0, B0=b0, B1=0.02)
    settled = rj.simulate("coupled", base, np.zeros(4), transient_cycles=0, record_cycles=400)
    _, curves = branch_curves(base, np.asarray(settled.final_state), 1, box, known)
    row = ds.sel(B0=b0, method="nearest").isel(ic=0)
    two = (row["motion"].values == rj.Motion.periodic) & (row["period"].values == 2)
    if two.any():
        b1 = float(row["B1"].values[np.nonzero(two)[0][0]])
        p2 = rj.Params(r=3.5, he=0.05, hi=0.0, B0=b0, B1=b1)
        traj = rj.simulate(
            "coupled", p2, np.zeros(4), transient_cycles=args.transient, record_cycles=1
        )
        orbit = rj.shoot("coupled", p2, np.asarray(traj.section[0]), 2)
        print(f"  period-2 orbit at B0 = {b0}, B1 = {b1}: converged {bool(orbit.converged)}")
        if bool(orbit.converged) and int(orbit.minimal_period) == 2:
            curves += branch_curves(p2, np.asarray(orbit.state), 2, box, known + curves)[1]
    return curves


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="fig4a_curves")
    p.add_argument("--b1-step", type=float, default=0.02)
    p.add_argument("--b0-step", type=float, default=0.01)
    p.add_argument("--transient", type=int, default=1500)
    p.add_argument("--rows", default="0.03,0.05,0.07", help="the B0 rows branches start on")
    args = p.parse_args()
    rj.setup_jax()
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    ds = rj.open_atlas(atlas(args.out, args))
    t_atlas = time.perf_counter() - t0
    box = [[0.0, 0.3], [0.0, 0.1]]  # a margin round the atlas box [0.02, 0.24] x [0.02, 0.08]
    curves = []
    for b0 in (float(x) for x in args.rows.split(",")):
        curves += row_curves(ds, b0, box, args, curves)
    files = []
    for k, (label, c) in enumerate(curves):
        files.append(os.path.join(args.out, f"curve{k}_{label}_{c.kind}.h5"))
        rj.write_curve(files[-1], c)
    fig = rj.plot_motion_map(ds, "B1", "B0", title="Fig. 4a with its bifurcation curves",
                             curves=[c for _, c in curves])  # fmt: skip
    fig.savefig(os.path.join(args.out, "fig4a_curves.png"), dpi=130)
    table = side_table(ds, curves)
    summary = {
        "grid": {"B1": ds.sizes["B1"], "B0": ds.sizes["B0"]},
        "atlas_seconds": round(t_atlas, 1),
        "total_seconds": round(time.perf_counter() - t0, 1),
        "curves": files,
        "table": table,
    }
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

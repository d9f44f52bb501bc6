"""The atlases of Fig. 4a-c: the example specs shipped in the package (``rotorjax example``;
shrunk in the reduced modes), their motion and Lyapunov maps, and the checks of sections 4, 5
and 8 on them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax.paper import EQ23, EQ24, FIG4_B0, FIG4_B1, FIG4_ROTORS

from .common import count_labels, save
from .verdicts import fmt_counts, fraction, is_periodic, verdict_of


def _atlas_spec(name: str, size: dict) -> dict:
    """The shipped example spec ``name`` with this mode's grid and cycles."""
    spec = rj.parse_spec(rj.load_example(name)).to_dict()
    if size["atlas_grid"] is not None:
        spec["grid"].update({k: list(v) for k, v in size["atlas_grid"].items()})
    if size["atlas_cycles"] is not None:
        spec["integration"]["transient_cycles"], spec["integration"]["record_cycles"] = size[
            "atlas_cycles"
        ]
    return spec


def stage_atlas(name: str, out: Path, size: dict) -> dict:
    """One of Figs. 4a-c: the shipped example spec, shrunk in the reduced modes."""
    spec = _atlas_spec(name, size)
    path = out / f"{name}.h5"
    rj.run_atlas(spec, str(path), force=True, quiet=True)
    ds = rj.open_atlas(str(path))
    files = [path.name]
    files.append(save(rj.plot_motion_map(ds, title=spec.get("title")), out, f"{name}_motion.png"))
    files.append(
        save(rj.plot_lyapunov_map(ds, title=spec.get("title")), out, f"{name}_lyapunov.png")
    )
    codes = np.asarray(ds["motion"].values).reshape(-1)
    b0 = np.asarray(ds["B0"].broadcast_like(ds["motion"]).transpose(*ds["motion"].dims)).ravel()
    b1 = np.asarray(ds["B1"].broadcast_like(ds["motion"]).transpose(*ds["motion"].dims)).ravel()
    chaotic = [(float(x), float(y)) for x, y, c in zip(b1, b0, codes, strict=True) if c == 5]
    lam = np.asarray(ds["lyapunov"].values)[..., 0]
    return dict(
        counts=count_labels(ds),
        num_rotors=int(codes.size),
        chaotic_points=chaotic,
        max_lyapunov=float(np.nanmax(lam)),
        cycles=(spec["integration"]["transient_cycles"], spec["integration"]["record_cycles"]),
        files=files,
    )


def c_grid(R, ctx):
    """Eq. (25)'s grid: 84 rotors per set in the spec of Fig. 4a."""
    shape = rj.parse_spec(rj.load_example("fig4a")).shape
    n = int(np.prod(shape))
    run = R["fig4a"]["num_rotors"]
    text = f"spec grid {shape} = {n} rotors per set, 9 sets = {9 * n}; this run: {run} per set"
    return (text, *verdict_of(n == FIG4_ROTORS, ctx))


def c_4a_qp(strong: bool):
    """The check that Fig. 4a is quasi-periodic: over half of it (``strong``), or often
    (a tenth or more)."""

    def check(R, ctx):
        c = R["fig4a"]["counts"]
        qp = fraction(c, "quasi-periodic")
        ok = qp > 0.5 if strong else qp >= 0.1
        text = f"quasi-periodic {qp:.0%} of the map ({fmt_counts(c)})"
        return (text, *verdict_of(ok, ctx, partial=qp > 0))

    return check


def c_4a_chaos(R, ctx):
    """Fig. 4a is chaotic near the points (23), (24) where eq. (22) is (within 2.5 steps)."""
    pts = R["fig4a"]["chaotic_points"]
    if not pts:
        return "no chaotic rotor in the map", *verdict_of(False, ctx)
    # distance in grid steps (B1 step 0.02, B0 step 0.01) to (23) or (24)
    targets = [(EQ23["B1"], EQ23["B0"]), (EQ24["B1"], EQ24["B0"])]
    db1, db0 = FIG4_B1["step"], FIG4_B0["step"]
    d = min(math.hypot((x - a) / db1, (y - b) / db0) for x, y in pts for a, b in targets)
    text = f"{len(pts)} chaotic rotors; the nearest {d:.1f} grid steps from (23)/(24)"
    return (text, *verdict_of(d <= 2.5, ctx))


def c_4b(R, ctx):
    """Fig. 4b (internal damping) is periodic everywhere and synchronous over half of it."""
    c = R["fig4b"]["counts"]
    periodic = all(is_periodic(k) for k in c)
    sync = fraction(c, "synchronous", "synchronous-after-chaotic-transient")
    text = f"{fmt_counts(c)}; synchronous {sync:.0%}"
    return (text, *verdict_of(periodic and sync > 0.5, ctx, partial=periodic or sync > 0.5))


def c_4c(R, ctx):
    """Fig. 4c (small damping): mostly periodic, little quasi-periodic, never chaotic."""
    c = R["fig4c"]["counts"]
    chaos = c.get("chaotic", 0)
    qp = fraction(c, "quasi-periodic")
    per = sum(v for k, v in c.items() if is_periodic(k)) / max(1, sum(c.values()))
    text = f"{fmt_counts(c)}; periodic {per:.0%}, quasi-periodic {qp:.0%}, chaotic {chaos}"
    ok = chaos == 0 and qp <= 0.25 and per >= 0.5
    return (text, *verdict_of(ok, ctx, partial=chaos == 0))


def c_4_symbols(R, ctx):
    """Fig. 4's seven kinds of motion all occur in the three maps."""
    kinds = {
        "synchronous": "synchronous",
        "period-2": "period-2",
        "period-4": "period-4",
        "period-8": "period-8",
        "synchronous-after-chaotic-transient": "sync after chaotic transient",
        "quasi-periodic": "quasi-periodic",
        "chaotic": "chaotic",
    }
    seen = set()
    for k in ("fig4a", "fig4b", "fig4c"):
        seen |= set(R[k]["counts"])
    missing = [v for k, v in kinds.items() if k not in seen]
    extra = sorted(seen - set(kinds))
    text = f"found: {', '.join(sorted(seen))}" + (
        f"; not found: {', '.join(missing)}" if missing else ""
    )
    if extra:
        text += f" (others: {', '.join(extra)})"
    return (text, *verdict_of(not missing, ctx, partial=len(missing) <= 2))

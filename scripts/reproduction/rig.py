"""Section 8: the rig of section 7 with a small damping, as a physical-units atlas over the
reference tension T0 and the unbalance e, and the checks of what section 8 says of it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax.paper import RIG, RIG_OMEGA

from .common import count_labels, save
from .verdicts import fmt_counts, verdict_of


def stage_rig(out: Path, size: dict) -> dict:
    """Section 8: the rig of section 7 with the small damping measured there (zeta of order
    1e-3), over the reference tension T0 and the unbalance e (a physical-units atlas)."""
    grid = dict(L=RIG["L"], d=RIG["d"], m=RIG["m"], E=RIG["E"], omega=RIG_OMEGA)
    grid.update(zeta_e=0.0015, zeta_i=0.002)
    grid.update({k: list(v) for k, v in size["rig_grid"].items()})
    transient, record = size["rig_cycles"]
    spec = dict(
        model="coupled",
        title="Section 8: the rig, zeta_e = 0.0015, zeta_i = 0.002, over T0 and e",
        grid=grid,
        initial_conditions=dict(S1=[0.0, 0.0, 0.0, 0.0]),
        integration=dict(transient_cycles=transient, record_cycles=record),
        analysis=dict(lyapunov="largest", max_period=32),
    )
    path = out / "sec8_rig.h5"
    rj.run_atlas(spec, str(path), force=True, quiet=True)
    ds = rj.open_atlas(str(path))
    sel = {"omega": RIG_OMEGA} if "omega" in ds.dims else None
    fig = rj.plot_motion_map(ds, x="e", y="T0", select=sel, title=spec["title"])
    name = save(fig, out, "sec8_rig_motion.png")
    labels = np.asarray(ds["motion_label"].values)
    t0_axis = list(ds["motion_label"].dims).index("T0")
    qp_t0 = sorted(
        {
            float(ds["T0"].values[idx[t0_axis]])
            for idx in zip(*np.nonzero(labels == "quasi-periodic"), strict=True)
        }
    )
    return dict(
        counts=count_labels(ds),
        num_rotors=int(labels.size),
        qp_T0=qp_t0,
        cycles=(transient, record),
        files=[path.name, name],
    )


def c_rig_no_chaos(R, ctx):
    """No chaotic rotor in the rig's atlas."""
    c = R["rig"]["counts"]
    return (f"{fmt_counts(c)}", *verdict_of(c.get("chaotic", 0) == 0, ctx))


def c_rig_qp(R, ctx):
    """Quasi-periodic motion at two or more of the rig atlas's tensions T0."""
    t0 = R["rig"]["qp_T0"]
    text = f"quasi-periodic at T0 = {', '.join(f'{x:g}' for x in t0) or 'none'} N"
    return (text, *verdict_of(len(t0) >= 2, ctx, partial=len(t0) == 1))

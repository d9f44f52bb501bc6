"""Fig. 6: the bifurcation sweep of the shipped example ``fig6`` along eq. (27), and the checks
of what section 5 says of each range of r and each initial-condition set S1-S3."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax import paper
from rotorjax.paper import EQ27_REFERENCE, FIG6_CYCLES, FIG6_R

from .common import save
from .verdicts import NOT_CHECKED, verdict_of


def stage_fig6(out: Path, size: dict) -> dict:
    """Fig. 6: the sweep of the shipped example ``fig6`` along eq. (27)."""
    spec = rj.load_example("fig6")
    spec = json.loads(json.dumps(spec))
    if size["sweep_values"] is not None:
        spec["sweep"]["values"] = list(size["sweep_values"])
    if size["sweep_cycles"] is not None:
        t, r = size["sweep_cycles"]
        spec["integration"]["transient_cycles"], spec["integration"]["record_cycles"] = t, r
    path = out / "fig6.h5"
    sweep = rj.run_sweep(spec, str(path), force=True)
    fig = rj.plot_bifurcation(sweep)
    name = save(fig, out, "fig6_bifurcation.png")
    values = np.asarray(sweep.values)
    ds = rj.open_atlas(str(path))  # the HDF5 file reads back
    law = rj.fixed_rotor_path(values, rj.Params(**EQ27_REFERENCE))
    expected = paper.eq27(values)
    law_err = max(
        float(np.max(np.abs(np.asarray(getattr(law, k)) - v) / np.abs(v)))
        for k, v in expected.items()
    )
    return dict(
        values=[float(v) for v in values],
        ic=list(sweep.ic_names),
        motion=np.asarray(sweep.motion[0]).tolist(),
        period=np.asarray(sweep.period[0]).tolist(),
        lyapunov=np.asarray(sweep.lyapunov[0]).tolist(),
        section=np.asarray(sweep.section[0]),
        record=int(np.asarray(sweep.section).shape[-2]),
        transient=int(sweep.transient_cycles),
        law_rel_error=law_err,
        read_back=list(ds.sizes.items()),
        files=[path.name, name],
    )


def _f6(R):
    """The sweep's results, its values of r, and the index of each IC set."""
    f = R["fig6"]
    return f, np.asarray(f["values"]), {n: i for i, n in enumerate(f["ic"])}


def _label6(f, v, i):
    """The motion label of IC set ``i`` at the ``v``-th value of r."""
    return rj.motion_label(f["motion"][v][i], f["period"][v][i])


def _same(f, v, a, b, tol=0.05) -> bool:
    """Whether two IC sets reached the same attractor: every recent section point of ``a``
    lies within ``tol`` (relative to the size of ``b``'s section) of ``b``'s points."""
    sa, sb = f["section"][v, a], f["section"][v, b]
    scale = max(float(np.ptp(sb, axis=0).max()), 1e-3 * max(1.0, float(np.abs(sb).max())))
    d = np.min(np.max(np.abs(sa[-16:, None, :] - sb[None, :, :]), axis=-1), axis=1)
    return bool(np.max(d) <= tol * scale + 1e-6)


def range_check(lo, hi, ics, expect, *, lo_open=False, same_as=None, differ_from=None, except_r=()):
    """A Fig. 6 claim over ``lo <= r <= hi``: each IC set's label satisfies ``expect``."""

    def check(R, ctx):
        f, values, idx = _f6(R)
        sel = [
            k
            for k, r in enumerate(values)
            if (lo < r if lo_open else lo <= r) and r <= hi + 1e-9 and round(r, 4) not in except_r
        ]
        if not sel:
            return (f"no r in [{lo}, {hi}] in this run", NOT_CHECKED, "reduced r values")
        good, parts = 0, []
        total = 0
        for k in sel:
            for ic in ics:
                total += 1
                lab = _label6(f, k, idx[ic])
                ok = expect(lab)
                if same_as is not None:
                    ok &= _same(f, k, idx[ic], idx[same_as])
                if differ_from is not None:
                    ok &= not _same(f, k, idx[ic], idx[differ_from])
                good += ok
                parts.append(f"r={values[k]:g} {ic}: {lab}{'' if ok else ' (x)'}")
        lost = any(ic in ("S2", "S3") for ic in ics) or same_as in ("S2", "S3")
        text = f"{good}/{total} as stated: " + "; ".join(parts)
        return (text, *verdict_of(good == total, ctx, partial=good >= 0.5 * total, lost_ics=lost))

    return check


def is_label(label):
    """The test that a motion label is ``label``."""
    return lambda lab: lab == label


def _at_r(r: float):
    """Make ``check(f, k, idx, ctx)`` a Fig. 6 check of the single value ``r``: it gets the
    sweep's results, ``r``'s index ``k`` and the IC sets' indices, or the claim is not
    checked where this run has no such ``r``."""

    def wrap(check):
        @functools.wraps(check)
        def at(R, ctx):
            f, values, idx = _f6(R)
            ks = [k for k, v in enumerate(values) if abs(v - r) < 1e-9]
            if not ks:
                return (f"r = {r:g} not in this run", NOT_CHECKED, "reduced r values")
            return check(f, ks[0], idx, ctx)

        return at

    return wrap


@_at_r(4.0)
def c_6_r4_segments(f, k, idx, ctx):
    """r = 4: S1, S2 chaotic, their v section points on two segments (a wide empty stretch)."""
    # "Gathering densely on two segments": the widest stretch of the v range that holds at
    # most 5% of the points (a sparse bridge between two dense bands does not fill the gap;
    # the one-band chaos of r = 3.5 reads 11-12% by this measure)
    parts, ok = [], True
    for ic in ("S1", "S2"):
        lab = _label6(f, k, idx[ic])
        v = np.sort(f["section"][k, idx[ic], :, 2])
        m = int(0.05 * len(v))
        gap = float(np.max(v[m + 1 :] - v[: len(v) - m - 1]) / max(np.ptp(v), 1e-12))
        parts.append(f"{ic}: {lab}, widest stretch of v holding <= 5% of the points = {gap:.0%}")
        ok &= lab == "chaotic" and gap > 0.2
    return ("; ".join(parts), *verdict_of(ok, ctx, lost_ics=True))


@_at_r(4.25)
def c_6_r425(f, k, idx, ctx):
    """r = 4.25: S1 has a 2-point section, S2 a 4-point one."""
    p1, p2 = f["period"][k][idx["S1"]], f["period"][k][idx["S2"]]
    text = f"S1: {_label6(f, k, idx['S1'])}, S2: {_label6(f, k, idx['S2'])}"
    return (text, *verdict_of(p1 == 2 and p2 == 4, ctx, partial=p1 == 2 or p2 == 4, lost_ics=True))


def c_6_setup(R, ctx):
    """Fig. 6's setup: 39 values of r in [0.5, 10], 2000 + 200 cycles, eq. (27)'s law."""
    f = R["fig6"]
    v = np.asarray(f["values"])
    n, lo, hi = len(paper.grid_axis(FIG6_R)), FIG6_R["start"], FIG6_R["stop"]
    full = len(v) == n and abs(v[0] - lo) < 1e-9 and abs(v[-1] - hi) < 1e-9
    ok = full and f["record"] == FIG6_CYCLES[1] and f["transient"] == FIG6_CYCLES[0]
    text = (
        f"{len(v)} values of r in [{v.min():g}, {v.max():g}], {f['transient']} transient + "
        f"{f['record']} section points, 3 IC sets; eq. (27) law to {f['law_rel_error']:.1e}"
    )
    ok &= f["law_rel_error"] < 1e-12
    return (text, *verdict_of(ok, ctx, partial=f["law_rel_error"] < 1e-12))


def c_27(R, ctx):
    """rotorjax's fixed-rotor path is eq. (27) as printed, to rounding."""
    e = R["fig6"]["law_rel_error"]
    return (
        f"fixed_rotor_path vs eq. (27): max relative error {e:.1e}",
        *verdict_of(e < 1e-12, ctx),
    )

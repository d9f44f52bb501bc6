"""Fig. 6: the bifurcation sweep of the shipped example ``fig6`` along eq. (27), and the checks
of what section 5 says of each range of r and each initial-condition set S1-S3.

The paper's S2 and S3 are lost from the text (the example's are a search's guesses), so where
S2 or S3 misses the stated motion, the stage also runs a seeded set of random initial states
at that r: if some of them reach the stated motion, the paper's claim is about an attractor
that exists there, and what decides it is the lost initial state (verdict
:data:`~.verdicts.UNDETERMINED`); only where none does is it a disagreement."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax import paper
from rotorjax.paper import EQ27_REFERENCE, FIG6_CYCLES, FIG6_R

from .common import save
from .verdicts import NOT_CHECKED, UNDETERMINED, verdict_of

#: The initial-condition sets the text does not give (the example's are a search's guesses).
LOST_ICS = ("S2", "S3")
#: How many random initial states test a lost set's miss, their seed, and their box: each
#: component uniform in [-RANDOM_BOX, RANDOM_BOX], which spans the given S1 (rest) and the
#: guessed S2, S3 (components up to 1).
RANDOM_STARTS, RANDOM_SEED, RANDOM_BOX = 24, 27, 1.0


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
    result = dict(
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
    result["starts"] = _random_starts(spec, _lost_misses(result), out)
    if result["starts"]["values"]:
        result["files"].append("fig6_starts.h5")
    return result


def _lost_misses(f: dict) -> list[float]:
    """The values of r where a lost set (S2, S3) misses the motion a Fig. 6 claim states for
    it: every claim's check says where (its ``lost_misses``)."""
    from .claims import CLAIMS  # the claims import this module

    misses = set()
    for claim in CLAIMS:
        if "fig6" in claim.stages and hasattr(claim.check, "lost_misses"):
            misses |= claim.check.lost_misses(f)
    return sorted(misses)


def _random_starts(spec: dict, values: list[float], out: Path) -> dict:
    """:data:`RANDOM_STARTS` seeded random initial states at each of ``values`` (the sweep's
    spec and cycles otherwise): their labels and sections, by value of r."""
    if not values:
        return dict(values=[], labels=[], section=np.zeros((0, RANDOM_STARTS, 0, 4)))
    rng = np.random.default_rng(RANDOM_SEED)
    states = rng.uniform(-RANDOM_BOX, RANDOM_BOX, size=(RANDOM_STARTS, 4))
    spec = json.loads(json.dumps(spec))
    spec["sweep"]["values"] = [float(v) for v in values]
    spec["initial_conditions"] = {f"R{j:02d}": [float(x) for x in s] for j, s in enumerate(states)}
    spec["title"] = f"Fig. 6: {RANDOM_STARTS} random initial states where S2 or S3 misses"
    sweep = rj.run_sweep(spec, str(out / "fig6_starts.h5"), force=True)
    motion, period = np.asarray(sweep.motion[0]), np.asarray(sweep.period[0])
    labels = [
        [rj.motion_label(m, p) for m, p in zip(mv, pv, strict=True)]
        for mv, pv in zip(motion, period, strict=True)
    ]
    return dict(
        values=[float(v) for v in values], labels=labels, section=np.asarray(sweep.section[0])
    )


def _f6(R):
    """The sweep's results, its values of r, and the index of each IC set."""
    f = R["fig6"]
    return f, np.asarray(f["values"]), {n: i for i, n in enumerate(f["ic"])}


def _label6(f, v, i):
    """The motion label of IC set ``i`` at the ``v``-th value of r."""
    return rj.motion_label(f["motion"][v][i], f["period"][v][i])


def _same(f, v, a, b, tol=0.05) -> bool:
    """Whether two IC sets reached the same attractor at the ``v``-th r (:func:`_same_set`)."""
    return _same_set(f["section"][v, a], f["section"][v, b], tol)


def _same_set(sa, sb, tol=0.05) -> bool:
    """Whether two section records are of the same attractor: every recent point of ``sa``
    lies within ``tol`` (relative to the size of ``sb``'s section) of ``sb``'s points."""
    sa, sb = np.asarray(sa), np.asarray(sb)
    scale = max(float(np.ptp(sb, axis=0).max()), 1e-3 * max(1.0, float(np.abs(sb).max())))
    d = np.min(np.max(np.abs(sa[-16:, None, :] - sb[None, :, :]), axis=-1), axis=1)
    return bool(np.max(d) <= tol * scale + 1e-6)


class RangeCheck:
    """A Fig. 6 claim over ``lo <= r <= hi`` (``lo < r`` with ``lo_open``, the values
    ``except_r`` left out): each IC set of ``ics`` has a label that satisfies ``expect``, the
    same attractor as the set ``same_as`` and another than ``differ_from``.

    Called as ``check(results, ctx) -> (produced, verdict, why)``. Where a lost set (S2, S3)
    misses, the random starts at that r (the stage's ``starts``, run where
    :meth:`lost_misses` says) decide between :data:`~.verdicts.UNDETERMINED` (some reach the
    stated motion) and a disagreement (none does)."""

    def __init__(
        self, lo, hi, ics, expect, *, lo_open=False, same_as=None, differ_from=None, except_r=()
    ):
        self.lo, self.hi, self.ics, self.expect, self.lo_open = lo, hi, ics, expect, lo_open
        self.same_as, self.differ_from, self.except_r = same_as, differ_from, except_r

    def selected(self, values) -> list[int]:
        """The indices of the values of r the claim is about."""
        lo, hi = self.lo, self.hi
        return [
            k
            for k, r in enumerate(values)
            if (lo < r if self.lo_open else lo <= r)
            and r <= hi + 1e-9
            and round(r, 4) not in self.except_r
        ]

    def lane_ok(self, f, k, idx, lab, section, given_only=False) -> bool:
        """Whether a lane with label ``lab`` and ``section`` at the ``k``-th r is as stated;
        ``given_only``: compare with the sets the text gives only (a random start cannot be a
        lost set, but may be the attractor one reached)."""
        ok = self.expect(lab)
        for other, want in ((self.same_as, True), (self.differ_from, False)):
            if other is not None and not (given_only and other in LOST_ICS):
                ok = ok and _same_set(section, f["section"][k, idx[other]]) == want
        return bool(ok)

    def misses(self, f) -> list[tuple[int, str]]:
        """``(k, ic)`` of every lane not as stated."""
        idx = {n: i for i, n in enumerate(f["ic"])}
        return [
            (k, ic)
            for k in self.selected(np.asarray(f["values"]))
            for ic in self.ics
            if not self.lane_ok(f, k, idx, _label6(f, k, idx[ic]), f["section"][k, idx[ic]])
        ]

    def lost_misses(self, f) -> set[float]:
        """The values of r where a lost set (S2, S3) is not as stated."""
        values = np.asarray(f["values"])
        return {float(values[k]) for k, ic in self.misses(f) if ic in LOST_ICS}

    def stated(self) -> str:
        """The stated motion, in words."""
        text = getattr(self.expect, "label", "the stated motion")
        if self.same_as is not None and self.same_as not in LOST_ICS:
            text += f" coinciding with {self.same_as}"
        if self.differ_from is not None and self.differ_from not in LOST_ICS:
            text += f" distinct from {self.differ_from}"
        return text

    def reached(self, f, k, idx) -> tuple[int, int, list[str]] | None:
        """``(reaching, tried, given)``: the random starts at the ``k``-th r that reach the
        stated motion, and the sets the text gives (S1) that reach it themselves (they are
        initial states too); None where no random start was run at that r."""
        starts, r = f.get("starts") or {}, float(np.asarray(f["values"])[k])
        js = [j for j, v in enumerate(starts.get("values", ())) if abs(v - r) < 1e-9]
        if not js:
            return None
        labels, sections = starts["labels"][js[0]], starts["section"][js[0]]
        n = sum(
            self.lane_ok(f, k, idx, lab, sections[i], given_only=True)
            for i, lab in enumerate(labels)
        )
        given = [
            ic
            for ic in f["ic"]
            if ic not in LOST_ICS
            and self.lane_ok(
                f, k, idx, _label6(f, k, idx[ic]), f["section"][k, idx[ic]], given_only=True
            )
        ]
        return n, len(labels), given

    def __call__(self, R, ctx):
        f, values, idx = _f6(R)
        sel = self.selected(values)
        if not sel:
            return (f"no r in [{self.lo}, {self.hi}] in this run", NOT_CHECKED, "reduced r values")
        missed = self.misses(f)
        total = len(sel) * len(self.ics)
        parts = [
            f"r={values[k]:g} {ic}: {_label6(f, k, idx[ic])}{' (x)' if (k, ic) in missed else ''}"
            for k in sel
            for ic in self.ics
        ]
        text = f"{total - len(missed)}/{total} as stated: " + "; ".join(parts)
        if not missed:
            return text, *verdict_of(True, ctx)
        return self._judge_misses(f, values, idx, missed, total, text, ctx)

    def _judge_misses(self, f, values, idx, missed, total, text, ctx):
        """The verdict where some lanes miss: undetermined if every miss is of a lost set and
        random starts reach the stated motion at its r, else partly or disagrees."""
        ks = sorted({k for k, ic in missed if ic in LOST_ICS})
        reach = {k: self.reached(f, k, idx) for k in ks}
        if ks:
            text += "; random starts: " + "; ".join(
                _reach_text(values[k], reach[k], self.stated()) for k in ks
            )
        if all(ic in LOST_ICS and _reachable(reach[k]) for k, ic in missed):
            sets = "/".join(sorted({ic for _, ic in missed}))
            where = ", ".join(f"{values[k]:g}" for k in ks)
            why = (
                f"the stated motion exists at r = {where} (other initial states reach it); "
                f"which attractor the paper's {sets} reached is not in the text"
            )
            if ctx["mode"] != "full":
                why += f"; reduced size (--{ctx['mode']}): shorter horizons"
            return text, UNDETERMINED, why
        lost = any(ic in LOST_ICS for ic in self.ics) or self.same_as in LOST_ICS
        verdict, why = verdict_of(False, ctx, partial=len(missed) <= 0.5 * total, lost_ics=lost)
        none_reach = [
            f"{values[k]:g}" for k in ks if reach[k] is not None and not _reachable(reach[k])
        ]
        if none_reach:
            why = f"no random initial state reaches it at r = {', '.join(none_reach)}; " + why
        return text, verdict, why


def _reachable(reach) -> bool:
    """Whether some initial state (a random start or a set the text gives) reaches it."""
    return reach is not None and (reach[0] > 0 or bool(reach[2]))


def _reach_text(r, reach, stated: str) -> str:
    """``"r=8.5: 5 of 24 reach quasi-periodic"`` (and the given sets that reach it)."""
    if reach is None:
        return f"r={r:g}: none run"
    n, tried, given = reach
    also = f" ({', '.join(given)} itself does)" if given else ""
    return f"r={r:g}: {n} of {tried} reach {stated}{also}"


def range_check(lo, hi, ics, expect, **kw) -> RangeCheck:
    """A Fig. 6 claim over a range of r (:class:`RangeCheck`)."""
    return RangeCheck(lo, hi, ics, expect, **kw)


def is_label(label):
    """The test that a motion label is ``label`` (its ``label``: the stated motion)."""

    def test(lab) -> bool:
        return lab == label

    test.label = label
    return test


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

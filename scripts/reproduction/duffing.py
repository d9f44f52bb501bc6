"""Section 4: Ueda's Duffing equations (21)-(22) at the points (23), (24) and at Ueda's high
forcing, and the exact equations (11) at case (26) for three values of mu."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax.paper import CASE_26, EQ23, EQ24, UEDA_B1

from .common import SETTINGS
from .verdicts import fmt_counts, verdict_of

#: Initial states for the Duffing checks (the paper gives none): rest and eight on a grid.
DUFFING_STATES = np.array(
    [[0.0, 0.0, 0.0, 0.0]] + [[0.0, 0.0, v, w] for v in (-1.0, -0.5, 0.5, 1.0) for w in (-0.5, 0.5)]
)


def stage_duffing(out: Path, size: dict) -> dict:
    """Section 4: Ueda's Duffing equations (21)-(22) (model ``high_speed``) at (23), (24), at
    the same B1 with no B0 (eq. (21) alone, by symmetry) and at a high B1 (Ueda's chaos,
    B1 = 7.5, h = 0.05), each from the nine ``DUFFING_STATES``; and the exact equations (11)
    at case (26), from rest, for three values of mu."""
    transient, record = size["check_cycles"]
    rows = {
        "eq23": EQ23,
        "eq24": EQ24,
        "eq21_B1_0.16": dict(EQ23, B0=0.0),
        "eq21_B1_7.5": dict(EQ23, B0=0.0, B1=UEDA_B1),
    }
    params = rj.Params(**{k: np.array([[c[k]] for c in rows.values()]) for k in CASE_26})
    kw = dict(transient_cycles=transient, record_cycles=record, lyapunov="largest")
    an = rj.analyse("high_speed", params, DUFFING_STATES[None], **kw)  # (4, 9)
    labels = np.asarray(an.labels)
    lam = np.asarray(an.lyapunov)[..., 0]
    res = {}
    for i, k in enumerate(rows):
        names, counts = np.unique(labels[i], return_counts=True)
        res[k] = dict(
            counts={str(a): int(b) for a, b in zip(names, counts, strict=True)},
            num_chaotic=int(np.sum(lam[i] > SETTINGS.chaos_threshold)),
            num_states=int(lam.shape[1]),
            lyapunov=float(np.nanmax(lam[i])),
        )
    mus = [100.0, float(rj.DEFAULT_MU), 5000.0]
    p = rj.Params(**CASE_26, mu=np.array(mus))
    ex = rj.analyse("exact", p, np.zeros((len(mus), 4)), **kw)
    co = rj.analyse("coupled", rj.Params(**CASE_26), np.zeros(4), **kw)
    res["exact"] = [
        dict(mu=m, label=str(ex.labels[i]), lyapunov=float(ex.lyapunov[i, 0]))
        for i, m in enumerate(mus)
    ]
    res["coupled"] = dict(label=str(co.labels), lyapunov=float(co.lyapunov[0]))
    res["cycles"] = (transient, record)
    res["files"] = []
    return res


def duffing_check(key):
    """The check that eq. (22) at the point ``key`` of :func:`stage_duffing` is chaotic from
    at least one of the ``DUFFING_STATES``."""

    def check(R, ctx):
        d = R["duffing"][key]
        lam, n, k = d["lyapunov"], d["num_states"], d["num_chaotic"]
        text = (
            f"chaotic from {k} of {n} initial states ({fmt_counts(d['counts'])}); "
            f"largest lambda1 = {lam:+.4f} 1/tau"
        )
        close = abs(lam - SETTINGS.chaos_threshold) < 0.005
        return (text, *verdict_of(k > 0, ctx, close=close, no_ics=len(DUFFING_STATES)))

    return check


def c_eq21(R, ctx):
    """Eq. (21) alone: regular at the small B1 of (23)-(24), chaotic at Ueda's high B1."""
    lo, hi = R["duffing"]["eq21_B1_0.16"], R["duffing"]["eq21_B1_7.5"]
    ok = lo["num_chaotic"] == 0 and hi["num_chaotic"] > 0
    text = (
        f"B1 = 0.16: chaotic from {lo['num_chaotic']} of {lo['num_states']} states "
        f"(largest lambda1 {lo['lyapunov']:+.4f}); B1 = 7.5: from {hi['num_chaotic']} "
        f"(largest lambda1 {hi['lyapunov']:+.4f})"
    )
    return (text, *verdict_of(ok, ctx))


def c_exact(R, ctx):
    """The exact equations (11) at case (26): chaotic like eq. (18), for every mu."""
    ex, co = R["duffing"]["exact"], R["duffing"]["coupled"]
    text = "; ".join(f"mu = {e['mu']:g}: {e['label']} ({e['lyapunov']:+.4f})" for e in ex)
    text += f"; eq. (18): {co['label']} ({co['lyapunov']:+.4f})"
    chaotic = [e["lyapunov"] > SETTINGS.chaos_threshold for e in ex]
    return (text, *verdict_of(all(chaotic), ctx, partial=any(chaotic)))

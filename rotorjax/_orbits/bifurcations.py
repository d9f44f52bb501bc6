"""Bifurcations on a branch: detected between consecutive points, located, labelled.

Between two corrected points the test functions of :meth:`BranchPoint.tests` are compared;
each one that changes sign is located by regula falsi (Illinois) along the chord, every trial
point corrected on the hyperplane normal to the chord, and labelled:

- the turn ``dlam/ds`` changes sign: a ``fold`` (with ``det(DP^n - I)``), or a
  ``branch_point`` without it; a period-``n`` branch that turns where it has collapsed onto
  an orbit of period ``d = n/2`` *ends* at a ``period_doubling`` of that orbit, reported with
  the multipliers of the period-``d`` orbit (solved at fixed ``lam``);
- ``det(DP^n - I)`` alone: a ``branch_point``;
- ``det(DP^n + I)``: a ``period_doubling``;
- the bialternate product ``prod_{i<j} (mu_i mu_j - 1)`` with the critical pair complex and
  on the unit circle: a ``neimark_sacker`` point.
"""

from __future__ import annotations

import numpy as np

from .branch import BifurcationPoint
from .corrector import BranchPoint, Corrector
from .floquet import BRANCH_POINT, FOLD, NEIMARK_SACKER, PERIOD_DOUBLING, is_real
from .phases import COLLAPSE_TOL, collapsed


def _locate(
    solver: Corrector, a: BranchPoint, b: BranchPoint, test: str, loc_tol: float, max_eval: int
):
    """Regula falsi (Illinois) on a test function along the chord between ``a`` and ``b``.

    Points between are corrected on the hyperplane through ``a + theta (b - a)`` normal to the
    chord. Returns the located point (with tangent) or ``None``.
    """
    chord = b.z - a.z
    length = float(np.linalg.norm(chord))
    normal = chord / length
    fa, fb = a.tests()[test], b.tests()[test]
    ta, tb = 0.0, 1.0
    best = None
    side = 0
    for _ in range(max_eval):
        theta = (ta * fb - tb * fa) / (fb - fa) if fb != fa else 0.5 * (ta + tb)
        if not (ta < theta < tb):
            theta = 0.5 * (ta + tb)
        p, _ = solver.correct(a.z + theta * chord, normal)
        if p is None:
            return best
        p.tangent = solver.tangent(p, chord)
        f = p.tests()[test]
        best = p
        if (tb - ta) * length < loc_tol or f == 0.0:
            break
        if np.sign(f) == np.sign(fa):
            ta, fa = theta, f
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            tb, fb = theta, f
            if side == 1:
                fa *= 0.5
            side = 1
        if abs(theta - ta) * length < loc_tol and abs(tb - theta) * length < loc_tol:
            break
    return best


def _sub_orbit(solver: Corrector, state, lam, d):
    """The period-``d`` orbit at ``lam`` (Newton at fixed ``lam`` from ``state``), or ``None``."""
    sub = Corrector(solver.field, solver.path, d, solver.cfg, solver.tol, solver.max_iter)
    return sub.solve_fixed(np.concatenate([state, [lam]]))


def located(solver, a, b, test: str, loc_tol: float):
    """The zero of ``test`` between ``a`` and ``b`` (branch or curve points, with their
    solver) by regula falsi or, where a corrector there fails (near a singular point of the
    system), the one of ``a``, ``b`` nearer to it: a detected sign change is never dropped,
    only located less accurately."""
    p = _locate(solver, a, b, test, loc_tol, 40)
    return p if p is not None else min((a, b), key=lambda q: abs(q.tests()[test]))


def collapse_point(solver: Corrector, p: BranchPoint, index: int) -> BifurcationPoint:
    """Where a period-``n`` branch ends on the orbit of period ``d = n/2`` it is born from:
    a ``period_doubling`` of that orbit, with its multipliers (solved at fixed ``lam``)."""
    _, d = p.subperiod_distance()
    sub = _sub_orbit(solver, p.z[:4], p.lam, d)
    return BifurcationPoint(
        kind=PERIOD_DOUBLING,
        value=p.lam,
        state=sub.z[:4] if sub is not None else p.z[:4],
        period=d,
        multipliers=sub.multipliers if sub is not None else p.multipliers,
        index=index,
        test=p.tests()["turn"],
        ends_branch=True,
    )


def locate_collapse(solver: Corrector, a: BranchPoint, b: BranchPoint, index: int, loc_tol):
    """The collapse between ``a`` and ``b`` (a step that crossed it) located where the turn
    ``dlam/ds`` changes sign, as a :func:`collapse_point`; ``None`` where it cannot be located
    there (the corrector fails near the singular point, or the located point is not
    collapsed)."""
    if np.sign(a.tests()["turn"]) == np.sign(b.tests()["turn"]):
        return None
    p = _locate(solver, a, b, "turn", loc_tol, 40)
    scale = 1.0 + float(np.abs(b.z).max())
    if p is None or not collapsed(p.z[:4], p.orbit, p.n, scale):
        return None
    return collapse_point(solver, p, index)


def detect(solver: Corrector, a: BranchPoint, b: BranchPoint, index: int, loc_tol: float):
    """Locate and label the bifurcations between two consecutive branch points."""
    ta, tb = a.tests(), b.tests()
    changed = {k for k in ta if np.sign(ta[k]) != np.sign(tb[k])}
    out = []
    scale = 1.0 + float(np.abs(b.z).max())
    if "turn" in changed:
        p = located(solver, a, b, "turn", loc_tol)
        dist, _ = p.subperiod_distance()
        if collapsed(p.z[:4], p.orbit, p.n, scale):
            return [collapse_point(solver, p, index)]
        kind = FOLD if "fold" in changed or dist >= COLLAPSE_TOL * scale else BRANCH_POINT
        out.append(_bif(kind, p, solver.n, index, "turn"))
    elif "fold" in changed:
        p = located(solver, a, b, "fold", loc_tol)
        out.append(_bif(BRANCH_POINT, p, solver.n, index, "fold"))
    if "pd" in changed:
        p = located(solver, a, b, "pd", loc_tol)
        out.append(_bif(PERIOD_DOUBLING, p, solver.n, index, "pd"))
    if "ns" in changed:
        p = _locate(solver, a, b, "ns", loc_tol, 40)
        if p is not None:
            mu = p.multipliers
            crit = mu[np.argsort(np.abs(np.abs(mu) - 1.0))[:2]]
            if not np.any(is_real(crit, 1e-6)) and abs(abs(crit[0]) - 1.0) < 1e-3:
                out.append(_bif(NEIMARK_SACKER, p, solver.n, index, "ns"))
    return sorted(out, key=lambda bp: bp.index)


def _bif(kind, p: BranchPoint, n, index, test) -> BifurcationPoint:
    return BifurcationPoint(
        kind=kind,
        value=p.lam,
        state=p.z[:4],
        period=n,
        multipliers=p.multipliers,
        index=index,
        test=p.tests()[test],
    )

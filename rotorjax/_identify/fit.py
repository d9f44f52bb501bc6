"""The least-squares fit: its settings, one Levenberg-Marquardt solve and one Gauss-Newton
covariance, shared by the trajectory fit (:func:`rotorjax.identify`) and the feature fit
(:func:`rotorjax.identify_features`).

**Why Levenberg-Marquardt (optimistix) and not an optax optimiser.** The problem is a small
nonlinear least-squares problem: a handful of parameters (damping, tension, unbalance, the
initial state), thousands of residuals. Levenberg-Marquardt uses that structure: its
Gauss-Newton model of the curvature converges in tens of iterations without a learning rate,
its trust region copes with the ill-scaled start, and the same Jacobian gives the Gauss-Newton
covariance, hence the standard errors. First-order optax optimisers would need thousands of
steps and tuning, and no covariance. The Jacobian is built in forward mode (``jac="fwd"``,
``diffrax.ForwardMode``): one Jacobian-vector product per parameter, cheap for a few
parameters, and free of the checkpointing of reverse mode.

**Degrees of freedom.** The residual variance is ``s^2 = |r|^2 / (n - k)``: ``n`` the
observations (data residuals, plus the joins of a multiple-shooting fit, each of which
removes one of the segment states' parameters), ``k`` the rank of the Jacobian, the number of
parameter directions the data determine. For a fit whose parameters are all identifiable
``k`` is the number of fitted parameters (``n_data - n_free`` for a trajectory fit,
``n_features - n_free`` for a feature fit); an exact degeneracy (``zeta_e`` and ``zeta_i`` of
a free decay) fits one parameter fewer, and the combination the data do determine gets the
error of the merged parameter's fit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import SOLVERS
from .noise import toeplitz_product


class FitSettings(eqx.Module):
    """How a fit solves: the ODE solve inside it and the Levenberg-Marquardt termination.

    **Arguments:**

    - ``solver``: a diffrax solver name of :data:`rotorjax._engine.SOLVERS` (``"tsit5"``);
    - ``rtol``, ``atol``: the ODE solve's tolerances (``1e-8``, ``1e-10``);
    - ``max_ode_steps``: the ODE solve's step budget (``100_000``);
    - ``fit_rtol``, ``fit_atol``: Levenberg-Marquardt's relative and absolute tolerances
      (``1e-6`` each);
    - ``max_iterations``: Levenberg-Marquardt's iteration budget (``200``).

    **Raises:** ``ValueError`` for an unknown solver, a tolerance that is not a positive
    finite number, or a budget that is not a positive integer.
    """

    solver: str = eqx.field(default="tsit5", static=True)
    rtol: float = eqx.field(default=1e-8, static=True)
    atol: float = eqx.field(default=1e-10, static=True)
    max_ode_steps: int = eqx.field(default=100_000, static=True)
    fit_rtol: float = eqx.field(default=1e-6, static=True)
    fit_atol: float = eqx.field(default=1e-6, static=True)
    max_iterations: int = eqx.field(default=200, static=True)

    def __check_init__(self):
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}: choose one of {', '.join(SOLVERS)}")
        for name in ("rtol", "atol", "fit_rtol", "fit_atol"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        for name in ("max_ode_steps", "max_iterations"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v > 0):
                raise ValueError(f"{name} must be a positive integer, got {v!r}")


class Solution(NamedTuple):
    """What :func:`levenberg_marquardt` found (traced arrays)."""

    theta: jax.Array  # the estimate, natural units
    jac: jax.Array  # (N, P) the residual's Jacobian in the optimiser's coordinates
    dmap: jax.Array  # (P, P) the Jacobian of the map z -> theta
    steps: jax.Array  # iterations taken
    converged: jax.Array  # the solver met its tolerances


def levenberg_marquardt(
    residual: Callable, to_natural: Callable, z0, settings: FitSettings
) -> Solution:
    """Minimise ``|residual(to_natural(z))|^2`` from ``z0`` (traceable, one start).

    **Arguments:** ``residual`` maps natural parameters to the residual vector; ``to_natural``
    maps the optimiser's coordinates ``z`` to them (the transforms); ``z0`` the start;
    ``settings`` the tolerances and the iteration budget. Non-finite residuals (a diverged
    solve) read as ``1e6``, so the trust region steps back.

    **Returns:** a :class:`Solution`, with the Jacobians at the optimum for
    :func:`gauss_newton`.
    """
    import optimistix as optx  # imported where used: commands that do not fit start without it

    solver = optx.LevenbergMarquardt(rtol=settings.fit_rtol, atol=settings.fit_atol)

    def fn(z, _):
        r = residual(to_natural(z))
        return jnp.where(jnp.isfinite(r), r, 1e6)

    sol = optx.least_squares(
        fn,
        solver,
        z0,
        options={"jac": "fwd"},
        max_steps=settings.max_iterations,
        throw=False,
    )
    theta = to_natural(sol.value)
    jac = jax.jacfwd(lambda z: residual(to_natural(z)))(sol.value)
    dmap = jax.jacfwd(to_natural)(sol.value)
    ok = sol.result == optx.RESULTS.successful
    return Solution(theta, jac, dmap, sol.stats["num_steps"], ok)


#: A direction of the scaled Jacobian whose singular value is below this fraction of the
#: largest is one the data do not determine (forward-mode Jacobians of an exact degeneracy,
#: such as zeta_e and zeta_i at omega = 0, read ~1e-15; the weakest identifiable directions
#: of the rig's fits ~1e-5).
NULL_TOL = 1e-8


class GaussNewton(eqx.Module):
    """The result of :func:`gauss_newton`."""

    covariance: np.ndarray
    stderr: np.ndarray
    identifiable: np.ndarray
    condition_number: float
    null_space: np.ndarray  # (k, P) rows in natural units (largest weight 1)
    pinv_covariance: np.ndarray  # finite: valid for combinations the null space does not touch


def _meat(Js, s2: float, groups) -> np.ndarray:
    """``J^T Sigma J`` of the sandwich: each group ``(rows, noise)`` of rows (one channel, in
    time order) with the Toeplitz covariance of its :class:`~.noise.NoiseModel` (its
    ``variance`` relative to the residual's mean square, times ``s2``), the other rows white
    with variance ``s2``."""
    white = np.ones(Js.shape[0], bool)
    out = np.zeros((Js.shape[1], Js.shape[1]))
    for rows, model in groups:
        rows = np.asarray(rows, int)
        white[rows] = False
        J = Js[rows]
        out += J.T @ toeplitz_product(s2 * model.autocovariance(len(rows)), J)
    return out + s2 * Js[white].T @ Js[white]


def gauss_newton(
    jac, dmap, theta, residual, n_observations: int, tol: float = NULL_TOL, noise=None
) -> GaussNewton:
    """The Gauss-Newton covariance of a least-squares fit, honest about rank, and under
    correlated noise its sandwich form.

    **Arguments:** ``jac`` ``(N, P)`` the residual's Jacobian in the optimiser's coordinates
    ``z``; ``dmap`` ``(P, P)`` the Jacobian of the map ``z -> theta`` (diagonal: each
    parameter its own transform); ``theta`` ``(P,)`` the estimate; ``residual`` the
    residual (``N``, or its first rows); ``n_observations`` the observations behind it (see
    the module docstring: the residual's degrees of freedom are ``n_observations - rank``,
    ``s^2 = |r|^2 / dof``, ``NaN`` when ``dof <= 0``); ``tol`` the relative singular value
    below which a direction is not determined; ``noise``: ``None`` (white noise: ``s^2
    (J^T J)^-1``) or ``[(rows, NoiseModel), ...]``, the rows of ``jac`` of each channel in
    time order with its noise model, whose ``variance`` is taken relative (1: the residual's
    ``s^2``): the covariance is then the sandwich ``A^+ J^T Sigma J A^+`` (``A = J^T J``,
    ``Sigma`` the noise models' Toeplitz covariance; :mod:`.noise`).

    The Jacobian is taken to relative units, ``J_s = J_z diag(|theta| / dtheta/dz)``, and
    decomposed, ``J_s = U S V^T``. Directions with ``S_i < tol S_max`` are the null space:
    the data do not determine them, and every parameter with a component along one gets an
    infinite standard error (not the truncated or negative variance a plain inverse gives).
    The covariance ``s^2 V S^-2 V^T`` is taken over the other directions, so combinations
    orthogonal to the null space keep finite errors.

    **Returns:** a :class:`GaussNewton`: the covariance in natural units (``inf`` rows and
    columns for the unidentifiable parameters), standard errors, the per-parameter mask, the
    condition number ``S_max / S_min`` and the null directions (all ``NaN`` when the scaled
    Jacobian is not finite).
    """
    jac, dmap, theta = (np.asarray(a, float) for a in (jac, dmap, theta))
    r = np.asarray(residual, float)
    P = theta.shape[0]
    d = np.diag(dmap).copy()
    scale = np.where(np.abs(theta) > 1e-12, np.abs(theta), 1.0)
    with np.errstate(all="ignore"):
        col = scale / np.where(d != 0, d, np.nan)
        Js = jac * col[None, :]
    if not np.all(np.isfinite(Js)):
        nan = np.full((P, P), np.nan)
        return GaussNewton(
            nan, np.full(P, np.nan), np.zeros(P, bool), math.nan, np.zeros((0, P)), nan
        )
    # only V is used: the thin SVD (an (N, N) U for thousands of samples costs seconds)
    _, S, Vt = np.linalg.svd(Js, full_matrices=Js.shape[0] < P)
    S = np.concatenate([S, np.zeros(max(0, P - S.shape[0]))])
    keep = S > tol * S[0] if S[0] > 0 else np.zeros(P, bool)
    dof = int(n_observations) - int(np.sum(keep))
    s2 = float(r @ r) / max(dof, 1) if dof > 0 else math.nan
    cond = float(S[0] / S[keep][-1]) if keep.all() else math.inf
    V = Vt.T
    a_inv = (V[:, keep] / S[keep] ** 2) @ V[:, keep].T
    cov_s = a_inv * s2 if noise is None else a_inv @ _meat(Js, s2, noise) @ a_inv
    null = V[:, ~keep].T  # rows: null directions in scaled units
    in_null = np.any(np.abs(null) > 1e-6, axis=0) if null.size else np.zeros(P, bool)
    pinv = cov_s * scale[:, None] * scale[None, :]
    cov = pinv.copy()
    cov[in_null, :] = np.inf
    cov[:, in_null] = np.inf
    err = np.sqrt(np.clip(np.diag(cov), 0, None))
    err[in_null] = np.inf
    null_nat = null * scale[None, :]
    if null_nat.size:
        null_nat = null_nat / np.max(np.abs(null_nat), axis=1, keepdims=True)
    return GaussNewton(cov, err, ~in_null, cond, null_nat, pinv)


def _expression(w, names) -> str:
    """``w`` (weights over ``names``, zero where absent) as ``a + 0.31 b - c``."""
    terms = []
    for k in np.flatnonzero(w):
        c = w[k]
        coef = f"{abs(c):.3g} " if f"{abs(c):.3g}" != "1" else ""
        terms.append(("- " if c < 0 else "+ ") + coef + names[k])
    return " ".join(terms).removeprefix("+ ")


def _combination(w, theta, cov, kind: str, parameter: str | None) -> dict:
    var = float(w @ cov @ w)
    return {
        "kind": kind,
        "parameter": parameter,
        "value": float(w @ theta[: w.shape[0]]),
        "stderr": math.sqrt(var) if var >= 0 else math.nan,
    }


def determined_combinations(gn: GaussNewton, theta, names) -> tuple:
    """What the data determine among the parameters of one null direction of two: for a null
    direction ``(a, b)`` of parameters ``i, j`` (natural units) the combination
    ``b theta_i - a theta_j`` up to scale, printed ``zeta_e + zeta_i`` when ``a = -b``, with
    its value and standard error (from the pseudo-inverse covariance).

    **Returns:** a tuple of ``{"kind": "exact", "parameter": None, "expression", "value",
    "stderr"}``, one per such direction.
    """
    out = []
    theta = np.asarray(theta, float)
    cov = np.asarray(gn.pinv_covariance)
    for v in np.asarray(gn.null_space):
        idx = np.flatnonzero(np.abs(v) > 1e-6)
        if len(idx) != 2 or max(idx) >= len(names):
            continue
        i, j = idx
        w = np.zeros_like(v)
        w[i], w[j] = -v[j], v[i]
        w = w / np.max(np.abs(w))
        if w[i] < 0:
            w = -w
        combo = _combination(w, theta, cov, "exact", None)
        out.append({"expression": _expression(w[: len(names)], names), **combo})
    return tuple(out)


#: A free parameter whose standard error exceeds this fraction of its estimate is practically
#: unidentifiable: its 2-sigma interval contains zero, so the record does not tell the
#: parameter from its absence (Raue et al. 2009 call a parameter practically unidentifiable
#: when its confidence interval is unbounded or spans its range). The condition number is
#: not the flag: it depends on the units and on every other parameter, and a parameter can be
#: well determined in an ill-conditioned fit; it is reported beside the flag.
REL_STDERR_LIMIT = 0.5
#: A partner enters a determined combination when its term moves the combination by at least
#: this fraction of the flagged parameter's own error.
PARTNER_SHARE = 0.1


def practical_combinations(gn: GaussNewton, theta, names, flagged) -> tuple:
    """What the data do determine about each practically unidentifiable parameter ``i``: the
    combination ``theta_i + sum_j c_j theta_j`` of least variance, ``c = F_i / F_ii`` (the row
    of the Fisher matrix ``F``, the inverse of the finite covariance): the best-determined
    direction with unit weight on ``theta_i``, its error ``1 / sqrt(F_ii)``, the conditional
    error of ``theta_i``. Partners whose term moves it by less than :data:`PARTNER_SHARE` of
    ``theta_i``'s error, and the parameters the caller did not name, are dropped (the stated
    error is that of the combination as printed; where what is left is no better determined
    than ``theta_i`` itself, ``theta_i`` alone is given). A combination of ``theta_i`` alone
    says that the record hardly depends on it among the named parameters (not that it trades
    off with one of them).

    **Returns:** a tuple of ``{"kind": "practical", "parameter", "expression", "value",
    "stderr"}``, one per flagged parameter.
    """
    theta = np.asarray(theta, float)
    cov = np.asarray(gn.pinv_covariance)
    ok = np.asarray(gn.identifiable, bool)
    err = np.sqrt(np.clip(np.diag(cov), 0, None))
    scale = np.where(err > 0, err, 1.0)
    idx = np.flatnonzero(ok)
    fisher = np.linalg.pinv(cov[np.ix_(idx, idx)] / np.outer(scale[idx], scale[idx]))
    out = []
    for name in flagged:
        i = list(names).index(name)
        k = int(np.flatnonzero(idx == i)[0])
        c = np.zeros(theta.shape[0])
        c[idx] = fisher[k] / fisher[k, k] * scale[i] / scale[idx]
        share = np.abs(c) * err / err[i]
        c[(share < PARTNER_SHARE) | (np.arange(c.shape[0]) >= len(names))] = 0.0
        c[i] = 1.0
        if not float(c @ cov @ c) < err[i] ** 2:  # the dropped terms carried it: none better
            c = np.eye(theta.shape[0])[i]
        combo = _combination(c, theta, cov, "practical", name)
        out.append({"expression": _expression(c[: len(names)], names), **combo})
    return tuple(out)


def identifiability(gn: GaussNewton, theta, names, exempt=()) -> dict:
    """The :class:`rotorjax.FitResult` fields of a Gauss-Newton analysis (``stderr``,
    ``covariance``, ``identifiable``, ``condition_number``, ``null_space``, ``combinations``)
    for the free parameters ``names`` (the first ``len(names)`` of ``theta``).

    ``identifiable`` is false for a parameter the data do not determine (an infinite error)
    and for one whose relative error exceeds :data:`REL_STDERR_LIMIT` (practically
    unidentifiable: :func:`practical_combinations` says what is determined instead), except
    the names in ``exempt`` (the initial state and the phase, whose value 0 is no absence).
    """
    p = len(names)
    theta = np.asarray(theta, float)
    null = [
        {n: float(v[i]) for i, n in enumerate(names) if abs(v[i]) > 1e-6}
        for v in np.asarray(gn.null_space)
    ]
    finite = np.asarray(gn.identifiable, bool)
    with np.errstate(all="ignore"):
        rel = np.asarray(gn.stderr[:p]) / np.abs(theta[:p])
    flagged = [
        n for i, n in enumerate(names)
        if finite[i] and n not in exempt and not rel[i] <= REL_STDERR_LIMIT
    ]  # fmt: skip
    combos = determined_combinations(gn, theta, list(names))
    if flagged and np.all(np.isfinite(gn.pinv_covariance)):
        combos += practical_combinations(gn, theta, names, flagged)
    return dict(
        stderr={n: float(gn.stderr[i]) for i, n in enumerate(names)},
        covariance=np.asarray(gn.covariance)[:p, :p],
        identifiable={n: bool(finite[i]) and n not in flagged for i, n in enumerate(names)},
        condition_number=float(gn.condition_number),
        null_space=tuple(v for v in null if v),
        combinations=combos,
    )

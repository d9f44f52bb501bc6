"""Lyapunov exponents from the tangent dynamics of the same vector field (jax.linearize).

The tangent vectors ``Q`` obey ``Q' = J(tau, y) Q`` with ``J Q`` computed by forward-mode
differentiation of the model itself: no Jacobian is written by hand. State and tangents are
integrated together by the engine; once per forcing cycle ``Q`` is re-orthonormalised by a QR
decomposition and ``log |R_ii|`` accumulated (Benettin et al. 1980; Shimada and Nagashima
1979), the method of ref. [12] of the seed paper behind its Fig. 8.

The tangent basis starts from :func:`initial_basis`: ``k`` orthonormal columns drawn once from
a fixed seed, the same for every lane. A start along the coordinate axes (the identity) would
be wrong for any model whose equations split into independent blocks (``uncoupled``,
``high_speed``, a user model, the coupled one on an invariant plane): Gram-Schmidt never mixes
the blocks, so each exponent would be the largest of the block its start vector lies in. A
generic basis has a component along every Oseledets direction, so the ``j``-th column sees
the ``j``-th exponent of the whole system. The finite-time estimates are then sorted largest
first (nearly degenerate exponents can swap places over a finite record).

**Standard errors.** Each exponent is the mean of the per-cycle growth ``log |R_jj|`` over the
``K`` recorded cycles, and its standard error comes from the same record by batch means
(:func:`batch_means_stderr`): the record is cut into ``K // b`` blocks of
``b = ceil(sqrt(K))`` cycles, and the error of the mean is the scatter of the block means
over the square root of their number. The rule ``b ~ sqrt(K)`` makes the estimator consistent
for a correlated series whose correlations decay (Flegal and Jones 2010, Ann. Stat. 38: the
block grows with the record, the number of blocks too); the per-cycle growth of a chaotic
orbit decorrelates within a few cycles, far inside ``b = 45`` at ``K = 2000``. For a torus the
growth is a quasi-periodic function of the phase, its mean converges as ``1/K`` and block means
overstate its error (on the safe side: a zero exponent is not called positive). Measured at
``r = 3.5, he = 0.05, hi = 0, B0 = 0.08, B1 = 0.14`` (the chaotic set with a small exponent of
issue 34): see :data:`STDERR_CHECK`.

**The transient measure.** ``transient_max`` is the largest finite-time growth over windows of
the transient of the *whole* tangent space: the log of the largest singular value of the
window's propagator, per unit time. The run carries the full basis (``n`` tangent vectors)
through the transient, whatever ``num_exponents``, and multiplies the triangular factors of
the window's QR steps, ``R_w = R_c ... R_1``: the propagator is ``M = Q_end R_w Q_start^T`` with
orthogonal ``Q``, so ``sigma_max(M) = sigma_max(R_w)``. It does not depend on the tangent seed
(any orthonormal start gives the same singular values) nor on an orthogonal change of
coordinates (``M -> U M U^T``), unlike the growth of one tangent vector, which depended on the
direction it happened to have at the window's start (issue 34: over 12 seeds a Fig. 4b point
read 0.0105-0.0231). The record then continues with the ``num_exponents`` leading columns.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._engine import (
    TWO_PI,
    Integrator,
    Recording,
    Status,
    Trajectory,
    batch_lanes,
    check_cycles,
    check_output_memory,
    flatten_batch,
    init_lane,
    init_lanes,
    lane_mesh,
    lane_steps,
    map_chunks,
    mesh_devices,
    require_x64,
    run_lanes,
    run_segments,
    segmentable,
    shard_lanes,
    state_size,
    to_device,
)
from .._model import MODELS, Params, VectorField, get_model


class LyapunovResult(eqx.Module):
    """The Lyapunov exponents :func:`lyapunov` measured, for a batch of shape ``batch``.

    - ``exponents``: ``(*batch, k)`` the ``k`` largest exponents in units of ``1/tau``,
      averaged over the recorded cycles, largest first;
    - ``stderr``: ``(*batch, k)`` the standard error of each exponent, from the record's own
      per-cycle growth by batch means (:func:`batch_means_stderr`; NaN when the record has
      fewer than 4 cycles or the lane failed);
    - ``running``: ``(*batch, K, k)`` the running estimate after each recorded cycle, sorted
      largest first at every cycle (the convergence curve of the seed paper's Fig. 8), or
      ``None``;
    - ``transient``: ``(*batch, k)`` the finite-time exponents over the transient, largest
      first (NaN when there was none);
    - ``transient_max``: ``(*batch,)`` the largest finite-time growth of the whole tangent
      space over any window of ``window`` transient cycles, ``log sigma_max`` of the window's
      propagator per unit time (independent of the coordinates and of the tangent seed; see
      the module docstring): a chaotic transient shows as a positive value;
    - ``contraction``: ``(*batch,)`` the orbit-averaged phase-space contraction rate (the
      divergence of the vector field, ``-2 (he + hi)`` for the built-in models);
    - ``sum_residual``: ``(*batch,)`` ``sum(exponents) - contraction`` (NaN unless ``k``
      equals the state size), the check of the sum rule;
    - ``trajectory``: the :class:`~rotorjax.Trajectory` of the base state, integrated
      alongside.
    """

    exponents: Float[Array, "*batch k"]
    stderr: Float[Array, "*batch k"]
    running: Float[Array, "*batch K k"] | None
    transient: Float[Array, "*batch k"]
    transient_max: Float[Array, "*batch"]
    contraction: Float[Array, "*batch"]
    sum_residual: Float[Array, "*batch"]
    trajectory: Trajectory

    @property
    def largest(self) -> Array:
        """The largest exponent, ``(*batch,)``."""
        return self.exponents[..., 0]

    @property
    def largest_stderr(self) -> Array:
        """The standard error of the largest exponent, ``(*batch,)``."""
        return self.stderr[..., 0]


@functools.cache  # one closure per (field, n, k, divergence): the chunk compiles once
def tangent_field(field: VectorField, n: int, k: int, divergence: bool):
    """tangent_field(field, n, k, divergence)

    The vector field of the state, ``k`` tangent vectors and (when ``divergence``) the
    integral of the divergence ``tr J``, on the flat state ``[y (n), Q (n*k), (int div)]``.
    ``J Q`` comes from ``jax.linearize`` of ``field``; ``tr J`` from its action on the unit
    vectors.
    """

    def g(t, Y, args):
        y = Y[:n]
        fy, jvp = jax.linearize(lambda z: field(t, z, args), y)
        # Column j of Q (n x k, row-major in Y) is the strided slice Y[n + j :: k], and the
        # result is one stack of its entries, in the order of Y. Slices and stacks keep the
        # lane axis of the engine's vmap where it is; a reshape or a concatenate moves it to
        # the front, and XLA then lays every stage's tangents out lanes-first and transposes
        # them at each use (a 256-lane run took 1.1x as long for one exponent, 1.7-2.1x for
        # four). One exponent's results are bitwise those of the reshape; with more, the
        # error estimate can round differently in its last bits (XLA compiles its sum to
        # other instructions), and a lane then takes other steps.
        JQ = [jvp(Y[n + j : n + n * k : k]) for j in range(k)]
        entries = [fy[i] for i in range(n)] + [JQ[j][i] for i in range(n) for j in range(k)]
        if divergence:
            J = jax.vmap(jvp, in_axes=1, out_axes=1)(jnp.eye(n, dtype=y.dtype))
            entries.append(jnp.trace(J))
        return jnp.stack(entries)

    return g


#: The seed of :func:`initial_basis` (fixed: results are bitwise reproducible across runs,
#: device counts, chunk sizes and resumes).
BASIS_SEED = 20_260_216


@functools.cache
def initial_basis(n: int, k: int) -> np.ndarray:
    """initial_basis(n, k) -> (n, k) float64

    The starting tangent vectors of :func:`lyapunov`: the orthonormalised (QR, positive
    diagonal) columns of an ``n x k`` standard normal matrix drawn with
    ``numpy.random.default_rng(BASIS_SEED)``. Generic: with probability one no column, and no
    span of the first ``j`` columns, is orthogonal to an Oseledets direction of the system, so
    the method converges to the ``k`` largest exponents for any model, whatever its
    coordinates. Deterministic, and the same for every lane.
    """
    a = np.random.default_rng(BASIS_SEED).standard_normal((n, k))
    q, r = np.linalg.qr(a)
    q = q * np.sign(np.diag(r))[None, :]
    q.setflags(write=False)
    return q


def block_length(K: int) -> int:
    """The block length of :func:`batch_means_stderr` for a record of ``K`` cycles:
    ``ceil(sqrt(K))`` (``b ~ sqrt(K)``: Flegal and Jones 2010)."""
    return max(1, math.ceil(math.sqrt(K)))


def batch_means_stderr(x, axis: int = -2) -> np.ndarray:
    """The standard error of the mean of the series ``x`` along ``axis``, by batch means.

    The ``K`` values are cut into ``m = K // b`` consecutive blocks of ``b =``
    :func:`block_length` ``(K)`` (the last ``K - m b`` values are left out of the scatter, not
    of the mean); the error is ``std(block means, ddof=1) / sqrt(m)``. Consistent for a
    series whose correlations decay (the block and the number of blocks both grow with
    ``K``); for a quasi-periodic series (a torus) it overstates the error.

    **Arguments:** ``x``: the series, e.g. the per-cycle ``log |R_jj|`` ``(B, K, k)``;
    ``axis``: its time axis.

    **Returns:** the standard errors, ``x``'s shape without ``axis`` (NaN where ``K < 4``:
    fewer than two blocks).
    """
    x = np.moveaxis(np.asarray(x, float), axis, -1)
    K = x.shape[-1]
    b = block_length(K)
    m = K // b
    if m < 2:
        return np.full(x.shape[:-1], np.nan)
    means = x[..., : m * b].reshape(*x.shape[:-1], m, b).mean(axis=-1)
    return np.std(means, axis=-1, ddof=1) / math.sqrt(m)


def sort_exponents(x, axis: int = -1) -> np.ndarray:
    """Exponents sorted largest first along ``axis``, NaN last."""
    x = np.asarray(x, float)
    return -np.sort(-x, axis=axis)


def _gram_schmidt(Q):
    """The thin QR decomposition ``Q = q R`` of ``n x k`` tangent vectors by modified
    Gram-Schmidt, applied twice ("twice is enough"): returns ``q`` and ``diag(R) > 0``.

    Plain elementwise arithmetic (``k`` is at most the state size), so the engine vectorises
    it over the lanes; the same ``R`` diagonal as a Householder QR with positive diagonal.
    """
    cols, diag = [], []
    for i in range(Q.shape[1]):
        v = Q[:, i]
        for _ in range(2):
            for c in cols:
                v = v - jnp.dot(c, v) * c
        norm = jnp.sqrt(jnp.dot(v, v))
        cols.append(v / norm)
        diag.append(norm)
    return jnp.stack(cols, axis=1), jnp.stack(diag)


def _matmul(a, b):
    """``a @ b`` of small matrices as products and a sum (no ``dot_general``): the engine
    vectorises it over the lanes, where a batched product of 4 x 4 matrices, called at
    every step, cost 5x the whole run of one tangent vector."""
    return jnp.sum(a[:, :, None] * b[None, :, :], axis=1)


def _log_sigma_max(P, squarings: int = 8):
    """``log`` of the largest singular value of the square matrix ``P``: half the log of the
    largest eigenvalue of ``A = P^T P``, from ``tr(A^p)^(1/p)`` with ``p = 2^squarings``
    (repeated squaring, each power scaled to unit trace). An upper bound within a factor
    ``n^(1/p)`` of that eigenvalue (``log(n) / 512`` in ``log sigma`` at ``p = 256``); plain
    arithmetic, so the engine vectorises it over the lanes."""
    A = _matmul(P.T, P)
    t = jnp.trace(A)
    B, ell = A / t, jnp.log(t)
    for i in range(squarings):
        C = _matmul(B, B)
        tc = jnp.trace(C)
        B, ell = C / tc, ell + jnp.log(tc) / 2.0 ** (i + 1)
    return 0.5 * ell


def _qr_observer(n: int, k: int, transient: int, window: int):
    """Per-cycle QR re-orthonormalisation, accumulating ``log |R_ii|``; over the transient
    the sum of the logs and, when the basis is full (``k == n``), the product of each
    window's triangular factors (scaled, its log scale apart) and the largest growth of a
    window, ``log sigma_max(R_w) / (2 pi window)`` (see the module docstring)."""
    full = k == n

    def observe(cycle, Y, acc):
        Q = Y[n : n + n * k].reshape(n, k)
        q, d = _gram_schmidt(Q)
        logs = jnp.log(d)
        tr_sum, (P, log_scale), win_max = acc
        in_transient = cycle < transient
        tr_sum = tr_sum + jnp.where(in_transient, logs, 0.0)
        if full:
            R = jnp.triu(_matmul(q.T, Q))  # the QR's triangular factor: Q = q R
            RP = _matmul(R, P)
            size = jnp.max(jnp.abs(RP))
            P = jnp.where(in_transient, RP / size, P)
            log_scale = jnp.where(in_transient, log_scale + jnp.log(size), log_scale)
            closes = in_transient & ((cycle + 1) % window == 0)
            growth = (log_scale + _log_sigma_max(P)) / (TWO_PI * window)
            win_max = jnp.where(closes, jnp.maximum(win_max, growth), win_max)
            P = jnp.where(closes, jnp.eye(n, dtype=P.dtype), P)
            log_scale = jnp.where(closes, 0.0, log_scale)
        Y = Y.at[n : n + n * k].set(q.reshape(-1))
        return Y, (tr_sum, (P, log_scale), win_max), logs

    return observe


class _ChunkOutputs(NamedTuple):
    """What one chunk of :func:`lyapunov` gives, lanes first."""

    logs: Array  # (B, K, k) log |R_ii| of each recorded cycle
    transient_sum: Array  # (B, k or n) the sum of log |R_ii| over the transient
    transient_max: Array  # (B,) the largest growth of a transient window (-inf: none)
    div: Array  # (B,) the mean divergence over the record (NaN unless integrated)
    section: Array  # (B, K, n)
    samples: Array  # (B, K, max(S, 1), n)
    final: Array  # (B, n), NaN for a failed lane
    status: Array
    n_acc: Array
    n_rej: Array
    executed: Array  # (B,) lane-steps, NaN for the diffeqsolve backend


def _tangent_observer(n, k, divergence, transient, window, B):
    """The per-cycle observer of the tangent run and its initial state (lanes first): the
    QR step, and the per-cycle sum and reset of the divergence integral when it is run."""
    qr = _qr_observer(n, k, transient, window)
    acc0 = (jnp.zeros(k), (jnp.eye(n), jnp.zeros(())), jnp.full((), -jnp.inf))
    if divergence:
        # The divergence integral is summed per cycle and reset: it stays of order one, so
        # the step controller's relative tolerance keeps its absolute error small.
        def observe(cycle, Y, acc):
            inner, div_sum = acc
            Y, inner, out = qr(cycle, Y, inner)
            div_sum = div_sum + jnp.where(cycle >= transient, Y[-1], 0.0)
            return Y.at[-1].set(0.0), (inner, div_sum), out

        acc0 = (acc0, jnp.zeros(()))
    else:
        observe = qr
    acc0 = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (B, *jnp.shape(x))), acc0)
    return observe, acc0


def _start(y0, n, k, divergence):
    """The flat tangent states ``[y, Q0 (n x k), (0)]`` of the lanes ``y0 (B, n)``."""
    B = y0.shape[0]
    Q0 = jnp.broadcast_to(jnp.asarray(initial_basis(n, k)).reshape(-1), (B, n * k))
    parts = [jnp.asarray(y0, float), Q0]
    if divergence:
        parts.append(jnp.zeros((B, 1)))
    return jnp.concatenate(parts, axis=1)


def _full_transient(g_full, args, y0, n, k, transient, window, cfg: Integrator):
    """The transient with the full basis (``n`` tangent vectors, when ``num_exponents < n``):
    the states to restart the record from at cycle ``transient``, with the ``k`` leading
    columns (a lane that failed restarts from NaN: flagged at once, it takes no step), the
    lanes as the transient left them, the observer's final state and the lane-steps taken."""
    B = y0.shape[0]
    lane = init_lanes(g_full, args, _start(y0, n, n, False), cfg)
    observe, acc0 = _tangent_observer(n, n, False, transient, window, B)
    quiet = Recording(record_from=transient, save=False)
    out = run_lanes(
        g_full, args, lane, 0, transient, cfg, recording=quiet, observe=observe, obs_state=acc0
    )
    return _reduced(out, n, k, B)


def _reduced(out, n, k, B):
    """What :func:`_full_transient` gives of the transient's :class:`LaneOutputs` ``out``."""
    Y = out.lane.y  # (n + n n, B), lanes last; Q row-major: Q[i, j] = Y[n + i n + j]
    Qk = Y[n:].reshape(n, n, B)[:, :k, :].reshape(n * k, B)
    ok = (out.lane.status == Status.ok)[None, :]
    Y2 = jnp.where(ok, jnp.concatenate([Y[:n], Qk]), jnp.nan)
    return Y2, out.lane, out.obs_state, lane_steps(out.executed, B)


def _restart(g, args, t0, Y, cfg: Integrator):
    """Lanes (lanes last) started at the times ``t0 (B,)`` from the states ``Y (m, B)``."""
    one = jax.vmap(lambda a, t, y: init_lane(g, a, t, y, cfg))(args, t0, Y.T)
    return eqx.tree_at(lambda s: (s.y, s.f), one, (one.y.T, one.f.T))


def _lyapunov_lanes(
    g, g_full, args, y0, n, k, divergence, transient, record, window, samples_per_cycle,
    cfg: Integrator,
) -> _ChunkOutputs:  # fmt: skip
    """The tangent run of a chunk: one run when the basis is full or there is no transient
    (``g_full`` None); else the transient with the full basis (``g_full``), then the record
    with ``k`` vectors (``g``) from where it ended."""
    B = y0.shape[0]
    first = first_acc = first_steps = None
    if g_full is None:
        lane, k0 = init_lanes(g, args, _start(y0, n, k, divergence), cfg), 0
    else:
        Y, first, first_acc, first_steps = _full_transient(
            g_full, args, y0, n, k, transient, window, cfg
        )
        lane, k0 = _restart(g, args, first.t, Y, cfg), transient
    cycles = transient + record if first is None else record
    observe, acc0 = _tangent_observer(n, k, divergence, transient, window, B)
    rec = Recording(samples_per_cycle=samples_per_cycle, record_from=cycles - record,
                    project=lambda Y: Y[:n])  # fmt: skip
    out = run_lanes(g, args, lane, k0, cycles, cfg, recording=rec, observe=observe, obs_state=acc0)
    return _outputs(out, n, B, divergence, record, first, first_acc, first_steps)


def _outputs(out, n, B, divergence, record, first, first_acc, first_steps) -> _ChunkOutputs:
    """The :class:`_ChunkOutputs` of the tangent run's :class:`LaneOutputs` ``out`` (and of
    the full-basis transient before it: ``first``, its lanes, ``None`` without one)."""
    lane, acc, samples = out.lane, out.obs_state, out.samples
    div = jnp.full(B, jnp.nan)
    if divergence:
        acc, div_sum = acc
        div = div_sum / (TWO_PI * record)
    status, n_acc, n_rej = lane.status, lane.n_acc, lane.n_rej
    executed = lane_steps(out.executed, B)
    if first is not None:  # the transient's accumulators and steps
        acc = first_acc
        status = jnp.where(first.status != Status.ok, first.status, status)
        n_acc, n_rej = n_acc + first.n_acc, n_rej + first.n_rej
        executed = executed + first_steps
    tr_sum, _, tr_max = acc
    final = jnp.where(status == Status.ok, lane.y[:n], jnp.nan).T
    return _ChunkOutputs(
        out.observed, tr_sum, tr_max, div, samples[:, :, 0, :], samples, final, status,
        n_acc, n_rej, executed,
    )  # fmt: skip


@eqx.filter_jit
def _lyapunov_chunk(
    g, g_full, params, y0, n, k, divergence, transient, record, window, samples_per_cycle, cfg,
    mesh=None,
):  # fmt: skip
    fn = lambda p, y: _lyapunov_lanes(
        g, g_full, p, y, n, k, divergence, transient, record, window, samples_per_cycle, cfg
    )
    return shard_lanes(fn, mesh)(params, y0)


_init_lanes = eqx.filter_jit(init_lanes)  # compiled alone: the start of a run in segments
_restart_lanes = eqx.filter_jit(lambda g, args, t0, Y, cfg: _restart(g, args, t0, Y, cfg))


@eqx.filter_jit
def _tangent_segment(g, args, lane, acc, k0, cycles, record_from, shape, cfg):
    """Cycles ``k0 .. k0 + cycles - 1`` of a tangent run (``k0`` traced), recording from
    its cycle ``record_from``; ``shape`` is ``(n, k, divergence, transient, window,
    samples_per_cycle, save)``."""
    n, k, divergence, transient, window, samples, save = shape
    observe, _ = _tangent_observer(n, k, divergence, transient, window, lane.t.shape[0])
    rec = Recording(samples_per_cycle=samples, record_from=record_from,
                    project=lambda Y: Y[:n], save=save)  # fmt: skip
    return run_lanes(g, args, lane, k0, cycles, cfg, recording=rec, observe=observe, obs_state=acc)


def _lyapunov_segments(
    g, g_full, args, y0, n, k, divergence, transient, record, window, samples_per_cycle,
    cfg: Integrator, report,
) -> _ChunkOutputs:  # fmt: skip
    """:func:`_lyapunov_lanes` of one rotor run in segments of cycles
    (:func:`rotorjax._engine.run_segments`: the same bits), ``report(cycles)`` after each."""
    B, y0 = y0.shape[0], jnp.asarray(y0)
    _, acc0 = _tangent_observer(n, k, divergence, transient, window, B)
    shape = (n, k, divergence, transient, window, samples_per_cycle, True)
    seg = lambda G, sh: (
        lambda ln, acc, k0, c, rf: _tangent_segment(G, args, ln, acc, k0, c, rf, sh, cfg)
    )
    first = first_acc = first_steps = None
    if g_full is None:
        lane, k0, cycles = _init_lanes(g, args, _start(y0, n, k, divergence), cfg), 0, transient
    else:  # the transient with the full basis, as _full_transient runs it
        lane = _init_lanes(g_full, args, _start(y0, n, n, False), cfg)
        _, acc_full = _tangent_observer(n, n, False, transient, window, B)
        quiet = (n, n, False, transient, window, 0, False)
        out = run_segments(seg(g_full, quiet), lane, acc_full, transient, 0, False, report)
        Y2, first, first_acc, first_steps = _reduced(out, n, k, B)
        lane, k0, cycles = _restart_lanes(g, args, first.t, Y2, cfg), transient, 0
    together = samples_per_cycle == 0
    out = run_segments(seg(g, shape), lane, acc0, cycles, record, together, report, start=k0)
    return _outputs(out, n, B, divergence, record, first, first_acc, first_steps)


def _builtin(field) -> bool:
    return any(field is f for f in MODELS.values())


class _Problem(NamedTuple):
    """A checked :func:`lyapunov` problem."""

    field: VectorField
    g: VectorField  # the tangent field of ``field``
    n: int  # the state size
    k: int  # the exponents
    divergence: bool  # whether the divergence integral rides along (full spectrum, user model)
    cfg: Integrator  # bounded to the state


def _problem(field, params, y0, num_exponents, cfg: Integrator) -> _Problem:
    """The tangent problem of ``field``, its arguments checked."""
    n = state_size(field, params, y0)
    k = n if num_exponents is None else num_exponents
    if not (isinstance(k, int) and 1 <= k <= n):
        raise ValueError(f"num_exponents must be an integer in 1..{n}, got {num_exponents!r}")
    divergence = k == n and not _builtin(field)
    # the bound is on the state, not on the tangents or the divergence integral beside it
    cfg = dataclasses.replace(cfg, bounded=n)
    g = tangent_field(field, n, k, divergence)
    return _Problem(field, g, n, k, divergence, cfg)


def _run(prob: _Problem, flat_p, flat_y, transient, record, window, samples, progress, report):
    """The tangent run of the flat lanes, chunk by chunk: their :class:`_ChunkOutputs`. With
    fewer exponents than the state size, the transient runs with the full basis (the
    coordinate- and seed-free transient measure of the module docstring)."""
    cfg = prob.cfg
    mesh = lane_mesh(cfg.devices, flat_y.shape[0])
    split = transient > 0 and prob.k < prob.n
    g_full = tangent_field(prob.field, prob.n, prob.n, False) if split else None
    fn = lambda p, y: _lyapunov_chunk(
        prob.g, g_full, p, y, prob.n, prob.k, prob.divergence, transient, record, window,
        samples, cfg,
    )  # fmt: skip
    n_lanes = flat_y.shape[0]
    if report is not None and mesh is None and segmentable(cfg, n_lanes, transient + record):
        fn = lambda p, y: _lyapunov_segments(
            prob.g, g_full, p, y, prob.n, prob.k, prob.divergence, transient, record, window,
            samples, cfg, report,
        )  # fmt: skip
    return map_chunks(
        fn, (flat_p, flat_y), flat_y.shape[0], cfg.chunk_size, progress,
        devices=mesh_devices(mesh), fill=(None, np.nan), bucket=True,
    )  # fmt: skip


class _Exponents(NamedTuple):
    """The flat estimates of a run, lanes first (before reshaping to the batch)."""

    exponents: np.ndarray  # (B, k), NaN for a failed lane
    stderr: np.ndarray  # (B, k) their standard errors (batch means), NaN for a failed lane
    running: np.ndarray | None  # (B, K, k)
    transient: np.ndarray  # (B, k)
    transient_max: np.ndarray  # (B,)
    contraction: np.ndarray  # (B,)
    sum_residual: np.ndarray  # (B,), NaN for a failed lane


def _exponents(prob: _Problem, out: _ChunkOutputs, flat_p, transient_cycles, K, keep_running):
    """The exponents, their standard errors and the checks on them from the accumulated
    ``log |R_ii|``."""
    tr_sum, tr_max = np.asarray(out.transient_sum), np.asarray(out.transient_max)
    logs = np.asarray(out.logs)
    cum = np.cumsum(logs, axis=1)
    raw = cum[:, -1, :] / (TWO_PI * K)
    order = np.argsort(-raw, axis=-1)  # largest first, NaN last (as sort_exponents)
    exps = np.take_along_axis(raw, order, axis=-1)
    stderr = np.take_along_axis(batch_means_stderr(logs, axis=1) / TWO_PI, order, axis=-1)
    running = (
        sort_exponents(cum / (TWO_PI * np.arange(1, K + 1))[None, :, None])
        if keep_running
        else None
    )
    transient = (
        sort_exponents(tr_sum / (TWO_PI * transient_cycles))[:, : prob.k]
        if transient_cycles
        else np.full_like(raw, np.nan)
    )
    tr_max = np.where(np.isfinite(tr_max), tr_max, np.nan)
    if prob.divergence:
        contraction = np.asarray(out.div)
    elif _builtin(prob.field):
        contraction = flat_p.contraction_rate()  # host fields (flatten_batch): NumPy's
    else:
        contraction = np.full(exps.shape[0], np.nan)
    full = prob.k == prob.n
    residual = exps.sum(axis=1) - contraction if full else np.full(exps.shape[0], np.nan)
    bad = out.status != Status.ok
    exps = np.where(bad[:, None], np.nan, exps)
    stderr = np.where(bad[:, None], np.nan, stderr)
    residual = np.where(bad, np.nan, residual)
    return _Exponents(exps, stderr, running, transient, tr_max, contraction, residual)


def _result(prob, out: _ChunkOutputs, est: _Exponents, batch, K, transient_cycles, samples):
    """The :class:`LyapunovResult` of batch shape ``batch``."""
    n, k = prob.n, prob.k
    shape = lambda x, *tail: to_device(np.reshape(x, (*batch, *tail)))
    traj = Trajectory(
        section=shape(out.section, K, n),
        samples=shape(out.samples, *out.samples.shape[1:]) if samples else None,
        final_state=shape(out.final, n),
        status=shape(out.status),
        num_steps=shape(out.n_acc),
        num_rejected=shape(out.n_rej),
        transient_cycles=transient_cycles,
        samples_per_cycle=samples,
        lane_steps=shape(out.executed),
    )
    return LyapunovResult(
        exponents=shape(est.exponents, k),
        stderr=shape(est.stderr, k),
        running=shape(est.running, K, k) if est.running is not None else None,
        transient=shape(est.transient, k),
        transient_max=shape(est.transient_max),
        contraction=shape(est.contraction),
        sum_residual=shape(est.sum_residual),
        trajectory=traj,
    )


def lyapunov(
    model: str | VectorField,
    params: Params,
    y0=None,
    *,
    transient_cycles: int = 0,
    record_cycles: int = 1000,
    num_exponents: int | None = None,
    window: int = 50,
    samples_per_cycle: int = 0,
    keep_running: bool = True,
    integrator: Integrator | None = None,
    progress=None,
    cycle_progress=None,
) -> LyapunovResult:
    """Lyapunov exponents of a batch of rotors by the Benettin / Shimada-Nagashima method.

    Exponents are in units of ``1/tau`` (per radian of the forcing phase). The sum rule
    ``sum(lambda) = <div f>`` holds for the full spectrum; for models (18)-(22)
    ``div f = -2 (he + hi)`` (Fig. 8 of the seed paper).

    **Arguments:**

    - ``model``, ``params``, ``y0``, ``transient_cycles``, ``record_cycles``,
      ``samples_per_cycle``, ``integrator``, ``progress``, ``cycle_progress``: as for
      :func:`rotorjax.simulate`;
    - ``num_exponents``: how many (default: all, i.e. the state size; ``1`` is the cheaper
      largest-exponent option);
    - ``window``: length in cycles of the finite-time windows over the transient;
    - ``keep_running``: keep the per-cycle running estimate (memory ``K * k`` per rotor).

    **Returns:** a :class:`LyapunovResult` whose leading axes are the broadcast batch shape.

    **Raises:** ``RuntimeError`` in float32; ``ValueError`` for counts out of range, a
    ``y0`` that does not fit the model or the params, or an output too large for memory.
    """
    require_x64()
    cfg = Integrator() if integrator is None else integrator
    field = get_model(model)
    check_cycles(transient_cycles, record_cycles, samples_per_cycle)
    if not (isinstance(window, int) and window >= 1):
        raise ValueError(f"window must be a positive integer, got {window!r}")
    if y0 is None:
        y0 = np.zeros(4)
    prob = _problem(field, params, y0, num_exponents, cfg)
    check_output_memory(
        batch_lanes(params, y0),
        record_cycles,
        samples_per_cycle + (prob.k if keep_running else 0),  # the running estimates: K x k
        prob.n,
    )
    batch, flat_p, flat_y = flatten_batch(params, y0, prob.n)
    T, K, S = int(transient_cycles), int(record_cycles), int(samples_per_cycle)
    out = _run(prob, flat_p, flat_y, T, K, window, S, progress, cycle_progress)
    est = _exponents(prob, out, flat_p, transient_cycles, K, keep_running)
    return _result(prob, out, est, batch, K, T, S)

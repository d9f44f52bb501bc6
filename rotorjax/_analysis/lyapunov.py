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
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, NamedTuple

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
    init_lanes,
    lane_mesh,
    lane_steps,
    map_chunks,
    mesh_devices,
    require_x64,
    run_lanes,
    shard_lanes,
    state_size,
    to_device,
)
from .._model import MODELS, Params, VectorField, get_model


class LyapunovResult(eqx.Module):
    """The Lyapunov exponents :func:`lyapunov` measured, for a batch of shape ``batch``.

    - ``exponents``: ``(*batch, k)`` the ``k`` largest exponents in units of ``1/tau``,
      averaged over the recorded cycles, largest first;
    - ``running``: ``(*batch, K, k)`` the running estimate after each recorded cycle, sorted
      largest first at every cycle (the convergence curve of the seed paper's Fig. 8), or
      ``None``;
    - ``transient``: ``(*batch, k)`` the finite-time exponents over the transient, largest
      first (NaN when there was none);
    - ``transient_max``: ``(*batch,)`` the largest finite-time exponent over any window of
      ``window`` transient cycles: a chaotic transient shows as a positive value;
    - ``contraction``: ``(*batch,)`` the orbit-averaged phase-space contraction rate (the
      divergence of the vector field, ``-2 (he + hi)`` for the built-in models);
    - ``sum_residual``: ``(*batch,)`` ``sum(exponents) - contraction`` (NaN unless ``k``
      equals the state size), the check of the sum rule;
    - ``trajectory``: the :class:`~rotorjax.Trajectory` of the base state, integrated
      alongside.
    """

    exponents: Float[Array, "*batch k"]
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


def _qr_observer(n: int, k: int, transient: int, window: int):
    """Per-cycle QR re-orthonormalisation, accumulating ``log |R_ii|``."""

    def observe(cycle, Y, acc):
        Q = Y[n : n + n * k].reshape(n, k)
        q, d = _gram_schmidt(Q)
        logs = jnp.log(d)
        tr_sum, win_sum, win_max = acc
        in_transient = cycle < transient
        tr_sum = tr_sum + jnp.where(in_transient, logs, 0.0)
        win_sum = jnp.where(in_transient, win_sum + logs[0], win_sum)
        closes = in_transient & ((cycle + 1) % window == 0)
        win_max = jnp.where(closes, jnp.maximum(win_max, win_sum / (TWO_PI * window)), win_max)
        win_sum = jnp.where(closes, 0.0, win_sum)
        Y = Y.at[n : n + n * k].set(q.reshape(-1))
        return Y, (tr_sum, win_sum, win_max), logs

    return observe


class _ChunkOutputs(NamedTuple):
    """What one chunk of :func:`lyapunov` gives, lanes first."""

    logs: Array  # (B, K, k) log |R_ii| of each recorded cycle
    acc: Any  # the QR observer's (transient sum, window sum, window max)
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
    acc0 = (jnp.zeros(k), jnp.zeros(()), jnp.full((), -jnp.inf))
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


def _lyapunov_lanes(
    g, args, y0, n, k, divergence, transient, record, window, samples_per_cycle, cfg: Integrator
) -> _ChunkOutputs:
    B = y0.shape[0]
    Q0 = jnp.broadcast_to(jnp.asarray(initial_basis(n, k)).reshape(-1), (B, n * k))
    parts = [jnp.asarray(y0, float), Q0]
    if divergence:
        parts.append(jnp.zeros((B, 1)))
    Y0 = jnp.concatenate(parts, axis=1)
    lane = init_lanes(g, args, Y0, cfg)
    observe, acc0 = _tangent_observer(n, k, divergence, transient, window, B)
    project = lambda Y: Y[:n]
    rec = Recording(samples_per_cycle=samples_per_cycle, record_from=transient, project=project)
    out = run_lanes(
        g, args, lane, 0, transient + record, cfg, recording=rec, observe=observe, obs_state=acc0
    )
    lane, acc, samples = out.lane, out.obs_state, out.samples
    if divergence:
        acc, div_sum = acc
        div = div_sum / (TWO_PI * record)
    else:
        div = jnp.full(B, jnp.nan)
    ok = lane.status == Status.ok
    final = jnp.where(ok, lane.y[:n], jnp.nan).T
    section = samples[:, :, 0, :]
    executed = lane_steps(out.executed, B)
    return _ChunkOutputs(
        out.observed, acc, div, section, samples, final, lane.status, lane.n_acc, lane.n_rej,
        executed,
    )  # fmt: skip


@eqx.filter_jit
def _lyapunov_chunk(
    g, params, y0, n, k, divergence, transient, record, window, samples_per_cycle, cfg, mesh=None
):
    fn = lambda p, y: _lyapunov_lanes(
        g, p, y, n, k, divergence, transient, record, window, samples_per_cycle, cfg
    )
    return shard_lanes(fn, mesh)(params, y0)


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


def _run(prob: _Problem, flat_p, flat_y, transient, record, window, samples, progress):
    """The tangent run of the flat lanes, chunk by chunk: their :class:`_ChunkOutputs`."""
    cfg = prob.cfg
    mesh = lane_mesh(cfg.devices, flat_y.shape[0])
    fn = lambda p, y: _lyapunov_chunk(
        prob.g, p, y, prob.n, prob.k, prob.divergence, transient, record, window, samples, cfg
    )
    return map_chunks(
        fn, (flat_p, flat_y), flat_y.shape[0], cfg.chunk_size, progress,
        devices=mesh_devices(mesh), fill=(None, np.nan), bucket=True,
    )  # fmt: skip


class _Exponents(NamedTuple):
    """The flat estimates of a run, lanes first (before reshaping to the batch)."""

    exponents: np.ndarray  # (B, k), NaN for a failed lane
    running: np.ndarray | None  # (B, K, k)
    transient: np.ndarray  # (B, k)
    transient_max: np.ndarray  # (B,)
    contraction: np.ndarray  # (B,)
    sum_residual: np.ndarray  # (B,), NaN for a failed lane


def _exponents(prob: _Problem, out: _ChunkOutputs, flat_p, transient_cycles, K, keep_running):
    """The exponents and the checks on them from the accumulated ``log |R_ii|``."""
    tr_sum, _, tr_max = out.acc
    cum = np.cumsum(out.logs, axis=1)
    exps = sort_exponents(cum[:, -1, :] / (TWO_PI * K))
    running = (
        sort_exponents(cum / (TWO_PI * np.arange(1, K + 1))[None, :, None])
        if keep_running
        else None
    )
    transient = (
        sort_exponents(tr_sum / (TWO_PI * transient_cycles))
        if transient_cycles
        else np.full_like(tr_sum, np.nan)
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
    residual = np.where(bad, np.nan, residual)
    return _Exponents(exps, running, transient, tr_max, contraction, residual)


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
) -> LyapunovResult:
    """Lyapunov exponents of a batch of rotors by the Benettin / Shimada-Nagashima method.

    Exponents are in units of ``1/tau`` (per radian of the forcing phase). The sum rule
    ``sum(lambda) = <div f>`` holds for the full spectrum; for models (18)-(22)
    ``div f = -2 (he + hi)`` (Fig. 8 of the seed paper).

    **Arguments:**

    - ``model``, ``params``, ``y0``, ``transient_cycles``, ``record_cycles``,
      ``samples_per_cycle``, ``integrator``, ``progress``: as for :func:`rotorjax.simulate`;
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
    out = _run(prob, flat_p, flat_y, T, K, window, S, progress)
    est = _exponents(prob, out, flat_p, transient_cycles, K, keep_running)
    return _result(prob, out, est, batch, K, T, S)

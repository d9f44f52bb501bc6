import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax._analysis.lyapunov import lyapunov

# Two forced linear oscillators, x'' + c x' + k x = cos(tau): one underdamped (c1 = 0.3,
# k1 = 1: both exponents -c1/2), one overdamped (c2 = 2.5, k2 = 1: exponents
# (-c2 +- sqrt(c2^2 - 4 k2)) / 2 = -0.5, -2).
C1, K1, C2, K2 = 0.3, 1.0, 2.5, 1.0
EXPECTED = np.array([-0.15, -0.15, -0.5, -2.0])


def oscillators(tau, y, p):
    return jnp.stack(
        [
            y[1],
            jnp.cos(tau) - C1 * y[1] - K1 * y[0],
            y[3],
            jnp.cos(tau) - C2 * y[3] - K2 * y[2],
        ]
    )


def test_linear_oscillators_give_their_analytic_exponents():
    res = lyapunov(oscillators, rj.Params(1.0), jnp.ones(4), transient_cycles=0, record_cycles=500)
    np.testing.assert_allclose(np.asarray(res.exponents), EXPECTED, atol=1e-3)
    # for a user field the contraction rate is the orbit average of tr J = -(c1 + c2)
    np.testing.assert_allclose(res.contraction, -(C1 + C2), rtol=1e-10)
    assert abs(float(res.sum_residual)) < 1e-6
    assert res.running.shape == (500, 4)
    np.testing.assert_allclose(res.running[-1], res.exponents, rtol=1e-12)
    # the running estimate converges: halfway it is already within 2e-3
    np.testing.assert_allclose(res.running[249], EXPECTED, atol=2e-3)


def test_largest_exponent_alone_matches_the_spectrum():
    one = lyapunov(oscillators, rj.Params(1.0), jnp.ones(4), record_cycles=500, num_exponents=1)
    assert one.exponents.shape == (1,)
    np.testing.assert_allclose(one.largest, -0.15, atol=1e-3)
    assert np.isnan(one.sum_residual)


@pytest.fixture(scope="module")
def grid_run():
    """One short run of a (2, 3) batch around case (26); the second row starts beyond bound."""
    p = rj.Params(3.5, 0.05, 0.0, 0.045, jnp.array([[0.1, 0.179, 0.2]]))
    y0 = np.array([[[0.0, 0.0, 0.0, 0.0]], [[2e3, 0.0, 0.0, 0.0]]])
    return lyapunov("coupled", p, y0, transient_cycles=20, record_cycles=50, window=10)


def test_batch_shape_is_kept(grid_run):
    res = grid_run
    assert res.exponents.shape == (2, 3, 4)
    assert res.running.shape == (2, 3, 50, 4)
    assert res.transient.shape == (2, 3, 4)
    assert res.transient_max.shape == (2, 3)
    assert res.trajectory.section.shape == (2, 3, 50, 4)


def test_sum_rule_for_the_builtin_models(grid_run):
    # sum(lambda) = -2 (he + hi) is an identity of the QR products: it holds at any horizon
    res = grid_run
    np.testing.assert_allclose(res.contraction, -0.1)
    assert np.all(np.abs(np.asarray(res.sum_residual[0])) < 1e-6)
    np.testing.assert_allclose(res.running[0, :, -1], res.exponents[0], rtol=1e-12)


def test_failed_lanes_are_values_not_exceptions(grid_run):
    res = grid_run
    np.testing.assert_array_equal(res.trajectory.status[0], rj.Status.ok)
    np.testing.assert_array_equal(res.trajectory.status[1], rj.Status.unbounded)
    assert np.all(np.isfinite(res.exponents[0])) and np.all(np.isnan(res.exponents[1]))
    assert np.all(np.isnan(res.sum_residual[1]))
    assert np.all(np.isnan(res.trajectory.section[1]))


def test_transient_estimates(grid_run, case26):
    res = grid_run
    assert np.all(np.isfinite(res.transient[0])) and np.all(np.isfinite(res.transient_max[0]))
    # the maximum over the windows is at least the whole-transient average
    assert np.all(np.asarray(res.transient_max[0]) >= np.asarray(res.transient[0, :, 0]) - 1e-12)
    # a transient shorter than one window has no windowed estimate
    short = lyapunov(
        "coupled", case26, transient_cycles=5, record_cycles=50, num_exponents=1, window=10
    )
    assert np.isfinite(short.transient[0]) and np.isnan(short.transient_max)


def test_bad_arguments(case26):
    with pytest.raises(ValueError, match="window"):
        lyapunov("coupled", case26, window=0)
    with pytest.raises(ValueError, match="num_exponents"):
        lyapunov("coupled", case26, num_exponents=5)
    with pytest.raises(ValueError, match="record_cycles"):
        lyapunov("coupled", case26, record_cycles=0)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_gram_schmidt_is_a_qr_with_positive_diagonal(k, rng):
    from rotorjax._analysis.lyapunov import _gram_schmidt

    Q = rng.normal(size=(4, k)) * np.array([1e3, 1.0, 1e-2, 10.0])[:, None]
    q, d = _gram_schmidt(jnp.asarray(Q))
    _, r = np.linalg.qr(Q)
    np.testing.assert_allclose(np.asarray(d), np.abs(np.diag(r)), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(q).T @ np.asarray(q), np.eye(k), atol=1e-14)
    R = np.asarray(q).T @ Q  # upper triangular, with the diagonal d
    np.testing.assert_allclose(np.tril(R, -1), 0, atol=1e-10 * np.abs(Q).max())


# A block-diagonal linear system whose most unstable block comes LAST: a forced damped
# oscillator (-0.15, -0.15), an overdamped one (-0.5, -2) and, in the last two coordinates,
# an unforced unstable node at rest (+0.2, +0.05). A tangent basis started on the coordinate
# axes would never see the last block in its first vectors.
BLOCKS = np.array([0.2, 0.05, -0.15, -0.15, -0.5, -2.0])


def blocks(tau, y, p):
    return jnp.stack(
        [
            y[1],
            jnp.cos(tau) - C1 * y[1] - K1 * y[0],
            y[3],
            jnp.cos(tau) - C2 * y[3] - K2 * y[2],
            0.2 * y[4],
            0.05 * y[5],
        ]
    )


@pytest.mark.parametrize("k", [1, 2, 6])
def test_block_diagonal_system_gives_the_largest_exponents_first(k):
    y0 = jnp.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    res = lyapunov(blocks, rj.Params(1.0), y0, record_cycles=300, num_exponents=k)
    assert res.exponents.shape == (k,)
    np.testing.assert_allclose(np.asarray(res.exponents), BLOCKS[:k], atol=2e-3)
    assert np.all(np.diff(np.asarray(res.running), axis=-1) <= 0)  # sorted at every cycle
    if k == 6:  # the divergence of a user field is integrated beside it: ~rtol
        assert abs(float(res.sum_residual)) < 1e-6


def test_initial_basis_is_generic_orthonormal_and_fixed():
    from rotorjax._analysis.lyapunov import initial_basis

    q = initial_basis(4, 4)
    np.testing.assert_allclose(q.T @ q, np.eye(4), atol=1e-14)
    assert np.all(np.abs(q) > 1e-3)  # a component along every coordinate axis
    np.testing.assert_array_equal(initial_basis(4, 2), initial_basis(4, 2))
    np.testing.assert_allclose(np.abs(initial_basis(6, 1)).sum() ** 2 > 1.5, True)


def _rotated(field, R):
    """The same model in the coordinates z = R y."""
    Rj = jnp.asarray(R)
    return lambda tau, z, p: Rj @ field(tau, Rj.T @ z, p)


# The synchronous case (26) with internal damping only: exponents -0.0094 (a pair) and
# -0.0406 (a pair). A rotation or permutation of the coordinates changes the steps and where
# the fixed start basis lies in the pairs' planes, not the orbit. Measured after 300 + 300
# cycles: the single largest exponent moves by 1.4e-4 (1.9e-5 after 1200 cycles: the O(1/T)
# finite-time error of one vector in a rotating pair), the full spectrum by 1.7e-5, and the
# pair sums (the growth of the pairs' planes) by < 1e-10.
@pytest.mark.parametrize("num,atol", [(1, 3e-4), (None, 5e-5)])
def test_spectrum_does_not_depend_on_the_coordinates(num, atol, rng):
    from rotorjax import get_model

    p = rj.Params(3.5, 0.0, 0.05, 0.045, 0.179)
    R, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    P = np.eye(4)[[2, 3, 0, 1]]  # v first, then u: a permutation
    y0 = np.array([0.1, 0.0, -0.2, 0.05])
    kw = dict(transient_cycles=300, record_cycles=300, num_exponents=num)
    base = np.asarray(lyapunov("coupled", p, y0, **kw).exponents)
    for M in (R, P):
        other = np.asarray(lyapunov(_rotated(get_model("coupled"), M), p, M @ y0, **kw).exponents)
        np.testing.assert_allclose(other, base, atol=atol)
        if num is None:
            np.testing.assert_allclose(np.cumsum(other)[1::2], np.cumsum(base)[1::2], atol=1e-9)
    np.testing.assert_allclose(base[0], -0.0094, atol=5e-4)


def _single_block(model, axis):
    """One equation of eqs. (19)-(22) as a 2-state user model: ``u`` (axis 0) or ``v``."""
    lin = 0.0 if model == "high_speed" else 1.0

    def f(tau, y, p):
        force = p.B1 * jnp.cos(tau) if axis == 0 else p.B1 * jnp.sin(tau) - p.B0
        acc = force - (p.he + p.hi) * y[1] - lin * y[0] / p.r**2 - y[0] ** 3
        return jnp.stack([y[1], acc])

    return f


@pytest.mark.parametrize(
    "model,params",
    [
        ("high_speed", dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.16)),  # eq. (22) at (23)
        ("uncoupled", dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)),  # case (26)
    ],
)
def test_split_models_give_the_union_of_their_blocks(model, params):
    # (19)-(20) and (21)-(22) are two independent oscillators: the spectrum of the pair is
    # the union of the two 2-state spectra, and each pair sums to -(he + hi) (Liouville).
    p = rj.Params(**params)
    y0 = np.array([0.1, 0.0, 0.3, 0.0])
    kw = dict(transient_cycles=300, record_cycles=700)
    full = lyapunov(model, p, y0, **kw)
    u = lyapunov(_single_block(model, 0), p, y0[:2], **kw)
    v = lyapunov(_single_block(model, 1), p, y0[2:], **kw)
    h = params["he"] + params["hi"]
    for block in (u, v):  # user fields: the divergence is integrated, to ~rtol
        np.testing.assert_allclose(float(block.contraction), -h, rtol=1e-6)
        assert abs(float(block.sum_residual)) < 1e-6
    assert abs(float(full.sum_residual)) < 1e-9  # built-in: -2 (he + hi) exactly
    union = np.sort(np.concatenate([u.exponents, v.exponents]))[::-1]
    lam = np.asarray(full.exponents)
    # the v block (eq. 22 / 20) is chaotic: one positive exponent, largest first
    assert lam[0] > 0.03 and np.all(np.diff(lam) <= 0)
    # finite-time estimates of one chaotic set along two different step sequences: 1e-2
    np.testing.assert_allclose(lam, union, atol=1e-2)
    # the largest-exponent mode sees the largest exponent of the whole system
    one = lyapunov(model, p, y0, num_exponents=1, **kw)
    np.testing.assert_allclose(float(one.largest), lam[0], atol=1e-2)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_tangent_field_orders_its_entries_as_the_flat_state(k, rng):
    """``[y, Q (n x k, row-major), int div]`` in, ``[f(y), J Q, tr J]`` out, in that order: a
    linear field ``A y`` with a non-symmetric ``A`` gives ``A Q`` entry for entry."""
    from rotorjax._analysis.lyapunov import tangent_field

    n = 4
    A = jnp.asarray(rng.standard_normal((n, n)))
    g = tangent_field(lambda t, y, p: A @ y, n, k, True)
    y, Q = rng.standard_normal(n), rng.standard_normal((n, k))
    out = np.asarray(g(0.0, jnp.concatenate([y, Q.reshape(-1), jnp.zeros(1)]), None))
    np.testing.assert_allclose(out[:n], A @ y, rtol=1e-14)
    np.testing.assert_allclose(out[n : n + n * k].reshape(n, k), A @ Q, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(out[-1], np.trace(A), rtol=1e-14)


def _primitives(jaxpr):
    """Every equation of ``jaxpr`` and of the jaxprs inside it."""
    for eqn in jaxpr.eqns:
        yield eqn
        for v in eqn.params.values():
            inner = getattr(v, "jaxpr", v)
            if hasattr(inner, "eqns"):
                yield from _primitives(inner)


@pytest.mark.parametrize("k", [1, 4])
def test_tangent_field_keeps_the_lane_axis_last(k):
    """Batched as the engine batches it (state ``(n + n k, B)``), the tangent field moves no
    lane axis: no concatenate, no transpose of more than one row. (A reshape or concatenate
    inside it moved the lanes first, and XLA then transposed every stage's tangents at each
    use: 1.1x slower for one exponent, 1.7-2.1x for four.)"""
    import jax

    from rotorjax._analysis.lyapunov import tangent_field

    B, n = 16, 4
    g = tangent_field(rj.get_model("coupled"), n, k, False)
    p = jax.tree_util.tree_map(
        lambda x: jnp.broadcast_to(jnp.asarray(x, float), (B,)),
        rj.Params(3.5, 0.05, 0.01, 0.05, 0.1),
    )
    fb = jax.vmap(g, in_axes=(0, 1, 0), out_axes=1)
    jaxpr = jax.make_jaxpr(fb)(jnp.zeros(B), jnp.zeros((n + n * k, B)), p).jaxpr
    moves = [
        str(e.primitive)
        for e in _primitives(jaxpr)
        if str(e.primitive) == "concatenate"
        or (str(e.primitive) == "transpose" and min(e.invars[0].aval.shape) > 1)
    ]
    assert moves == []


def test_a_rotor_alone_gives_the_bits_it_gets_in_a_batch():
    """One rotor runs on a padded 8-lane program, not a one-lane one (whose machine code,
    with XLA's default CPU emitters, rounded the tangent run differently): the same rotor
    gives the same bits alone, in a batch and in an atlas."""
    B1 = np.linspace(0.06, 0.179, 16)
    kw = dict(transient_cycles=30, record_cycles=60, num_exponents=1)
    cfg = rj.Integrator(devices=1)
    batch = lyapunov("coupled", rj.Params(3.5, 0.05, 0.0, 0.045, B1), integrator=cfg, **kw)
    for i in (0, 5, 15):
        alone = lyapunov("coupled", rj.Params(3.5, 0.05, 0.0, 0.045, B1[i]), integrator=cfg, **kw)
        np.testing.assert_array_equal(alone.exponents, batch.exponents[i])
        np.testing.assert_array_equal(alone.trajectory.final_state, batch.trajectory.final_state[i])
        np.testing.assert_array_equal(alone.trajectory.num_steps, batch.trajectory.num_steps[i])


def test_batch_means_stderr_of_a_white_series_is_the_error_of_its_mean():
    from rotorjax._analysis.lyapunov import batch_means_stderr, block_length

    assert block_length(2000) == 45 and block_length(1) == 1
    x = np.random.default_rng(3).standard_normal((400, 2000))  # 400 white series of 2000
    se = batch_means_stderr(x, axis=-1)
    # the error of the mean of 2000 unit normals is 1/sqrt(2000); 44 batches estimate it to
    # about 1/sqrt(2 * 43) = 11% each, the median of 400 to about 1%
    np.testing.assert_allclose(np.median(se), 1 / np.sqrt(2000), rtol=0.05)
    assert np.all(np.isnan(batch_means_stderr(x[:, :3], axis=-1)))  # fewer than two blocks


def test_every_exponent_has_its_standard_error(grid_run):
    res = grid_run
    se = np.asarray(res.stderr)
    assert se.shape == np.asarray(res.exponents).shape
    assert np.all(np.isfinite(se[0])) and np.all(se[0] >= 0) and np.all(np.isnan(se[1]))
    # the standard error is the scatter of block means of the record's own per-cycle growth
    from rotorjax._analysis.lyapunov import batch_means_stderr

    r = np.asarray(res.running[0, 0])  # one lane, sorted running estimates (K, k)
    K = r.shape[0]
    if r.shape[1] == 1:
        logs = np.diff(np.concatenate([[0.0], r[:, 0] * 2 * np.pi * np.arange(1, K + 1)]))
        np.testing.assert_allclose(se[0, 0, 0], batch_means_stderr(logs, 0) / (2 * np.pi))


def _other_basis(n, k):
    """An orthonormal tangent start other than :func:`initial_basis`'s (another seed)."""
    q, r = np.linalg.qr(np.random.default_rng(99).standard_normal((n, k)))
    return q * np.sign(np.diag(r))[None, :]


# A synchronous approach with a strong non-normal transient growth (case (26) with internal
# damping only, from rest): the growth of ONE tangent vector over a window depends on where
# the vector points at the window's start (issue 34: in rotated coordinates 0.0077 instead of
# 0.0033); the largest singular value of the window's propagator does not. The runs differ
# only in their steps (the error norm sees the rotated state and the other tangents): the
# orbit is not chaotic, so the two agree to the integration's tolerance (measured: ~1e-9
# relative; 1e-6 allowed).
@pytest.mark.parametrize("num", [1, None])
def test_the_transient_measure_does_not_depend_on_coordinates_or_tangent_seed(
    num, rng, monkeypatch
):
    import importlib

    from rotorjax import get_model

    module = importlib.import_module("rotorjax._analysis.lyapunov")
    p = rj.Params(3.5, 0.0, 0.05, 0.045, 0.179)
    kw = dict(transient_cycles=100, record_cycles=4, num_exponents=num)
    base = float(lyapunov("coupled", p, np.zeros(4), **kw).transient_max)
    R, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    M = R[[2, 0, 3, 1]]  # an orthogonal matrix times a permutation
    rotated = float(lyapunov(_rotated(get_model("coupled"), M), p, np.zeros(4), **kw).transient_max)
    monkeypatch.setattr(module, "initial_basis", _other_basis)
    coupled = get_model("coupled")
    seeded = float(lyapunov(lambda t, y, a: coupled(t, y, a), p, np.zeros(4), **kw).transient_max)
    assert base > 0.0
    np.testing.assert_allclose([rotated, seeded], base, rtol=1e-6)

import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax._lyapunov import lyapunov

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
    from rotorjax._lyapunov import _gram_schmidt

    Q = rng.normal(size=(4, k)) * np.array([1e3, 1.0, 1e-2, 10.0])[:, None]
    q, d = _gram_schmidt(jnp.asarray(Q))
    _, r = np.linalg.qr(Q)
    np.testing.assert_allclose(np.asarray(d), np.abs(np.diag(r)), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(q).T @ np.asarray(q), np.eye(k), atol=1e-14)
    R = np.asarray(q).T @ Q  # upper triangular, with the diagonal d
    np.testing.assert_allclose(np.tril(R, -1), 0, atol=1e-10 * np.abs(Q).max())

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rotorjax._model.trig import _P1, _P2, _P3, _P4, _PI_2, sincos


@pytest.mark.parametrize("lo, hi", [(-10.0, 10.0), (0.0, 1e4), (1e4, 1e6), (1e6, 1e8)])
def test_sincos_matches_libm_to_two_ulp(rng, lo, hi):
    x = rng.uniform(lo, hi, 20000)
    s, c = map(np.asarray, jax.jit(sincos)(jnp.asarray(x)))
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=1.2e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=1.2e-16)
    # relative accuracy too, away from the zeros (where libm's own result is tiny)
    big = np.abs(np.sin(x)) > 1e-3
    assert np.max(np.abs(s - np.sin(x))[big] / np.spacing(np.abs(np.sin(x))[big])) <= 2


def test_sincos_on_the_quadrant_boundaries_and_landing_points():
    k = np.arange(-40, 4000)
    for x in (k * np.pi / 2, 2 * np.pi * k, np.nextafter(k * np.pi / 4, np.inf)):
        s, c = map(np.asarray, sincos(jnp.asarray(x)))
        np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=1.2e-16)
        np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=1.2e-16)
    s, c = sincos(0.0)
    assert float(s) == 0.0 and float(c) == 1.0


def test_reduction_constants_sum_to_half_pi():
    import math
    from fractions import Fraction

    parts = [_P1, _P2, _P3]
    for p in parts:  # 27 significant bits: n * p is exact for n < 2**26
        mantissa, _ = math.frexp(p)
        assert (mantissa * 2**27).is_integer()
    rest = _PI_2 - sum(Fraction(p) for p in (*parts, _P4))
    assert abs(float(rest)) < 1e-40


def test_sincos_differentiates_to_cos_and_minus_sin():
    x = jnp.linspace(-7.0, 30.0, 101)
    ds = jax.vmap(jax.grad(lambda t: sincos(t)[0]))(x)
    dc = jax.vmap(jax.grad(lambda t: sincos(t)[1]))(x)
    np.testing.assert_allclose(ds, np.cos(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dc, -np.sin(x), rtol=0, atol=1e-15)

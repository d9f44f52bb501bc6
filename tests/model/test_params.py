import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj


@pytest.mark.parametrize(
    "field,value,msg",
    [
        ("r", 0.0, "'r' must be > 0"),
        ("r", -1.0, "'r' must be > 0"),
        ("he", -0.01, "'he' must be >= 0"),
        ("hi", -0.01, "'hi' must be >= 0"),
        ("mu", 0.0, "'mu' must be > 0"),
        ("B0", float("nan"), "'B0' must be finite"),
        ("B1", float("inf"), "'B1' must be finite"),
    ],
)
def test_invalid_parameters_name_the_field(field, value, msg):
    kw = dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
    kw[field] = value
    with pytest.raises(ValueError, match=msg):
        rj.Params(**kw)


def test_array_validation_and_broadcast():
    with pytest.raises(ValueError, match="'he'"):
        rj.Params(r=3.5, he=np.array([0.1, -0.1]))
    p = rj.Params(r=3.5, B0=np.linspace(0.02, 0.08, 7)[:, None], B1=np.linspace(0, 1, 12))
    assert p.batch_shape == (7, 12)
    assert p.broadcast().he.shape == (7, 12)


def test_zeta_conversion():
    p = rj.Params.from_zeta(r=2.0, zeta_e=0.05, zeta_i=0.02, B0=0.01, B1=0.1)
    assert np.isclose(p.he, 0.05) and np.isclose(p.hi, 0.02)
    assert np.isclose(p.zeta_e, 0.05) and np.isclose(p.zeta_i, 0.02)
    with pytest.raises(ValueError, match="zeta_e"):
        rj.Params.from_zeta(r=2.0, zeta_e=-1.0)


def test_params_is_a_vmappable_pytree():
    p = rj.Params(r=jnp.array([1.0, 2.0]), he=0.1)
    rates = jax.vmap(lambda q: q.contraction_rate())(p.broadcast())
    np.testing.assert_allclose(rates, [-0.2, -0.2])
    # host fields give NumPy's result, JAX fields JAX's: the same bits
    host = rj.Params(r=1.0, he=np.array([0.1, 0.03]), hi=np.array([0.0, 0.07]))
    on_jax = rj.Params(r=1.0, he=jnp.array([0.1, 0.03]), hi=jnp.array([0.0, 0.07]))
    assert isinstance(host.contraction_rate(), np.ndarray)
    assert isinstance(on_jax.contraction_rate(), jax.Array)
    np.testing.assert_array_equal(host.contraction_rate(), np.asarray(on_jax.contraction_rate()))


def test_damping_conversion_is_eq17_in_one_place():
    from rotorjax._model import damping_coefficient
    from rotorjax._model.params import damping_ratio

    r = np.array([2.0, 3.5])
    assert np.array_equal(damping_coefficient([0.01, 0.02], r), 2 * np.array([0.01, 0.02]) / r)
    assert np.array_equal(damping_ratio(damping_coefficient(0.01, 2.0), 2.0), 0.01)
    p = rj.Params.from_zeta(r, 0.01, 0.02)
    assert np.array_equal(p.he, damping_coefficient(0.01, r))
    assert np.array_equal(p.zeta_i, damping_ratio(p.hi, r))
    # traceable: the damping of a fit can be differentiated through
    grad = jax.grad(lambda z: damping_coefficient(z, 2.0))(0.01)
    assert grad == pytest.approx(1.0)

"""The fused loop's tableaux are diffrax's, float for float, and it runs without diffrax."""

import subprocess
import sys

import pytest

from rotorjax._engine import SOLVERS
from rotorjax._engine.step import tableau
from rotorjax._engine.tableaux import TABLEAUX, from_diffrax


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_the_written_out_tableaux_are_diffraxs(name):
    ours, theirs = TABLEAUX[name], from_diffrax(name)
    for field in ("c", "a", "b", "e", "fsal", "order"):
        assert getattr(ours, field) == getattr(theirs, field), (name, field)
    assert tableau(name) is ours
    assert len(ours.b) == len(ours.c) + 1 and len(ours.a) == len(ours.c)


def test_every_solver_has_a_tableau_and_an_unknown_one_is_named():
    assert set(TABLEAUX) == set(SOLVERS)
    with pytest.raises(ValueError, match="unknown solver 'rk4'"):
        tableau("rk4")
    assert "tsit5" in SOLVERS and "rk4" not in SOLVERS


def test_a_fused_run_imports_no_diffrax():
    code = (
        "import sys, jax; jax.config.update('jax_enable_x64', True); import rotorjax as rj; "
        "tr = rj.simulate('coupled', rj.Params(3.5, 0.05, 0.0, 0.05, 0.1), record_cycles=2); "
        "assert tr.section.shape == (2, 4); print('diffrax' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"], out.stderr[-2000:]


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_the_dense_output_is_diffraxs_interpolant(name):
    """``dense_point`` on a step's stages gives diffrax's own interpolation of that step
    (``solver.interpolation_cls``), at every theta, to rounding."""
    import jax.numpy as jnp
    import numpy as np

    from rotorjax._engine.step import Step, dense_point

    tab = TABLEAUX[name]
    rng = np.random.default_rng(3)
    n = len(tab.c) + 1
    ks = tuple(jnp.asarray(rng.normal(size=3)) for _ in range(n))
    y0, h = jnp.asarray(rng.normal(size=3)), 0.37
    y1 = y0 + h * sum(b * k for b, k in zip(tab.b, ks, strict=True))
    theirs = SOLVERS[name]().interpolation_cls(
        t0=0.0, t1=h, y0=y0, y1=y1, k=jnp.stack([h * k for k in ks])
    )
    for theta in (0.0, 0.13, 0.5, 0.77, 1.0):
        ours = dense_point(tab, Step(0.0, h, y0, ks), theta)
        np.testing.assert_allclose(ours, theirs.evaluate(theta * h), rtol=1e-13, atol=1e-14)
    # at theta = 1 it is the step's solution (Dopri8's printed coefficients: to 1e-12)
    np.testing.assert_allclose(dense_point(tab, Step(0.0, h, y0, ks), 1.0), y1, rtol=1e-11)

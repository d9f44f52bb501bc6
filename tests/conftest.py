import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import rotorjax as rj  # noqa: E402

#: The paper's chaotic case (26).
CASE_26 = dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
#: The paper's quasi-periodic case (28).
CASE_28 = dict(r=2.16, he=0.0015, hi=0.002, B0=0.029, B1=0.02)


@pytest.fixture
def case26():
    return rj.Params(**CASE_26)


@pytest.fixture
def case28():
    return rj.Params(**CASE_28)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)

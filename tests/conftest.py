import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import rotorjax as rj  # noqa: E402
from rotorjax.paper import CASE_26, CASE_28  # noqa: E402  (the paper's cases (26) and (28))


@pytest.fixture
def case26():
    return rj.Params(**CASE_26)


@pytest.fixture
def case28():
    return rj.Params(**CASE_28)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)

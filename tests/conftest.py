import os
import pathlib

# The command line's XLA flags for every test (read when XLA starts, so before any test runs
# a computation), so that each test checks the programs a `rotorjax` command runs whatever
# ran first in its pytest-xdist worker; ROTORJAX_TEST_XLA=default keeps JAX's own
# (tests/engine/test_widths.py runs a check that way in a subprocess).
if os.environ.get("ROTORJAX_TEST_XLA") != "default":
    from rotorjax._setup import add_xla_flags

    add_xla_flags()

import jax  # noqa: E402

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


@pytest.fixture(scope="session")
def notebook_cache(request, tmp_path_factory):
    """The folder where notebooks executed at reduced size are cached (docs/notebook_cache.py):
    one per test session, shared by the pytest-xdist workers (so the docs build and the
    notebook tests execute each notebook once between them); ``$ROTORJAX_NOTEBOOK_CACHE`` if
    set (a cache kept across sessions)."""
    import os

    explicit = os.environ.get("ROTORJAX_NOTEBOOK_CACHE")
    if explicit:
        return pathlib.Path(explicit)
    base = tmp_path_factory.getbasetemp()
    if hasattr(request.config, "workerinput"):  # xdist: the session's folder, above the worker's
        base = base.parent
    return base / "notebook-cache"


@pytest.fixture(scope="session")
def nbcache():
    """The module docs/notebook_cache.py (build tooling, loaded by its path)."""
    import importlib.util
    import sys

    path = pathlib.Path(__file__).resolve().parent.parent / "docs" / "notebook_cache.py"
    if "rotorjax_notebook_cache" not in sys.modules:
        spec = importlib.util.spec_from_file_location("rotorjax_notebook_cache", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # (its dataclass looks its module up)
        spec.loader.exec_module(module)
    return sys.modules["rotorjax_notebook_cache"]

"""notebooks/03_identification.ipynb executed at the reduced sizes of its metadata (from the
cache the docs build renders, docs/notebook_cache.py): the parameters are recovered."""

import pytest

pytest.importorskip("nbformat")
pytest.importorskip("nbclient")

from test_notebooks import outputs  # noqa: E402


@pytest.mark.slow
def test_notebook_runs_reduced_and_recovers_the_parameters(nbcache, notebook_cache):
    executed = nbcache.execute(nbcache.NOTEBOOKS / "03_identification.ipynb", notebook_cache)
    summary, images = outputs(executed)
    assert images >= 2  # the free decay, the forced orbit
    assert summary["converged"] == [True, True]
    # eq. (30) is biased at the notebook's large amplitude (nonlinear, x-y energy exchange)
    assert summary["logdec_x"] == pytest.approx(2e-3, rel=0.25)
    for name, truth in (("zeta_e", 2e-3), ("T0", 170.0), ("m", 0.4)):
        est, err = summary["free"][name]
        assert est == pytest.approx(truth, rel=0.03) and abs(est - truth) < 4 * err, name
    for name, truth in (("zeta_e", 1.5e-3), ("zeta_i", 2.5e-3), ("e", 5e-4)):
        est, err = summary["forced"][name]
        assert est == pytest.approx(truth, rel=0.1) and abs(est - truth) < 4 * err, name

"""Run notebooks/03_identification.ipynb with reduced sizes (nbclient) and check its summary."""

import json
import os
import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = pathlib.Path(__file__).resolve().parents[2] / "notebooks" / "03_identification.ipynb"
REDUCED = """FREE_DURATION = 2.0
FREE_RATE = 250.0
FORCED_DURATION = 0.8
FORCED_RATE = 500.0
MAKE_PLOTS = False"""


@pytest.mark.slow
def test_notebook_runs_reduced_and_recovers_the_parameters():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(c.get("outputs", []) == [] for c in nb.cells if c.cell_type == "code")
    i = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
    nb.cells.insert(i + 1, nbformat.v4.new_code_cell(REDUCED))
    os.environ.setdefault("MPLBACKEND", "Agg")
    client = nbclient.NotebookClient(
        nb,
        timeout=900,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    )
    client.execute()
    out = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.output_type == "stream")
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["converged"] == [True, True]
    # eq. (30) is biased at the notebook's large amplitude (nonlinear, x-y energy exchange)
    assert summary["logdec_x"] == pytest.approx(2e-3, rel=0.25)
    for name, truth in (("zeta_e", 2e-3), ("T0", 170.0), ("m", 0.4)):
        est, err = summary["free"][name]
        assert est == pytest.approx(truth, rel=0.03) and abs(est - truth) < 4 * err, name
    for name, truth in (("zeta_e", 1.5e-3), ("zeta_i", 2.5e-3), ("e", 5e-4)):
        est, err = summary["forced"][name]
        assert est == pytest.approx(truth, rel=0.1) and abs(est - truth) < 4 * err, name

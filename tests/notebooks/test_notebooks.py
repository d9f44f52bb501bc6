"""The notebooks of ``notebooks/``: committed without outputs, with their reduced sizes in
their metadata (``rotorjax.reduced``); executed at those sizes (docs/notebook_cache.py, from the
same cache the docs build renders, so in the suite each notebook runs once for both) and their
outputs checked: no error, figures drawn, the printed summary.

03_identification is checked in test_notebook_identification.py."""

import json

import pytest

nbformat = pytest.importorskip("nbformat")
pytest.importorskip("nbclient")

LABELS = {
    "synchronous",
    "synchronous-after-chaotic-transient",
    "quasi-periodic",
    "chaotic",
    "unsettled",  # still converging at these reduced horizons (issue 13)
}


def _valid(label: str) -> bool:
    return label in LABELS or (label.startswith("period-") and int(label[7:]) >= 2)


def test_every_notebook_is_clean_and_carries_its_reduced_sizes(nbcache):
    """Each notebook (any added to notebooks/ too): no outputs in git, one ``parameters`` cell,
    reduced sizes that only reassign its names, inserted right after it."""
    sources = nbcache.notebooks()
    assert len(sources) >= 3
    for source in sources:
        nb = nbformat.read(source, as_version=4)
        assert all(c.get("outputs", []) == [] for c in nb.cells if c.cell_type == "code"), (
            f"{source.name}: outputs must be cleared in git"
        )
        assert all(c.get("execution_count") is None for c in nb.cells if c.cell_type == "code")
        reduced = nbcache.reduced_code(nb, source.name)  # raises, naming it, if missing or bad
        run = nbcache.prepared(nb, source.name)
        i = nbcache.parameters_index(run, source.name)
        assert run.cells[i + 1].metadata["tags"] == [nbcache.INJECTED_TAG]
        assert reduced.strip() in run.cells[i + 1].source
        assert nbcache.NOTE_TAG in run.cells[1].metadata["tags"]
        assert len(run.cells) == len(nb.cells) + 2


def outputs(executed):
    """(the JSON summary printed by the last cell, the number of figures) of an executed
    notebook; fails on any error output."""
    nb = executed.read()
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors, errors
    images = sum("image/png" in o.get("data", {}) for c in code for o in c.outputs)
    out = "".join(o.get("text", "") for o in code[-1].outputs if o.output_type == "stream")
    return json.loads(out.strip().splitlines()[-1]), images


@pytest.mark.slow
def test_notebook_01_one_rotor(nbcache, notebook_cache):
    executed = nbcache.execute(nbcache.NOTEBOOKS / "01_one_rotor.ipynb", notebook_cache)
    summary, images = outputs(executed)
    assert images >= 5  # Lyapunov plot, two eight-panel figures, two orbit plots
    assert _valid(summary["case26"]) and _valid(summary["case28"])
    assert summary["case26"] == "chaotic"  # eq. (26): chaotic already after 150 cycles
    lam = summary["lambda"]
    assert len(lam) == 4 and lam == sorted(lam, reverse=True)
    assert abs(summary["sum_residual"]) < 1e-6  # sum rule: sum(lambda) = -2 (he + hi)
    assert summary["r_rig"] == pytest.approx(2.164, abs=1e-3)  # eq. (32): r = 2.16
    assert summary["u_per_x"] == pytest.approx(40.32, abs=0.01)  # section 7: 40.4 1/m


@pytest.mark.slow
def test_notebook_02_atlases_and_bifurcations(nbcache, notebook_cache):
    source = nbcache.NOTEBOOKS / "02_atlases_and_bifurcations.ipynb"
    executed = nbcache.execute(source, notebook_cache)
    summary, images = outputs(executed)
    assert images >= 3  # the motion map, the Lyapunov map, the bifurcation diagram
    assert summary["num_rotors"] == 3 * 2 * 2
    assert set(summary["atlas"]) == {"he=0.05,hi=0", "he=0,hi=0.05", "he=0.005,hi=0.005"}
    for counts in summary["atlas"].values():
        assert sum(counts.values()) == 4 and all(_valid(k) for k in counts)
    assert set(summary["sweep"]) == {"S1", "S2", "S3"}
    for labs in summary["sweep"].values():
        assert len(labs) == 2 and all(_valid(k) for k in labs)
    assert (executed.work / "fig4_atlas.h5").exists() and (executed.work / "fig6_sweep.h5").exists()

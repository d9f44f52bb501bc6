"""The notebooks of ``notebooks/``: committed without outputs, with their reduced sizes in
their metadata (``rotorjax.reduced``); executed at those sizes (docs/notebook_cache.py, from the
same cache the docs build renders, so in the suite each notebook runs once for both) and their
outputs checked: no error, figures drawn, the printed summary.

03_identification is checked in test_notebook_identification.py."""

import json
import os
import pathlib
import subprocess
import sys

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
    # the text's claim: at these horizons (1000 + 300 here, for these four rotors as at the
    # paper's 2000 + 2000) every rotor of the three sets settles, the weakly damped Fig. 4c
    # set included; at 300 + 300 23 of its 24 were unsettled
    assert summary["unsettled"] == 0
    assert not any("unsettled" in counts for counts in summary["atlas"].values())
    assert summary["case26"] == "chaotic"  # the rotor nearest case (26): chaotic, as in Fig. 4a
    # the files went to OUT (a temporary folder), nothing into the folder the kernel ran in
    assert summary["files"] == ["fig4_atlas.h5", "fig6_sweep.h5"]
    assert sorted(p.name for p in executed.work.iterdir()) == []


@pytest.mark.slow
def test_notebook_04_interactive(nbcache, notebook_cache):
    """The explorers' notebook runs (every explorer built, without a browser:
    tests/interactive/test_browser.py drives them); with no atlas found it makes one in OUT."""
    executed = nbcache.execute(nbcache.NOTEBOOKS / "04_interactive.ipynb", notebook_cache)
    summary, _ = outputs(executed)
    assert _valid(summary["rotor"]) and summary["sweep_values"] == 2
    assert summary["atlas_axes"]["damping"] == 3  # the three sets of Fig. 4
    made = (executed.work / "fig4_small.h5").resolve()  # no atlas found: made, in OUT = "."
    assert pathlib.Path(summary["atlas"]) == made and made.is_file()


#: The first cells of each notebook that set its files up: the parameters and the setup cell
#: after them (imports, OUT, where the inputs are), run alone: nothing heavy is computed.
SETUP_CELLS = 2


def _setup(nbcache, name: str, cwd, env) -> dict:
    """Run a notebook's parameters and setup cells in ``cwd`` (magics dropped); the names
    they define that name files, as strings."""
    nb = nbformat.read(nbcache.NOTEBOOKS / name, as_version=4)
    i = nbcache.parameters_index(nb, name)
    code = "\n".join(c.source for c in nb.cells[i : i + SETUP_CELLS])
    code = "\n".join(line for line in code.splitlines() if not line.startswith("%"))
    code += (
        "\nimport json as _j\nprint(_j.dumps({k: str(v) for k, v in dict(globals()).items()"
        " if k in ('OUT', 'ATLAS_FILE', 'SWEEP_FILE')}))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_notebooks_find_their_inputs_and_never_write_into_their_folder(nbcache, tmp_path):
    """Run from ``notebooks/`` as Jupyter runs them, beside a repository root that holds the
    README's main job (``fig4_quick.h5``): 04 explores that atlas, and every notebook's
    files go to OUT, a folder of its own, not ``notebooks/``."""
    root = tmp_path / "clone"
    folder = root / "notebooks"
    folder.mkdir(parents=True)
    (root / "fig4_quick.h5").write_bytes(b"")  # only looked for, not opened here
    env = {**os.environ, "PYTHONPATH": str(nbcache.ROOT), "TMPDIR": str(tmp_path)}
    for name in ("02_atlases_and_bifurcations.ipynb", "04_interactive.ipynb"):
        names = _setup(nbcache, name, folder, env)
        out = pathlib.Path(names["OUT"])
        assert out.is_absolute() and folder not in out.parents and out != folder, (name, out)
    assert names["ATLAS_FILE"] == str(root / "fig4_quick.h5")  # 04: the main job's atlas
    assert pathlib.Path(names["SWEEP_FILE"]).parent == out  # none there: made in OUT
    assert list(folder.iterdir()) == []

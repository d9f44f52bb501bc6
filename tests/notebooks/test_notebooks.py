"""Run notebooks 01 (one rotor) and 02 (atlases and bifurcations) with reduced sizes (nbclient,
sizes injected after the "parameters" cell, working directory a temporary folder) and check
their outputs: no error, figures drawn, the printed summary."""

import json
import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = pathlib.Path(__file__).resolve().parents[2] / "notebooks"
LABELS = {
    "synchronous",
    "synchronous-after-chaotic-transient",
    "quasi-periodic",
    "chaotic",
    "unsettled",  # still converging at these reduced horizons (issue 13)
}


def _valid(label: str) -> bool:
    return label in LABELS or (label.startswith("period-") and int(label[7:]) >= 2)


def _run(name: str, reduced: str, cwd: pathlib.Path):
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    assert all(c.get("outputs", []) == [] for c in nb.cells if c.cell_type == "code"), (
        f"{name}: outputs must be cleared in git"
    )
    i = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
    nb.cells.insert(i + 1, nbformat.v4.new_code_cell(reduced))
    client = nbclient.NotebookClient(
        nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}
    )
    client.execute()
    images = sum(
        "image/png" in o.get("data", {})
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
    )
    out = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.output_type == "stream")
    return json.loads(out.strip().splitlines()[-1]), images


@pytest.mark.slow
def test_notebook_01_one_rotor(tmp_path):
    reduced = "TRANSIENT = 150\nRECORD = 200\nSAMPLES = 16\nPLOT_CYCLES = 5"
    summary, images = _run("01_one_rotor.ipynb", reduced, tmp_path)
    assert images >= 5  # Lyapunov plot, two eight-panel figures, two orbit plots
    assert _valid(summary["case26"]) and _valid(summary["case28"])
    assert summary["case26"] == "chaotic"  # eq. (26): chaotic already after 150 cycles
    lam = summary["lambda"]
    assert len(lam) == 4 and lam == sorted(lam, reverse=True)
    assert abs(summary["sum_residual"]) < 1e-6  # sum rule: sum(lambda) = -2 (he + hi)
    assert summary["r_rig"] == pytest.approx(2.164, abs=1e-3)  # eq. (32): r = 2.16
    assert summary["u_per_x"] == pytest.approx(40.32, abs=0.01)  # section 7: 40.4 1/m


@pytest.mark.slow
def test_notebook_02_atlases_and_bifurcations(tmp_path):
    reduced = (
        "B0 = [0.03, 0.045]\nB1 = [0.10, 0.18]\nTRANSIENT = 100\nRECORD = 100\n"
        "R_VALUES = [2.5, 3.5]\nSWEEP_TRANSIENT = 100\nSWEEP_RECORD = 20"
    )
    summary, images = _run("02_atlases_and_bifurcations.ipynb", reduced, tmp_path)
    assert images >= 3  # the motion map, the Lyapunov map, the bifurcation diagram
    assert summary["num_rotors"] == 3 * 2 * 2
    assert set(summary["atlas"]) == {"he=0.05,hi=0", "he=0,hi=0.05", "he=0.005,hi=0.005"}
    for counts in summary["atlas"].values():
        assert sum(counts.values()) == 4 and all(_valid(k) for k in counts)
    assert set(summary["sweep"]) == {"S1", "S2", "S3"}
    for labs in summary["sweep"].values():
        assert len(labs) == 2 and all(_valid(k) for k in labs)
    assert (tmp_path / "fig4_atlas.h5").exists() and (tmp_path / "fig6_sweep.h5").exists()

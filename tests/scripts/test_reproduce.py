"""scripts/reproduce_paper.py --quick, end to end: every figure, data file and the table are
written, the table has one row per claim, and the numbers the quick run can already settle
(the conversion of eqs. (29)-(32), case (26) chaotic with the sum rule, case (28)
quasi-periodic, eq. (27)) agree with the paper."""

import importlib.util
import json
import os
import pathlib
import subprocess
import sys

import h5py
import pytest

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "reproduce_paper.py"


def _module():
    spec = importlib.util.spec_from_file_location("reproduce_paper", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_claims_are_unique_and_point_to_written_files():
    mod = _module()
    ids = [c.id for c in mod.CLAIMS]
    assert len(ids) == len(set(ids)) and len(ids) >= 40
    written = set(mod.FIGURES) | set(mod.DATA_FILES)
    for c in mod.CLAIMS:
        assert c.where and c.text and callable(c.check), c.id
        assert set(c.files) <= written, c.id
        assert set(c.stages) <= {
            "conversion",
            "cases",
            "duffing",
            "fig4a",
            "fig4b",
            "fig4c",
            "rig",
            "fig6",
        }, c.id


def test_a_failed_stage_is_reported_not_hidden():
    mod = _module()
    rows = mod.evaluate({}, {"cases": "RuntimeError: boom"}, "quick")
    by_id = {r["id"]: r for r in rows}
    assert by_id["fig8"]["verdict"] == mod.ERROR and "boom" in by_id["fig8"]["produced"]
    assert by_id["fig5-window"]["verdict"] == mod.AGREES  # needs no stage: 23.9 cycles ~ 20


@pytest.mark.slow
def test_quick_reproduction_writes_everything(tmp_path):
    mod = _module()
    out = tmp_path / "repro"
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--out", str(out), "--quick"],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    for stage in ("conversion", "cases", "duffing", "fig4a", "fig4b", "fig4c", "rig", "fig6"):
        assert f"] {stage} ok (" in proc.stdout, stage  # progress per stage, with its time
    for name in mod.FIGURES:
        path = out / name
        assert path.stat().st_size > 10_000 and path.read_bytes()[:4] == b"\x89PNG", name
    for name in mod.DATA_FILES:
        assert (out / name).stat().st_size > 0, name
    for name in ("fig4a.h5", "fig4b.h5", "fig4c.h5", "sec8_rig.h5"):
        with h5py.File(out / name) as f:
            assert f.attrs["format"] == "rotorjax-atlas" and bool(f.attrs["complete"])
    with h5py.File(out / "fig6.h5") as f:
        assert f.attrs["format"] == "rotorjax-sweep"

    table = (out / "REPRODUCTION.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    ids = {line.split("|")[1].strip() for line in rows}
    assert {c.id for c in mod.CLAIMS} <= ids  # a row per claim
    claims = {r["id"]: r for r in json.loads((out / "claims.json").read_text())["rows"]}
    assert len(claims) == len(mod.CLAIMS)
    verdicts = {"agrees", "partly", "disagrees", "not checked"}
    assert all(r["verdict"] in verdicts for r in claims.values())  # no stage failed
    assert all(r["why"] for r in claims.values() if r["verdict"] in ("partly", "disagrees"))
    # what even the quick sizes settle:
    for cid in ("conv-32", "fig9-axes", "eq27", "s5-26-chaos", "fig8", "s5-28-qp", "fig9-half"):
        assert claims[cid]["verdict"] == "agrees", (cid, claims[cid])
    conv = json.loads((out / "conversion.json").read_text())
    values = {r["quantity"]: r["rotorjax"] for r in conv["rows"]}
    assert values["r"] == pytest.approx(2.164, abs=1e-3)
    assert values["sqrt_mu"] == pytest.approx(26.177, abs=1e-3)

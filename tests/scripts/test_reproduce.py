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
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "reproduce_paper.py"
#: The committed table (made by the full mode).
TABLE = ROOT / "docs" / "REPRODUCTION.md"
#: The stages of the three shipped Fig. 4 atlases.
ATLASES = ("fig4a", "fig4b", "fig4c")
REGENERATE = (
    "regenerate with python scripts/reproduce_paper.py --out repro --only fig4a,fig4b,fig4c "
    "--update docs/REPRODUCTION.md (or the whole table: python scripts/reproduce_paper.py "
    "--out repro && cp repro/REPRODUCTION.md docs/)"
)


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


def test_the_committed_table_has_a_row_per_claim_and_its_summary():
    mod = _module()
    text = TABLE.read_text()
    rows = mod.parse_table(text)
    assert set(rows) == {c.id for c in mod.CLAIMS}, REGENERATE
    summary = [line for line in text.splitlines() if line.startswith("Summary: ")]
    assert len(summary) == 1 and "Mode: **full**" in text
    assert _counts(summary[0]) == _counts(mod.summary_line(list(rows.values()))), REGENERATE


def _counts(summary: str) -> dict[str, int]:
    """The verdict counts of a summary line, whatever their order."""
    body = summary.removeprefix("Summary: ").rsplit(" of ", 1)[0]
    return {part.split(" ", 1)[1]: int(part.split(" ", 1)[0]) for part in body.split(", ")}


def _fig6(labels, sections, starts=None):
    """Synthetic Fig. 6 results: ``labels[v][i]`` of S1-S3 at r = 8.5, 9.25, 9.5 and their
    sections; ``starts``: ``(values, labels, sections)`` of random initial states."""
    code = {"synchronous": 1, "quasi-periodic": 4, "chaotic": 5}
    f = dict(
        values=[8.5, 9.25, 9.5],
        ic=["S1", "S2", "S3"],
        motion=[[code[lab] for lab in row] for row in labels],
        period=[[1 for _ in row] for row in labels],
        section=np.asarray(sections, float),
    )
    if starts is not None:
        f["starts"] = dict(values=starts[0], labels=starts[1], section=np.asarray(starts[2]))
    return {"fig6": f}


def test_a_lost_initial_state_is_undetermined_where_random_starts_reach_the_motion():
    mod = _module()
    by_id = {c.id: c.check for c in mod.CLAIMS}
    sync, qp = "synchronous", "quasi-periodic"
    whirl = np.tile([0.5, 0.0, 0.5, 0.0], (8, 1))  # S1's synchronous whirl, one point
    other = np.tile([2.0, 0.0, 2.0, 0.0], (8, 1))  # another synchronous whirl
    torus = np.stack([np.cos(np.arange(8)), np.sin(np.arange(8)), np.zeros(8), np.zeros(8)], 1)
    labels = [[sync, qp, sync], [sync, qp, sync], [sync, qp, sync]]  # S2 quasi-periodic at 9.25
    sections = [[whirl, torus, other]] * 3
    ctx = {"mode": "full"}
    # S3 synchronous at 8.5 where the paper says quasi-periodic: no random starts run
    produced, verdict, _ = by_id["fig6-S3-8.5"](_fig6(labels, sections), ctx)
    assert verdict == "disagrees" and "none run" in produced
    # ... 3 of 4 random starts reach a torus there: not determined by the lost S3
    starts = ([8.5], [[qp, qp, sync, qp]], [[torus, torus, whirl, torus]])
    produced, verdict, why = by_id["fig6-S3-8.5"](_fig6(labels, sections, starts), ctx)
    assert verdict == mod.UNDETERMINED and "3 of 4 reach quasi-periodic" in produced
    assert "r = 8.5" in why and "S3" in why
    # ... none does: a disagreement that says so
    starts = ([8.5], [[sync] * 4], [[whirl] * 4])
    produced, verdict, why = by_id["fig6-S3-8.5"](_fig6(labels, sections, starts), ctx)
    assert verdict == "disagrees" and "0 of 4" in produced and "no random initial" in why
    # S2 synchronous coinciding with S1 at 9.25, 9.5: S1 (given) reaches it itself, so it
    # exists; a start on another whirl does not count
    starts = ([9.25, 9.5], [[sync, sync], [sync, qp]], [[whirl, other], [other, torus]])
    produced, verdict, why = by_id["fig6-S2-9.25"](_fig6(labels, sections, starts), ctx)
    assert "r=9.25: 1 of 2 reach synchronous coinciding with S1 (S1 itself does)" in produced
    assert "r=9.5: 0 of 2 reach synchronous coinciding with S1 (S1 itself does)" in produced
    assert verdict == mod.UNDETERMINED
    # ... where S1 is not synchronous at 9.5 and no start reaches it: disagrees, and says so
    labels_95 = [*labels[:2], [qp, qp, sync]]
    produced, verdict, why = by_id["fig6-S2-9.25"](_fig6(labels_95, sections, starts), ctx)
    assert "r=9.5: 0 of 2 reach synchronous coinciding with S1;" in produced + ";"
    assert verdict == "disagrees" and "r = 9.5" in why
    # a miss of S1 (given in the text) is never excused by random starts
    labels_s1 = [[qp, qp, sync]] * 3
    starts = ([8.5, 9.25, 9.5], [[sync]] * 3, [[whirl]] * 3)
    verdict = by_id["fig6-S1-high"](_fig6(labels_s1, sections, starts), ctx)[1]
    assert verdict == "disagrees"
    rows = mod.evaluate(_fig6(labels, sections, starts), {}, "full")
    assert mod.UNDETERMINED in mod.summary_line([r for r in rows if r["id"].startswith("fig6")])


def test_a_partial_regeneration_rewrites_only_its_rows(tmp_path):
    mod = _module()
    table = tmp_path / "REPRODUCTION.md"
    table.write_text(TABLE.read_text())
    before = mod.parse_table(table.read_text())
    row = dict(before["s8-2"], id="s8-2", files=["fig4b_motion.png"])
    row.update(produced="synchronous: 84 | all", verdict="disagrees", why="a test")
    mod.update_report(table, [row], {"fig4b": 1.5}, {}, "full")
    text = table.read_text()
    after = mod.parse_table(text)
    assert after["s8-2"]["produced"] == "synchronous: 84 | all"  # escaped and read back
    assert after["s8-2"]["verdict"] == "disagrees"
    assert {k: v for k, v in after.items() if k != "s8-2"} == {
        k: v for k, v in before.items() if k != "s8-2"
    }
    assert "| fig4b | 1.5 | ok |" in text
    assert [line for line in text.splitlines() if line.startswith("Summary: ")] == [
        mod.summary_line(list(after.values()))
    ]
    with pytest.raises(ValueError, match="quick"):
        mod.update_report(table, [row], {}, {}, "quick")
    with pytest.raises(ValueError, match="no row for nosuch"):
        mod.update_report(table, [dict(row, id="nosuch")], {}, {}, "full")


@pytest.fixture(scope="module")
def atlas_rows(tmp_path_factory):
    """The claims the three Fig. 4 atlases decide, judged on one full-size run of each (the
    stage and the checks that made the committed rows)."""
    mod = _module()
    out = tmp_path_factory.mktemp("fig4")
    results = {name: mod.stage_atlas(name, out, mod.SIZES["full"]) for name in ATLASES}
    ids = set(mod.claims_of(ATLASES))
    return [r for r in mod.evaluate(results, {}, "full") if r["id"] in ids]


@pytest.mark.slow
def test_the_committed_fig4_rows_are_what_the_code_gives(atlas_rows):
    mod = _module()
    committed = mod.parse_table(TABLE.read_text())
    assert {r["id"] for r in atlas_rows} >= {"s5-4a-qp", "s5-2-4b", "s5-3-4c", "fig4-symbols"}
    drift = []
    for r in atlas_rows:
        old = committed.get(r["id"])
        new = {k: mod.esc(r[k]).replace("\\|", "|") for k in ("produced", "verdict", "why")}
        if old is None:
            drift.append(f"{r['id']}: no row in {TABLE.name}")
            continue
        for key, value in new.items():
            if old[key] != value:
                drift.append(f"{r['id']} {key}: committed {old[key]!r}, the code gives {value!r}")
    assert not drift, "\n".join([f"{TABLE} drifted; {REGENERATE}:", *drift])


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
    verdicts = {"agrees", "partly", "disagrees", "not checked", mod.UNDETERMINED}
    assert all(r["verdict"] in verdicts for r in claims.values())  # no stage failed
    assert all(r["why"] for r in claims.values() if r["verdict"] in ("partly", "disagrees"))
    # what even the quick sizes settle:
    for cid in ("conv-32", "fig9-axes", "eq27", "s5-26-chaos", "fig8", "s5-28-qp", "fig9-half"):
        assert claims[cid]["verdict"] == "agrees", (cid, claims[cid])
    conv = json.loads((out / "conversion.json").read_text())
    values = {r["quantity"]: r["rotorjax"] for r in conv["rows"]}
    assert values["r"] == pytest.approx(2.164, abs=1e-3)
    assert values["sqrt_mu"] == pytest.approx(26.177, abs=1e-3)

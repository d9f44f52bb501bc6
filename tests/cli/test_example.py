"""``rotorjax example [NAME]`` and ``--example NAME`` (the example specs shipped inside the
package): the listing, the printed spec, exactly one of SPEC / --example, and runs and resumes
of examples (tiny examples put in place of the shipped ones, so the runs take seconds)."""

import pathlib

import h5py
import pytest
from helpers import SPECS

import rotorjax as rj
from rotorjax._cli import main
from rotorjax._specs import examples

TINY_ATLAS = """# A tiny atlas.
model = "coupled"
title = "tiny atlas"
[grid]
r = 3.5
he = 0.05
B0 = [0.03]
B1 = [0.1, 0.2]
[integration]
transient_cycles = 4
record_cycles = 6
[analysis]
lyapunov = "none"
"""
TINY_SWEEP = """# A tiny sweep.
[sweep]
parameter = "r"
values = [1.0, 1.5]
[grid]
he = 0.1
B1 = 0.05
[integration]
transient_cycles = 4
record_cycles = 4
[analysis]
lyapunov = "none"
"""
TINY_BASINS = """# A tiny basin map.
[grid]
r = 1.3
he = 0.1
B1 = 0.07
[basins]
x = { component = "u", values = [-0.5, 0.5] }
y = { component = "v", values = [0.0] }
[integration]
transient_cycles = 20
record_cycles = 8
"""


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    """Three tiny examples in place of the shipped ones."""
    folder = tmp_path / "examples"
    folder.mkdir()
    for name, text in (("atlas", TINY_ATLAS), ("sweep", TINY_SWEEP), ("basins", TINY_BASINS)):
        (folder / f"tiny_{name}.toml").write_text(text)
    monkeypatch.setattr(examples, "_folder", lambda: folder)
    monkeypatch.chdir(tmp_path)
    return folder


def test_the_listing_names_every_example_and_its_command(capsys):
    code, out, err = run(capsys, "example")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].split() == ["NAME", "RUN", "WITH", "DESCRIPTION"]
    rows = {line.split()[0]: line for line in lines[1:]}
    assert sorted(rows) == sorted(p.stem for p in SPECS.glob("*.toml"))
    assert "atlas run" in rows["fig4a"] and "Fig. 4a of the seed paper" in rows["fig4a"]
    assert "bifurcation" in rows["fig6"] and "basins" in rows["basins_whirls"]
    assert "orbits continue" in rows["orbits_eq27_period2"]


def test_an_example_prints_as_its_file(capsys, tmp_path):
    code, out, _ = run(capsys, "example", "fig4a")
    assert code == 0 and out == (SPECS / "fig4a.toml").read_text()
    copy = tmp_path / "fig4a.toml"  # rotorjax example fig4a > fig4a.toml
    copy.write_text(out)
    assert rj.load_spec(str(copy)) == rj.parse_spec(rj.load_example("fig4a"))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["example", "fig5"], "unknown example 'fig5'; the examples are: basins_whirls, "),
        (["atlas", "run", "--out", "a.h5"], "give a spec file SPEC or --example NAME (one of"),
        (["atlas", "run", "s.toml", "--example", "fig4a", "--out", "a.h5"], "(not both)"),
        (["bifurcation", "--out", "s.h5"], "give a spec file SPEC or --example NAME"),
        (["basins", "--out", "b.h5"], "give a spec file SPEC or --example NAME"),
        (["orbits", "continue", "--out", "b.h5"], "give a spec file SPEC or --example NAME"),
        (["atlas", "run", "--example", "fig6", "--out", "a.h5"], "is a sweep spec, not an atlas"),
        (["bifurcation", "--example", "fig4a", "--out", "s.h5"], "is an atlas spec, not a sweep"),
        (["basins", "--example", "fig6", "--out", "b.h5"], "is a sweep spec, not a basins"),
        (["orbits", "continue", "--example", "fig6", "--out", "b.h5"], "not a continuation"),
        (["orbits", "curve", "--out", "c.h5"], "give a spec file SPEC or --example NAME"),
        (["orbits", "curve", "--example", "orbits_backbone", "--out", "c.h5"], "not a curve"),
        (["atlas", "run", "--example", "nope", "--out", "a.h5"], "unknown example 'nope'"),
    ],
)
def test_refusals_are_one_line(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err, err
    assert not list(tmp_path.iterdir())  # nothing written


def test_atlas_run_of_an_example_and_its_resume(capsys, tiny):
    code, _, err = run(
        capsys, "atlas", "run", "--example", "tiny_atlas", "--out", "a.h5", "--quiet"
    )
    assert code == 0, err
    ds = rj.open_atlas("a.h5")
    assert ds.attrs["complete"] and ds["motion_label"].size == 2
    assert ds.attrs["title"] == "tiny atlas"
    with h5py.File("a.h5") as f:
        stored = f.attrs["spec"]
    # a resume of the same example leaves the finished file as it is
    code, _, err = run(
        capsys, "atlas", "run", "--example", "tiny_atlas", "--out", "a.h5", "--resume", "--quiet"
    )
    assert code == 0, err
    with h5py.File("a.h5") as f:
        assert f.attrs["spec"] == stored
    # the same spec as a file is the same run; another spec is refused by the stored-spec check
    pathlib.Path("same.toml").write_text(TINY_ATLAS)
    assert main(["atlas", "run", "same.toml", "--out", "a.h5", "--resume", "--quiet"]) == 0
    pathlib.Path("other.toml").write_text(TINY_ATLAS.replace("he = 0.05", "he = 0.06"))
    code, _, err = run(capsys, "atlas", "run", "other.toml", "--out", "a.h5", "--resume")
    assert code == 2 and "the stored spec differs from this one (grid.he" in err
    code, _, err = run(capsys, "atlas", "run", "--example", "tiny_atlas", "--out", "a.h5")
    assert code == 2 and "--resume" in err and "--force" in err


def test_bifurcation_and_basins_of_examples(capsys, tiny):
    code, out, err = run(
        capsys, "bifurcation", "--example", "tiny_sweep", "--out", "s.h5", "--quiet", "--json"
    )
    assert code == 0, err
    assert '"values": 2' in out and rj.open_sweep("s.h5").attrs["complete"]
    code, _, err = run(
        capsys, "bifurcation", "--example", "tiny_sweep", "--out", "s.h5", "--resume", "--quiet"
    )
    assert code == 0, err  # the resume of a finished sweep of the same example
    code, out, err = run(capsys, "basins", "--example", "tiny_basins", "--out", "b.h5", "--quiet")
    assert code == 0, err
    assert rj.read_basins("b.h5").label.shape == (1, 2)


def test_orbits_continue_of_the_shipped_backbone(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(
        capsys, "orbits", "continue", "--example", "orbits_backbone", "--out", "b.h5", "--json"
    )
    assert code == 0, err
    # the hardening backbone of eq. (18) at B0 = 0: two folds between r = 0.9 and 1.6
    assert [b.kind for b in rj.read_branch("b.h5").bifurcations] == ["fold", "fold"]
    assert '"parameter": "r"' in out

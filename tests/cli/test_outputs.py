"""Every command that writes, by one discipline (issue 31): no write through a link beside
an output, no existing file replaced without --force, never a file of another kind, no
figure over a result or over its input, a resume only of the same spec; each refusal one
line, exit status 2, before any work."""

import io
import json
import os
import tomllib

import h5py
import numpy as np
import pytest
from helpers import SPEC, SPECS, fake_analyse

from rotorjax import Params
from rotorjax._cli import main
from rotorjax._cli._common import in_flags
from rotorjax._studies.atlas import run_atlas
from rotorjax._studies.basins import Attractor, Basins, write_basins

TINY = (
    'model = "coupled"\n[grid]\nr = 3.5\nhe = 0.05\nB0 = [0.03]\nB1 = [0.1]\n'
    "[integration]\ntransient_cycles = 1\nrecord_cycles = 2\n"
)
VICTIM = b"the user's own data\n"


def refused(capsys, *argv):
    """Run a command that must be refused: exit status 2, one line; returns the line."""
    code = main(list(argv))
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    return err


def _tagged(path, fmt=None):
    with h5py.File(path, "w") as f:
        if fmt is not None:
            f.attrs["format"] = fmt
        f["samples"] = np.arange(5.0)
    return path.read_bytes()


@pytest.fixture
def tiny(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY)
    return spec


@pytest.fixture(scope="module")
def atlas(tmp_path_factory):
    out = tmp_path_factory.mktemp("atlas") / "a.h5"
    spec = {**SPEC, "grid": {**SPEC["grid"], "B0": [0.02], "B1": [0.04, 0.06]}}
    run_atlas(spec, str(out), analyse_fn=fake_analyse, quiet=True, stream=io.StringIO())
    return out


def test_a_symlinked_lock_or_pieces_directory_is_refused_not_followed(capsys, tmp_path, tiny):
    victim = tmp_path / "victim"
    victim.write_bytes(VICTIM)
    out = tmp_path / "OUT.h5"
    os.symlink(victim, str(out) + ".lock")
    err = refused(capsys, "atlas", "run", str(tiny), "--out", str(out), "--quiet")
    assert f"{out}.lock: is a symbolic link" in err
    err = refused(
        capsys, "orbits", "continue", "--example", "orbits_eq27_period2", "--out", str(out)
    )
    assert f"{out}.lock: is a symbolic link" in err
    assert victim.read_bytes() == VICTIM and not out.exists()
    os.remove(str(out) + ".lock")
    (tmp_path / "elsewhere").mkdir()
    os.symlink(tmp_path / "elsewhere", str(out) + ".parts")
    err = refused(capsys, "atlas", "run", str(tiny), "--out", str(out), "--quiet")
    assert f"{out}.parts: is a symbolic link" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "argv,fmt,what",
    [
        (["orbits", "continue", "--example", "orbits_eq27_period2"], "rotorjax-branch", "branch"),
        (["orbits", "curve", "--example", "orbits_curve_whirl"], "rotorjax-curve", "curve"),
        (["basins", "--example", "basins_whirls", "--quiet"], "rotorjax-basins", "basin map"),
        (["simulate", "--cycles", "2"], "rotorjax-run", "run"),
    ],
)
def test_an_existing_output_is_replaced_only_with_force_and_only_by_its_kind(
    capsys, tmp_path, argv, fmt, what
):
    out = tmp_path / "x.h5"
    before = _tagged(out, fmt)
    err = refused(capsys, *argv, "--out", str(out))
    assert f"{out}: a rotorjax {what} exists; overwrite it with --force" in err
    for other in (None, "rotorjax-atlas"):  # a measurement, or a rotorjax file of another kind
        before = _tagged(out, other)
        for force in ([], ["--force"]):
            err = refused(capsys, *argv, "--out", str(out), *force)
            assert f"{out} is not a rotorjax {what} (" in err and "choose another" in err
            assert out.read_bytes() == before


def test_an_atlas_run_never_offers_force_over_a_measurement(capsys, tmp_path, tiny):
    record = tmp_path / "record.h5"
    before = _tagged(record)
    for force in ([], ["--force"], ["--resume"]):
        err = refused(capsys, "atlas", "run", str(tiny), "--out", str(record), "--quiet", *force)
        assert f"{record} is not a rotorjax atlas (an HDF5 file of another kind" in err
        assert "unfinished atlas" not in err
        assert record.read_bytes() == before
    sweep = tmp_path / "sweep.h5"
    _tagged(sweep, "rotorjax-atlas")
    err = refused(capsys, "bifurcation", "--example", "fig6", "--out", str(sweep), "--force")
    assert "is not a rotorjax sweep file" in err


def test_a_figure_never_replaces_a_result_or_its_input(capsys, tmp_path, atlas, monkeypatch):
    monkeypatch.chdir(atlas.parent)
    before = atlas.read_bytes()
    err = refused(capsys, "atlas", "plot", str(atlas), "--out", "a.h5")
    assert f"ATLAS {atlas} and --out a.h5 are the same file" in err
    os.symlink(atlas, tmp_path / "a.png")
    err = refused(capsys, "atlas", "plot", str(atlas), "--out", str(tmp_path / "a.png"))
    assert "are the same file" in err
    err = refused(capsys, "atlas", "plot", "a.h5", "--out", "m.png", "--lyapunov-out", "./m.png")
    assert "--out m.png and --lyapunov-out ./m.png are the same file" in err
    for argv in (
        ["basins", "--example", "basins_whirls"],
        ["bifurcation", "--example", "fig6"],
        ["orbits", "continue", "--example", "orbits_eq27_period2"],
        ["orbits", "curve", "--example", "orbits_curve_whirl"],
    ):
        out = tmp_path / "r.h5"
        err = refused(capsys, *argv, "--out", str(out), "--plot", str(tmp_path / "sub/../r.h5"))
        assert f"--out {out} and --plot" in err and "are the same file" in err
    err = refused(capsys, "simulate", "--out", "r.h5", "--plot-orbit", "r.h5")
    assert "--out r.h5 and --plot-orbit r.h5 are the same file" in err
    err = refused(capsys, "bifurcation", "--example", "fig6", "--out", "s.h5", "--plot", "a.h5")
    assert "a.h5 is not a figure (a rotorjax atlas file" in err
    png = tmp_path / "m.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n")
    err = refused(capsys, "atlas", "plot", str(atlas), "--out", str(png))
    assert f"{png}: a figure exists; overwrite it with --force" in err
    assert atlas.read_bytes() == before


def _basins_file(path, spec: dict):
    """A basin map stored with ``spec`` (a stand-in: its content is not what is tested)."""
    a = Attractor(period=1, points=np.zeros((1, 4)), count=4, kind="period 1")
    b = Basins(
        components=("u", "v"),
        x=np.array([0.0, 1.0]),
        y=np.array([0.0, 1.0]),
        label=np.zeros((2, 2), int),
        attractors=(a,),
        fractions=np.array([1.0]),
        failed_fraction=0.0,
        final_section=np.zeros((2, 2, 4)),
        params=Params(r=1.3, he=0.1, B1=0.07),
        model="coupled",
    )
    write_basins(str(path), b, title=spec.get("title", ""), spec_json=json.dumps(spec))


def test_basins_resume_keeps_only_a_map_of_the_same_spec(capsys, tmp_path):
    data = tomllib.loads((SPECS / "basins_whirls.toml").read_text())
    out = tmp_path / "b.h5"
    _basins_file(out, {**data, "grid": {**data["grid"], "r": 1.2}})
    argv = ["basins", "--example", "basins_whirls", "--out", str(out), "--resume", "--quiet"]
    err = refused(capsys, *argv)
    assert f"{out}: made from another spec (grid.r" in err and "--force" in err
    _basins_file(out, data)
    assert main(argv) == 0
    assert "period 1: 100.0% of the grid" in capsys.readouterr().out


def test_the_cluster_remedy_is_said_as_a_flag():
    line = 'spec.toml: its [cluster] table is ignored; run on it with cluster="spec"'
    assert in_flags(line).endswith("run on it with --cluster spec")

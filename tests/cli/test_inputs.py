"""Bad input fails fast and clearly (issue 15, lists 4-6): for each, the exit status, one
line naming the thing that is wrong, no traceback, nothing computed or allocated first."""

import glob
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import pytest

from rotorjax._cli import main

SMALL = """
model = "coupled"
[grid]
r = 3.5
he = 0.05
B0 = [0.03]
B1 = [0.1, 0.2]
[integration]
transient_cycles = 5
record_cycles = 5
"""


def refused(capsys, *argv, code=2, within=10.0):
    """Run the command; it must exit ``code`` quickly with one line on stderr."""
    t0 = time.perf_counter()
    assert main(list(argv)) == code
    took = time.perf_counter() - t0
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert took < within, f"refused after {took:.1f} s"
    return err


@pytest.mark.parametrize(
    "argv",
    [
        ("atlas", "run", "{d}", "--out", "{d}/a.h5"),
        ("bifurcation", "{d}", "--out", "{d}/b.h5"),
        ("basins", "{d}", "--out", "{d}/b.h5"),
        ("orbits", "continue", "{d}", "--out", "{d}/b.h5"),
    ],
)
def test_a_directory_given_as_the_spec(capsys, tmp_path, argv):
    err = refused(capsys, *(a.format(d=tmp_path) for a in argv))
    assert f"{tmp_path}: is a directory" in err


def test_outputs_checked_before_any_work(capsys, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SMALL)
    err = refused(capsys, "atlas", "run", str(spec), "--out", str(tmp_path / "no" / "a.h5"))
    assert "output directory" in err and "does not exist" in err
    err = refused(capsys, "atlas", "run", str(spec), "--out", str(spec), "--force")
    assert "is the input" in err and spec.read_text() == SMALL  # the spec is untouched
    err = refused(capsys, "atlas", "run", str(spec), "--out", str(tmp_path))
    assert "is a directory" in err
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o555)
        err = refused(capsys, "atlas", "run", str(spec), "--out", str(ro / "a.h5"))
        assert "not writable" in err
    err = refused(capsys, "simulate", "--cycles", "2", "--out", str(tmp_path))
    assert "is a directory" in err
    assert not list(tmp_path.glob("*.part"))
    run = tmp_path / "run.h5"
    assert main(["simulate", "--cycles", "2", "--transient", "1", "--out", str(run)]) == 0
    capsys.readouterr()
    err = refused(capsys, "simulate", "--cycles", "2", "--out", str(run))
    assert "exists" in err and "--force" in err
    assert main(["simulate", "--cycles", "2", "--out", str(run), "--force"]) == 0


def test_files_that_are_not_what_they_claim(capsys, tmp_path):
    notes = tmp_path / "notes.h5"
    notes.write_text("my notes")
    err = refused(capsys, "identify", str(notes), "--free", "he")
    assert "notes.h5: not a readable HDF5 file" in err
    err = refused(capsys, "atlas", "info", str(tmp_path))
    assert "is a directory" in err
    latin = tmp_path / "latin.toml"
    latin.write_bytes("title = 'Gr\xfc\xdfe'\n".encode("latin-1"))
    err = refused(capsys, "atlas", "run", str(latin), "--out", str(tmp_path / "a.h5"))
    assert "latin.toml: not UTF-8" in err
    csv = tmp_path / "rec.csv"
    csv.write_bytes("t,x,y\n0,0,0\n# caf\xe9\n".encode("latin-1"))
    err = refused(capsys, "identify", str(csv), "--free", "he")
    assert "rec.csv: not UTF-8" in err


@pytest.mark.parametrize(
    "argv,needle",
    [
        (("simulate", "--transient", "99999999999999999999"), "transient_cycles must be at most"),
        (("simulate", "--cycles", "1000000000", "--samples-per-cycle", "64"), "memory"),
        (("simulate", "--rtol", "-1e-8"), "rtol must be a positive"),  # not "expected one argument"
        (("orbits", "find", "--max-iter", "0"), "--max-iter"),
    ],
)
def test_numbers_out_of_range(capsys, argv, needle):
    assert needle in refused(capsys, *argv)


def test_negative_lists_parse_as_typed(capsys):
    import json

    assert (
        main(["simulate", "--y0", "-1,0,0,0", "--transient", "0", "--cycles", "2", "--json"]) == 0
    )
    assert json.loads(capsys.readouterr().out)["y0"] == [-1.0, 0.0, 0.0, 0.0]
    code = main(["orbits", "find", "--r", "1.2", "--he", "0.1", "--B1", "0.05",
                 "--guess", "-0.5,0,0,0", "--json"])  # fmt: skip
    assert code in (0, 1) and json.loads(capsys.readouterr().out)["period"] == 1


@pytest.mark.parametrize(
    "grid,needle",
    [
        ("B0 = { start = 0.0, stop = 1.0, num = 1000000000 }", "grid.B0.num"),
        (
            "B0 = { start = 0.0, stop = 1.0, num = 100000 }\n"
            "B1 = { start = 0.0, stop = 1.0, num = 100000 }",
            "grid: a grid of 1e+10 points",
        ),
    ],
)
def test_grids_too_large_are_refused_at_once(capsys, tmp_path, grid, needle):
    spec = tmp_path / "big.toml"
    spec.write_text(f'model = "coupled"\n[grid]\nr = 3.5\nhe = 0.05\n{grid}\n')
    err = refused(capsys, "atlas", "run", str(spec), "--out", str(tmp_path / "a.h5"), within=5)
    assert needle in err


@pytest.mark.parametrize(
    "analysis,needle",
    [
        ("max_period = 1000000001", "analysis.max_period: must be at most 1e+09"),
        ("spectrum = true\nsamples_per_cycle = 100000000", "memory"),
        ("max_period = 99999999999999999999", "must be at most"),  # beyond int64
    ],
)
def test_spec_values_that_cannot_fit(capsys, tmp_path, analysis, needle):
    spec = tmp_path / "s.toml"
    spec.write_text(SMALL + "[analysis]\n" + analysis + "\n")
    err = refused(capsys, "atlas", "run", str(spec), "--out", str(tmp_path / "a.h5"))
    assert needle in err


def test_a_huge_max_period_costs_nothing(tmp_path):
    """Only the shifts a record can test (K // 2) are held: max_period = 1e9 allocates
    nothing and labels as max_period = 2 would."""
    from helpers import fake_analyse  # noqa: F401  (the fixtures' module, for its SPEC)

    import rotorjax as rj

    p = rj.Params(3.5, 0.0, 0.05, 0.045, 0.179)
    a = rj.analyse("coupled", p, transient_cycles=50, record_cycles=8, max_period=10**9)
    b = rj.analyse("coupled", p, transient_cycles=50, record_cycles=8, max_period=4)
    assert str(a.labels) == str(b.labels) and int(a.period) == int(b.period)


def test_a_changed_spec_names_the_key_on_resume(tmp_path):
    import tomllib

    from helpers import fake_analyse

    from rotorjax._specs.spec import parse_spec
    from rotorjax._studies.atlas import run_atlas

    data = tomllib.loads(SMALL)
    out = tmp_path / "a.h5"

    class Stop(Exception):
        pass

    calls = []

    def once(*a, **kw):
        if calls:  # the other chunk (two are in flight): stop once the first is committed
            deadline = time.monotonic() + 60
            while not glob.glob(f"{out}.parts/piece-*.h5") and time.monotonic() < deadline:
                time.sleep(0.05)
            raise Stop
        calls.append(1)
        return fake_analyse(*a, **kw)

    import jax

    with pytest.raises(Stop):  # one chunk committed, the next one stopped
        run_atlas(
            parse_spec(data), out, chunk_size=1, quiet=True, analyse_fn=once,
            devices=jax.local_devices()[:1],
        )  # fmt: skip
    assert len(glob.glob(f"{out}.parts/piece-*.h5")) == 1
    data["integration"]["record_cycles"] = 6
    with pytest.raises(ValueError, match=r"integration\.record_cycles \(stored 5, now 6\)"):
        run_atlas(parse_spec(data), pathlib.Path(out), resume=True, quiet=True)


def test_a_bounded_rotor_is_bounded_with_or_without_exponents():
    import rotorjax as rj

    p = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=1e3)  # extreme forcing, |y| ~ 10-100
    traj = rj.simulate("coupled", p, np.zeros(4), transient_cycles=2, record_cycles=3)
    lyap = rj.lyapunov("coupled", p, np.zeros(4), transient_cycles=2, record_cycles=3)
    assert int(traj.status) == int(lyap.trajectory.status) == rj.Status.ok


def test_rms_spectrum_refuses_float32():
    code = (
        "import numpy as np\nfrom rotorjax._analysis.spectra import rms_spectrum\n"
        "rms_spectrum(np.sin(np.linspace(0, 20, 64)), 8)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, "JAX_ENABLE_X64": "0"})  # fmt: skip
    assert r.returncode != 0 and "float64" in r.stderr.splitlines()[-1]

import json
import subprocess
import sys

import pytest

from rotorjax._cli import main


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_simulate_json_case26(capsys):
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--model",
        "coupled",
        "--r",
        "3.5",
        "--he",
        "0.05",
        "--hi",
        "0",
        "--B0",
        "0.045",
        "--B1",
        "0.179",
        "--transient",
        "20",
        "--cycles",
        "30",
        "--json",
    )
    assert code == 0
    obj = json.loads(out)
    assert obj["params"]["B1"] == 0.179 and obj["status"] == "ok"
    assert len(obj["final_state"]) == 4 and len(obj["section"]) == 30
    assert obj["num_steps"] > 0


def test_zeta_alternative_and_out_file(capsys, tmp_path):
    path = tmp_path / "run.h5"
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--r",
        "2.0",
        "--zeta-e",
        "0.05",
        "--B1",
        "0.1",
        "--transient",
        "2",
        "--cycles",
        "3",
        "--out",
        str(path),
        "--json",
    )
    assert code == 0
    assert json.loads(out)["params"]["he"] == pytest.approx(0.05)
    from rotorjax._engine.runfile import read_run

    traj, params, attrs = read_run(str(path))
    assert traj.section.shape == (3, 4) and attrs["model"] == "coupled"


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["simulate", "--model", "nope"], "--model: invalid choice: 'nope'"),
        (["simulate", "--he", "-0.1"], "parameter 'he' must be >= 0, got -0.1"),
        (["simulate", "--zeta-i", "-0.1"], "parameter 'zeta_i' must be >= 0, got -0.1"),
        (["simulate", "--he", "0.1", "--zeta-e", "0.1"], "--zeta-e: not allowed with"),
        (["simulate", "--r", "0"], "parameter 'r' must be > 0, got 0.0"),
        (["simulate", "--r", "nan"], "parameter 'r' must be finite, got nan"),
        (["simulate", "--cycles", "0"], "record_cycles must be an integer >= 1, got 0"),
        (["simulate", "--cycles", "0", "--classify"], "record_cycles must be an integer >= 1"),
        (["simulate", "--samples-per-cycle", "-1", "--classify"], "samples_per_cycle must be"),
        (["simulate", "--max-period", "0", "--classify"], "max_period must be an integer >= 1"),
        (["simulate", "--solver", "euler"], "--solver: invalid choice: 'euler'"),
        (["orbits", "find", "--period", "0"], "period must be an integer >= 1, got 0"),
        (["orbits", "find", "--tol", "0"], "tol must be a positive finite number, got 0.0"),
        (["orbits", "find", "--settle", "-1"], "--settle must be >= 0, got -1"),
    ],
)
def test_bad_arguments_one_line(capsys, argv, needle):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_damping_as_zeta_is_params_from_zeta_bit_for_bit(capsys):
    """--zeta-e/--zeta-i go through Params.from_zeta (he = 2 zeta_e / r, eq. 17); --he/--hi
    are taken as given, and the two forms mix."""
    import rotorjax as rj

    argv = ["simulate", "--r", "2.7", "--zeta-e", "0.031", "--hi", "0.02", "--cycles", "1"]
    code, out, _ = run_cli(capsys, *argv, "--transient", "0", "--json")
    assert code == 0
    want = rj.Params.from_zeta(2.7, zeta_e=0.031)
    got = json.loads(out)["params"]
    assert got["he"] == float(want.he) and got["hi"] == 0.02 and got["r"] == 2.7


def test_library_remedies_are_said_as_flags(capsys):
    """The library names its remedies in its own terms; the command line says the flag."""
    from rotorjax._cli._common import in_flags

    assert in_flags("x.h5: exists; finish it with resume=True or overwrite it with force=True") == (
        "x.h5: exists; finish it with --resume or overwrite it with --force"
    )
    assert in_flags("settle it by shooting (shoot=True)") == "settle it by shooting (--shoot)"
    code, _, err = run_cli(
        capsys, "simulate", "--cycles", "1000000000", "--samples-per-cycle", "64"
    )
    assert code == 2 and "use --allow-large or set ROTORJAX_ALLOW_LARGE=1" in err


def test_an_existing_atlas_is_refused_in_flags(capsys, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        'model = "coupled"\n[grid]\nr = 3.5\nhe = 0.05\nB0 = [0.03]\nB1 = [0.1]\n'
        "[integration]\ntransient_cycles = 1\nrecord_cycles = 2\n"
    )
    out = tmp_path / "a.h5"
    assert main(["atlas", "run", str(spec), "--out", str(out), "--quiet"]) == 0
    code, _, err = run_cli(capsys, "atlas", "run", str(spec), "--out", str(out), "--quiet")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "finished atlas exists; finish it with --resume or overwrite it with --force" in err


def test_an_interrupted_atlas_run_says_how_to_finish_it(capsys, tmp_path, monkeypatch):
    import rotorjax._cli.atlas as atlas_cli

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(atlas_cli, "run_atlas", interrupted)
    spec = tmp_path / "s.toml"
    spec.write_text('model = "coupled"\n[grid]\nr = 3.5\nB0 = [0.03]\nB1 = [0.1]\n')
    out = tmp_path / "a.h5"
    code, _, err = run_cli(capsys, "atlas", "run", str(spec), "--out", str(out), "--quiet")
    assert code == 130 and len(err.strip().splitlines()) == 1
    assert err.startswith("rotorjax atlas: interrupted: the work committed is kept")
    assert f"--resume finishes {out}" in err


def test_an_interrupted_sweep_says_how_to_finish_it(capsys, tmp_path, monkeypatch):
    import rotorjax._cli.sweeps as sweeps_cli

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweeps_cli, "run_sweep", interrupted)
    out = tmp_path / "s.h5"
    code, _, err = run_cli(capsys, "bifurcation", "--example", "fig6", "--out", str(out), "--quiet")
    assert code == 130 and len(err.strip().splitlines()) == 1
    assert err.startswith("rotorjax bifurcation: interrupted: the work committed is kept")
    assert f"--resume finishes {out}" in err


def test_malformed_y0_exits_nonzero():
    proc = subprocess.run(
        [sys.executable, "-m", "rotorjax", "simulate", "--y0", "1,2,x"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode != 0
    assert "--y0" in proc.stderr and "Traceback" not in proc.stderr


def test_the_command_exits_with_its_status_and_all_its_output():
    """The console entry point ends the process at once (``os._exit``) after the command:
    what the command printed to a pipe still arrives whole, and its exit status is main's."""
    listing = subprocess.run(
        [sys.executable, "-m", "rotorjax", "example"], capture_output=True, text=True
    )
    assert listing.returncode == 0 and "fig4_quick" in listing.stdout
    assert listing.stdout.endswith("\n") and len(listing.stdout.splitlines()) >= 3
    missing = subprocess.run(
        [sys.executable, "-m", "rotorjax", "atlas", "info", "/no/such/atlas.h5"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert missing.returncode == 2 and "no such file" in missing.stderr


def test_convert_paper_rig(capsys):
    code, out, _ = run_cli(
        capsys,
        "convert",
        "--L",
        "0.3",
        "--d",
        "1.2e-3",
        "--m",
        "0.4",
        "--E",
        "206e9",
        "--T0",
        "170",
        "--e",
        "0.5e-3",
        "--omega",
        "115.2",
        "--json",
    )
    assert code == 0
    obj = json.loads(out)
    assert set(obj) >= {"omega0", "r", "mu", "B0", "B1", "he", "hi", "u_per_x", "uprime_per_xdot"}
    assert obj["r"] == pytest.approx(2.16, abs=0.01)
    assert obj["u_per_x"] == pytest.approx(40.4, rel=0.005)


def test_convert_bad_value(capsys):
    code, _, err = run_cli(
        capsys,
        "convert",
        "--L",
        "-0.3",
        "--d",
        "1.2e-3",
        "--m",
        "0.4",
        "--E",
        "206e9",
        "--T0",
        "170",
        "--omega",
        "115.2",
    )
    assert code == 2 and "'L'" in err


def test_simulate_analyses_and_figures(capsys, tmp_path):
    """Case (26) through the CLI: exponents, label, spectrum peaks, the three figures."""
    figs = [tmp_path / "eight.png", tmp_path / "orbit.png", tmp_path / "lyap.png"]
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--r",
        "3.5",
        "--he",
        "0.05",
        "--hi",
        "0",
        "--B0",
        "0.045",
        "--B1",
        "0.179",
        "--transient",
        "300",
        "--cycles",
        "300",
        "--lyapunov",
        "--classify",
        "--samples-per-cycle",
        "16",
        "--plot",
        str(figs[0]),
        "--plot-orbit",
        str(figs[1]),
        "--plot-lyapunov",
        str(figs[2]),
        "--json",
    )
    assert code == 0
    obj = json.loads(out)
    assert len(obj["lyapunov"]) == 4
    assert obj["lyapunov"][0] > 0.01 and obj["motion"] == "chaotic"
    assert obj["lyapunov"] == sorted(obj["lyapunov"], reverse=True)
    assert abs(obj["lyapunov_sum_residual"]) < 1e-3
    assert obj["period"] is None and isinstance(obj["margin"], float)
    se = obj["lyapunov_stderr"]  # every exponent with its standard error
    assert len(se) == 4 and all(0 < e < 0.01 for e in se)
    assert obj["lyapunov_largest_stderr"] == se[0]
    peaks = obj["spectrum_peaks"]
    assert peaks and {p["axis"] for p in peaks} <= {"u", "v"}
    strongest = max(peaks, key=lambda p: p["rms"])
    assert abs(strongest["order"] - 1.0) < 0.01  # the forced line of the unbalance
    for fig in figs:
        assert fig.stat().st_size > 10_000


def test_simulate_classify_synchronous(capsys):
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--r",
        "3.5",
        "--he",
        "0",
        "--hi",
        "0.05",
        "--B0",
        "0.045",
        "--B1",
        "0.179",
        "--transient",
        "300",
        "--cycles",
        "64",
        "--classify",
        "--json",
    )
    obj = json.loads(out)
    assert code == 0 and obj["motion"] == "synchronous" and obj["period"] == 1
    assert "lyapunov" not in obj and obj["lyapunov_largest"] < 0
    assert obj["lyapunov_largest_stderr"] >= 0


def test_simulate_eq22_at_23_is_chaotic_largest_first(capsys):
    """The command of issue 13: the paper's eq. (22) at (23). Its v equation is chaotic; the
    exponents come largest first and the verdict uses the largest."""
    code, out, _ = run_cli(
        capsys,
        *("simulate", "--model", "high_speed", "--r", "1", "--he", "0.05", "--hi", "0"),
        *("--B0", "0.045", "--B1", "0.16", "--y0=0,0,0,0", "--transient", "1000"),
        *("--cycles", "1500", "--lyapunov", "--classify", "--json"),
    )
    assert code == 0
    obj = json.loads(out)
    lam = obj["lyapunov"]
    assert lam == sorted(lam, reverse=True) and lam[0] > 0.03
    assert obj["lyapunov_largest"] == lam[0]
    assert obj["motion"] == "chaotic" and obj["margin"] > 0
    assert obj["consistent"] is True and obj["flags"] == [] and obj["reasons"] == []


def test_simulate_says_why_a_verdict_is_qualified(capsys):
    """A loose rtol: the period test runs at the integration's resolution, and the human
    summary says so under the motion line."""
    code, out, _ = run_cli(
        capsys,
        *("simulate", "--r", "3.5", "--he", "0", "--hi", "0.05", "--B0", "0.045"),
        *("--B1", "0.179", "--rtol", "1e-5", "--transient", "500", "--cycles", "500"),
        "--classify",
    )
    assert code == 0
    lines = out.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("motion synchronous"))
    assert "INCONSISTENT" not in lines[i]
    assert lines[i + 1].startswith("  - the integration tolerance limits the period test")
    # the largest exponent with its standard error
    assert any(line.startswith("largest Lyapunov exponent [1/tau]: -") and " +- " in line
               for line in lines)  # fmt: skip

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
        (["simulate", "--model", "nope"], "--model"),
        (["simulate", "--he", "-0.1"], "--he"),
        (["simulate", "--zeta-i", "-0.1"], "--zeta-i"),
        (["simulate", "--he", "0.1", "--zeta-e", "0.1"], "--zeta-e"),
        (["simulate", "--r", "0"], "--r"),
        (["simulate", "--cycles", "0"], "--cycles"),
    ],
)
def test_bad_arguments_one_line(capsys, argv, needle):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_malformed_y0_exits_nonzero():
    proc = subprocess.run(
        [sys.executable, "-m", "rotorjax", "simulate", "--y0", "1,2,x"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode != 0
    assert "--y0" in proc.stderr and "Traceback" not in proc.stderr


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

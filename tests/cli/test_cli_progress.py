"""Every long command shows its progress on stderr: in a pipe (here: captured, not a
terminal) plain lines, no carriage return, a bounded number of them; ``--quiet`` silences
them; the results are the same with and without (the one rotor of ``simulate`` runs in
segments of cycles only to report them)."""

import json

import numpy as np

import rotorjax as rj
from rotorjax._cli import main

SWEEP = """
[sweep]
parameter = "r"
values = [1.0, 1.5, 2.0]
values_per_step = 1
[grid]
he = 0.1
B1 = 0.05
[integration]
transient_cycles = 4
record_cycles = 4
[analysis]
lyapunov = "none"
"""
ATLAS = """
model = "coupled"
[grid]
r = 3.5
he = 0.05
B0 = [0.03]
B1 = [0.1, 0.15, 0.2]
[integration]
transient_cycles = 4
record_cycles = 6
[analysis]
lyapunov = "none"
"""
CURVE = """
model = "coupled"
[params]
r = 1.0
he = 0.1
hi = 0.0
B0 = 0.0
B1 = 0.05
[curve]
kind = "fold"
parameters = ["r", "B1"]
period = 1
start = { r = 1.16, B1 = 0.05 }
guess = [-0.1, 0.48, -0.48, -0.1]
bounds = { r = [0.9, 1.6], B1 = [0.0, 0.07] }
ds = 0.02
max_points = 2
"""


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def plain_lines(err: str, desc: str, most: int) -> list[str]:
    assert "\r" not in err
    lines = [line for line in err.splitlines() if line.startswith(f"{desc}: ")]
    assert 1 <= len(lines) <= most, err
    return lines


def test_simulate_of_one_rotor_says_its_cycles_and_quiet_gives_the_same_bits(capsys):
    argv = ["simulate", "--B0", "0.045", "--B1", "0.179", "--he", "0.05", "--hi", "0"]
    argv += ["--transient", "20", "--cycles", "20", "--json"]  # 10 segments of 4 cycles
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    lines = plain_lines(err, "simulate", 10)
    assert lines[-1].startswith("simulate: 40/40 cycles, ") and "cycles/s" in lines[-1]
    code, quiet_out, quiet_err = run(capsys, *argv, "--quiet")
    assert code == 0 and quiet_err == ""
    assert json.loads(out) == json.loads(quiet_out)  # repr floats: the same bits


def test_simulate_with_an_analysis_says_the_cycles_of_its_tangent_run(capsys):
    argv = ["simulate", "--B0", "0.045", "--B1", "0.179", "--he", "0.05", "--hi", "0"]
    argv += ["--transient", "20", "--cycles", "20", "--classify", "--json"]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    # the transient with the full basis, then the record: 10 segments each, at most
    lines = plain_lines(err, "simulate", 20)
    assert lines[-1].startswith("simulate: 40/40 cycles, ")
    assert json.loads(out)["motion"]


def test_bifurcation_says_its_rotors_in_lines_not_a_bar(capsys, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP)
    out = str(tmp_path / "s.h5")
    code, _, err = run(capsys, "bifurcation", str(spec), "--out", out)
    assert code == 0, err
    lines = plain_lines(err, "bifurcation", 3)  # a line a step at most
    assert lines[-1].startswith("bifurcation: 3/3 rotors")
    loud = rj.open_sweep(out)["final_state"].values
    code, _, err = run(capsys, "bifurcation", str(spec), "--out", out, "--force", "--quiet")
    assert code == 0 and err == ""
    np.testing.assert_array_equal(rj.open_sweep(out)["final_state"].values, loud)


def test_atlas_lines_say_that_chunks_run_at_once_and_count_them(capsys, tmp_path):
    spec = tmp_path / "a.toml"
    spec.write_text(ATLAS)
    out = str(tmp_path / "a.h5")
    code, _, err = run(capsys, "atlas", "run", str(spec), "--out", out, "--chunk-size", "1")
    assert code == 0, err
    lines = plain_lines(err, "atlas", 3)
    assert len(lines) == 3
    for i, line in enumerate(lines, 1):  # in the order they finish, counted
        assert f"({i} of 3 done; chunks run 2 at a time, in any order)" in line
    assert lines[-1].endswith("ETA 0:00:00") and "3/3 rotors" in lines[-1]
    code, _, err = run(capsys, "atlas", "run", str(spec), "--out", out, "--force", "--quiet")
    assert code == 0 and err == ""


def test_orbits_curve_says_each_point(capsys, tmp_path):
    spec = tmp_path / "c.toml"
    spec.write_text(CURVE)
    out = str(tmp_path / "c.h5")
    code, stdout, err = run(capsys, "orbits", "curve", str(spec), "--out", out, "--json")
    assert code == 0, err
    lines = plain_lines(err, "orbits curve", 4)  # at most 2 points each way
    points = len(json.loads(stdout)["points"])
    assert len(lines) == points - 1  # the start is no step
    assert lines[0].startswith("orbits curve: r = ") and "B1 = " in lines[0]
    quiet = str(tmp_path / "quiet.h5")  # another file: an existing one is refused
    code, _, err = run(capsys, "orbits", "curve", str(spec), "--out", quiet, "--quiet")
    assert code == 0 and err == ""


def test_identify_says_each_fit(capsys, tmp_path):
    tau = np.linspace(0.0, 12.0, 40)
    truth = {"r": 0.8, "he": 0.1, "u0": 0.2, "v0": -0.1}
    rec = rj.synthesize("coupled", tau, truth, units="scaled", noise=1e-3, seed=2)
    path = tmp_path / "r.csv"
    rj.write_csv(path, rec)
    argv = ["identify", str(path), "--free", "he", "--fixed", "r=0.8", "--bootstrap", "2"]
    argv += ["--max-iterations", "20", "--json"]
    code, out, err = run(capsys, *argv)
    assert code in (0, 1), err
    lines = plain_lines(err, "identify", 3)
    assert len(lines) == 3 and lines[-1].startswith("identify: 3/3 fits, ")
    code, quiet_out, err = run(capsys, *argv, "--quiet")
    assert err == "" and json.loads(quiet_out) == json.loads(out)


def test_orbits_find_says_the_cycles_of_its_settling_run(capsys):
    argv = ["orbits", "find", "--r", "1.2", "--he", "0.1", "--B1", "0.05", "--settle", "40"]
    argv += ["--guess=-0.1,0.48,-0.48,-0.1", "--json"]  # 10 segments of 4, as simulate's
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    lines = plain_lines(err, "orbits find: settle", 10)
    assert lines[-1].startswith("orbits find: settle: 40/40 cycles, ")
    code, quiet_out, err = run(capsys, *argv, "--quiet")
    assert code == 0 and err == "" and json.loads(quiet_out) == json.loads(out)

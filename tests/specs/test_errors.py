"""Every problem of a spec is reported at once (rotorjax._specs.errors): for each kind of spec,
a spec with several problems in several tables gives one ValueError that lists each of them,
naming its key (and, read from a file, the file); the command line prints them as a few
lines, with exit status 2 and no traceback. The continuation and curve specs' old table name
``[integrator]`` is still read, with a warning."""

import copy
import re
import warnings

import pytest

import rotorjax as rj
from rotorjax._specs import (
    SpecError,
    load_continuation_spec,
    load_curve_spec,
    parse_cluster,
    parse_continuation_spec,
    parse_curve_spec,
    parse_values,
)
from rotorjax._studies import parse_basins_spec
from rotorjax._studies.sweeps import parse_sweep_spec


def assert_all_reported(parse, spec: dict, wheres: list[str]) -> SpecError:
    """``parse(spec)`` fails with exactly the problems at ``wheres``, each on its own line."""
    with pytest.raises(SpecError) as caught:
        parse(copy.deepcopy(spec))
    err = caught.value
    assert [w for w, _ in err.problems] == wheres, str(err)
    lines = str(err).splitlines()
    assert lines[0] == f"{len(wheres)} errors:"
    for line, where in zip(lines[1:], wheres, strict=True):
        assert line.startswith(f"  {where}: "), (line, where)
    return err


ATLAS_BAD = {
    "model": "coupled",
    "colour": "blue",
    "grid": {"r": 3.5, "B0": "0.05", "B1": {"start": 0.3, "stop": 0.1, "num": 3}, "Q": 1.0},
    "initial_conditions": {"S1": [0.0, 0.0, 0.0], "S2": [0.0, "a", 0.0, 0.0]},
    "integration": {"rtol": -1.0, "solver": "euler", "record_cycles": 0},
    "analysis": {"lyapunov": "all", "max_period": 0, "spectrum": "yes"},
    "cluster": {"kind": "local", "walltime": "2h"},
}
ATLAS_WHERES = [
    "colour",
    "grid.Q",
    "grid.B0",
    "grid.B1",
    "initial_conditions.S1",
    "initial_conditions.S2[1]",
    "integration.rtol",
    "integration.record_cycles",
    "integration.solver",
    "analysis.lyapunov",
    "analysis.max_period",
    "analysis.spectrum",
    "cluster.walltime",
]


def test_an_atlas_spec_reports_every_problem_of_every_table():
    err = assert_all_reported(rj.parse_spec, ATLAS_BAD, ATLAS_WHERES)
    text = str(err)
    assert "grid.B0: must be a number, got '0.05'" in text
    assert "grid.B1: descending range" in text
    assert "integration.solver: unknown solver 'euler'" in text


def test_a_file_names_itself_once_then_every_problem(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[grid]\nr = 3.5\nB0 = "x"\n[integration]\nrtol = -1.0\n[analysis]\nlyapunov = "all"\n'
    )
    with pytest.raises(ValueError) as caught:
        rj.load_spec(str(spec))
    assert str(caught.value).splitlines() == [
        f"{spec}: 3 errors:",
        "  grid.B0: must be a number, got 'x'",
        "  integration.rtol: must be > 0, got -1.0",
        "  analysis.lyapunov: must be one of ('none', 'largest', 'spectrum'), got 'all'",
    ]


def test_one_problem_reads_as_before():
    with pytest.raises(ValueError, match=r"^grid\.B0: must be a number, got '0.05'$"):
        rj.parse_spec({"grid": {"r": 3.5, "B0": "0.05"}})


def test_a_table_that_is_not_a_table_ends_only_its_own_checks():
    bad = {"grid": {"r": 3.5}, "integration": 3, "analysis": {"max_period": 0}}
    assert_all_reported(rj.parse_spec, bad, ["integration", "analysis.max_period"])


def test_a_range_reports_each_of_its_keys():
    bad = {"start": "a", "stop": 1.0, "step": 0.0, "by": 2}
    with pytest.raises(SpecError) as caught:
        parse_values("grid.B0", bad)
    assert [w for w, _ in caught.value.problems] == ["grid.B0.by", "grid.B0.start", "grid.B0.step"]


def test_a_sweep_spec_reports_every_problem():
    bad = {
        "sweep": {"parameter": "r", "values": [1.0, 3.0, 2.0], "mode": "sideways", "x": 1},
        "initial_conditions": {"S1": [0.0]},
        "integration": {"transient_cycles": -1},
        "analysis": {"num_peaks": 0},
    }
    wheres = [
        "sweep.x",
        "sweep.values",
        "sweep.mode",
        "initial_conditions.S1",
        "integration.transient_cycles",
        "analysis.num_peaks",
    ]
    assert_all_reported(parse_sweep_spec, bad, wheres)


def test_a_basins_spec_reports_every_problem():
    bad = {
        "grid": {"r": [1.2, 1.3], "he": -0.1},
        "basins": {
            "x": {"component": "w", "values": [0.0, 0.1]},
            "y": {"component": "v"},
            "base_state": [0.0, 0.0],
            "tol": 0.0,
        },
        "integration": {"zz": 1},
    }
    wheres = [
        "grid.he",
        "basins.x.component",
        "basins.y.values",
        "basins.base_state",
        "basins.tol",
        "integration.zz",
    ]
    assert_all_reported(parse_basins_spec, bad, wheres)


CONT = {
    "params": {"r": 1.0, "he": 0.1, "B1": 0.05},
    "continuation": {"parameter": "r", "start": 0.9, "stop": 1.6},
}


def test_a_continuation_spec_reports_every_problem():
    bad = copy.deepcopy(CONT)
    bad["params"]["he"] = "x"
    bad["continuation"].update(period=0, ds=0.0, guess=[0.0, 0.0])
    bad["integration"] = {"solver": "euler", "atol": "tiny"}
    bad["extra"] = 1
    wheres = [
        "extra",
        "params.he",
        "continuation.period",
        "continuation.guess",
        "continuation.ds",
        "integration.solver",
        "integration.atol",
    ]
    assert_all_reported(parse_continuation_spec, bad, wheres)


CURVE = {
    "params": {"r": 1.0, "he": 0.1, "B1": 0.05},
    "curve": {
        "kind": "fold",
        "parameters": ["r", "B1"],
        "start": {"r": 1.16, "B1": 0.05},
        "guess": [0.0, 0.0, 0.0, 0.0],
        "bounds": {"r": [0.9, 1.6], "B1": [0.0, 0.08]},
    },
}


def test_a_curve_spec_reports_every_problem():
    bad = copy.deepcopy(CURVE)
    bad["curve"].update(kind="hopf", guess=[1.0], ds=-1.0, bounds={"r": [1.6, 0.9]})
    bad["integration"] = {"rtol": 0.0}
    wheres = [
        "integration.rtol",
        "curve.kind",
        "curve.guess",
        "curve.bounds.r",
        "curve.bounds.B1",
        "curve.ds",
    ]
    assert_all_reported(parse_curve_spec, bad, wheres)


def test_a_cluster_table_reports_every_problem():
    bad = {"kind": "slurm", "cores": 0, "walltime": "2h", "memory": "lots", "queues": "q"}
    wheres = ["cluster.queues", "cluster.cores", "cluster.memory", "cluster.walltime"]
    assert_all_reported(parse_cluster, bad, wheres)


def test_the_command_line_prints_every_problem_as_a_few_lines(tmp_path, capsys):
    from rotorjax._cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text('[grid]\nr = 3.5\nB0 = "x"\nB1 = [0.1, 0.1]\n[analysis]\nmax_period = 0\n')
    code = main(["atlas", "run", str(spec), "--out", str(tmp_path / "a.h5")])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert lines[0] == f"rotorjax atlas: error: {spec}: 3 errors:"
    assert [re.match(r"  ([\w.\[\]]+): ", line).group(1) for line in lines[1:]] == [
        "grid.B0",
        "grid.B1",
        "analysis.max_period",
    ]
    assert not (tmp_path / "a.h5").exists()


def test_the_old_integrator_table_is_read_with_a_warning(tmp_path):
    old = {**CONT, "integrator": {"rtol": 1e-9}}
    with pytest.warns(FutureWarning, match=r"'integrator' is now called 'integration'"):
        spec = parse_continuation_spec(copy.deepcopy(old))
    assert spec.integrator.rtol == 1e-9
    new = parse_continuation_spec({**CONT, "integration": {"rtol": 1e-9}})
    assert spec == new
    # an error in it names the table as the spec writes it
    with pytest.warns(FutureWarning), pytest.raises(ValueError, match=r"^integrator\.rtol: "):
        parse_continuation_spec({**CONT, "integrator": {"rtol": -1.0}})
    with pytest.warns(FutureWarning):
        curve = parse_curve_spec({**CURVE, "integrator": {"solver": "dopri8"}})
    assert curve.integrator.solver == "dopri8"
    # both names: one of them must go
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="integrator: the old name of 'integration'"):
            parse_continuation_spec({**CONT, "integrator": {}, "integration": {}})
    # from a file, the warning names the file
    path = tmp_path / "old.toml"
    path.write_text(
        '[params]\nr = 1.0\nhe = 0.1\nB1 = 0.05\n[continuation]\nparameter = "r"\n'
        "start = 0.9\nstop = 1.6\n[integrator]\nrtol = 1e-9\n"
    )
    with pytest.warns(FutureWarning, match=rf"^{re.escape(str(path))}: 'integrator' is now"):
        assert load_continuation_spec(str(path)).integrator.rtol == 1e-9
    curve_file = tmp_path / "curve.toml"
    curve_file.write_text(
        '[params]\nr = 1.0\nhe = 0.1\nB1 = 0.05\n[curve]\nkind = "fold"\n'
        'parameters = ["r", "B1"]\nstart = { r = 1.16, B1 = 0.05 }\nguess = [0.0, 0.0, 0.0, 0.0]\n'
        "bounds = { r = [0.9, 1.6], B1 = [0.0, 0.08] }\n[integrator]\natol = 1e-12\n"
    )
    with pytest.warns(FutureWarning, match="is now called"):
        assert load_curve_spec(str(curve_file)).integrator.atol == 1e-12

"""Run specifications: the value / list / range syntax, zipped and physical grids, rejections."""

import copy

import numpy as np
import pytest
from helpers import SPECS

import rotorjax as rj
from rotorjax._specs.spec import (
    AtlasSpec,
    load_spec,
    parse_analysis,
    parse_initial_conditions,
    parse_integration,
    parse_spec,
    parse_values,
)

BASE = {
    "model": "coupled",
    "grid": {
        "r": 3.5,
        "he": 0.05,
        "hi": 0.0,
        "B0": {"start": 0.02, "stop": 0.08, "step": 0.01},
        "B1": {"start": 0.02, "stop": 0.24, "num": 12},
    },
    "integration": {"transient_cycles": 10, "record_cycles": 20},
}

PHYSICAL = {
    "grid": {
        "L": 0.3,
        "d": 1.2e-3,
        "m": 1.0,
        "E": 206e9,
        "T0": [150.0, 170.0],
        "omega": {"start": 50.0, "stop": 150.0, "num": 3},
        "e": 1e-4,
        "zeta_e": 0.01,
    }
}


def with_changes(base, path, value):
    """A deep copy of ``base`` with ``base[path[0]][path[1]]... = value`` (None deletes)."""
    out = copy.deepcopy(base)
    node = out
    for key in path[:-1]:
        node = node.setdefault(key, {})
    if value is None:
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    return out


def test_step_range_is_inclusive_and_exact():
    b0 = parse_values("B0", {"start": 0.02, "stop": 0.08, "step": 0.01})
    b1 = parse_values("B1", {"start": 0.02, "stop": 0.24, "step": 0.02})
    assert b0.tolist() == [0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08]
    assert len(b1) == 12 and b1[0] == 0.02 and b1[-1] == 0.24
    assert b1[8] == 0.18  # exact decimals, so ds.sel(B1=0.18) finds it
    np.testing.assert_array_equal(
        parse_values("x", {"start": 1, "stop": 2, "num": 5}), np.linspace(1, 2, 5)
    )
    assert parse_values("x", 2.5).ndim == 0
    assert parse_values("x", [3, 1.5]).tolist() == [3.0, 1.5]


def test_paper_grid_and_axis_order():
    spec = parse_spec(BASE)
    assert spec.dims == ("B0", "B1", "ic")
    assert spec.shape == (7, 12, 1)
    assert spec.num_lanes == 84
    p = spec.params()
    assert p.batch_shape == (7, 12)
    np.testing.assert_allclose(np.asarray(p.B0)[:, 0], np.arange(7) * 0.01 + 0.02)
    np.testing.assert_allclose(np.asarray(p.B1)[0], np.linspace(0.02, 0.24, 12))
    assert np.all(np.asarray(p.he) == 0.05) and np.all(np.asarray(p.mu) == rj.DEFAULT_MU)
    assert spec.initial_conditions == (("rest", (0.0, 0.0, 0.0, 0.0)),)


def test_zipped_axis():
    data = with_changes(
        BASE, ("grid", "damping"), {"he": [0.05, 0.0, 0.005], "hi": [0.0, 0.05, 0.005]}
    )
    data["grid"].pop("he")
    data["grid"].pop("hi")
    spec = parse_spec(data)
    assert spec.dims == ("B0", "B1", "damping", "ic")
    axis = spec.axes[2]
    assert axis.zipped and axis.members == ("he", "hi")
    assert axis.labels() == ["he=0.05,hi=0", "he=0,hi=0.05", "he=0.005,hi=0.005"]
    p = spec.params()
    np.testing.assert_array_equal(np.asarray(p.he)[3, 4], [0.05, 0.0, 0.005])
    np.testing.assert_array_equal(np.asarray(p.hi)[0, 0], [0.0, 0.05, 0.005])


def test_zeta_damping_uses_each_points_r():
    data = {"grid": {"r": [2.0, 4.0], "zeta_e": 0.1, "zeta_i": [0.0, 0.02], "B1": 0.1}}
    p = parse_spec(data).params()
    r = np.array([2.0, 4.0])[:, None]
    np.testing.assert_allclose(np.asarray(p.he), np.broadcast_to(0.2 / r, (2, 2)))
    np.testing.assert_allclose(np.asarray(p.hi), 2 * np.array([0.0, 0.02])[None, :] / r)


def test_physical_grid_matches_the_foundation_conversion():
    spec = parse_spec(PHYSICAL)
    assert spec.kind == "physical" and spec.dims == ("T0", "omega", "ic")
    p = spec.params()
    omega = np.linspace(50.0, 150.0, 3)
    for i, T0 in enumerate((150.0, 170.0)):
        rotor = rj.PhysicalRotor(L=0.3, d=1.2e-3, m=1.0, E=206e9, T0=T0, e=1e-4, zeta_e=0.01)
        ref = rotor.params(omega)
        for name in ("r", "he", "hi", "B0", "B1", "mu"):
            np.testing.assert_allclose(np.asarray(getattr(p, name))[i], getattr(ref, name))
        # analytic: r = omega / sqrt(2 T0 / (m L))
        np.testing.assert_allclose(np.asarray(p.r)[i], omega / np.sqrt(2 * T0 / 0.3))
    assert set(spec.grid_values()) >= {"L", "d", "m", "E", "T0", "omega", "e", "g"}


def test_round_trip_and_toml(tmp_path):
    spec = parse_spec(BASE)
    assert AtlasSpec.from_dict(spec.to_dict()) == spec
    text = """
model = "coupled"
[grid]
r = 3.5
he = 0.05
hi = 0.0
B0 = { start = 0.02, stop = 0.08, step = 0.01 }
B1 = { start = 0.02, stop = 0.24, num = 12 }
[integration]
transient_cycles = 10
record_cycles = 20
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert load_spec(str(path)) == spec
    bad = tmp_path / "bad.toml"
    bad.write_text("model = \n")
    with pytest.raises(ValueError, match="bad.toml: not valid TOML"):
        load_spec(str(bad))
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        load_spec(str(tmp_path / "nope.toml"))


@pytest.mark.parametrize("name", ["fig4a", "fig4b", "fig4c"])
def test_shipped_fig4_specs(name):
    spec = load_spec(str(SPECS / f"{name}.toml"))
    he, hi = {"fig4a": (0.05, 0.0), "fig4b": (0.0, 0.05), "fig4c": (0.005, 0.005)}[name]
    assert spec.shape == (7, 12, 1) and spec.num_lanes == 84
    p = spec.params()
    assert np.all(np.asarray(p.r) == 3.5)
    assert np.all(np.asarray(p.he) == he) and np.all(np.asarray(p.hi) == hi)
    assert spec.integration.transient_cycles == 2000 and spec.integration.record_cycles == 2000
    assert spec.analysis.lyapunov == "largest"
    assert spec.initial_states().tolist() == [[0.0, 0.0, 0.0, 0.0]]


def test_quick_spec_loads():
    spec = load_spec(str(SPECS / "fig4_quick.toml"))
    assert spec.dims[0] == "damping" and spec.shape[0] == 3


def test_tables_for_reuse():
    it = parse_integration(
        {"transient_cycles": 5, "record_cycles": 7, "solver": "dopri8", "rtol": 1e-9}
    )
    cfg = it.integrator(chunk_size=16)
    assert (cfg.solver, cfg.rtol, cfg.atol, cfg.chunk_size) == ("dopri8", 1e-9, 1e-10, 16)
    assert parse_integration(None) == parse_integration({})
    an = parse_analysis(
        {"lyapunov": "spectrum", "max_period": 8, "classifier": {"chaos_threshold": 0.01}}
    )
    kw = an.kwargs()
    assert kw["lyapunov"] == "spectrum" and kw["max_period"] == 8
    assert kw["settings"].chaos_threshold == 0.01
    assert an.num_exponents == 4
    ics = parse_initial_conditions({"S1": [0, 0, 0, 0], "S2": [0.1, 0, -0.1, 0]})
    assert ics == (("S1", (0.0, 0.0, 0.0, 0.0)), ("S2", (0.1, 0.0, -0.1, 0.0)))


def test_the_integration_table_is_the_integrators_fields():
    """``[integration]`` = the horizon + every ``Integrator`` field but those the runner
    decides; its defaults are ``Integrator()``'s, and the canonical form stored with an
    atlas keeps its old keys (extra fields appear only when set)."""
    default = parse_integration(None)
    assert default.integrator() == rj.Integrator()
    assert list(default.to_dict()) == [
        "transient_cycles", "record_cycles", "solver", "rtol", "atol",
        "max_steps_per_cycle", "bound", "backend",
    ]  # fmt: skip
    it = parse_integration({"safety": 0.8, "compaction": 0, "solver": "dopri5"})
    assert it.solver == "dopri5" and it.safety == 0.8
    cfg = it.integrator(chunk_size=8)
    assert (cfg.safety, cfg.compaction, cfg.chunk_size) == (0.8, 0, 8)
    stored = it.to_dict()
    assert stored["safety"] == 0.8 and stored["compaction"] == 0 and "factormin" not in stored
    assert parse_integration(stored) == it


# Every rejection: (where to change, new value, the key the message must name).
REJECTIONS = [
    (("colour",), "red", "colour: unknown key"),
    (("model",), "duffing", "model: unknown model"),
    (("title",), 3, "title: must be a string"),
    (("grid",), None, "grid: missing table"),
    (("grid", "Bx"), 1.0, "grid.Bx: unknown parameter"),
    (("grid", "B0"), "0.05", "grid.B0: must be a number"),
    (("grid", "B0"), True, "grid.B0: must be a number"),
    (("grid", "B0"), float("nan"), "grid.B0: must be finite"),
    (("grid", "B0"), [], "grid.B0: empty list"),
    (("grid", "B0"), [0.1, "x"], r"grid.B0\[1\]: must be a number"),
    (("grid", "B0"), [0.02, 0.04, 0.02], r"grid.B0: repeats the point 0.02 \(positions 0 and 2\)"),
    (("grid", "damp"), {"he": [0.1, 0.1], "hi": [0.0, 0.0]}, "grid.damp: repeats the point"),
    (("grid", "B0"), {"start": 0.08, "stop": 0.02, "step": 0.01}, "grid.B0: descending"),
    (("grid", "B0"), {"start": 0.02, "stop": 0.08, "step": 0.0}, "grid.B0.step: must be > 0"),
    (("grid", "B0"), {"start": 0.02, "stop": 0.08, "step": -0.01}, "grid.B0.step"),
    (("grid", "B0"), {"start": 0.02, "stop": 0.08, "num": 0}, "grid.B0.num: .*empty"),
    (("grid", "B0"), {"start": 0.02, "stop": 0.08}, "grid.B0: a range needs exactly one"),
    (("grid", "B0"), {"start": 0.02, "stop": 0.08, "step": 0.01, "num": 3}, "grid.B0"),
    (("grid", "B0"), {"start": 0.02, "step": 0.01}, "grid.B0: a range needs 'start' and"),
    (("grid", "B0"), {"start": 0.02, "stop": 0.04, "by": 0.01}, "grid.B0.by: unknown key"),
    (("grid", "r"), 0.0, "grid.r: must be > 0"),
    (("grid", "r"), [3.5, -1.0], "grid.r: must be > 0"),
    (("grid", "r"), None, "grid: missing required parameter 'r'"),
    (("grid", "he"), -0.01, "grid.he: must be >= 0"),
    (("grid", "mu"), 0.0, "grid.mu: must be > 0"),
    (("grid", "zeta_e"), 0.1, "grid.zeta_e: give either 'he' or 'zeta_e'"),
    (("grid", "L"), 0.3, "grid.r: unknown parameter .*physical"),
    (("grid", "ic"), [1.0], "grid.ic: 'ic' is reserved"),
    (("grid", "damp"), {"he": [0.1], "hi": [0.0, 0.1]}, "grid.damp: zipped members"),
    (("grid", "damp"), {"he": 0.1}, "grid.damp.he: a zipped axis member must be"),
    (("grid", "damp"), {"zz": [0.1]}, "grid.damp.zz: unknown parameter"),
    (("grid", "damp"), {"r": [3.5]}, "grid.damp.r: parameter 'r' given twice"),
    (("grid", "damp"), {"he2": [-0.1]}, "grid.damp.he2: unknown parameter"),
    (("integration", "transient_cycles"), 1.5, "integration.transient_cycles: must be an int"),
    (("integration", "record_cycles"), 0, "integration.record_cycles: must be >= 1"),
    (("integration", "solver"), "euler", "integration.solver: unknown solver"),
    (("integration", "rtol"), -1e-8, "integration.rtol: must be > 0"),
    (("integration", "step"), 0.1, "integration.step: unknown key"),
    (("integration", "chunk_size"), 8, "integration.chunk_size: unknown key"),
    (("integration", "backend"), "euler", "integration.backend: unknown backend 'euler'"),
    (("integration", "safety"), "high", "integration.safety: must be a number"),
    (("integration", "compaction"), -1, "integration.compaction: must be >= 0"),
    (("integration",), [1], "integration: must be a table"),
    (("analysis", "lyapunov"), "all", "analysis.lyapunov: must be one of"),
    (("analysis", "spectrum"), "yes", "analysis.spectrum: must be true or false"),
    (("analysis", "max_period"), 0, "analysis.max_period: must be >= 1"),
    (("analysis", "samples_per_cycle"), 1, "analysis.samples_per_cycle: must be >= 2"),
    (("analysis", "colour"), 1, "analysis.colour: unknown key"),
    (("analysis", "classifier"), {"nope": 1}, "analysis.classifier.nope: unknown key"),
    (("analysis", "classifier"), {"chaos_threshold": "x"}, "analysis.classifier.chaos_thr"),
    (("initial_conditions", "S1"), [0.0, 0.0], "initial_conditions.S1: must be a list of 4"),
    (("initial_conditions", "S1"), [0, 0, 0, "a"], r"initial_conditions.S1\[3\]"),
]


@pytest.mark.parametrize(("path", "value", "message"), REJECTIONS)
def test_rejections_name_the_key(path, value, message):
    data = with_changes(BASE, path, value)
    if path == ("grid", "damp") and "r" not in value:  # he / hi move into the zipped axis
        data["grid"].pop("he")
        data["grid"].pop("hi")
    with pytest.raises(ValueError, match=message):
        parse_spec(data)


def test_physical_rejections():
    with pytest.raises(ValueError, match="grid: missing required parameter 'omega'"):
        parse_spec(with_changes(PHYSICAL, ("grid", "omega"), None))
    with pytest.raises(ValueError, match="grid.T0: must be > 0"):
        parse_spec(with_changes(PHYSICAL, ("grid", "T0"), [170.0, 0.0]))
    with pytest.raises(ValueError, match="grid.e: must be >= 0"):
        parse_spec(with_changes(PHYSICAL, ("grid", "e"), -1e-4))
    with pytest.raises(ValueError, match="grid.B0: unknown parameter .*physical"):
        parse_spec(with_changes(PHYSICAL, ("grid", "B0"), 0.1))
    with pytest.raises(ValueError, match="grid.omega.num"):
        parse_spec(with_changes(PHYSICAL, ("grid", "omega"), {"start": 1, "stop": 2, "num": 1}))

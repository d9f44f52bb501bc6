"""Pseudo-arclength continuation of periodic orbits (rotorjax._orbits.continuation), its
branch file (rotorjax._orbits.branch), its spec (rotorjax._specs.continuation) and the
parameter paths it follows (rotorjax._model.path)."""

import numpy as np
import pytest

import rotorjax as rj
from rotorjax._model.path import ParameterPath, SweepPath
from rotorjax._orbits.branch import read_branch, write_branch
from rotorjax._orbits.continuation import continue_orbit
from rotorjax._specs.continuation import (
    continue_spec,
    parse_continuation_spec,
)
from rotorjax._specs.continuation import load_continuation_spec as load_spec

HE, B1 = 0.1, 0.05
REF = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)


def backbone_folds(he, B1):
    """The speed ratios where a^2 [(1/r^2 + a^2 - 1)^2 + he^2] = B1^2 turns (d r / d a = 0).

    With A = a^2, w = 1/r^2 + A - 1: the curve is A (w^2 + he^2) = B1^2 and it turns where
    w^2 + 2 A w + he^2 = 0, so w solves w^4 + 2 he^2 w^2 + 2 B1^2 w + he^4 = 0, w < 0.
    """
    roots = np.roots([1.0, 0.0, 2 * he**2, 2 * B1**2, he**4])
    w = np.sort(roots[(np.abs(roots.imag) < 1e-12) & (roots.real < 0)].real)
    A = -(w**2 + he**2) / (2 * w)
    return np.sort(1 / np.sqrt(w + 1 - A))


@pytest.fixture(scope="module")
def backbone_branch():
    base = rj.Params(r=1.0, he=HE, hi=0.0, B0=0.0, B1=B1)
    path = ParameterPath.single(base, "r")
    return continue_orbit("coupled", path, np.zeros(4), 0.9, 1.6, 1, ds=0.05, ds_max=0.2)


def test_fixed_rotor_path_matches_eq27():
    path = ParameterPath.fixed_rotor(REF)
    for r in (0.5, 3.0, 7.75):
        a, b = path(r), rj.fixed_rotor_path(r, REF)
        for name in ("r", "he", "hi", "B0", "B1", "mu"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-14)
    p = ParameterPath.single(rj.Params(r=1.0, B1=0.1), "B1")(0.3)
    assert float(p.B1) == 0.3 and float(p.r) == 1.0


def test_one_path_concept_for_sweeps_and_continuation():
    """SweepPath is ParameterPath built the sweeps' way: the same laws, values and checks."""
    sweep = SweepPath("r", "fixed_rotor", REF)
    cont = ParameterPath.fixed_rotor(REF)
    assert isinstance(sweep, ParameterPath) and sweep.parameter == cont.parameter == "r"
    r = np.array([3.0, 3.5, 4.0])
    for a, b in ((sweep.params(r), cont.params(r)), (sweep(3.0), cont(3.0))):
        for name in ("r", "he", "hi", "B0", "B1", "mu"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    one = SweepPath("B1", base=REF)
    assert one.law == "none" and one.kind == "parameter"  # the sweeps' spelling, kept
    assert float(one(0.3).B1) == 0.3 and one.params([0.1, 0.2]).r.shape == (2,)
    same = ParameterPath.from_description(cont.describe())
    assert same.law == "fixed_rotor" and same.describe() == cont.describe()
    rotor = rj.PhysicalRotor(L=0.3, d=1.2e-3, m=0.4, E=206e9, T0=170.0, e=1e-4)
    phys = ParameterPath.physical(rotor)
    assert ParameterPath.from_description(phys.describe()).describe() == phys.describe()
    for bad, match in (
        (lambda: ParameterPath(REF, "zz"), "'zz'"),
        (lambda: ParameterPath(REF, "B1", "fixed_rotor"), "fixed_rotor"),
        (lambda: ParameterPath(REF, law="sideways"), "law"),
        (lambda: SweepPath("r", "physical"), "omega"),
        (lambda: SweepPath("omega", "physical"), "rotor"),
        (lambda: SweepPath("r"), "base"),
        (lambda: ParameterPath.single(rj.Params(r=np.array([1.0, 2.0])), "r"), "scalars"),
    ):
        with pytest.raises(ValueError, match=match):
            bad()
    with pytest.raises(ValueError, match="physical"):
        continue_orbit("coupled", phys, np.zeros(4), 100.0, 120.0)


def test_backbone_branch_with_unstable_middle_and_folds(backbone_branch):
    br = backbone_branch
    # the last point lies on the bound (the step that left the interval clipped onto it)
    assert br.end == "stop_reached" and br.values[-1] == 1.6
    assert np.all((br.values >= 0.9) & (br.values <= 1.6)), br.values
    r, a = np.asarray(br.values), br.amplitude
    resid = a**2 * ((1 / r**2 + a**2 - 1) ** 2 + HE**2) - B1**2
    assert np.max(np.abs(resid)) < 1e-10
    folds = br.bifurcations_of("fold")
    assert len(folds) == 2 and len(br.bifurcations) == 2
    expected = backbone_folds(HE, B1)
    assert len(expected) == 2
    np.testing.assert_allclose(sorted(f.value for f in folds), expected, atol=1e-6)
    for f in folds:
        assert abs(f.critical - 1.0) < 1e-5
    # the branch turns back: r is not monotonic, and between the folds it is unstable
    i1, i2 = sorted(f.index for f in folds)
    stable = np.asarray(br.stable)
    assert stable[: i1 + 1].all() and stable[i2 + 1 :].all()
    assert not stable[i1 + 1 : i2 + 1].any() and i2 > i1
    # the middle branch has one real multiplier > 1: a saddle
    mid = np.asarray(br.multipliers)[i1 + 1 : i2 + 1]
    assert np.all(np.abs(mid[:, 0].imag) < 1e-8) and np.all(mid[:, 0].real > 1)
    det = np.exp(-2 * HE * 2 * np.pi)
    np.testing.assert_allclose(np.prod(br.multipliers, axis=-1), det, atol=1e-9)


def test_neimark_sacker_of_internal_damping_whirl():
    """Internal damping destabilises the whirl above r = 1 + he/hi (linear theory): a complex
    pair of multipliers leaves the unit circle (the rotating-frame Hopf bifurcation)."""
    he, hi = 0.02, 0.06
    base = rj.Params(r=1.0, he=he, hi=hi, B0=0.0, B1=0.005)
    path = ParameterPath.single(base, "r")
    br = continue_orbit("coupled", path, np.zeros(4), 1.05, 1.6, 1, ds=0.05, ds_max=0.1)
    ns = br.bifurcations_of("neimark_sacker")
    assert len(ns) == 1 and len(br.bifurcations) == 1
    b = ns[0]
    # tiny amplitude (a ~ 0.01): the linear threshold holds to the nonlinear shift a^2 ~ 1e-4
    assert abs(b.value - (1 + he / hi)) < 2e-3
    crit = np.asarray(b.multipliers)[:2]
    np.testing.assert_allclose(np.abs(crit), 1.0, atol=1e-6)
    assert np.all(np.abs(crit.imag) > 0.5)
    stable = np.asarray(br.stable)
    assert stable[: b.index + 1].all() and not stable[b.index + 1 :].any()


def test_branch_file_roundtrip(tmp_path, backbone_branch):
    out = tmp_path / "b.h5"
    write_branch(str(out), backbone_branch)
    assert not (tmp_path / "b.h5.part").exists()
    back = read_branch(str(out))
    np.testing.assert_array_equal(back.values, backbone_branch.values)
    np.testing.assert_array_equal(back.multipliers, backbone_branch.multipliers)
    assert [b.kind for b in back.bifurcations] == ["fold", "fold"]
    assert back.end == backbone_branch.end and back.period == 1 and back.parameter == "r"
    np.testing.assert_allclose(back.path(1.3).B1, B1)
    with pytest.raises(FileNotFoundError):
        read_branch(str(tmp_path / "missing.h5"))


def test_spec_validation_names_the_key(tmp_path):
    good = {
        "model": "coupled",
        "params": {"r": 1.0, "he": 0.1, "B1": 0.05},
        "continuation": {"parameter": "r", "start": 0.9, "stop": 1.6},
    }
    spec = parse_continuation_spec(good)
    assert spec.path.law == "parameter" and spec.options["period"] == 1
    assert spec.integrator == rj.Integrator(solver="tsit5", rtol=1e-11, atol=1e-13)
    bad = [
        ({**good, "bogus": 1}, "bogus"),
        ({**good, "model": "nope"}, "model"),
        ({**good, "continuation": {**good["continuation"], "period": 0}}, "period"),
        ({**good, "continuation": {**good["continuation"], "parameter": "x"}}, "parameter"),
        ({**good, "continuation": {**good["continuation"], "guess": [1, 2]}}, "guess"),
        ({**good, "params": {"he": 0.1}}, "'r'"),
        ({**good, "params": {"r": -1.0}}, "'r'"),
        ({**good, "path": {"law": "fixed_rotor", "reference": {"r": 3.5}}}, "not both"),
        ({**good, "continuation": {"parameter": "r", "stop": 1.6}}, "missing 'start'"),
        ({**good, "continuation": {**good["continuation"], "ds": 0}}, "continuation.ds"),
        ({**good, "continuation": {**good["continuation"], "stop": 0.9}}, "differ"),
        ({**good, "continuation": {**good["continuation"], "bounds": [2, 1]}}, "bounds"),
        ({**good, "integration": {"order": 5}}, "integration.order"),
        ({**good, "integration": {"solver": "euler"}}, "integration.solver: unknown solver"),
    ]
    for spec_dict, match in bad:
        with pytest.raises(ValueError, match=match):
            parse_continuation_spec(spec_dict)
    f = tmp_path / "s.toml"
    f.write_text('model = "coupled"\n[path]\nlaw = "fixed_rotor"\nreference = { r = 3.5 }\n')
    with pytest.raises(ValueError, match="continuation"):
        load_spec(str(f))
    f.write_text("not = [toml")
    with pytest.raises(ValueError, match="TOML"):
        load_spec(str(f))


def test_spec_file_runs(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        'model = "coupled"\n[params]\nr = 1.0\nhe = 0.1\nB1 = 0.05\n'
        '[continuation]\nparameter = "r"\nstart = 0.9\nstop = 1.0\nds = 0.05\n'
    )
    br = continue_spec(load_spec(str(f)))
    assert br.end == "stop_reached" and br.stable.all()


@pytest.mark.slow
def test_paper_path_period_two_and_four_end_at_period_doublings():
    """Eq. (27): the period-2 orbit at r = 3 and the period-4 orbit at r = 3.25, continued
    backwards, end where they collapse onto the orbit of half the period: a period doubling
    (a multiplier -1 of that orbit)."""
    path = ParameterPath.fixed_rotor(REF)
    found = {}
    for r0, n in ((3.0, 2), (3.25, 4)):
        p = rj.fixed_rotor_path(r0, REF)
        traj = rj.simulate("coupled", p, np.zeros(4), transient_cycles=1500, record_cycles=1)
        br = continue_orbit(
            "coupled", path, np.asarray(traj.section[0]), r0, 2.0, n, ds=0.02, ds_max=0.05
        )
        assert br.end == "period_doubling"
        (pd,) = br.bifurcations_of("period_doubling")
        assert pd.ends_branch and pd.period == n // 2 and pd.value < r0
        assert abs(pd.critical + 1.0) < 1e-5
        assert br.stable.all()  # stable all the way down to the doubling
        h = 2 * float(path(pd.value).he)
        np.testing.assert_allclose(
            np.prod(pd.multipliers), np.exp(-h * 2 * np.pi * (n // 2)), atol=1e-9
        )
        hb = 2 * np.asarray(br.params.he)
        np.testing.assert_allclose(
            np.prod(br.multipliers, axis=-1), np.exp(-hb * 2 * np.pi * n), atol=1e-9
        )
        found[n] = pd.value
    # measured: 2.84400 (period 1 -> 2) and 3.14620 (period 2 -> 4)
    assert 2.75 < found[2] < 3.0 and 3.0 < found[4] < 3.25


@pytest.mark.slow
def test_paper_path_period_three_dies_in_a_fold_before_the_quasi_periodic_range():
    """Eq. (27), 5 <= r <= 5.5: the period-3 subharmonic. Continued up in r it loses stability
    at a located fold (multiplier +1) just below r = 5.75 and turns back as a saddle: no
    period-3 orbit of this branch exists in the quasi-periodic range 5.75 < r < 7.75."""
    path = ParameterPath.fixed_rotor(REF)
    br = continue_orbit(
        "coupled",
        path,
        np.zeros(4),
        5.5,
        7.75,
        3,
        settle_cycles=1500,
        ds=0.05,
        ds_max=0.25,
        bounds=(5.4, 7.75),
    )
    (fold,) = br.bifurcations_of("fold")
    assert 5.6 < fold.value < 5.75
    assert abs(fold.critical - 1.0) < 1e-5
    assert np.max(br.values) < 5.75
    stable = np.asarray(br.stable)
    assert stable[: fold.index + 1].all() and not stable[fold.index + 1 :].any()


def test_cli_continue_writes_branch_and_plot(tmp_path, capsys):
    import argparse
    import json

    from rotorjax._cli import orbits

    spec = tmp_path / "s.toml"
    spec.write_text(
        'model = "coupled"\n[params]\nr = 1.0\nhe = 0.1\nB1 = 0.05\n'
        '[continuation]\nparameter = "r"\nstart = 0.9\nstop = 1.6\nds = 0.05\nds_max = 0.2\n'
    )
    out, png = tmp_path / "b.h5", tmp_path / "b.png"
    parser = argparse.ArgumentParser(prog="rotorjax")
    orbits.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        ["orbits", "continue", str(spec), "--out", str(out), "--plot", str(png), "--json"]
    )
    assert args.func(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [b["kind"] for b in summary["bifurcations"]] == ["fold", "fold"]
    assert png.stat().st_size > 1000
    assert len(read_branch(str(out)).values) == summary["points"]


def test_plot_overlays_a_sweep(backbone_branch):
    from rotorjax.plot._orbits import plot_branches

    sweep = (np.array([1.0, 1.2]), np.zeros((2, 3, 4)))
    fig = plot_branches(backbone_branch, component="u", sweep=sweep)
    ax = fig.axes[0]
    styles = {line.get_linestyle() for line in ax.get_lines()}
    assert {"-", "--"} <= styles  # stable solid, unstable dashed
    with pytest.raises(ValueError, match="component"):
        plot_branches(backbone_branch, component="w")

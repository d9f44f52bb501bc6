"""Two-parameter bifurcation curves (rotorjax._orbits.curves, .augmented, .curve_file), their
spec (rotorjax._specs.curve), ``rotorjax orbits curve`` and the overlay on the atlas maps."""

import argparse
import json

import numpy as np
import pytest

import rotorjax as rj
from rotorjax._model.path import ParameterPath
from rotorjax._orbits.augmented import ParameterPlane, compound
from rotorjax._orbits.branch import write_branch
from rotorjax._orbits.continuation import continue_orbit
from rotorjax._orbits.curve_file import read_curve, write_curve
from rotorjax._orbits.curves import continue_curve, curve_from_branch
from rotorjax._orbits.phases import closes, subperiod_distance
from rotorjax._specs.curve import parse_curve_spec

HE, B1 = 0.1, 0.05
REF = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
FOLD_BOX = [[0.9, 1.6], [0.0, 0.07]]


def exact_fold_B1(r, he, sign):
    """The fold curve of the B0 = 0 whirl in closed form.

    With A = a^2, c = 1/r^2 - 1, the whirl is B1^2 = A ((c + A)^2 + he^2); at fixed r it turns
    where d(B1^2)/dA = 3 A^2 + 4 c A + c^2 + he^2 = 0, A = (-2c +- sqrt(c^2 - 3 he^2)) / 3,
    and B1 = sqrt(A ((c + A)^2 + he^2)). The two branches meet in a cusp at c^2 = 3 he^2:
    r = 1 / sqrt(1 - sqrt(3) he).
    """
    c = 1 / np.asarray(r) ** 2 - 1
    A = (-2 * c + sign * np.sqrt(c**2 - 3 * he**2)) / 3
    return np.sqrt(A * ((c + A) ** 2 + he**2)), A


def crossing(curve, p2, column=0):
    """``p1`` where the curve crosses ``p2`` (cubic through the 4 nearest points)."""
    pts = np.asarray(curve.points)
    s = np.sign(pts[:, 1] - p2)
    (idx,) = np.nonzero(s[:-1] != s[1:])
    i = int(idx[0])
    sl = slice(max(i - 1, 0), min(i + 3, len(pts)))
    return float(np.polyval(np.polyfit(pts[sl, 1], pts[sl, 0], 3), p2))


@pytest.fixture(scope="module")
def backbone_branch():
    base = rj.Params(r=1.0, he=HE, hi=0.0, B0=0.0, B1=B1)
    path = ParameterPath.single(base, "r")
    return continue_orbit("coupled", path, np.zeros(4), 0.9, 1.6, 1, ds=0.05, ds_max=0.2)


@pytest.fixture(scope="module")
def fold_curve(backbone_branch, tmp_path_factory):
    """The fold curve in (r, B1) from the branch file's first fold (spec + command line)."""
    from rotorjax._cli import orbits

    folder = tmp_path_factory.mktemp("curve")
    write_branch(str(folder / "b.h5"), backbone_branch)
    spec = folder / "c.toml"
    spec.write_text(
        '[curve]\nparameters = ["r", "B1"]\nbranch = "b.h5"\nindex = 0\n'
        "bounds = { r = [0.9, 1.6], B1 = [0.0, 0.07] }\nds = 0.02\nds_max = 0.06\n"
    )
    out = folder / "c.h5"
    parser = argparse.ArgumentParser(prog="rotorjax")
    orbits.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        ["orbits", "curve", str(spec), "--out", str(out), "--plot", str(folder / "c.png"), "--json"]
    )
    return folder, args


def test_fold_curve_of_the_whirl_is_exact_with_its_cusp(fold_curve, capsys):
    folder, args = fold_curve
    assert args.func(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["kind"] == "fold" and summary["parameters"] == ["r", "B1"]
    assert summary["status"] == "bounds"
    assert (folder / "c.png").stat().st_size > 1000
    curve = read_curve(str(folder / "c.h5"))
    np.testing.assert_array_equal(curve.points, summary["points"])
    assert len(summary["states"]) == len(summary["points"])
    r, b1 = curve.points[:, 0], curve.points[:, 1]
    # the box (B1 <= 0.07) is smaller than the curve: both ends stop on its edge, not beyond
    assert curve.ends == ("bounds", "bounds")
    assert np.all((r >= 0.9) & (r <= 1.6) & (b1 >= 0.0) & (b1 <= 0.07)), curve.points
    assert b1[0] == b1[-1] == 0.07
    states = np.asarray(curve.states)
    a2 = states[:, 0] ** 2 + states[:, 2] ** 2
    sides = set()
    for sign in (1, -1):
        expect, A = exact_fold_B1(r, HE, sign)
        on = np.abs(A - a2) < 1e-3  # the points on this branch of the fold curve
        sides.add(int(on.sum()) >= 3)
        np.testing.assert_allclose(b1[on], expect[on], atol=1e-6)
    assert sides == {True}  # both branches, several points each
    (cusp,) = curve.codim2_of("cusp")
    r_cusp = 1 / np.sqrt(1 - np.sqrt(3) * HE)
    assert abs(cusp.p1 - r_cusp) < 1e-6
    assert abs(cusp.p2 - exact_fold_B1(r_cusp, HE, 1)[0]) < 1e-6
    assert summary["codim2"] == [{"type": "cusp", "p1": cusp.p1, "p2": cusp.p2}]
    for m in curve.multipliers:  # a fold point: one multiplier +1
        assert np.min(np.abs(m - 1)) < 1e-7


def test_neimark_sacker_curve_passes_through_the_located_point(monkeypatch):
    """Internal damping: the NS point of a one-parameter branch in r (hi = 0.06) lies on the
    NS curve in (r, hi) started elsewhere (hi = 0.066)."""
    he, hi = 0.02, 0.06
    path = ParameterPath.single(rj.Params(r=1.0, he=he, hi=hi, B0=0.0, B1=0.005), "r")
    br = continue_orbit("coupled", path, np.zeros(4), 1.25, 1.45, 1, ds=0.05, ds_max=0.1)
    (ns,) = br.bifurcations_of("neimark_sacker")
    curve = continue_curve(
        "coupled", "neimark_sacker", path, "hi", np.asarray(ns.state), (1 + he / 0.066, 0.066),
        bounds=[[1.2, 1.5], [0.05, 0.08]], ds=0.02, ds_max=0.04,
    )  # fmt: skip
    assert curve.kind == "neimark_sacker" and curve.status == "bounds"
    # the cubic through the curve's points, spaced ~0.005 in hi, is good to ~1e-5
    assert abs(crossing(curve, hi) - ns.value) < 2e-5
    # the linear threshold r = 1 + he/hi, shifted by the a^2 ~ 1e-4 of the tiny whirl
    np.testing.assert_allclose(curve.points[:, 0], 1 + he / curve.points[:, 1], atol=3e-3)
    mu = np.asarray(curve.multipliers)[:, :2]
    np.testing.assert_allclose(np.abs(mu), 1.0, atol=1e-7)
    assert not np.asarray(curve.neutral).any() and curve.codim2 == ()

    # a loop closed by the forward walk is not walked again backwards (each of its points and
    # codim-2 points would be found twice)
    import rotorjax._orbits.curves as curves_module

    walks = []

    def closed_walk(solver, first, control, progress=None):
        walks.append(first)
        return [first], [], "closed"

    monkeypatch.setattr(curves_module, "_walk", closed_walk)
    loop = continue_curve(
        "coupled", "neimark_sacker", path, "hi", np.asarray(ns.state), (1 + he / 0.066, 0.066),
        bounds=[[1.2, 1.5], [0.05, 0.08]], ds=0.02, ds_max=0.04,
    )  # fmt: skip
    assert len(walks) == 1 and loop.ends == ("closed", "closed") and len(loop.points) == 2


@pytest.mark.slow
def test_eq27_period_doubling_lies_on_the_pd_curve():
    """Eq. (27): the PD of the synchronous orbit found by the one-parameter continuation in r
    lies on the PD curve in (r, reference B1) started at another B1."""
    path = ParameterPath.fixed_rotor(REF)
    p = rj.fixed_rotor_path(3.0, REF)
    traj = rj.simulate("coupled", p, np.zeros(4), transient_cycles=600, record_cycles=1)
    orbit = rj.shoot("coupled", p, np.asarray(traj.section[0]), 1)
    br = continue_orbit("coupled", path, np.asarray(orbit.state), 2.95, 2.7, 1, ds=0.05)
    (pd,) = br.bifurcations_of("period_doubling")
    assert abs(pd.value - 2.84400) < 1e-4  # as the period-2 branch's end (test_continuation)
    curve = continue_curve(
        "coupled", "period_doubling", path, "B1", np.asarray(pd.state), (pd.value, 0.188),
        bounds=[[2.6, 3.1], [0.17, 0.2]], ds=0.01, ds_max=0.02,
    )  # fmt: skip
    assert abs(crossing(curve, REF.B1) - pd.value) < 2e-5
    for m in curve.multipliers:
        assert np.min(np.abs(m + 1)) < 1e-7


def test_compound_matrix_and_plane():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(4, 4))
    mu = np.linalg.eigvals(J)
    pairs = sorted(mu[i] * mu[j] for i in range(4) for j in range(i + 1, 4))
    got = sorted(np.linalg.eigvals(np.asarray(compound(J))))
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(pairs), atol=1e-10)
    plane = ParameterPlane(ParameterPath.fixed_rotor(REF), "B1")
    p = plane(3.0, 0.179)  # on the line p2 = reference B1: eq. (27) itself
    q = rj.fixed_rotor_path(3.0, REF)
    for name in ("r", "he", "B0", "B1"):
        np.testing.assert_allclose(getattr(p, name), getattr(q, name), rtol=1e-14)
    assert float(plane(3.0, 0.2).B1) == pytest.approx(0.2 * 3.5 / 3.0)
    for bad, match in (
        (lambda: ParameterPlane(ParameterPath.fixed_rotor(REF), "r"), "differ"),
        (lambda: ParameterPlane(ParameterPath.single(REF, "B1"), "zz"), "zz"),
    ):
        with pytest.raises(ValueError, match=match):
            bad()


def test_curve_arguments_and_spec_validation(backbone_branch):
    path = ParameterPath.single(rj.Params(r=1.0, he=HE, B1=B1), "r")
    ok = dict(bounds=FOLD_BOX)
    for kwargs, match in (
        (dict(kind="hopf"), "kind"),
        (dict(start=(2.0, 0.05)), "outside"),
        (dict(bounds=[[1.0, 0.9], [0, 1]]), "bounds"),
        (dict(guess=[0.0, 0.0]), "guess"),
    ):
        args = dict(kind="fold", guess=np.zeros(4), start=(1.1, 0.05), **ok) | kwargs
        with pytest.raises(ValueError, match=match):
            continue_curve("coupled", args.pop("kind"), path, "B1", args.pop("guess"),
                           args.pop("start"), **args)  # fmt: skip
    with pytest.raises(ValueError, match="index"):
        curve_from_branch(backbone_branch, 5, "B1", bounds=FOLD_BOX)
    good = {
        "model": "coupled",
        "params": {"r": 1.0, "he": 0.1, "B1": 0.05},
        "curve": {
            "kind": "fold",
            "parameters": ["r", "B1"],
            "start": {"r": 1.16, "B1": 0.05},
            "guess": [0.0, 0.0, 0.0, 0.0],
            "bounds": {"r": [0.9, 1.6], "B1": [0.0, 0.08]},
        },
    }
    spec = parse_curve_spec(good)
    assert spec.kind == "fold" and spec.start == (1.16, 0.05) and spec.options["period"] == 1
    c = good["curve"]
    bad = [
        ({**good, "bogus": 1}, "bogus"),
        ({**good, "curve": {**c, "kind": "hopf"}}, "curve.kind"),
        ({**good, "curve": {**c, "parameters": ["r", "r"]}}, "curve.parameters"),
        ({**good, "curve": {**c, "parameters": ["r", "zz"]}}, "curve.parameters"),
        ({**good, "curve": {**c, "bounds": {"r": [0.9, 1.6]}}}, "curve.bounds.B1"),
        ({**good, "curve": {**c, "bounds": {**c["bounds"], "r": [2, 1]}}}, "curve.bounds.r"),
        ({**good, "curve": {**c, "start": {"r": 1.1}}}, "curve.start"),
        ({**good, "curve": {**c, "guess": [1, 2]}}, "curve.guess"),
        ({**good, "curve": {**c, "ds": 0}}, "curve.ds"),
        ({**good, "curve": {**c, "index": 1}}, "curve.index"),
        ({**good, "curve": {**c, "branch": "b.h5"}}, "params"),
        ({**good, "params": {"he": 0.1}}, "'r'"),
        ({**good, "integration": {"solver": "euler"}}, "integration.solver"),
    ]
    for spec_dict, match in bad:
        with pytest.raises(ValueError, match=match):
            parse_curve_spec(spec_dict)


def test_curve_file_and_overlay(tmp_path):
    """A curve file round trip (with a codim-2 point and a neutral stretch), and the overlay
    on an atlas-like figure in its style; a curve in other parameters is refused."""
    from matplotlib.figure import Figure

    from rotorjax._orbits import CODIM2_TYPES
    from rotorjax._orbits.curve_file import BifurcationCurve, Codim2Point
    from rotorjax.plot._curves import CURVE_STYLES, overlay_curves

    pts = np.array([[0.1, 0.02], [0.12, 0.03], [0.14, 0.05]])
    c2 = Codim2Point("1:2", 0.13, 0.04, np.zeros(4), np.ones(4) + 0j, 1)
    others = tuple(Codim2Point(t, 0.1 + 0.01 * i, 0.02, np.zeros(4), np.ones(4) + 0j, 0)
                   for i, t in enumerate(CODIM2_TYPES) if t != "1:2")  # fmt: skip
    curve = BifurcationCurve(
        kind="neimark_sacker", parameters=("B1", "B0"), points=pts, states=np.zeros((3, 4)),
        multipliers=np.ones((3, 4)) + 0j, neutral=np.array([False, False, True]),
        codim2=(c2, *others), ends=("bounds", "orbit_lost"), model="coupled", period=1,
        path=ParameterPath.single(REF, "B1"),
    )  # fmt: skip
    write_curve(str(tmp_path / "c.h5"), curve)
    back = read_curve(str(tmp_path / "c.h5"))
    assert back.status == "bounds/orbit_lost" and back.parameters == ("B1", "B0")
    assert back.codim2_of("1:2")[0].p1 == 0.13 and back.neutral.tolist() == [0, 0, 1]
    assert back.path.describe() == curve.path.describe()
    fig = Figure()
    ax = fig.subplots()
    ax.set_xlim(0, 0.3)
    overlay_curves(fig, [str(tmp_path / "c.h5")], "B1", "B0")
    styles = {(ln.get_linestyle(), ln.get_color()) for ln in ax.get_lines()}
    assert ("-.", CURVE_STYLES["neimark_sacker"]["color"]) in styles and ax.get_xlim() == (0, 0.3)
    assert ":" in {s for s, _ in styles}  # the neutral-saddle stretch
    assert len(ax.collections) == len(CODIM2_TYPES)  # every type of codim-2 point is marked
    with pytest.raises(ValueError, match="cannot be drawn"):
        overlay_curves(fig, [curve], "B1", "r")
    (tmp_path / "x.h5").write_text("not hdf5")
    with pytest.raises(ValueError, match="x.h5"):
        read_curve(str(tmp_path / "x.h5"))


@pytest.mark.slow
def test_atlas_labels_switch_across_the_ns_curve(tmp_path):
    """Internal damping (he = 0.05): a small atlas over (r, hi) is synchronous left of the NS
    curve and not synchronous right of it; each row switches within one grid step of it."""
    he = 0.05
    spec = {
        "model": "coupled",
        "grid": {"r": [1.1, 1.25, 1.4, 1.6], "he": he, "hi": [0.1, 0.15], "B1": 0.005},
        "initial_conditions": {"S1": [0.001, 0.0, 0.0, 0.001]},
        "integration": {"transient_cycles": 600, "record_cycles": 200},
        "analysis": {"lyapunov": "none", "max_period": 4},
    }
    rj.run_atlas(spec, str(tmp_path / "a.h5"), quiet=True)
    ds = rj.open_atlas(str(tmp_path / "a.h5"))
    path = ParameterPath.single(rj.Params(r=1.0, he=he, hi=0.12, B0=0.0, B1=0.005), "r")
    curve = continue_curve(
        "coupled", "neimark_sacker", path, "hi", np.zeros(4), (1 + he / 0.12, 0.12),
        bounds=[[1.1, 1.7], [0.08, 0.17]], ds=0.02, ds_max=0.04,
    )  # fmt: skip
    r = ds["r"].values
    for hi in ds["hi"].values:
        edge = crossing(curve, hi)
        motion = ds["motion"].sel(hi=hi).isel(ic=0).transpose("r").values
        sync = motion == rj.Motion.synchronous
        assert sync[r < edge].all() and not sync[r > edge].any()
        step = r[1] - r[0]
        assert r[sync].max() > edge - step and r[~sync].min() < edge + step


def test_a_loop_closes_on_any_copy_of_a_period_n_orbit():
    """A period-2 orbit's section points y and P(y) are one orbit: a walk that comes back to
    its start parameters on P(y) has covered its parameter curve and is closed (walking on
    would find every point, and every codim-2 point, twice); elsewhere it is not."""
    y, py = np.array([0.1, 0.0, -0.1, 0.0]), np.array([-0.1, 0.0, 0.1, 0.0])
    first, orbit = np.concatenate([y, [0.10, 0.05]]), np.stack([y, py])
    assert closes(np.concatenate([y, [0.10, 0.05 + 1e-4]]), first, orbit, 2, 1e-3)  # itself
    assert closes(np.concatenate([py, [0.10, 0.05 + 1e-4]]), first, orbit, 2, 1e-3)  # copy
    assert not closes(np.concatenate([py, [0.12, 0.05]]), first, orbit, 2, 1e-3)
    assert not closes(np.concatenate([y + 0.01, [0.10, 0.05]]), first, orbit, 2, 1e-3)
    assert not closes(np.concatenate([py, [0.10, 0.05]]), first, orbit, 1, 1e-3)  # period 1
    assert subperiod_distance(y, orbit, 2) == (0.2, 1) and subperiod_distance(y, orbit, 1)[1] == 1


#: A period-2 fold curve of Fig. 4a's plane (r = 3.5, he = 0.05, hi = 0) near where it ends:
#: a point of it (B1, B0) and its orbit's section point, as continued from the fold located at
#: B1 = 0.09963 on the period-2 branch of (B0, B1) = (0.03, 0.04) in B1.
GPD_START, GPD_GUESS = (0.028214, 0.036426), (-0.0208746, 0.0015416, -0.0980636, -0.0428443)


@pytest.mark.slow
def test_a_period_two_fold_curve_ends_where_its_orbit_is_born():
    """Walking a fold curve of period-2 orbits, the orbit's two section points merge: there
    the period-1 orbit it is born from has a multiplier -1 with a fold of the doubled orbit (a
    generalized period doubling). Beyond it the walk would retrace the curve on the phase-
    shifted copy (each codim-2 point listed twice, and a false cusp at the turn); it ends
    there instead, and the point is checked independently: the period-1 orbit shot there has
    a multiplier -1."""
    base = rj.Params(r=3.5, he=0.05, hi=0.0, B0=GPD_START[1], B1=GPD_START[0])
    path = ParameterPath.single(base, "B1")
    box = [[0.02, 0.05], [0.02, 0.045]]
    curve = continue_curve("coupled", "fold", path, "B0", GPD_GUESS, GPD_START, 2, bounds=box,
                           ds=0.005, ds_max=0.02)  # fmt: skip
    assert sorted(curve.ends) == ["bounds", "collapsed"]
    assert [c.type for c in curve.codim2] == ["generalized_period_doubling"]
    (gpd,) = curve.codim2
    end = 0 if curve.ends[0] == "collapsed" else -1
    assert np.allclose(curve.points[end], [gpd.p1, gpd.p2]) and np.allclose(
        curve.states[end], gpd.state
    )
    assert gpd.p1 == pytest.approx(0.02661, abs=2e-4) and gpd.p2 == pytest.approx(0.03348, abs=2e-4)
    at = rj.Params(r=3.5, he=0.05, hi=0.0, B0=gpd.p2, B1=gpd.p1)
    one = rj.shoot("coupled", at, np.asarray(gpd.state), 1)
    assert bool(one.converged) and np.max(np.abs(np.asarray(one.state) - gpd.state)) < 1e-3
    assert np.min(np.abs(np.asarray(one.multipliers) + 1.0)) < 1e-3
    assert np.min(np.abs(np.asarray(curve.multipliers)[:, None] - 1.0)) < 1e-6  # a fold curve


@pytest.mark.slow
def test_a_closed_branch_ends_after_one_loop():
    """The period-2 orbit of (B0, B1) = (0.07, 0.1) in Fig. 4a's plane lies on an isola in
    B1 between two folds: its continuation comes back to its start (on the other section
    point of the orbit) and ends "closed", each fold located once (it used to go round until
    max_points, listing the folds again on every loop)."""
    p2 = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.07, B1=0.1)
    traj = rj.simulate("coupled", p2, np.zeros(4), transient_cycles=800, record_cycles=1)
    orbit = rj.shoot("coupled", p2, np.asarray(traj.section[0]), 2)
    assert int(orbit.minimal_period) == 2
    path = ParameterPath.single(p2, "B1")
    br = continue_orbit("coupled", path, np.asarray(orbit.state), 0.1, 0.3, 2, ds=0.01,
                        ds_max=0.03, bounds=(0.0, 0.3), max_points=150)  # fmt: skip
    assert br.end == "closed" and len(br.values) < 60
    folds = sorted(round(float(b.value), 4) for b in br.bifurcations)
    assert [b.kind for b in br.bifurcations] == ["fold", "fold"]
    assert folds == pytest.approx([0.0517, 0.1230], abs=2e-4)
    assert abs(br.values[-1] - 0.1) < 0.03


#: A point of the period-2 fold curve from the fold at B1 = 0.11753 of the same branch (B0 =
#: 0.03) and its orbit's section point, some steps before its 1:1 resonance.
ONE_START, ONE_GUESS = (0.101101, 0.019693), (0.0452421, -0.0529751, 0.2267361, -0.1941350)


@pytest.mark.slow
def test_a_fold_curve_meets_a_one_to_one_resonance():
    """On a period-2 fold curve of Fig. 4a's plane a second multiplier passes through +1 (a
    double multiplier +1, 1:1): on one side of it the fold is of a saddle (another multiplier
    > 1), on the other of a node (the others inside the unit circle). Checked independently
    at the located point by shooting the orbit there: two multipliers at +1."""
    base = rj.Params(r=3.5, he=0.05, hi=0.0, B0=ONE_START[1], B1=ONE_START[0])
    path = ParameterPath.single(base, "B1")
    box = [[0.075, 0.11], [0.015, 0.03]]
    curve = continue_curve("coupled", "fold", path, "B0", ONE_GUESS, ONE_START, 2, bounds=box,
                           ds=0.005, ds_max=0.02)  # fmt: skip
    assert curve.ends == ("bounds", "bounds")
    (one,) = curve.codim2
    assert one.type == "1:1"
    assert one.p1 == pytest.approx(0.08764, abs=2e-4) and one.p2 == pytest.approx(0.02307, abs=2e-4)
    at = rj.Params(r=3.5, he=0.05, hi=0.0, B0=one.p2, B1=one.p1)
    orbit = rj.shoot("coupled", at, np.asarray(one.state), 2)
    mu = np.sort(np.abs(np.asarray(orbit.multipliers) - 1.0))
    assert bool(orbit.converged) and mu[1] < 1e-3  # two multipliers at +1
    others = [np.delete(m, np.argmin(np.abs(m - 1))) for m in np.asarray(curve.multipliers)]
    saddle = np.array([np.max(np.abs(o)) > 1.0 for o in others])
    (switch,) = np.nonzero(saddle[1:] != saddle[:-1])  # once, where the 1:1 point lies
    assert switch.tolist() == [one.index]


#: Points near the 1:2 resonance of the synchronous orbit in Fig. 4a's plane, on its
#: Neimark-Sacker and its period-doubling curve (B1, B0), with the orbit's section point.
NS_START, NS_GUESS = (0.0740563, 0.0497891), (-0.0884666, 0.0039284, -0.2836210, -0.1091325)
PD_START, PD_GUESS = (0.1215030, 0.0473465), (-0.1446039, 0.0055195, -0.2527539, -0.1702929)


@pytest.mark.slow
def test_neimark_sacker_and_period_doubling_curves_meet_at_one_to_two():
    """Fig. 4a's synchronous region is bounded by a Neimark-Sacker and a period-doubling
    curve of the synchronous orbit. They meet at a 1:2 resonance (a double multiplier -1),
    located on each curve by a different augmented system: the two locations agree, the orbit
    shot there has two multipliers -1, and past it the Neimark-Sacker curve goes on as a
    curve of neutral saddles (its pair real: mu, 1/mu)."""
    found = {}
    for kind, start, guess, box in (
        ("neimark_sacker", NS_START, NS_GUESS, [[0.073, 0.1], [0.047, 0.051]]),
        ("period_doubling", PD_START, PD_GUESS, [[0.08, 0.125], [0.045, 0.051]]),
    ):
        base = rj.Params(r=3.5, he=0.05, hi=0.0, B0=start[1], B1=start[0])
        path = ParameterPath.single(base, "B1")
        curve = continue_curve("coupled", kind, path, "B0", guess, start, 1, bounds=box,
                               ds=0.005, ds_max=0.02)  # fmt: skip
        (found[kind],) = curve.codim2
        assert found[kind].type == "1:2" and curve.ends == ("bounds", "bounds")
        if kind == "neimark_sacker":
            (switch,) = np.nonzero(curve.neutral[1:] != curve.neutral[:-1])
            assert switch.tolist() == [found[kind].index]
    ns, pd = found["neimark_sacker"], found["period_doubling"]
    assert abs(ns.p1 - pd.p1) < 1e-8 and abs(ns.p2 - pd.p2) < 1e-8
    assert ns.p1 == pytest.approx(0.0903, abs=2e-4) and ns.p2 == pytest.approx(0.0490, abs=2e-4)
    at = rj.Params(r=3.5, he=0.05, hi=0.0, B0=pd.p2, B1=pd.p1)
    orbit = rj.shoot("coupled", at, np.asarray(pd.state), 1)
    mu = np.sort(np.abs(np.asarray(orbit.multipliers) + 1.0))
    assert bool(orbit.converged) and mu[1] < 1e-3  # two multipliers at -1

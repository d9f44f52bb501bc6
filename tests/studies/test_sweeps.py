import numpy as np
import pytest

import rotorjax as rj
from rotorjax._analysis.analyse import analyse
from rotorjax._studies.sweeps import (
    SweepPath,
    backbone_folds,
    bifurcation,
    frequency_response,
    sweep_steps,
    whirl_branches,
)

CASE26 = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)


@pytest.mark.parametrize("r,he,B1", [(0.8, 0.05, 0.1), (1.3, 0.1, 0.07), (3.0, 0.05, 0.1)])
def test_whirl_radii_solve_the_cubic(r, he, B1):
    w = whirl_branches(r, he, B1)
    a = w.radius[np.isfinite(w.radius)]
    assert len(a) in (1, 3)
    np.testing.assert_allclose(a**2 * ((1 / r**2 + a**2 - 1) ** 2 + he**2), B1**2, rtol=1e-12)


def test_whirl_states_are_solutions_and_stability_is_right():
    """Every branch is an exact solution of eq. (18); a perturbation decays on the stable
    branches and grows on the middle (saddle) one."""
    r, he, B1 = 1.3, 0.1, 0.07
    w = whirl_branches(r, he, B1)
    assert list(w.stable) == [True, False, True]
    y0 = w.state()
    p = rj.Params(r, he, 0.0, 0.0, B1)
    cfg = rj.Integrator(rtol=1e-11, atol=1e-13)
    exact = rj.simulate("coupled", p, y0, record_cycles=3, integrator=cfg)
    np.testing.assert_allclose(exact.section, np.broadcast_to(y0[:, None], (3, 3, 4)), atol=1e-8)
    kick = y0 + 1e-6 * np.array([1.0, 0.0, 1.0, 0.0])
    traj = rj.simulate("coupled", p, kick, record_cycles=40, integrator=cfg)
    dist = np.max(np.abs(np.asarray(traj.section) - y0[:, None]), axis=-1)
    assert dist[0, -1] < dist[0, 0] and dist[2, -1] < dist[2, 0]
    assert dist[1, -1] > 10 * dist[1, 0]
    # the predicted growth rate of the saddle: log(d_K/d_0) / tau
    rate = np.log(dist[1, 20] / dist[1, 10]) / (2 * np.pi * 10)
    assert rate == pytest.approx(w.growth[1], rel=0.05)


def test_internal_damping_destabilises_the_supercritical_whirl():
    # small whirl above the critical speed, internal damping beyond external: unstable
    assert not whirl_branches(1.5, 0.05, 0.1, hi=0.3).stable[0]
    assert whirl_branches(1.5, 0.05, 0.1, hi=0.0).stable[0]


def test_folds_of_the_backbone():
    folds = backbone_folds(np.linspace(0.5, 3, 2501), 0.1, 0.07)
    assert len(folds) == 2
    # at a fold the cubic has a double root: its discriminant vanishes
    for rf in folds:
        k = 1 / rf**2 - 1
        b, c, d = 2 * k, k * k + 0.01, -(0.07**2)
        disc = 18 * b * c * d - 4 * b**3 * d + b * b * c * c - 4 * c**3 - 27 * d * d
        assert abs(disc) < 1e-3 * (b * b * c * c)


def test_paths():
    r = np.array([3.0, 3.5, 4.0])
    p = SweepPath("r", "fixed_rotor", CASE26).params(r)
    q = rj.fixed_rotor_path(r, CASE26)
    for name in ("r", "he", "B0", "B1"):
        np.testing.assert_allclose(getattr(p, name), getattr(q, name))
    p = SweepPath("B1", base=CASE26).params(np.array([0.1, 0.2]))
    np.testing.assert_allclose(p.B1, [0.1, 0.2])
    np.testing.assert_allclose(p.r, [3.5, 3.5])
    rotor = rj.PhysicalRotor(L=0.3, d=1.2e-3, m=0.4, E=206e9, T0=170.0, e=1e-4)
    p = SweepPath("omega", "physical", rotor=rotor).params(np.array([100.0, 120.0]))
    np.testing.assert_allclose(p.r, np.array([100.0, 120.0]) / rotor.omega0)
    with pytest.raises(ValueError, match="'zz'"):
        SweepPath("zz", base=CASE26)
    with pytest.raises(ValueError, match="fixed_rotor"):
        SweepPath("B1", "fixed_rotor", CASE26)
    with pytest.raises(ValueError, match="mode"):
        bifurcation("coupled", SweepPath("r", base=CASE26), [3.0], [0, 0, 0, 0], mode="sideways")
    with pytest.raises(ValueError, match="increasing"):
        bifurcation("coupled", SweepPath("r", base=CASE26), [3.0, 2.0], [0, 0, 0, 0])


def test_sweep_plan():
    assert [s.values for s in sweep_steps("independent", 5, 2)] == [(0, 1), (2, 3), (4,)]
    steps = sweep_steps("continuation-both", 3)
    assert [(s.d, s.values, s.after) for s in steps] == [
        (0, (0,), -1),
        (0, (1,), 0),
        (0, (2,), 1),
        (1, (2,), 2),
        (1, (1,), 3),
        (1, (0,), 4),
    ]


@pytest.mark.slow
def test_independent_sweep_is_one_batch_equal_to_separate_analyses():
    path = SweepPath("r", "fixed_rotor", CASE26)
    r = np.array([2.5, 3.0])
    ics = {"rest": [0.0, 0.0, 0.0, 0.0], "big": [1.0, 0.0, 0.0, 1.0]}
    sw = bifurcation(
        "coupled", path, r, ics, transient_cycles=60, record_cycles=8, samples_per_cycle=4
    )
    assert sw.section.shape == (1, 2, 2, 8, 4)
    assert sw.ic_names == ("rest", "big")
    one = analyse(
        "coupled",
        rj.fixed_rotor_path(3.0, CASE26),
        np.array(ics["big"]),
        transient_cycles=60,
        record_cycles=8,
        max_period=16,
        section_points_kept=8,
    )
    np.testing.assert_allclose(sw.section[0, 1, 1], one.section, atol=1e-10)
    assert int(sw.motion[0, 1, 1]) == int(one.motion)
    ds = sw.to_dataset()
    assert {"direction", "r", "ic"} <= set(ds.dims)
    np.testing.assert_allclose(ds["B1"].values, 0.179 * 3.5 / r)
    np.testing.assert_allclose(
        ds["section"].sel(r=3.0, ic="big", direction="independent").values, one.section
    )


def test_up_and_down_sweeps_follow_the_backbone_and_jump_at_its_folds():
    """B0 = 0: continuation up from rest rides the upper stable whirl past the lower fold
    and drops at the upper fold; coming down it stays on the lower whirl until the lower
    fold and jumps up (hysteresis of the hardening rotor)."""
    he, B1 = 0.1, 0.07
    r = np.round(np.arange(0.9, 1.71, 0.05), 10)
    lo, hi = backbone_folds(np.linspace(0.9, 1.7, 8001), he, B1)
    fr = frequency_response(
        "coupled",
        SweepPath("r", base=rj.Params(1.0, he, 0.0, 0.0, B1)),
        r,
        transient_cycles=250,
        record_cycles=8,
        samples_per_cycle=8,
    )
    up, down = np.asarray(fr.amplitude)[:, :, 0]
    w = whirl_branches(r, he, B1)
    radius, stable = np.asarray(w.radius), np.asarray(w.stable)
    top = np.nanmax(np.where(stable, radius, np.nan), axis=-1)
    bottom = np.nanmin(np.where(stable, radius, np.nan), axis=-1)
    # every steady amplitude is a stable branch's radius (the orbit is the circular whirl)
    for amp in (up, down):
        err = np.nanmin(np.abs(np.where(stable, radius, np.nan) - amp[:, None]), axis=-1)
        assert np.all(err < 2e-3)
    between = (r > lo) & (r < hi)
    np.testing.assert_allclose(up[r < hi], top[r < hi], atol=2e-3)
    np.testing.assert_allclose(up[r > hi], bottom[r > hi], atol=2e-3)
    np.testing.assert_allclose(down[r > lo], bottom[r > lo], atol=2e-3)
    np.testing.assert_allclose(down[r < lo], top[r < lo], atol=2e-3)
    assert np.all(up[between] > down[between] + 0.2)  # the hysteresis loop
    # the jumps: the largest change of the up sweep straddles the upper fold, of the down
    # sweep the lower fold
    j = np.argmax(np.abs(np.diff(up)))
    assert r[j] < hi < r[j + 1]
    j = np.argmax(np.abs(np.diff(down)))
    assert r[j] < lo < r[j + 1]


def continuation_spec(values):
    """A short continuation sweep in r along eq. (27), from case (26)."""
    return {
        "model": "coupled",
        "sweep": {"parameter": "r", "values": values, "mode": "continuation-up"},
        "path": {
            "law": "fixed_rotor",
            "reference": {"r": 3.5, "he": 0.05, "B0": 0.045, "B1": 0.179},
        },
        "initial_conditions": {"S1": [0.0, 0.0, 0.0, 0.0]},
        "integration": {"transient_cycles": 20, "record_cycles": 8},
        "analysis": {"lyapunov": "none", "samples_per_cycle": 4},
    }


@pytest.mark.slow
def test_spec_file_resume_and_cli(tmp_path):
    import argparse

    from rotorjax._cli import sweeps as sweeps_cli
    from rotorjax._studies.sweeps import open_sweep, parse_sweep_spec, run_sweep

    spec = continuation_spec([3.0, 3.25])
    out = str(tmp_path / "b.h5")
    sw = run_sweep(spec, out)
    ds = open_sweep(out)
    assert ds.attrs["complete"] and {"r", "ic", "direction"} <= set(ds.dims)
    np.testing.assert_allclose(ds["section"].values, np.asarray(sw.section))
    from rotorjax import open_atlas

    same = open_atlas(out)  # the atlas reader opens sweep files too
    assert set(same.dims) == set(ds.dims)
    np.testing.assert_array_equal(same["motion"].values, ds["motion"].values)
    with pytest.raises(FileExistsError):
        run_sweep(spec, out)
    again = run_sweep(spec, out, resume=True)  # every step done: read back, not recomputed
    np.testing.assert_array_equal(np.asarray(again.section), np.asarray(sw.section))
    with pytest.raises(ValueError, match="sweep.mode"):
        parse_sweep_spec({**spec, "sweep": {**spec["sweep"], "mode": "zigzag"}})
    with pytest.raises(ValueError, match="path.reference"):
        parse_sweep_spec({**spec, "path": {"law": "fixed_rotor"}})
    import tomllib  # noqa: F401  (the CLI reads TOML)

    toml = tmp_path / "s.toml"
    toml.write_text(
        'model = "coupled"\n[sweep]\nparameter = "B1"\nvalues = [0.05, 0.06]\n'
        "[grid]\nr = 1.3\nhe = 0.1\n[integration]\ntransient_cycles = 10\nrecord_cycles = 4\n"
        '[analysis]\nlyapunov = "none"\n'
    )
    png = tmp_path / "f.png"
    parser = argparse.ArgumentParser()
    sweeps_cli.register(parser.add_subparsers())
    argv = ["bifurcation", str(toml), "--out", str(tmp_path / "c.h5"), "--plot", str(png)]
    args = parser.parse_args([*argv, "--quiet"])
    rc = args.func(args)
    assert rc == 0 and png.stat().st_size > 0
    assert open_sweep(str(tmp_path / "c.h5"))["B1"].values.tolist() == [0.05, 0.06]


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_to_the_uninterrupted_file(tmp_path):
    """A continuation sweep stopped after its second step: the file does not exist yet, its
    pieces read as an unfinished sweep, and the resume (which recomputes nothing done)
    gives the uninterrupted file, dataset for dataset."""
    from rotorjax._studies.sweeps import open_sweep, run_sweep

    spec = continuation_spec([3.0, 3.25, 3.5])
    full = tmp_path / "full.h5"
    run_sweep(spec, str(full))

    class Stop(Exception):
        pass

    def stop_after_two(n, calls=[]):  # noqa: B006  (counts the steps of this one run)
        calls.append(n)
        if len(calls) == 2:
            raise Stop

    part = tmp_path / "part.h5"
    with pytest.raises(Stop):
        run_sweep(spec, str(part), progress=stop_after_two)
    assert not part.exists()
    ds = open_sweep(str(part))
    assert not ds.attrs["complete"]
    assert (ds["motion_label"].values[0, :2] != "not computed").all()
    assert (ds["motion_label"].values[0, 2] == "not computed").all()
    with pytest.raises(FileExistsError, match="unfinished run"):
        run_sweep(spec, str(part))
    run_sweep(spec, str(part), resume=True)
    a, b = open_sweep(str(full)), open_sweep(str(part))
    assert b.attrs["complete"] and not (tmp_path / "part.h5.parts").exists()
    for name in ("section", "final_state", "status", "period", "motion", "amplitude"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.mark.slow
def test_the_shipped_frequency_response_shows_its_hysteresis(tmp_path):
    """The example response_B0 (the run-up / coast-down of the hardening whirl): its range and
    step hold the backbone's fold window, and its up and down sweeps, run as the spec says on
    the values around that window, differ inside it and agree outside (the Duffing jump)."""
    spec = rj.load_example("response_B0")
    grid, values = spec["grid"], spec["sweep"]["values"]
    r = np.arange(values["start"], values["stop"] + values["step"] / 2, values["step"])
    lo, hi = backbone_folds(np.linspace(r[0], r[-1], 4001), grid["he"], grid["B1"])
    assert np.sum((r > lo) & (r < hi)) >= 5  # the step resolves the window
    near = r[(r > lo - 0.06) & (r < hi + 0.06)]
    spec["sweep"]["values"] = [float(x) for x in near]
    rj.run_sweep(spec, str(tmp_path / "response.h5"))
    ds = rj.open_atlas(str(tmp_path / "response.h5"))
    amp = ds["amplitude"].squeeze()
    up, down = amp.sel(direction="up").values, amp.sel(direction="down").values
    inside = (near > lo) & (near < hi)
    assert np.all(up[inside] > down[inside] + 0.1), (near, up, down)
    np.testing.assert_allclose(up[~inside], down[~inside], atol=1e-4)

"""Tests of rotorjax._identify (and the ``identify`` command): recovery of known parameters
from synthetic records with noise, Gauss-Newton standard errors, gradients through the solve,
multiple shooting, multi-start, validation.

The fits share their compiled code where the problem shape is the same (same record length,
free parameters and settings), so the free-decay tests and the CLI test compile once.
"""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rotorjax import PAPER_RIG, FitSettings, identify, synthesize
from rotorjax._identify.parameters import initial_velocity
from rotorjax._identify.problem import make_problem
from rotorjax._identify.scaling import setup
from rotorjax._identify.transforms import Transform
from rotorjax._io.records import Record, write_csv
from rotorjax._model.physical import PhysicalRotor

FREE_DECAY = ["zeta_e", "T0", "m", "u0", "up0", "v0", "vp0"]
#: 20 micrometres of probe noise on a few millimetres of motion.
NOISE = 2e-5


def _free_decay(u0, v0=-1.5e-3, seed=1, g=9.80665):
    """3 s of free oscillation of the rig at omega = 0 sampled at 500 Hz (about 25 cycles)."""
    t = np.arange(0.0, 3.0, 1.0 / 500)
    truth = dict(zeta_e=2e-3, T0=170.0, m=0.4, u0=u0, v0=v0, g=g)
    return synthesize("coupled", t, truth, omega=0.0, noise=NOISE, seed=seed), truth


@pytest.fixture
def cli_main(monkeypatch):
    """``rotorjax._cli.main`` with the ``identify`` command registered (until the lead adds it
    to ``rotorjax/_cli/__init__.py``, after which this changes nothing)."""
    import argparse

    import rotorjax._cli as cli
    from rotorjax._cli import identify as identify_cmd

    original = cli.build_parser

    def build_parser():
        parser = original()
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        if "identify" not in sub.choices:
            identify_cmd.register(sub)
        return parser

    monkeypatch.setattr(cli, "build_parser", build_parser)
    return cli.main


def _within(fit, truth, name, rel, nsigma=3.5):
    est, err = fit.estimates[name], fit.stderr[name]
    assert est == pytest.approx(truth[name], rel=rel), name
    assert abs(est - truth[name]) < nsigma * err, (name, est, err)


def test_setup_matches_physical_rotor():
    rig = {k: v for k, v in PAPER_RIG.items() if k != "phase"}
    vals = {**PAPER_RIG, "zeta_e": 1.5e-3, "zeta_i": 2.5e-3, "phase": 0.3}
    rotor = PhysicalRotor(**{**rig, "zeta_e": 1.5e-3, "zeta_i": 2.5e-3})
    j = {k: jnp.asarray(v) for k, v in vals.items()}
    st = setup(j, "physical", 115.2)
    ref, sc = rotor.params(115.2), rotor.scales(115.2)
    for n in ("r", "he", "hi", "B0", "B1", "mu"):
        assert float(getattr(st.params, n)) == pytest.approx(float(getattr(ref, n)), rel=1e-12)
    assert float(st.u_per_x) == pytest.approx(sc.u_per_x, rel=1e-12)
    assert float(st.up_per_xdot) == pytest.approx(sc.uprime_per_xdot, rel=1e-12)
    assert float(st.tau0) == 0.3 and float(st.tau_per_t) == 115.2
    # the paper's numbers (32) for the rig (29), (31)
    assert float(st.params.r) == pytest.approx(2.16, abs=0.01)
    assert float(st.params.B1) == pytest.approx(0.02, abs=0.001)
    # omega = 0: time scale omega0, r = 1, no unbalance, no cross terms, damping zeta_e + zeta_i
    st0 = setup(j, "physical", 0.0)
    at0 = rotor.params(rotor.omega0)
    assert float(st0.params.r) == 1.0 and float(st0.params.hi) == 0.0
    assert float(st0.params.B1) == 0.0
    assert float(st0.params.he) == pytest.approx(2 * (1.5e-3 + 2.5e-3), rel=1e-12)
    assert float(st0.params.B0) == pytest.approx(float(at0.B0), rel=1e-12)
    assert float(st0.tau_per_t) == pytest.approx(rotor.omega0, rel=1e-12)


def test_transforms_are_inverse_and_respect_bounds():
    for t, v in ((Transform("log"), 170.0), (Transform("id", scale=3e-3), -1e-3)):
        assert float(t.to_natural(t.to_free(v, "p"))) == pytest.approx(v, rel=1e-12)
    b = Transform("logistic", 0.1, 0.2)
    assert float(b.to_natural(b.to_free(0.15, "p"))) == pytest.approx(0.15, rel=1e-12)
    z = np.linspace(-50, 50, 11)
    assert np.all((np.asarray(b.to_natural(z)) >= 0.1) & (np.asarray(b.to_natural(z)) <= 0.2))


def test_initial_velocity_of_a_quadratic_is_exact():
    t = np.linspace(0.0, 0.1, 20)
    assert initial_velocity(t, 1 + 2 * t - 3 * t**2) == pytest.approx(2.0, rel=1e-10)


def test_gradients_agree_with_finite_differences():
    """The Jacobian of the residuals through the diffrax solve (forward mode) against central
    differences, on a short forced record of case (28) (scaled units)."""
    tau = np.linspace(0.0, 4 * np.pi, 120)
    truth = dict(r=2.16, he=0.0015, hi=0.002, B0=0.029, B1=0.02, u0=0.05, v0=-0.1)
    rec = synthesize("coupled", tau, truth, units="scaled", noise=1e-4, seed=2)
    settings = FitSettings(rtol=1e-12, atol=1e-14)
    fixed = {"r": 2.16, "B0": 0.029}
    init = dict(he=0.003, hi=0.001, B1=0.025, u0=0.04)
    problem, _, _ = make_problem(
        "coupled", rec, ["he", "hi", "B1", "u0", "up0"], fixed, init, None, None, 2, 10.0, settings
    )
    # he, hi, B1, u0, up0; the nuisance v0, vp0 (fitted with them); the second segment's state
    theta = jnp.asarray([0.003, 0.001, 0.025, 0.04, 0.01, -0.1, 0.0, 0.02, 0.01, -0.1, 0.0])
    assert problem.free == ("he", "hi", "B1", "u0", "up0", "v0", "vp0") and problem.reported == 5
    f = jax.jit(lambda th: problem.residual(th))
    jac = np.asarray(jax.jit(jax.jacfwd(lambda th: problem.residual(th)))(theta))
    fd = np.zeros_like(jac)
    for i in range(theta.shape[0]):
        h = 1e-6 * max(abs(float(theta[i])), 1e-2)
        e = jnp.zeros_like(theta).at[i].set(h)
        fd[:, i] = (np.asarray(f(theta + e)) - np.asarray(f(theta - e))) / (2 * h)
    assert np.all(np.isfinite(jac)) and np.abs(jac).max() > 0
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-6 * np.abs(jac).max())


@pytest.mark.slow
def test_free_decay_recovers_damping_and_tension_from_the_amplitude_dependent_frequency():
    """A free decay of the rig (omega = 0) from 4 mm (u ~ 0.35: the frequency rises ~5 % with
    amplitude): zeta, T0 *and* m free. The small-amplitude frequency only fixes T0 / m; the
    amplitude dependence (through mu = EA / (2 T0)) separates them (so does the stiffening by
    the static sag under the disk weight). A weightless rotor oscillating by 0.4 mm is nearly
    linear: there the same fit cannot separate them, T0's standard error grows tenfold."""
    rec, truth = _free_decay(4e-3)
    fit = identify(
        "coupled", rec, FREE_DECAY, omega=0.0, init=dict(zeta_e=3e-3, T0=160.0), check_model=False
    )
    assert fit.converged and fit.iterations < 200
    _within(fit, truth, "zeta_e", rel=0.02)
    _within(fit, truth, "T0", rel=0.02)
    _within(fit, truth, "m", rel=0.02)
    assert fit.residual == pytest.approx(NOISE, rel=0.1)  # the fit leaves the noise
    assert all(d["adequate"] and 0.9 < d["ratio"] < 1.1 for d in fit.adequacy.values())
    assert all(abs(d["autocorrelation"]) < 0.1 for d in fit.adequacy.values())
    assert all(fit.identifiable.values()) and np.isfinite(fit.condition_number)
    small, _ = _free_decay(4e-4, v0=4e-4, g=1e-6)
    weak = identify(
        "coupled",
        small,
        FREE_DECAY,
        omega=0.0,
        fixed={"g": 1e-6},
        init=dict(zeta_e=3e-3, T0=160.0),
        check_model=False,
    )
    assert weak.converged
    assert weak.stderr["T0"] / weak.estimates["T0"] > 10 * fit.stderr["T0"] / 170.0
    # the ratio T0 / m (the linear frequency) stays well determined
    assert weak.estimates["T0"] / weak.estimates["m"] == pytest.approx(170 / 0.4, rel=0.01)


@pytest.mark.slow
def test_cli_identify_json(tmp_path, capsys, cli_main):
    main = cli_main

    rec, truth = _free_decay(4e-3, seed=5)
    path = tmp_path / "decay.csv"
    write_csv(path, rec)
    code = main(
        [
            "identify",
            str(path),
            "--free",
            ",".join(FREE_DECAY),
            "--omega",
            "0",
            "--init",
            "zeta_e=0.003,T0=160",
            "--json",
            "--no-check-model",
        ]
    )
    obj = json.loads(capsys.readouterr().out)
    assert code == 0 and obj["converged"] is True
    assert set(obj["estimates"]) == set(FREE_DECAY) == set(obj["stderr"])
    assert obj["estimates"]["T0"] == pytest.approx(170.0, rel=0.02)
    assert obj["residual"] == pytest.approx(NOISE, rel=0.1)
    assert obj["iterations"] > 0


@pytest.mark.slow
def test_multiple_shooting_converges_where_a_single_shot_does_not():
    """8 s (68 cycles) of free decay, the fit started at T0 = 230 N (35 % high: the model's
    phase drifts by several cycles over the record), both fits given the same budget of 40
    Levenberg-Marquardt iterations. 16 segments with continuity penalties converge to the
    truth at the noise level in about 16; one long shot is still far off (its residual about
    50 times the noise; left to run, it stops after about 175 in a local minimum at T0 = 84 N,
    its residual 30 times the noise)."""
    t = np.arange(0.0, 8.0, 1.0 / 250)
    truth = dict(zeta_e=2e-3, T0=170.0, m=0.4, u0=4e-3, v0=-1.5e-3)
    rec = synthesize("coupled", t, truth, omega=0.0, noise=NOISE, seed=1)
    init = dict(zeta_e=3e-3, T0=230.0)
    budget = FitSettings(max_iterations=40)
    multi = identify(
        "coupled", rec, FREE_DECAY, omega=0.0, init=init, segments=16, check_model=False,
        settings=budget,
    )  # fmt: skip
    assert multi.converged and multi.iterations < 30 and multi.segment_states.shape == (16, 4)
    assert multi.residual == pytest.approx(NOISE, rel=0.1)
    assert multi.max_defect < 0.01
    _within(multi, truth, "T0", rel=0.01)
    _within(multi, truth, "zeta_e", rel=0.02)
    single = identify(
        "coupled", rec, FREE_DECAY, omega=0.0, init=init, check_model=False, settings=budget
    )
    assert not single.converged
    assert single.residual > 10 * NOISE
    assert abs(single.estimates["T0"] - 170.0) > 10.0


def test_cli_identify_errors(tmp_path, capsys, cli_main):
    main = cli_main

    path = tmp_path / "r.csv"
    path.write_text("t,x\n0,1\n1,2\n2,3\n")
    assert main(["identify", str(path), "--free", "zeta_e", "--omega", "0"]) == 2
    assert "missing column(s) 'y'" in capsys.readouterr().err
    write_csv(path, Record(np.arange(10.0), np.sin(np.arange(10.0)), np.cos(np.arange(10.0))))
    assert main(["identify", str(path), "--free", "zeta_e"]) == 2
    assert "needs the spin speed omega" in capsys.readouterr().err
    assert main(["identify", str(path), "--free", "nope", "--omega", "0"]) == 2
    assert "unknown parameter 'nope'" in capsys.readouterr().err
    # a usage error: one line, exit status 2 (no SystemExit out of main)
    assert main(["identify", str(path), "--free", "zeta_e", "--fixed", "T0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--fixed: expected name=value pairs" in err and len(err.splitlines()) == 1
    # a starting value the fit cannot use, a parameter with none: the flag that gives one
    argv = ["identify", str(path), "--free", "zeta_e", "--omega", "0", "--init", "zeta_e=0"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "parameter 'zeta_e'" in err and "--init zeta_e=VALUE" in err and "init[" not in err
    scaled = tmp_path / "s.csv"
    write_csv(scaled, Record(np.arange(10.0), np.sin(np.arange(10.0)), np.cos(np.arange(10.0)),
                             units="scaled"))  # fmt: skip
    assert main(["identify", str(scaled), "--free", "he"]) == 2
    assert "give it as --fixed r=VALUE or --init r=VALUE" in capsys.readouterr().err


def test_bad_fit_inputs():
    t = np.linspace(0, 1, 50)
    rec = Record(t, np.sin(20 * t), np.cos(20 * t))
    scaled = Record(t, np.sin(20 * t), np.cos(20 * t), units="scaled")
    with pytest.raises(ValueError, match="unknown parameter 'he' in free for a physical"):
        identify("coupled", rec, ["he"], omega=0.0)
    with pytest.raises(ValueError, match="both free and fixed"):
        identify("coupled", rec, ["T0"], fixed={"T0": 100.0}, omega=0.0)
    with pytest.raises(ValueError, match="needs the spin speed omega"):
        identify("coupled", rec, ["T0"])
    with pytest.raises(
        ValueError, match=r"starting value > 0, got 0.0: give one as init\['zeta_e'\]"
    ):
        identify("coupled", rec, ["zeta_e"], omega=0.0, init={"zeta_e": 0.0})
    with pytest.raises(ValueError, match="outside its bounds"):
        identify("coupled", rec, ["T0"], bounds={"T0": (1.0, 2.0)}, omega=0.0)
    with pytest.raises(ValueError, match=r"parameter 'r' needs a value: give it as fixed\['r'\]"):
        identify("coupled", scaled, ["he"], init={"he": 0.1})
    with pytest.raises(ValueError, match="omit omega"):
        identify("coupled", scaled, ["he"], fixed={"r": 1.0}, init={"he": 0.1}, omega=1.0)
    with pytest.raises(ValueError, match="unknown model"):
        identify("nope", scaled, ["he"], fixed={"r": 1.0}, init={"he": 0.1})
    with pytest.raises(ValueError, match="too short"):
        identify("coupled", rec, ["T0"], omega=0.0, segments=40)
    with pytest.raises(ValueError, match="'T0' must be > 0"):
        identify("coupled", rec, ["zeta_e"], fixed={"T0": -1.0}, init={"zeta_e": 1e-3}, omega=0)


@pytest.mark.slow
def test_forced_run_separates_external_and_internal_damping_multistart():
    """A forced run of the rig at omega = 115.2 rad/s (eq. 31: r = 2.16, e = 0.5 mm) starting
    off its orbit: the internal damping's cross terms (hi v, -hi u of eq. 18) make zeta_e and
    zeta_i separately identifiable. Two starts in one vmapped batch, the best kept."""
    t = np.arange(0.0, 1.5, 1.0 / 1000)
    truth = dict(zeta_e=1.5e-3, zeta_i=2.5e-3, e=5e-4, u0=1e-3, v0=-2e-3)
    rec = synthesize("coupled", t, truth, omega=115.2, noise=NOISE, seed=3)
    fit = identify(
        "coupled",
        rec,
        ["zeta_e", "zeta_i", "e", "u0", "up0", "v0", "vp0"],
        omega=115.2,
        init=dict(zeta_e=2.5e-3, e=4e-4),
        starts={"zeta_i": [1.5e-3, 5e-3]},
    )
    assert fit.converged
    assert fit.start_costs.shape == (2,) and fit.cost == pytest.approx(fit.start_costs.min())
    _within(fit, truth, "zeta_e", rel=0.05)
    _within(fit, truth, "zeta_i", rel=0.05)
    _within(fit, truth, "e", rel=0.01)
    assert fit.residual == pytest.approx(NOISE, rel=0.1)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["harmonics", "section"])
def test_feature_fit_recovers_forcing_from_a_steady_record(kind):
    """A steady forced orbit (scaled units, r = 2.16) whose start is unknown: the weight B0 and
    the unbalance B1 from the steady features (harmonic amplitudes, or section statistics),
    independent of the phase the record starts at."""
    from rotorjax import Features, identify_features

    spc = 32
    tau = 2 * np.pi * np.arange(130 * spc) / spc
    truth = dict(r=2.16, he=0.05, hi=0.02, B0=0.029, B1=0.05)
    long = synthesize("coupled", tau, truth, units="scaled", noise=5e-4, seed=4)
    rec = long.slice(100 * spc + 7)  # steady, starting between two section points
    fixed = {k: truth[k] for k in ("r", "he", "hi")}
    fit = identify_features(
        "coupled",
        rec,
        ["B0", "B1"],
        features=Features(kind=kind, orders=(1, 2, 3)),
        fixed=fixed,
        init=dict(B0=0.02, B1=0.04),
        transient_cycles=60,
        record_cycles=30,
    )
    assert fit.converged
    # the section's 30 noisy points carry less information than the harmonic fit of all samples
    rel = 0.02 if kind == "harmonics" else 0.05
    for n in ("B0", "B1"):
        assert fit.estimates[n] == pytest.approx(truth[n], rel=rel), n


def test_gauss_newton_on_a_linear_problem_and_an_exact_degeneracy(rng):
    """Oracle: for a linear model y = A theta + noise the covariance is s^2 (A^T A)^-1, s^2 on
    200 - 3 degrees of freedom. With a column repeated (two parameters entering only as their
    sum) both get infinite errors, and their sum keeps the error of the single merged
    parameter: the data determine 2 directions, so s^2 has 200 - 2 degrees of freedom, as in
    the fit of the merged model."""
    from rotorjax._identify.fit import determined_combinations, gauss_newton

    A = rng.normal(size=(200, 3))
    theta = np.array([0.5, 2.0, -1.0])
    r = 0.01 * rng.normal(size=200)
    gn = gauss_newton(A, np.eye(3), theta, r, n_observations=200)
    s2 = r @ r / 197
    np.testing.assert_allclose(gn.covariance, s2 * np.linalg.inv(A.T @ A), rtol=1e-10)
    assert gn.identifiable.all() and np.isfinite(gn.condition_number)
    # theta_0 and theta_1 enter only as theta_0 + theta_1
    B = np.column_stack([A[:, 0], A[:, 0], A[:, 2]])
    gn = gauss_newton(B, np.eye(3), theta, r, n_observations=200)
    assert gn.identifiable.tolist() == [False, False, True]
    assert np.isinf(gn.stderr[:2]).all() and np.isfinite(gn.stderr[2])
    assert gn.condition_number == np.inf
    (combo,) = determined_combinations(gn, theta, ["a", "b", "c"])
    assert combo["expression"] == "a + b" and combo["value"] == pytest.approx(2.5)
    merged = np.column_stack([A[:, 0], A[:, 2]])
    ref = np.sqrt(np.diag(r @ r / 198 * np.linalg.inv(merged.T @ merged)))
    assert combo["stderr"] == pytest.approx(ref[0], rel=1e-8)
    assert gn.stderr[2] == pytest.approx(ref[1], rel=1e-8)


def test_nearly_collinear_parameters_are_flagged_with_the_combination_determined(rng):
    """Oracle: y = a x1 + b x2 + c x3 with x2 = x1 + 1e-3 noise: a and b are each known to
    about 1 (relative errors far above REL_STDERR_LIMIT, yet finite: no exact null
    direction), c to 1e-3. Both are flagged, each with the combination of least variance and
    unit weight on it, a + b (the Fisher row), whose error is the linear model's for the sum;
    c stays identifiable and carries no combination."""
    from rotorjax._identify.fit import gauss_newton, identifiability

    x1, x3 = rng.normal(size=(2, 400))
    x2 = x1 + 1e-3 * rng.normal(size=400)
    A = np.column_stack([x1, x2, x3])
    theta = np.array([0.5, 0.7, 2.0])
    r = 0.01 * rng.normal(size=400)
    gn = gauss_newton(A, np.eye(3), theta, r, n_observations=400)
    out = identifiability(gn, theta, ("a", "b", "c"))
    assert out["identifiable"] == {"a": False, "b": False, "c": True}
    assert np.isfinite(out["condition_number"]) and out["condition_number"] > 100
    combos = {c["parameter"]: c for c in out["combinations"]}
    assert set(combos) == {"a", "b"}
    assert combos["a"]["expression"] == combos["b"]["expression"] == "a + b"
    w = np.array([1.0, 1.0, 0.0])
    sum_err = np.sqrt(w @ gn.covariance @ w)
    for c in combos.values():
        assert c["kind"] == "practical" and c["value"] == pytest.approx(1.2, rel=0.01)
        assert c["stderr"] == pytest.approx(sum_err, rel=0.05)
        assert c["stderr"] < 0.01 * out["stderr"][c["parameter"]]


@pytest.mark.slow
def test_a_free_decay_cannot_separate_external_from_internal_damping(tmp_path, capsys, cli_main):
    """Issue 17: at omega = 0 only zeta_e + zeta_i enters the equations. Both free: neither
    gets a standard error (no zero, no negative variance), the sum does, and it is right."""
    rec, truth = _free_decay(4e-3, seed=3)
    free = ["zeta_e", "zeta_i", "u0", "up0", "v0", "vp0"]
    fit = identify(
        "coupled", rec, free, omega=0.0, init=dict(zeta_e=1e-3, zeta_i=4e-3), check_model=False
    )
    assert fit.identifiable == {n: n not in ("zeta_e", "zeta_i") for n in free}
    assert np.isinf(fit.stderr["zeta_e"]) and np.isinf(fit.stderr["zeta_i"])
    assert all(fit.stderr[n] > 0 for n in free)
    (combo,) = fit.combinations
    assert combo["expression"] == "zeta_e + zeta_i"
    assert abs(combo["value"] - truth["zeta_e"]) < 3.5 * combo["stderr"] < 1e-4
    assert any("zeta_e + zeta_i is determined" in w for w in fit.warnings)
    path = tmp_path / "decay.csv"
    write_csv(path, rec)
    argv = ["identify", str(path), "--free", ",".join(free), "--omega", "0",
            "--init", "zeta_e=0.001,zeta_i=0.004", "--no-check-model"]  # fmt: skip
    assert cli_main(argv + ["--json"]) in (0, 1)
    obj = json.loads(capsys.readouterr().out)
    assert obj["identifiable"]["zeta_e"] is False and obj["stderr"]["zeta_e"] is None  # inf
    assert obj["combinations"][0]["expression"] == "zeta_e + zeta_i"
    cli_main(argv)
    out = capsys.readouterr().out
    assert "(not identifiable)" in out and "warning: only zeta_e + zeta_i is determined" in out


def test_residual_diagnostics_tell_noise_from_structure(rng):
    from rotorjax._identify.diagnostics import noise_level, residual_diagnostics

    t = np.linspace(0, 30, 3000)
    clean = np.stack([np.cos(2 * t), 0.5 * np.sin(2 * t)], -1)  # 100 samples per period
    noise = 1e-3 * rng.normal(size=clean.shape)
    data = clean + noise
    assert noise_level(data[:, 0]) == pytest.approx(1e-3, rel=0.05)  # the signal drops out
    white = residual_diagnostics(noise, data)
    assert all(d["adequate"] for d in white.values())
    assert all(abs(d["ratio"] - 1) < 0.05 for d in white.values())
    # a model error of twice the noise, smooth: flagged, by both tests
    bad = noise + 2e-3 * np.stack([np.sin(4 * t), np.cos(6 * t)], -1)
    d = residual_diagnostics(bad, data)
    assert not any(v["adequate"] for v in d.values())
    assert all(v["ratio"] > 1.5 and v["autocorrelation"] > 0.5 for v in d.values())
    # a smooth error below the noise but correlated: caught by the autocorrelation
    weak = noise + 0.8e-3 * np.stack([np.sin(4 * t), np.cos(6 * t)], -1)
    d = residual_diagnostics(weak, data)
    assert not any(v["adequate"] for v in d.values())


@pytest.mark.slow
def test_a_model_error_the_parameters_absorb_is_flagged():
    """Issue 17: a free decay of the rig at 4 mm made with the exact model (eq. 11) and
    fitted with the coupled one (eq. 18): the residual is the noise (the parameters absorb
    the model error: T0 and m shift by several of their standard errors), so only fitting the
    exact model beside it can tell. The same record fitted with exact: not flagged, the
    estimates within 2 standard errors of the truth."""
    t = np.arange(0.0, 3.0, 1.0 / 500)
    truth = dict(zeta_e=2e-3, T0=170.0, m=0.4, u0=4e-3, v0=-1.5e-3)
    rec = synthesize("exact", t, truth, omega=0.0, noise=NOISE, seed=1)
    init = dict(zeta_e=3e-3, T0=160.0)
    coupled = identify("coupled", rec, FREE_DECAY, omega=0.0, init=init)
    assert all(d["adequate"] for d in coupled.adequacy.values())  # the residual cannot tell
    assert not coupled.adequate and coupled.model_check["max_shift"] > 3
    assert any(w.startswith("model error: the exact model") for w in coupled.warnings)
    exact = identify("exact", rec, FREE_DECAY, omega=0.0, init=init)
    assert exact.adequate and exact.model_check == {}
    for name in ("zeta_e", "T0", "m"):
        assert abs(exact.estimates[name] - truth[name]) < 2 * exact.stderr[name], name


@pytest.mark.slow
def test_stated_errors_are_calibrated_over_noise_draws():
    """Issue 17: 30 noise draws (fixed seeds) of one synthetic free decay: the scatter of each
    free parameter's estimates is 0.7-1.3x its mean stated standard error, and the mean
    estimate is within 3 standard errors of the mean of the truth.

    The fits start at the truth (5-6 Levenberg-Marquardt iterations instead of 21-41 from the
    usual start): an estimate is the minimum of the least squares, not a function of the
    start, which the first draw checks by fitting it from the usual start too (the same
    estimates to 1e-4 of their standard errors; measured: 4e-6); convergence from far is what
    the other free-decay tests check."""
    t = np.arange(0.0, 3.0, 1.0 / 500)
    truth = dict(zeta_e=2e-3, T0=170.0, m=0.4, u0=4e-3, v0=-1.5e-3, up0=0.0, vp0=0.0)
    clean = synthesize("coupled", t, truth, omega=0.0)
    draws = 30
    est = {n: [] for n in FREE_DECAY}
    err = {n: [] for n in FREE_DECAY}
    near = {n: truth[n] for n in ("zeta_e", "T0", "m")}
    for seed in range(draws):
        noise = NOISE * np.random.default_rng(1000 + seed).standard_normal((len(t), 2))
        rec = Record(t, clean.x + noise[:, 0], clean.y + noise[:, 1])
        fit = identify("coupled", rec, FREE_DECAY, omega=0.0, init=near, check_model=False)
        assert fit.converged
        if seed == 0:  # the same minimum from the usual start
            far = identify("coupled", rec, FREE_DECAY, omega=0.0,
                           init=dict(zeta_e=3e-3, T0=160.0), check_model=False)  # fmt: skip
            assert far.converged and far.iterations > fit.iterations
            for n in FREE_DECAY:
                assert abs(far.estimates[n] - fit.estimates[n]) < 1e-4 * fit.stderr[n], n
                assert far.stderr[n] == pytest.approx(fit.stderr[n], rel=1e-6), n
        for n in FREE_DECAY:
            est[n].append(fit.estimates[n])
            err[n].append(fit.stderr[n])
    for n in FREE_DECAY:
        scatter, stated = np.std(est[n], ddof=1), np.mean(err[n])
        assert 0.7 < scatter / stated < 1.3, (n, scatter, stated)
        assert abs(np.mean(est[n]) - truth[n]) < 3 * stated / np.sqrt(draws), n


@pytest.mark.slow
def test_bootstrap_intervals_cover_the_truth():
    rec, truth = _free_decay(4e-3, seed=2)
    fit = identify(
        "coupled", rec, FREE_DECAY, omega=0.0, init=dict(zeta_e=3e-3, T0=160.0),
        check_model=False, bootstrap=12, seed=7,
    )  # fmt: skip
    assert set(fit.intervals) == set(FREE_DECAY)
    for name in ("zeta_e", "T0", "m"):
        lo, hi = fit.intervals[name]
        assert lo < fit.estimates[name] < hi
        # 12 refits: the percentile width is a rough 2 x 1.96 sigma
        assert 0.4 < (hi - lo) / (2 * 1.96 * fit.stderr[name]) < 2.0, name
        assert lo - 2 * fit.stderr[name] < truth[name] < hi + 2 * fit.stderr[name]


def _result(**kw):
    """A :class:`FitResult` with the fields the warnings read (the rest neutral)."""
    from rotorjax import FitResult

    base = dict(
        names=("he", "hi"), estimates={"he": 0.05, "hi": 0.1}, stderr={"he": 1e-3, "hi": 2e-3},
        values={}, covariance=np.eye(2), residual=1e-3, cost=1.0, iterations=5, converged=True,
        start_costs=np.ones(1), segment_states=np.zeros((1, 4)), max_defect=0.0,
        identifiable={"he": True, "hi": True}, condition_number=10.0, model="coupled",
    )  # fmt: skip
    return FitResult(**{**base, **kw})


def test_warnings_suggest_what_would_help():
    """Issues 30 and 34: a structured residual suggests the exact model only where the fit
    does not already use it (or the exact model was not already fitted beside it); where it
    is, the coloured noise the errors allow for and a parameter held fixed; a practically
    unidentifiable parameter says what the record determines and what would separate it; an
    initial state held at the first samples says to fit it."""
    bad = {"u": dict(rms=3e-3, noise=1e-3, ratio=3.0, autocorrelation=0.8, adequate=False)}
    noise = {"u": dict(order=1, coefficients=[0.8], lag1=0.8, inflation=9.0)}
    coupled = _result(adequacy=bad, noise=noise)
    (w,) = coupled.warnings
    assert "fit the exact model (eq. 11)" in w and "AR(1) noise model" in w
    exact = _result(adequacy=bad, noise=noise, model="exact")
    (w,) = exact.warnings
    assert "exact model" not in w and "coloured" in w and "held fixed" in w
    checked = _result(adequacy=bad, model="coupled", model_check={
        "reference": "exact", "shifts": {"he": 0.3}, "max_shift": 0.3,
        "reference_estimates": {"he": 0.05}, "adequate": True})  # fmt: skip
    assert "fit the exact model" not in checked.warnings[0]
    combo = dict(kind="practical", parameter="hi", expression="hi + 0.31 he", value=0.12,
                 stderr=1e-3)  # fmt: skip
    sloppy = _result(stderr={"he": 1e-3, "hi": 0.15}, combinations=(combo,),
                     identifiable={"he": True, "hi": False})  # fmt: skip
    (w,) = sloppy.warnings
    assert w.startswith("hi is not determined by this record: 0.1 +- 0.15 (relative error 1.5")
    assert "only hi + 0.31 he is determined: 0.12 +- 0.001" in w and "another excitation" in w
    alone = _result(combinations=({**combo, "expression": "hi"},))
    assert "hardly depends on it; a longer record" in alone.warnings[0]
    held = _result(state_from_record=("up0", "vp0"))
    assert "fit it (initial_state='fit'" in held.warnings[0]
    (w, _) = _result(state_from_record=("up0",), adequacy=bad).warnings
    assert "fit the initial state" in w and "exact model" not in w
    assert _result().warnings == []


@pytest.mark.slow
def test_a_practically_unidentifiable_parameter_is_flagged_with_what_is_determined():
    """Issue 34: hi in a steady whirl (scaled, r = 1.5, the orbit nearly circular: B0 =
    0.001): the internal damping does almost no work on a synchronous whirl, so hi comes out
    with a relative error far above REL_STDERR_LIMIT (before: reported identifiable, no
    warning). It is flagged, with the combination the record does determine; he and B1 stay
    determined, within 3.5 of their errors of the truth."""
    from rotorjax._identify.fit import REL_STDERR_LIMIT

    spc = 16
    tau = 2 * np.pi * np.arange(60 * spc) / spc
    truth = dict(r=1.5, he=0.05, hi=0.015, B0=0.001, B1=0.05)
    steady = synthesize("coupled", tau, truth, units="scaled").slice(52 * spc)
    noise = 1e-3 * np.random.default_rng(0).standard_normal((len(steady), 2))
    rec = Record(steady.time, steady.x + noise[:, 0], steady.y + noise[:, 1], units="scaled")
    fit = identify(
        "coupled", rec, ["he", "hi", "B1"], fixed=dict(r=1.5, B0=0.001),
        init=dict(he=0.05, hi=0.05, B1=0.05),
    )  # fmt: skip
    print("steady whirl:", fit.estimates, fit.stderr, fit.condition_number, fit.combinations)
    assert fit.stderr["hi"] > REL_STDERR_LIMIT * abs(fit.estimates["hi"])
    assert fit.identifiable == {"he": True, "hi": False, "B1": True}
    (combo,) = [c for c in fit.combinations if c["kind"] == "practical"]
    assert combo["parameter"] == "hi" and combo["expression"].startswith("hi")
    assert np.isfinite(combo["stderr"]) and combo["stderr"] <= fit.stderr["hi"] * (1 + 1e-9)
    assert any(w.startswith("hi is not determined by this record") for w in fit.warnings)
    for n in ("he", "B1"):
        assert abs(fit.estimates[n] - truth[n]) < 3.5 * fit.stderr[n], n


def _documented(path, pattern):
    import re
    from pathlib import Path

    return re.findall(pattern, (Path(__file__).parents[2] / path).read_text())


@pytest.mark.slow
def test_the_documented_identification_examples_run_as_documented(
    tmp_path, monkeypatch, capsys, cli_main
):
    """Issue 30: every identification example of docs/guides/identification.md and every
    ``rotorjax identify`` command of the README runs as written, the records made by the
    guide's own synthesizer blocks. The guide's fit recovers T0 within 3 of its standard errors
    (before: 169.417 +- 0.028 for a truth of 170, 21 sigma, its initial state held at the
    noisy first samples, and a warning that proposed the exact model); the CLI fits exit 0,
    converged, their estimates within 3.5 standard errors of the truth."""
    import shlex

    monkeypatch.chdir(tmp_path)
    namespace = {}
    for block in _documented("docs/guides/identification.md", r"(?s)```python\n(.*?)```"):
        exec(block, namespace)  # noqa: S102 - the guide's own code
    fit, truth = namespace["fit"], namespace["truth"]
    capsys.readouterr()  # the guide's prints
    with capsys.disabled():
        print("guide fit:", fit.estimates, fit.stderr, fit.warnings)
    assert fit.converged
    for name in ("zeta_e", "T0"):
        assert abs(fit.estimates[name] - truth[name]) < 3 * fit.stderr[name], name
    assert not any("exact model" in w for w in fit.warnings) or not fit.model_check["adequate"]
    for n in ("u0", "v0"):  # the fitted initial state
        assert fit.values[n] == pytest.approx(truth[n], abs=5e-5), n
    commands = _documented("docs/guides/identification.md", r"rotorjax identify [^`\n]*")
    commands += _documented("README.md", r"rotorjax identify [^`\n]*")
    truths = {"decay.csv": truth, "record.csv": namespace["scaled"]}
    assert {shlex.split(c)[2] for c in commands} == set(truths)
    for command in dict.fromkeys(commands):  # each distinct command once
        argv = shlex.split(command)[1:]
        code = cli_main(argv)
        out = capsys.readouterr()
        assert code == 0, (command, out.err)
        obj = json.loads(out.out)
        with capsys.disabled():
            print(command, obj["estimates"], obj["stderr"], obj["warnings"])
        assert obj["converged"] is True
        for name, est in obj["estimates"].items():
            err = obj["stderr"][name]
            assert abs(est - truths[argv[1]].get(name, 0.0)) < 3.5 * err, (command, name)

"""Shooting and period confirmation (rotorjax._orbits.shooting), Floquet multipliers
(rotorjax._orbits.floquet), and the Newton solver they stand on (rotorjax._orbits.newton)."""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax._orbits.floquet import bifurcation_hint, floquet_multipliers, multiplier_kind
from rotorjax._orbits.newton import Evaluation, NewtonStatus, newton
from rotorjax._orbits.shooting import ShootStatus, confirm_periods, poincare_map, shoot

#: A hardening circular whirl (B0 = 0): u + iv = a exp(i(tau - phi)).
WHIRL = dict(r=1.2, he=0.1, hi=0.0, B0=0.0, B1=0.05)
#: The seed paper's eq. (27) path through case (26).
REF = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)


def backbone_residual(a, r, he, B1):
    """a^2 [(1/r^2 + a^2 - 1)^2 + he^2] - B1^2: zero on the circular whirl of eq. (18)."""
    return a**2 * ((1 / r**2 + a**2 - 1) ** 2 + he**2) - B1**2


def rotating_frame_multipliers(model, params, state):
    """exp(2 pi eig A), A the Jacobian of the (autonomous) rotating-frame field at the whirl.

    With u + iv = (xi + i eta) e^{i tau}, y = T(tau) x and x' = T^-1 (f(tau, T x) - T'(tau) x).
    Only kinematics are written here; the right-hand side is the model's.
    """

    def T(tau):
        c, s = jnp.cos(tau), jnp.sin(tau)
        # (u, u', v, v') from (xi, xi', eta, eta')
        return jnp.array(
            [
                [c, 0.0, -s, 0.0],
                [-s, c, -c, -s],
                [s, 0.0, c, 0.0],
                [c, s, -s, c],
            ]
        )

    dT = jax.jacfwd(T)(0.0)
    T0 = T(0.0)

    def g(x):
        return jnp.linalg.solve(T0, model(0.0, T0 @ x, params) - dT @ x)

    x = jnp.linalg.solve(T0, jnp.asarray(state))
    assert np.max(np.abs(np.asarray(g(x)))) < 1e-8  # an equilibrium of the rotating frame
    A = np.asarray(jax.jacfwd(g)(x))
    return floquet_multipliers(np.asarray(jax.scipy.linalg.expm(2 * np.pi * A)))


def test_whirl_is_shot_to_the_backbone_with_the_right_multipliers():
    p = rj.Params(**WHIRL)
    res = shoot("coupled", p, np.zeros(4), 1)
    assert int(res.status) == ShootStatus.converged and bool(res.converged)
    assert float(res.residual) <= 1e-10
    s = np.asarray(res.state)
    a = math.hypot(s[0], s[2])
    assert abs(backbone_residual(a, WHIRL["r"], WHIRL["he"], WHIRL["B1"])) < 1e-10
    # circular: (u', v') = (-v, u) on the whirl
    np.testing.assert_allclose([s[1], s[3]], [-s[2], s[0]], atol=1e-9)
    mult = np.asarray(res.multipliers)
    expected = rotating_frame_multipliers(rj.coupled, p, s)
    np.testing.assert_allclose(np.sort_complex(mult), np.sort_complex(expected), atol=1e-7)
    # Liouville: the product is the contraction over one cycle
    det = np.exp(-2 * (WHIRL["he"] + WHIRL["hi"]) * 2 * np.pi)
    assert abs(np.prod(mult) - det) < 1e-9
    assert bool(res.stable) and int(res.minimal_period) == 1


def test_batched_shooting_reports_failures_per_candidate():
    p = rj.Params(**WHIRL)
    guesses = np.array([[0.0, 0.0, 0.0, 0.0], [0.1, 0.0, -0.1, 0.0], [5e3, 0.0, 0.0, 0.0]])
    res = shoot("coupled", p, guesses, 1, max_iter=10)
    status = np.asarray(res.status)
    assert status.tolist()[:2] == [ShootStatus.converged, ShootStatus.converged]
    assert status[2] == ShootStatus.integration
    np.testing.assert_allclose(res.state[0], res.state[1], atol=1e-9)
    assert res.state.shape == (3, 4) and res.multipliers.shape == (3, 4)
    # a failed candidate is no orbit: no multipliers, no minimal period, not stable
    mult = np.asarray(res.multipliers)
    assert np.all(np.isfinite(mult[:2])) and np.all(np.isnan(mult[2]))
    assert np.asarray(res.minimal_period).tolist() == [1, 1, 0]
    assert np.asarray(res.stable).tolist() == [True, True, False]
    assert res.bifurcation_hint.tolist()[2] == "none"


def test_poincare_map_is_the_engine_section():
    p = rj.Params(**WHIRL)
    y0 = np.array([0.1, 0.0, -0.05, 0.02])
    cfg = rj.Integrator(rtol=1e-11, atol=1e-13)
    y1, status = poincare_map("coupled", p, y0, 1, integrator=cfg)
    traj = rj.simulate("coupled", p, y0, record_cycles=2, integrator=cfg)
    assert int(status) == rj.Status.ok
    np.testing.assert_allclose(y1, traj.section[1], atol=1e-12)


def test_multiplier_kinds_and_hints():
    assert multiplier_kind(1.0) == "fold"
    assert multiplier_kind(-1.0 + 0j) == "period_doubling"
    assert multiplier_kind(np.exp(0.3j)) == "neimark_sacker"
    assert bifurcation_hint([0.3, 0.2, 0.1, 0.1]) == "none"
    assert bifurcation_hint([-1.2, 0.5, 0.1, 0.1]) == "period_doubling"
    assert bifurcation_hint([0.99, 0.5, 0.1, 0.1]) == "fold"
    assert bifurcation_hint([1.01 * np.exp(1j), 1.01 * np.exp(-1j), 0.1, 0.1]) == "neimark_sacker"
    assert bifurcation_hint([np.nan, 0.1, 0.1, 0.1]) == "none"
    mu = floquet_multipliers(np.diag([0.5, -2.0, 0.1, 1.5]))
    np.testing.assert_allclose(mu, [-2.0, 1.5, 0.5, 0.1])


def test_bad_input_names_the_argument():
    p = rj.Params(**WHIRL)
    with pytest.raises(ValueError, match="period"):
        shoot("coupled", p, np.zeros(4), 0)
    with pytest.raises(ValueError, match="tol"):
        shoot("coupled", p, np.zeros(4), 1, tol=-1.0)
    with pytest.raises(ValueError, match="y0"):
        shoot("coupled", p, np.zeros(3), 1)
    with pytest.raises(ValueError, match="points"):
        confirm_periods("coupled", p, np.zeros(3), 1)


def test_period_two_orbit_of_the_paper_path():
    """Eq. (27) at r = 3: the motion from rest is a period-2 subharmonic (section 5)."""
    p = rj.fixed_rotor_path(3.0, REF)
    traj = rj.simulate("coupled", p, np.zeros(4), transient_cycles=600, record_cycles=2)
    res = shoot("coupled", p, np.asarray(traj.section[-1]), 2)
    assert bool(res.converged) and int(res.minimal_period) == 2
    mult = np.asarray(res.multipliers)
    det = np.exp(-2 * (float(p.he) + float(p.hi)) * 2 * np.pi * 2)
    assert abs(np.prod(mult) - det) < 1e-9
    assert bool(res.stable)
    # the orbit's two section points are swapped by P
    orbit = np.asarray(res.orbit)
    assert np.max(np.abs(orbit[1] - orbit[0])) > 0.1


def test_confirm_periods_groups_labels_and_checks_minimal_period():
    p = rj.Params(**WHIRL)
    s = np.asarray(shoot("coupled", p, np.zeros(4), 1).state)
    points = np.stack([s + 1e-3, s, s])
    out = confirm_periods("coupled", p, points, np.array([1, 0, 2]))
    assert np.asarray(out.attempted).tolist() == [True, False, True]
    assert np.asarray(out.converged).tolist() == [True, False, True]
    # a period-2 label on a synchronous orbit converges but is not confirmed
    assert np.asarray(out.confirmed).tolist() == [True, False, False]
    assert np.asarray(out.minimal_period).tolist() == [1, 0, 1]
    np.testing.assert_allclose(out.state[0], s, atol=1e-9)
    assert np.all(np.isnan(np.asarray(out.state[1])))
    assert bool(out.stable[0])


def _orbits_cli(argv):
    import argparse

    from rotorjax._cli import orbits

    parser = argparse.ArgumentParser(prog="rotorjax")
    sub = parser.add_subparsers(dest="command")
    orbits.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_find_json(capsys):
    import json

    argv = ["orbits", "find", "--r", "1.2", "--he", "0.1", "--hi", "0", "--B0", "0"]
    argv += ["--B1", "0.05", "--period", "1", "--guess", "0,0,0,0", "--json"]
    assert _orbits_cli(argv) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("state", "period", "multipliers", "stable", "converged", "bifurcation_hint"):
        assert key in out
    assert out["converged"] and out["stable"] and out["period"] == 1
    assert len(out["state"]) == 4 and len(out["multipliers"]) == 4
    a = math.hypot(out["state"][0], out["state"][2])
    assert abs(backbone_residual(a, 1.2, 0.1, 0.05)) < 1e-10
    prod = np.prod([complex(re, im) for re, im in out["multipliers"]])
    assert abs(prod - np.exp(-0.2 * 2 * np.pi)) < 1e-9


#: A guess from which 3 Newton iterations do not reach the whirl (r = 1.2, he = 0.1, B1 = 0.05).
BAD_GUESS = ["--period", "1", "--guess", "0.9,0,0,0.9", "--max-iter", "3"]


def test_shooting_that_did_not_converge_reports_no_orbit():
    """The last iterate of an unconverged solve has a Jacobian but is no orbit: its
    eigenvalues are not presented as Floquet multipliers."""
    res = shoot("coupled", rj.Params(**WHIRL), np.array([0.9, 0.0, 0.0, 0.9]), 1, max_iter=3)
    assert int(res.status) == ShootStatus.max_iterations and float(res.residual) > 1e-3
    assert np.all(np.isfinite(np.asarray(res.jacobian)))  # DP^n at the last iterate, kept
    assert np.all(np.isnan(np.asarray(res.multipliers)))
    assert not bool(res.stable) and int(res.minimal_period) == 0
    assert str(res.bifurcation_hint) == "none"


def test_cli_find_from_a_bad_guess_says_it_did_not_converge(capsys):
    """``orbits find`` prints that Newton did not converge, with its residual, and no
    multipliers or stability; exit status 1; with --json they are null."""
    argv = ["orbits", "find", "--r", "1.2", "--he", "0.1", "--hi", "0", "--B0", "0"]
    argv += ["--B1", "0.05", *BAD_GUESS]
    assert _orbits_cli(argv) == 1
    text = capsys.readouterr().out
    assert "did not converge (max_iterations) after 3 iterations, residual" in text
    assert "multipliers:" not in text and "stable:" not in text, text
    assert _orbits_cli([*argv, "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["converged"] is False and out["status"] == "max_iterations"
    assert out["residual"] > 1e-3 and out["iterations"] == 3 and len(out["state"]) == 4
    for key in ("multipliers", "stable", "bifurcation_hint", "minimal_period"):
        assert out[key] is None, key


def test_the_documented_orbits_find_commands_find_the_whirl(capsys):
    """Every ``rotorjax orbits find`` of the README and the orbits guide runs as written
    (shlex-split, without ``rotorjax``) and finds the stable whirl on the backbone."""
    import pathlib
    import re
    import shlex

    root = pathlib.Path(__file__).resolve().parents[2]
    commands = set()
    for page in ("README.md", "docs/guides/orbits.md"):
        commands |= set(re.findall(r"rotorjax (orbits find [^`\n#]*)", (root / page).read_text()))
    assert commands
    for command in sorted(commands):
        argv = shlex.split(command)
        assert _orbits_cli(argv if "--json" in argv else [*argv, "--json"]) == 0, command
        out = json.loads(capsys.readouterr().out)
        assert out["converged"] and out["stable"], command
        a = math.hypot(out["state"][0], out["state"][2])
        assert abs(backbone_residual(a, 1.2, 0.1, 0.05)) < 1e-10, command


def test_shooting_takes_a_user_model_of_another_state_size():
    """A forced damped linear oscillator x'' + c x' + k x = cos(tau), as a 2-state user
    model: one periodic orbit, multipliers exp(2 pi (-c/2 +- i sqrt(k - c^2/4)))."""
    c, k = 0.3, 2.0

    def osc(tau, y, p):
        return jnp.stack([y[1], jnp.cos(tau) - c * y[1] - k * y[0]])

    res = rj.shoot(osc, rj.Params(1.0), np.array([0.1, 0.0]), 1)
    assert bool(res.converged) and res.state.shape == (2,) and res.jacobian.shape == (2, 2)
    # the steady response: x = Re(exp(i tau) / (k - 1 + i c)) at tau = 0
    np.testing.assert_allclose(float(res.state[0]), (k - 1) / ((k - 1) ** 2 + c**2), atol=1e-9)
    w = np.sqrt(k - c**2 / 4)
    expected = np.exp(2 * np.pi * (-c / 2)) * np.exp(np.array([1j, -1j]) * 2 * np.pi * w)
    got = np.asarray(res.multipliers)
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expected), atol=1e-8)
    y1, status = rj.poincare_map(osc, rj.Params(1.0), res.state)
    np.testing.assert_allclose(np.asarray(y1), np.asarray(res.state), atol=1e-9)


# ---------------------------------------------------------------------------------------------
# The one Newton (rotorjax._orbits.newton).
# ---------------------------------------------------------------------------------------------


def _sqrt2(x):
    """F(x) = x^2 - 2 in each component, its Jacobian by jax.jacfwd."""
    F = lambda x: x**2 - 2.0
    return Evaluation(F(x), jax.jacfwd(F)(x), jnp.max(jnp.abs(F(x))), jnp.asarray(True))


def test_newton_converges_quadratically_and_reports_per_lane():
    starts = jnp.array([[1.0, 3.0], [-1.0, -0.5], [0.0, 1.0]])
    solve = jax.jit(jax.vmap(lambda x: newton(_sqrt2, x, tol=1e-14, max_iter=30)))
    res = solve(starts)
    status = np.asarray(res.status)
    # the third lane starts where the Jacobian is singular (x = 0)
    assert status.tolist() == [NewtonStatus.converged] * 2 + [NewtonStatus.singular]
    np.testing.assert_allclose(np.asarray(res.value)[0], [math.sqrt(2)] * 2, rtol=1e-15)
    np.testing.assert_allclose(np.asarray(res.value)[1], [-math.sqrt(2)] * 2, rtol=1e-15)
    assert np.all(np.asarray(res.residual)[:2] <= 1e-14)
    # the evaluation comes back at the returned iterate
    ev = np.asarray(res.evaluation.value)
    np.testing.assert_allclose(ev, np.asarray(res.value) ** 2 - 2, atol=1e-15)
    assert 3 <= int(res.iterations[0]) <= 7 and int(res.iterations[2]) == 1
    # the singular lane keeps its start and its evaluation there
    np.testing.assert_array_equal(np.asarray(res.value)[2], [0.0, 1.0])


def test_newton_damping_min_steps_budget_and_failure():
    x0 = jnp.array([5.0])
    plain = newton(_sqrt2, x0, tol=1e-12, max_iter=40)
    damped = newton(_sqrt2, x0, tol=1e-12, max_iter=40, max_step=0.5)
    assert int(plain.status) == int(damped.status) == NewtonStatus.converged
    assert int(damped.iterations) > int(plain.iterations)  # at most 0.5 a step from 5
    # a start at the root converges without a step, unless a step is required
    at_root = jnp.array([math.sqrt(2)])
    assert int(newton(_sqrt2, at_root, tol=1e-12, max_iter=5).iterations) == 0
    moved = newton(_sqrt2, at_root, tol=1e-12, max_iter=5, min_steps=1)
    assert int(moved.status) == NewtonStatus.converged and int(moved.iterations) == 1
    out = newton(_sqrt2, x0, tol=1e-12, max_iter=2)
    assert int(out.status) == NewtonStatus.max_iterations and int(out.iterations) == 2

    def fails(x):
        return _sqrt2(x)._replace(ok=jnp.asarray(False))

    bad = newton(fails, x0, tol=1e-12, max_iter=5)
    assert int(bad.status) == NewtonStatus.failed and int(bad.iterations) == 0


def test_shoot_status_is_the_newton_status():
    assert ShootStatus.converged == NewtonStatus.converged
    assert ShootStatus.max_iterations == NewtonStatus.max_iterations
    assert ShootStatus.integration == NewtonStatus.failed
    assert ShootStatus.singular == NewtonStatus.singular

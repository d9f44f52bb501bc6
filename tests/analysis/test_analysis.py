import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax._analysis.analyse import Analysis, analyse
from rotorjax._analysis.classify import ClassifierSettings, Motion

#: A start in the basin of the subharmonics on the paper's eq. (27) path (found by a search
#: over 48 random initial states, seed 1, 800 transient cycles): period 2 at r = 3 (the
#: paper's S1 result at r = 3) and period 3 at r = 5.5 (the paper: 5 <= r <= 5.5).
Y_SUB = np.array([-0.25, -0.37, 0.38, -0.64])
#: A long chaotic transient that settles to the synchronous orbit, near the chaotic region of
#: Fig. 4a (r = 3.5, he = 0.05, hi = 0): B0 = 0.06, B1 = 0.225 from rest (found on a 6 x 4
#: grid of B0 in [0.04, 0.065], B1 in [0.215, 0.23], 8 starts each; here every start settled
#: to period 1 after 47-464 cycles of chaos, finite-time exponents 0.03-0.09 over them).
TRANSIENT_CHAOS = dict(r=3.5, he=0.05, hi=0.0, B0=0.06, B1=0.225)
REF_27 = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)


def stack(*ps):
    return rj.Params(
        **{k: np.array([float(getattr(p, k)) for p in ps]) for k in ("r", "he", "hi", "B0", "B1")}
    )


@pytest.fixture(scope="module")
def mixed():
    """One short batch: period 2, period 3, chaotic transient, Fig. 4b synchronous."""
    p = stack(
        rj.fixed_rotor_path(3.0, REF_27),
        rj.fixed_rotor_path(5.5, REF_27),
        rj.Params(**TRANSIENT_CHAOS),
        rj.Params(3.5, 0.0, 0.05, 0.045, 0.179),
    )
    y0 = np.stack([Y_SUB, Y_SUB, np.zeros(4), np.zeros(4)])
    # 800 transient cycles: the chaotic transient of TRANSIENT_CHAOS ends between cycles 176
    # and 464 depending on rounding (integrator, its implementation), well inside that.
    return analyse("coupled", p, y0, transient_cycles=800, record_cycles=64)


def test_subharmonics_are_found(mixed):
    assert mixed.labels[:2].tolist() == ["period-2", "period-3"]
    np.testing.assert_array_equal(mixed.motion[:2], Motion.periodic)
    np.testing.assert_array_equal(mixed.period[:2], [2, 3])
    assert np.all(mixed.lyapunov[:2, 0] < -0.01)
    assert np.all(mixed.margin[:2] > 1)
    assert np.all(mixed.dimension[:2] < 0.1)


def test_long_chaotic_transient_then_synchronous(mixed):
    assert mixed.labels[2] == "synchronous-after-chaotic-transient"
    assert mixed.period[2] == 1 and mixed.lyapunov[2, 0] < 0
    assert mixed.lyapunov_transient_max[2] > ClassifierSettings().transient_chaos_threshold
    assert mixed.margin[2] > 0
    # the transient is long: after 50 cycles the motion has not settled yet
    early = analyse("coupled", rj.Params(**TRANSIENT_CHAOS), transient_cycles=50, record_cycles=64)
    assert early.period == 0
    assert early.labels not in ("synchronous", "synchronous-after-chaotic-transient")


def test_internal_damping_alone_is_synchronous(mixed):
    # Fig. 4b of the seed paper: he = 0, hi = 0.05 at case (26)'s other values
    assert mixed.labels[3] == "synchronous"
    assert mixed.lyapunov[3, 0] < -0.005
    assert mixed.margin[3] > 0
    assert mixed.spread[3] < 1e-6


def test_result_shapes(mixed):
    assert isinstance(mixed, Analysis)
    assert mixed.batch_shape == (4,)
    assert mixed.lyapunov.shape == (4, 1)
    assert mixed.section.shape == (4, 64, 4)
    assert mixed.final_state.shape == (4, 4)
    assert mixed.spectrum_peaks is None
    assert np.all(np.isnan(mixed.sum_residual))


@pytest.mark.slow
def test_case26_is_chaotic_and_obeys_the_sum_rule(case26):
    # 1000 recorded cycles: the dimension reads the last 400 section points, and along this
    # trajectory cycles 500-1000 read 1.30 (a thin stretch of the attractor), 1000-1500 2.38
    a = analyse("coupled", case26, transient_cycles=500, record_cycles=1000, lyapunov="spectrum")
    assert a.labels == "chaotic"
    assert a.lyapunov.shape == (4,)
    assert 0.02 < a.lyapunov[0] < 0.05  # the paper's Fig. 8: about +0.032
    assert abs(float(a.sum_residual)) < 1e-3
    np.testing.assert_allclose(jnp.sum(a.lyapunov), -0.1, atol=1e-3)
    assert a.period == 0 and a.margin > 1
    assert a.dimension > 1.5  # a fractal cloud, not a curve


@pytest.mark.slow
def test_case28_is_quasi_periodic(case28):
    a = analyse("coupled", case28, transient_cycles=500, record_cycles=500)
    assert a.labels == "quasi-periodic"
    assert abs(float(a.lyapunov[0])) < 1e-3
    assert a.period == 0 and a.margin > 0.5
    assert 0.8 < a.dimension < 1.3  # a closed invariant curve


def forced_oscillators(tau, y, p):
    """x'' + c x' + k x = cos(tau), twice: (c, k) = (0.3, 1) and (2.5, 1)."""
    return jnp.stack(
        [
            y[1],
            jnp.cos(tau) - 0.3 * y[1] - y[0],
            y[3],
            jnp.cos(tau) - 2.5 * y[3] - y[2],
        ]
    )


def test_linear_user_model_gives_its_analytic_exponents():
    a = analyse(
        forced_oscillators,
        rj.Params(1.0),
        jnp.ones(4),
        transient_cycles=50,
        record_cycles=500,
        lyapunov="spectrum",
    )
    # underdamped: -c/2 twice; overdamped: (-c +- sqrt(c^2 - 4k)) / 2 = -0.5, -2
    np.testing.assert_allclose(np.asarray(a.lyapunov), [-0.15, -0.15, -0.5, -2.0], atol=1e-3)
    assert abs(float(a.sum_residual)) < 1e-6
    assert a.labels == "synchronous" and a.margin > 0  # a forced linear system: period 1


def whirl_radius(r, he, B1):
    """The synchronous circular whirl: a^2 [(1/r^2 + a^2 - 1)^2 + he^2] = B1^2."""
    k = 1 / r**2 - 1
    roots = np.roots([1, 2 * k, k**2 + he**2, -(B1**2)])
    return np.sqrt(np.max(roots[abs(roots.imag) < 1e-12].real))


def test_no_exponents_spectrum_peaks_and_failed_lanes():
    # a heavily damped circular whirl (no weight): u = a cos(tau - phi), v = a sin(tau - phi)
    p = rj.Params(0.8, 0.5, 0.0, 0.0, 0.1)
    y0 = np.array([[0.0, 0.0, 0.0, 0.0], [2e3, 0.0, 0.0, 0.0]])  # lane 1 starts beyond bound
    a = analyse(
        "coupled",
        p,
        y0,
        transient_cycles=40,
        record_cycles=50,
        lyapunov="none",
        spectrum=True,
        samples_per_cycle=16,
        section_points_kept=16,
    )
    assert a.lyapunov.shape == (2, 0)
    assert np.all(np.isnan(a.lyapunov_transient_max))
    assert a.labels.tolist() == ["synchronous", "unbounded"]
    assert a.section.shape == (2, 16, 4)
    assert a.spectrum_peaks.shape == (2, 10, 3)
    peaks = np.asarray(a.spectrum_peaks)
    rms = whirl_radius(0.8, 0.5, 0.1) / np.sqrt(2)
    for axis, row in ((0, peaks[0, 0]), (1, peaks[0, 5])):  # the strongest line of u, of v
        np.testing.assert_allclose(row[:2], [1.0, axis])
        np.testing.assert_allclose(row[2], rms, rtol=1e-6)
    assert np.all(np.isnan(peaks[1]))
    assert np.all(np.isnan(a.section[1])) and np.isnan(a.margin[1])
    np.testing.assert_array_equal(a.status, [rj.Status.ok, rj.Status.unbounded])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(lyapunov="all"), "lyapunov"),
        (dict(section_points_kept=0), "section_points_kept"),
        (dict(max_period=0), "max_period"),
        (dict(spectrum=True, samples_per_cycle=1), "samples_per_cycle"),
        (dict(spectrum="yes"), "spectrum"),
        (dict(settings=dict(chaos_threshold=0.1)), "settings"),
        (dict(transient_cycles=-1), "transient_cycles"),
    ],
)
def test_bad_arguments(kwargs, match, case26):
    with pytest.raises(ValueError, match=match):
        analyse("coupled", case26, **kwargs)


def test_shooting_confirms_periodic_labels_with_multipliers():
    """Fig. 4b point (he = 0, hi = 0.05): synchronous, confirmed by shooting; the chaotic
    case (26) is not attempted. The multipliers' product is the contraction over a cycle."""
    p = rj.Params(3.5, np.array([0.0, 0.05]), np.array([0.05, 0.0]), 0.045, 0.179)
    a = analyse("coupled", p, transient_cycles=300, record_cycles=64, shoot=True)
    assert list(a.labels) == ["synchronous", "chaotic"]
    assert bool(a.period_confirmed[0]) and not bool(a.period_confirmed[1])
    m = np.asarray(a.multipliers)
    assert np.all(np.abs(m[0]) < 1) and np.all(np.isnan(m[1]))
    np.testing.assert_allclose(np.prod(m[0]).real, np.exp(-2 * 0.05 * 2 * np.pi), rtol=1e-6)


# The slowly converging stable period-3 orbit of issue 13: multipliers of modulus 0.99636 and
# 0.75647 (pairs), lambda1 = -1.9e-4, inside the quasi-periodic band; after 2000 + 2000
# cycles the section is still 1e-3 of its scale away from recurring.
SLOW_PERIOD_3 = dict(r=3.5, he=0.005, hi=0.01, B0=0.02, B1=0.1)


@pytest.fixture(scope="module")
def slow_period_3():
    return analyse("coupled", rj.Params(**SLOW_PERIOD_3), shoot=True)


def test_a_slowly_converging_orbit_is_not_quasi_periodic(slow_period_3):
    a = analyse("coupled", rj.Params(**SLOW_PERIOD_3))
    assert str(a.labels) == "unsettled" and float(a.margin) > 0 and bool(a.consistent)
    # the settling rate of the section is the leading exponent of the orbit it approaches
    np.testing.assert_allclose(float(a.settling_rate), np.log(0.99636) / (6 * np.pi), rtol=0.1)
    assert any("still converging" in r for r in a.reasons())


def test_shooting_settles_an_unsettled_orbit(slow_period_3):
    a = slow_period_3
    assert str(a.labels) == "period-3" and int(a.period) == 3
    assert int(a.flags) == rj.Flag.shooting and bool(a.period_confirmed)
    # the multipliers of the period-3 orbit itself (not of a multiple of it)
    mods = np.sort(np.abs(np.asarray(a.multipliers)))[::-1]
    np.testing.assert_allclose(mods, [0.99636, 0.99636, 0.75647, 0.75647], atol=2e-5)
    np.testing.assert_allclose(float(a.margin), 1 - 0.99636, atol=2e-5)


# A point of the chaotic set with a small exponent (issue 34: r = 3.5, he = 0.05, hi = 0,
# B0 = 0.08, B1 = 0.14; lambda1 = +0.0031 +- 0.0001 over 40,000 cycles, the 2000-cycle
# estimates 0.0024-0.0036): the state after 42,000 cycles from rest, so that a short
# transient aligns the tangent vector and the record starts on the set.
SMALL_CHAOS = dict(r=3.5, he=0.05, hi=0.0, B0=0.08, B1=0.14)
Y_SMALL_CHAOS = np.array([-0.43911575222858895, 0.04610775683290308, -0.13986273956981707,
                          -0.2603132810950737])  # fmt: skip


def test_a_small_but_significant_exponent_is_chaos():
    a = analyse(
        "coupled", rj.Params(**SMALL_CHAOS), Y_SMALL_CHAOS, transient_cycles=50,
        record_cycles=2000,
    )  # fmt: skip
    lam, se = float(a.lyapunov[0]), float(a.lyapunov_stderr[0])
    s = ClassifierSettings()
    # below the old fixed threshold (0.005), above the floor and significantly positive
    assert s.chaos_threshold < lam < 0.005 and lam > s.significance * se > 0
    assert str(a.labels) == "chaotic" and bool(a.consistent)
    np.testing.assert_allclose(float(a.margin), lam / max(s.chaos_threshold, 3 * se) - 1)


# A slowly converging stable period-2 orbit (issue 34: he = hi = 0.005, B0 = B1 = 0.04,
# r = 3.5, rtol 1e-10; multipliers of P^2 0.695 +- 0.698i: modulus 0.985, an eighth of a
# turn). Its section after 1650 cycles from rest (one tangent vector; how far the approach
# has come by then depends on the steps taken): the deviation turns once in 16 cycles, so
# the section recurs after 16 cycles to 3.6e-6 (within period_rtol) and after 2 only to
# 3e-4 (shrinking): the recurrence test alone reads period 16.
SLOW_PERIOD_2 = dict(r=3.5, he=0.005, hi=0.005, B0=0.04, B1=0.04)
Y_SLOW_PERIOD_2 = np.array([0.24074507710137366, 0.14017653480442746, -0.38179347578310574,
                            0.08951313661924046])  # fmt: skip


@pytest.mark.parametrize("shoot", [False, True])
def test_a_period_that_shooting_contradicts_is_not_reported(shoot):
    kw = dict(transient_cycles=0, record_cycles=64, max_period=16, shoot=shoot,
              integrator=rj.Integrator(rtol=1e-10))  # fmt: skip
    p = rj.Params(**SLOW_PERIOD_2)
    a = analyse("coupled", p, Y_SLOW_PERIOD_2, **kw)
    if not shoot:  # the section still converges onto period 2: not settled, not period 16
        assert str(a.labels) == "unsettled" and bool(a.consistent)
        return
    assert str(a.labels) == "period-2" and int(a.period) == 2 and bool(a.period_confirmed)
    np.testing.assert_allclose(np.abs(np.asarray(a.multipliers))[:2], 0.985, atol=2e-3)
    # without the divisor test (a settling threshold no rate passes) the recurrence reads
    # period 16; shooting finds the stable period-2 orbit and the label follows it
    s = ClassifierSettings(settling_threshold=1.0)
    b = analyse("coupled", p, Y_SLOW_PERIOD_2, settings=s, **kw)
    assert str(b.labels) == "period-2" and bool(b.period_confirmed) and bool(b.consistent)
    assert int(b.flags) & rj.Flag.shooting
    np.testing.assert_allclose(np.asarray(b.multipliers), np.asarray(a.multipliers), atol=1e-8)


def test_a_loose_tolerance_is_resolved_and_said():
    """Case (26) with internal damping only is synchronous; at rtol = 1e-5 its section recurs
    to 1.5e-4 of its scale only, so the period test must run at the integration's
    resolution, and say so."""
    p = rj.Params(3.5, 0.0, 0.05, 0.045, 0.179)
    loose = rj.Integrator(rtol=1e-5)
    a = analyse("coupled", p, transient_cycles=500, record_cycles=500, integrator=loose)
    assert str(a.labels) == "synchronous" and float(a.margin) > 0
    assert int(a.flags) == rj.Flag.resolution and bool(a.consistent)
    assert float(a.period_tolerance) > 1e-4
    assert any("resolution" in r for r in a.reasons())
    tight = analyse("coupled", p, transient_cycles=500, record_cycles=500)
    assert str(tight.labels) == "synchronous" and int(tight.flags) == 0
    assert float(tight.period_tolerance) == rj.ClassifierSettings().period_rtol


def test_a_very_loose_integration_fails_the_sum_rule():
    p = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    a = analyse(
        "coupled", p, transient_cycles=50, record_cycles=100, lyapunov="spectrum",
        integrator=rj.Integrator(rtol=1e-2, atol=1e-4),
    )  # fmt: skip
    assert abs(float(a.sum_residual)) > rj.ClassifierSettings().sum_rule_tol
    assert int(a.flags) & rj.Flag.sum_rule and not bool(a.consistent)


@pytest.mark.parametrize("model", ["high_speed", "uncoupled"])
def test_split_models_at_the_papers_chaotic_values_are_chaotic(model):
    """Eq. (22) at (23) (and eqs. (19)-(20) at case (26)): the v equation is chaotic. Both
    exponent modes see it, largest first, whatever block it sits in."""
    B1 = 0.16 if model == "high_speed" else 0.179
    p = rj.Params(3.5, 0.05, 0.0, 0.045, B1)
    kw = dict(transient_cycles=500, record_cycles=800)
    spec = analyse(model, p, lyapunov="spectrum", **kw)
    one = analyse(model, p, lyapunov="largest", **kw)
    lam = np.asarray(spec.lyapunov)
    assert lam[0] > 0.03 and np.all(np.diff(lam) <= 0)
    for a in (spec, one):
        assert str(a.labels) == "chaotic" and bool(a.consistent)
    np.testing.assert_allclose(float(one.lyapunov[0]), lam[0], atol=1e-2)


def test_results_come_back_without_compiling_a_program():
    """A second batch of another size in the same bucket (so the engine's programs are
    reused) compiles nothing: the inputs are broadcast and flattened with NumPy and the
    host results handed back with ``device_put``; eager JAX ops (``jnp.asarray`` of NumPy,
    ``jnp.broadcast_to``) compiled a program for every new shape and dtype."""
    import rotorjax as rj
    from rotorjax._io import Profile

    cfg = rj.Integrator(chunk_size=16)
    # no tolerance check: its reruns compile the tighter tolerance's programs the first time
    # a batch's evidence needs them (which lanes do depends on the data, not the shapes)
    kw = dict(
        transient_cycles=2, record_cycles=12, integrator=cfg, lyapunov="largest",
        tolerance_check=None,
    )  # fmt: skip

    def batch(n):
        return rj.Params(3.5, 0.05, 0.0, np.linspace(0.02, 0.08, n), 0.1)

    rj.analyse("coupled", batch(10), **kw)  # compiles what a 16-lane chunk needs
    rj.simulate("coupled", batch(10), record_cycles=3, integrator=cfg)
    with Profile() as prof:  # 12 and 13 lanes: the same bucket of 16
        again = rj.analyse("coupled", batch(12), **kw)
        traj = rj.simulate("coupled", batch(13), record_cycles=3, integrator=cfg)
    assert again.motion.shape == (12,) and traj.section.shape == (13, 3, 4)
    assert prof.summary()["programs"] == 0

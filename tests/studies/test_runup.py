import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

import rotorjax as rj
from rotorjax._studies.runup import SpeedProfile, run_up, wire_stiffness

RIG = dict(L=0.3, d=1.2e-3, m=0.4, E=206e9, T0=170.0, e=0.2e-3, zeta_e=0.01, zeta_i=0.005)
TIGHT = rj.Integrator(rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("force,model", [("cubic", "coupled"), ("exact", "exact")])
def test_constant_speed_is_the_dimensionless_model(force, model):
    """At a constant speed eq. (9) is eq. (11) (exact wire) or eq. (18) (cubic wire) in
    other units: the run-up must reproduce simulate() through PhysicalRotor.scales."""
    rotor = rj.PhysicalRotor(**RIG)
    w = 2.0 * float(rotor.omega0)
    periods = 10
    ru = run_up(
        rotor,
        SpeedProfile.ramp(w, w, periods * 2 * np.pi / float(rotor.omega0)),
        force=force,
        samples_per_period=8,
        integrator=TIGHT,
    )
    assert int(ru.status) == 0
    traj = rj.simulate(
        model,
        rotor.params(w),
        np.zeros(4),
        record_cycles=2 * periods,
        samples_per_cycle=4,
        integrator=TIGHT,
    )  # r = 2: two forcing cycles per natural period, 4 samples each = 8 per period
    ref = rotor.scales(w).to_physical(np.asarray(traj.samples).reshape(-1, 4))
    np.testing.assert_allclose(np.asarray(ru.state), ref, atol=1e-9 * np.max(np.abs(ref)))
    np.testing.assert_allclose(ru.omega, w)


def test_angular_acceleration_term_against_the_mass_centre_form():
    """Written for the mass centre (x + e cos theta, y + e sin theta), Newton's law has no
    omegadot term at all; integrated with scipy it must agree with the disk-centre form of
    eq. (9) whose unbalance force carries e (omega^2 cos + omegadot sin)."""
    rotor = rj.PhysicalRotor(**RIG)
    w0 = float(rotor.omega0)
    T = 12 * 2 * np.pi / w0
    prof = SpeedProfile.ramp(0.5 * w0, 2.5 * w0, T)  # a fast ramp: omegadot matters
    ru = run_up(rotor, prof, force="exact", samples_per_period=4, integrator=TIGHT)
    L, e, ze, zi, mu = rotor.L, rotor.e, rotor.zeta_e, rotor.zeta_i, float(rotor.mu)
    g = rotor.g

    alpha = 2.0 * w0 / T  # the ramp's constant acceleration

    def rhs(t, z):
        omega, theta = 0.5 * w0 + alpha * t, 0.5 * w0 * t + 0.5 * alpha * t * t
        xg, xgd, yg, ygd = z
        x, y = xg - e * np.cos(theta), yg - e * np.sin(theta)
        xd, yd = xgd + e * omega * np.sin(theta), ygd - e * omega * np.cos(theta)
        k = w0**2 * float(wire_stiffness((x * x + y * y) / L**2, mu, "exact"))
        c = 2 * (ze + zi) * w0
        xdd = -c * xd - 2 * zi * w0 * omega * y - k * x
        ydd = -c * yd + 2 * zi * w0 * omega * x - k * y - g
        return [xgd, xdd, ygd, ydd]

    t = np.asarray(ru.t)
    z0 = [e, 0.0, 0.0, e * 0.5 * w0]  # disk centre at rest: x = 0, xdot = 0
    sol = solve_ivp(rhs, (0, t[-1]), z0, t_eval=t, method="DOP853", rtol=1e-11, atol=1e-14)
    om, th = 0.5 * w0 + alpha * t, 0.5 * w0 * t + 0.5 * alpha * t * t
    np.testing.assert_allclose(ru.omega, om, rtol=1e-12)
    x = sol.y[0] - e * np.cos(th)
    y = sol.y[2] - e * np.sin(th)
    xd = sol.y[1] + e * om * np.sin(th)
    s = np.asarray(ru.state)
    scale = np.max(np.abs(s[:, 0]))
    np.testing.assert_allclose(s[:, 0], x, atol=1e-6 * scale)
    np.testing.assert_allclose(s[:, 2], y, atol=1e-6 * scale)
    np.testing.assert_allclose(s[:, 1], xd, atol=1e-6 * np.max(np.abs(xd)))


def test_speed_profile_phase_is_the_integral_of_speed():
    prof = SpeedProfile(times=np.array([0.0, 1.0, 3.0]), speeds=np.array([10.0, 30.0, 5.0]))
    for t in (0.3, 1.0, 2.2, 3.0, 4.5):
        omega, omega_dot, theta = (float(q) for q in prof.evaluate(t))
        speed = lambda s: float(np.interp(s, [0, 1, 3, 1e9], [10, 30, 5, 5]))  # noqa: E731
        expected = quad(speed, 0, t, points=[1.0, 3.0], epsabs=1e-13, epsrel=1e-13)[0]
        assert theta == pytest.approx(expected, rel=1e-11)
        assert omega == pytest.approx(np.interp(t, [0, 1, 3], [10, 30, 5]))
        assert omega_dot == pytest.approx(20.0 if t < 1 else (-12.5 if t < 3 else 0.0))
    back = SpeedProfile.ramp(10.0, 20.0, 2.0, back=True)
    np.testing.assert_allclose(back.speeds, [10.0, 20.0, 10.0])
    np.testing.assert_allclose(back.duration, 4.0)


def test_runup_validation():
    with pytest.raises(ValueError, match="increasing"):
        SpeedProfile(times=np.array([0.0, 0.0]), speeds=np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="start at 0"):
        SpeedProfile(times=np.array([1.0, 2.0]), speeds=np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="force"):
        wire_stiffness(0.1, 10.0, "quartic")
    with pytest.raises(ValueError, match="force"):
        run_up(rj.PhysicalRotor(**RIG), SpeedProfile.ramp(1.0, 2.0, 1.0), force="linear")


def test_static_sag_balances_the_weight():
    """The disk at rest under its weight: the wire's restoring force k(rho^2) rho equals
    gamma = g / (L omega0^2), for both wire forces; integrated at zero speed it stays put."""
    rig = rj.PhysicalRotor(**RIG)
    L, w0 = RIG["L"], float(rig.omega0)
    gamma = float(rig.g) / (L * w0**2)
    for force in ("exact", "cubic"):
        y0 = rj.static_sag(rig, force)
        assert y0.shape == (4,) and y0[0] == y0[1] == y0[3] == 0.0 and y0[2] < 0
        rho = -y0[2] / L
        assert abs(float(wire_stiffness(rho**2, float(rig.mu), force)) * rho - gamma) < 1e-15
    run = run_up(rig, SpeedProfile.ramp(0.0, 0.0, 0.2), rj.static_sag(rig), integrator=TIGHT)
    # it stays put to the integration's error (TIGHT: 2.4e-11 in a velocity, of a sag 3e-3)
    np.testing.assert_allclose(np.asarray(run.state)[-1], rj.static_sag(rig), atol=1e-10)
    batch = rj.static_sag(rj.PhysicalRotor(**{**RIG, "T0": np.array([150.0, 170.0])}))
    assert batch.shape == (2, 4) and batch[0, 2] < batch[1, 2]  # a slacker wire sags more
    with pytest.raises(ValueError, match="mu"):
        rj.static_sag(rj.PhysicalRotor(**{**RIG, "E": 1e3}))


def test_a_slow_run_up_passes_through_the_resonance():
    """The guide's run-up (docs/guides/sweeps.md), shorter: from the static sag through the
    critical speed at 2 rad/s^2, the whirl radius has an interior maximum near the natural
    frequencies of the wire about its sag (x: omega0 sqrt(k), y: omega0 sqrt(k + 2 rho^2 k')),
    a little above them (the ramp delays the peak), well above both ends; the plot's legend
    lists the run-up alone (no coast-down line to name)."""
    rig = rj.PhysicalRotor(**{**RIG, "e": 0.1e-3, "zeta_i": 0.0})
    y0 = rj.static_sag(rig)
    run = run_up(rig, SpeedProfile.ramp(48.0, 72.0, 12.0), y0)
    assert int(run.status) == rj.Status.ok
    omega, amp, _ = run.envelope(16)  # one natural period per window
    rho2, mu, w0 = (y0[2] / RIG["L"]) ** 2, float(rig.mu), float(rig.omega0)
    k = float(wire_stiffness(rho2, mu))
    dk = (float(wire_stiffness(rho2 * (1 + 1e-6), mu)) - k) / (rho2 * 1e-6)
    w_x, w_y = w0 * np.sqrt(k), w0 * np.sqrt(k + 2 * rho2 * dk)
    i = int(np.argmax(amp))
    assert 0.1 * len(amp) < i < 0.9 * len(amp), (i, len(amp))
    assert w_x < omega[i] < 1.1 * w_y, (omega[i], w_x, w_y)
    assert amp[i] > 1.5 * max(amp[0], amp[-1]), (amp[i], amp[0], amp[-1])
    fig = rj.plot_runup(run)
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["run-up"]


def test_runup_legend_names_only_the_drawn_directions():
    """A run-up then coast-down names both; a coast-down alone names only itself."""
    rig = rj.PhysicalRotor(**RIG)
    both = run_up(rig, SpeedProfile.ramp(40.0, 45.0, 0.3, back=True))
    down = run_up(rig, SpeedProfile(times=np.array([0.0, 0.6]), speeds=np.array([45.0, 40.0])))
    for run, names in ((both, ["run-up", "coast-down"]), (down, ["coast-down"])):
        fig = rj.plot_runup(run, window=4)
        assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == names

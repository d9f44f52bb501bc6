import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rotorjax as rj

CASES = [
    ("coupled", rj.Params(3.5, 0.05, 0.0, 0.045, 0.179), [0.1, 0.0, -0.2, 0.1]),
    ("exact", rj.Params(2.16, 0.0015, 0.002, 0.029, 0.02, mu=685.24), [0.05, 0.0, 0.0, 0.02]),
    ("exact", rj.Params(1.5, 0.02, 0.01, 0.03, 0.2, mu=20.0), [0.3, 0.0, 0.1, 0.0]),
    ("uncoupled", rj.Params(3.0, 0.03, 0.02, 0.04, 0.15), [0.0, 0.1, 0.0, 0.0]),
    ("high_speed", rj.Params(3.0, 0.05, 0.0, 0.045, 0.16), [0.0, 0.0, 0.0, 0.0]),
]


def _scipy(model, params, y0, cycles):
    f = rj.get_model(model)
    sol = solve_ivp(
        lambda t, y: np.asarray(f(t, jnp.asarray(y), params)),
        (0.0, 2 * np.pi * cycles),
        np.asarray(y0, float),
        method="DOP853",
        rtol=1e-11,
        atol=1e-13,
        t_eval=2 * np.pi * np.arange(cycles + 1),
    )
    return sol.y.T


@pytest.mark.parametrize("model,params,y0", CASES)
@pytest.mark.parametrize("backend", ["fused", "diffeqsolve"])
def test_against_scipy_dop853(model, params, y0, backend):
    cycles = 4
    ref = _scipy(model, params, y0, cycles)
    traj = rj.simulate(
        model,
        params,
        jnp.asarray(y0),
        record_cycles=cycles,
        integrator=rj.Integrator(rtol=1e-10, atol=1e-12, backend=backend),
    )
    assert int(traj.status) == rj.Status.ok
    got = np.concatenate([np.asarray(traj.section), np.asarray(traj.final_state)[None]])
    np.testing.assert_allclose(got, ref, atol=1e-7, rtol=0)


@pytest.mark.parametrize("solver", ["tsit5", "dopri5", "dopri8"])
def test_solvers_agree(solver, case26):
    ref = _scipy("coupled", case26, [0, 0, 0, 0], 3)
    traj = rj.simulate(
        "coupled",
        case26,
        record_cycles=3,
        integrator=rj.Integrator(solver=solver, rtol=1e-10, atol=1e-12),
    )
    np.testing.assert_allclose(np.asarray(traj.final_state), ref[-1], atol=1e-7)


def test_paper_equations_by_hand():
    """Evaluate eq. (18) at one point by hand."""
    p = rj.Params(2.0, 0.1, 0.05, 0.03, 0.2)
    u, up, v, vp, tau = 0.3, -0.1, 0.2, 0.05, 0.7
    f = np.asarray(rj.coupled(tau, jnp.array([u, up, v, vp]), p))
    h = 0.15
    upp = 0.2 * np.cos(tau) - h * up - 0.05 * v - u**3 - (0.25 + v**2) * u
    vpp = 0.2 * np.sin(tau) - 0.03 - h * vp + 0.05 * u - v**3 - (0.25 + u**2) * v
    np.testing.assert_allclose(f, [up, upp, vp, vpp], rtol=1e-14)
    # eqs. (19)-(22) drop the coupling; (21)-(22) also the linear term
    fu = np.asarray(rj.uncoupled(tau, jnp.array([u, up, v, vp]), p))
    np.testing.assert_allclose(fu[1], 0.2 * np.cos(tau) - h * up - u / 4 - u**3, rtol=1e-14)
    fh = np.asarray(rj.high_speed(tau, jnp.array([u, up, v, vp]), p))
    np.testing.assert_allclose(fh[3], 0.2 * np.sin(tau) - 0.03 - h * vp - v**3, rtol=1e-14)


def test_exact_against_eq11_in_physical_variables():
    """The scaled exact model is eq. (11) after u_bar = r u / sqrt(mu)."""
    p = rj.Params(2.0, 0.1, 0.05, 0.03, 0.2, mu=50.0)
    y = np.array([0.3, -0.1, 0.2, 0.05])
    tau = 1.1
    s = p.r / np.sqrt(p.mu)
    ub, vb, ubp, vbp = s * y[0], s * y[2], s * y[1], s * y[3]
    ea_t0 = 2 * p.mu
    zsum_r = p.he + p.hi  # 2 (zeta_e + zeta_i) / r
    k = ((1 - ea_t0) / np.sqrt(1 + ub**2 + vb**2) + ea_t0) / p.r**2
    e_L = p.B1 / np.sqrt(p.mu) * p.r
    g_w2L = p.B0 / np.sqrt(p.mu) * p.r
    ubpp = e_L * np.cos(tau) - zsum_r * ubp - p.hi * vb - k * ub
    vbpp = e_L * np.sin(tau) - g_w2L - zsum_r * vbp + p.hi * ub - k * vb
    f = np.asarray(rj.exact(tau, jnp.asarray(y), p))
    np.testing.assert_allclose(f[[1, 3]], np.array([ubpp, vbpp]) / s, rtol=1e-12)


def test_exact_approaches_coupled_as_amplitude_shrinks():
    """The relative gap between eq. (11) and eq. (18) falls like amplitude^2."""
    gaps, amps = [], []
    for B1 in (0.04, 0.02, 0.01):
        p = rj.Params(0.8, 0.05, 0.0, 0.0, B1, mu=10.0)
        a = rj.simulate("exact", p, record_cycles=6, samples_per_cycle=16)
        b = rj.simulate("coupled", p, record_cycles=6, samples_per_cycle=16)
        sa, sb = np.asarray(a.samples), np.asarray(b.samples)
        size = np.abs(sb).max()
        gaps.append(np.abs(sa - sb).max() / size)
        amps.append(size)
    slope = np.polyfit(np.log(amps), np.log(gaps), 1)[0]
    assert 1.8 < slope < 2.2, (amps, gaps, slope)


def test_get_model_errors():
    with pytest.raises(ValueError, match="unknown model 'nope'"):
        rj.get_model("nope")
    f = lambda t, y, p: -y  # noqa: E731
    assert rj.get_model(f) is f


def test_the_state_names_are_written_once():
    from rotorjax._model import DISPLACEMENTS, STATE_COMPONENTS, STATE_LABELS, STATE_NAMES

    assert STATE_LABELS == ("u", "u'", "v", "v'")
    assert STATE_NAMES == ("u", "up", "v", "vp")
    assert STATE_COMPONENTS == {"u": 0, "u'": 1, "v": 2, "v'": 3}
    assert DISPLACEMENTS == (0, 2)
    # every model's state has one component per name
    for f in rj.MODELS.values():
        assert f(0.0, jnp.zeros(len(STATE_NAMES)), CASES[0][1]).shape == (len(STATE_NAMES),)

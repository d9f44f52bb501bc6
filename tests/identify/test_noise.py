"""Tests of rotorjax._identify.noise and of the errors it makes hold: the autoregressive model
of a residual, the sandwich covariance of ``gauss_newton`` under correlated noise (oracle: the
exact covariance of a linear least-squares estimate), and the coverage of a trajectory fit's
stated errors over seeded draws of white and AR(1) noise (issue 34, item 5).
"""

import numpy as np
import pytest

from rotorjax import identify, synthesize
from rotorjax._identify.fit import gauss_newton
from rotorjax._identify.noise import fit_noise, toeplitz_product
from rotorjax._io.records import Record

PHI = 0.8


def ar1(rng, shape, phi=PHI):
    """Stationary AR(1) noise of unit variance, ``shape = (n, channels)``, lag-1 ``phi``."""
    e = rng.standard_normal(shape)
    x = np.zeros(shape)
    x[0] = e[0]
    for i in range(1, shape[0]):
        x[i] = phi * x[i - 1] + np.sqrt(1 - phi**2) * e[i]
    return x


def test_the_noise_model_of_ar1_and_of_white_noise(rng):
    """Oracle: AR(1) noise of lag-1 0.8 is read as such (order 1 by Akaike's criterion, its
    coefficient within 3 of its standard errors sqrt((1 - phi^2) / N), the spectrum at zero
    frequency (1 + phi) / (1 - phi) = 9 times white noise's); white noise as white (order 0,
    or coefficients of order 1/sqrt(N)); the model's draws have its autocorrelation."""
    n = 4000
    x = ar1(rng, (n, 1))[:, 0]
    m = fit_noise(x, 1.0)
    assert m.order >= 1
    assert abs(m.coefficients[0] - PHI) < 3 * np.sqrt((1 - PHI**2) / n)
    assert m.inflation() == pytest.approx(9.0, rel=0.25)
    acov = m.autocovariance(4)
    np.testing.assert_allclose(acov / acov[0], PHI ** np.arange(4), atol=0.06)
    draw = m.draw(np.random.default_rng(1), 20_000)
    assert np.corrcoef(draw[1:], draw[:-1])[0, 1] == pytest.approx(PHI, abs=0.02)
    assert np.var(draw) == pytest.approx(1.0, rel=0.1)
    w = fit_noise(rng.standard_normal(n), 1.0)
    assert w.order <= 2 and np.all(np.abs(w.coefficients) < 4 / np.sqrt(n))
    assert w.inflation() == pytest.approx(1.0, abs=0.15)


def test_toeplitz_product_is_the_dense_product(rng):
    acov = 0.7 ** np.arange(50)
    dense = acov[np.abs(np.subtract.outer(np.arange(50), np.arange(50)))]
    x = rng.normal(size=(50, 3))
    np.testing.assert_allclose(toeplitz_product(acov, x), dense @ x, atol=1e-12)


def test_sandwich_covariance_covers_a_linear_fit_under_ar1_noise():
    """Oracle: for y = A theta + AR(1) noise (A: a slow sinusoid and a trend, the kind of
    regressor a rotor's Jacobian is) the white-noise covariance s^2 (A^T A)^-1 is too small
    (about a third of the draws within 2 stated sigma); with the residual's noise model
    ``gauss_newton`` gives the sandwich: 85-100 % of 300 draws within 2 sigma, for each
    parameter."""
    n = 300
    t = np.arange(n) / n
    A = np.column_stack([np.sin(2 * np.pi * 3 * t), t])
    theta = np.array([1.0, -0.5])
    inside = {"white": np.zeros(2), "sandwich": np.zeros(2)}
    draws = 300
    for s in range(draws):
        y = A @ theta + 0.1 * ar1(np.random.default_rng(s), (n, 1))[:, 0]
        est, *_ = np.linalg.lstsq(A, y, rcond=None)
        r = A @ est - y  # the residual of the fit, as a fit sees it
        white = gauss_newton(A, np.eye(2), est, r, n)
        groups = [(np.arange(n), fit_noise(r, 1.0))]
        hac = gauss_newton(A, np.eye(2), est, r, n, noise=groups)
        for key, gn in (("white", white), ("sandwich", hac)):
            inside[key] += np.abs(est - theta) < 2 * gn.stderr
    white, sandwich = inside["white"] / draws, inside["sandwich"] / draws
    print(f"linear fit, AR(1) 0.8: within 2 sigma white {white}, sandwich {sandwich}")
    assert np.all(white < 0.6)
    assert np.all((0.85 <= sandwich) & (sandwich <= 1.0))


# -- the coverage of a trajectory fit's stated errors (issue 34: must show) ------------------

#: A short forced transient of the coupled model (scaled units): 240 samples over 6 forcing
#: cycles, he and B1 free, the initial state fitted with them (nuisance), about 0.3 s per
#: fit once compiled (every draw reuses the one compiled fit: same shapes, same names).
TAU = np.linspace(0.0, 12 * np.pi, 240)
TRUTH = dict(r=1.3, he=0.08, hi=0.0, B0=0.0, B1=0.05, u0=0.3, v0=-0.2, up0=0.0, vp0=0.1)
FIXED = dict(r=1.3, hi=0.0, B0=0.0)
FREE = ["he", "B1"]
SIGMA = 0.01
DRAWS = 30


def coverage(phi: float, draws: int = DRAWS, seed0: int = 100):
    """The share of ``draws`` seeded fits whose estimate is within 2 stated standard errors
    of the truth, per free parameter, with AR(1) noise of lag-1 ``phi`` (0: white)."""
    clean = synthesize("coupled", TAU, TRUTH, units="scaled")
    inside = dict.fromkeys(FREE, 0)
    for s in range(draws):
        noise = SIGMA * ar1(np.random.default_rng(seed0 + s), (len(TAU), 2), phi)
        rec = Record(TAU, clean.x + noise[:, 0], clean.y + noise[:, 1], units="scaled")
        fit = identify("coupled", rec, FREE, fixed=FIXED, init=dict(he=0.08, B1=0.05))
        assert fit.converged
        for n in FREE:
            inside[n] += abs(fit.estimates[n] - TRUTH[n]) < 2 * fit.stderr[n]
    return {n: inside[n] / draws for n in FREE}


@pytest.mark.slow
def test_stated_errors_cover_the_truth_under_white_and_ar1_noise():
    """Issue 34: over 30 seeded draws each of white and AR(1) (lag-1 0.8) noise, 80-100 % of
    the estimates lie within 2 stated standard errors of the truth, for every free
    parameter. Measured before the change (the initial state held at the first samples, the
    white-noise covariance): white he 33 %, B1 13 %; AR(1) he 47 %, B1 33 % (with the state
    fitted but the white-noise covariance: white 93 %, 93 %; AR(1) 50 %, 50 %). After: white
    93 %, 93 %; AR(1) 97 %, 83 %."""
    white = coverage(0.0)
    coloured = coverage(PHI)
    print(f"within 2 stated sigma over {DRAWS} draws: white {white}, AR(1) {PHI}: {coloured}")
    for n in FREE:
        assert 0.8 <= white[n] <= 1.0, (n, white)
        assert 0.8 <= coloured[n] <= 1.0, (n, coloured)

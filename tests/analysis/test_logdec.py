"""Tests of rotorjax._analysis.logdec: eq. (30) on exact damped oscillations, the free decay."""

import numpy as np
import pytest

from rotorjax._analysis.logdec import cycle_amplitudes, log_decrement, record_log_decrement
from rotorjax._io.records import Record


def _damped(zeta, omega_n=53.3, a=1e-3, offset=0.0, fs=2000.0, duration=3.0, noise=0.0, seed=0):
    t = np.arange(0.0, duration, 1.0 / fs)
    wd = omega_n * np.sqrt(1 - zeta**2)
    s = offset + a * np.exp(-zeta * omega_n * t) * np.cos(wd * t + 0.3)
    if noise:
        s = s + noise * np.random.default_rng(seed).standard_normal(t.shape)
    return t, s


@pytest.mark.parametrize("zeta", [1.5e-3, 2.5e-3, 2e-2])
def test_linear_viscous_decay_gives_zeta(zeta):
    # for s = a exp(-zeta wn t) cos(wd t), ln(a_j / a_{j+k}) / (2 pi k) = zeta / sqrt(1 - zeta^2)
    t, s = _damped(zeta)
    ld = log_decrement(t, s, k=5)
    exact = zeta / np.sqrt(1 - zeta**2)
    assert ld.zeta_med == pytest.approx(exact, rel=1e-3)
    assert np.all(np.abs(ld.zeta - exact) < 1e-3 * exact)
    assert ld.n == (len(ld.amplitudes) - 1) // 5
    assert ld.frequency == pytest.approx(53.3 * np.sqrt(1 - zeta**2), rel=1e-3)


def test_static_offset_drops_out_and_windows_are_counted():
    t, s = _damped(2e-3, offset=-3e-3)
    ld = log_decrement(t, s, k=4, n=3, start=2)
    assert ld.n == 3 and ld.k == 4
    assert ld.zeta_med == pytest.approx(2e-3, rel=2e-3)
    tp, a = cycle_amplitudes(t, s)
    np.testing.assert_allclose(a, 1e-3 * np.exp(-2e-3 * 53.3 * tp), rtol=2e-3)


def test_noise_gives_a_spread_that_covers_the_truth():
    t, s = _damped(2e-3, noise=1e-5, seed=4)
    ld = log_decrement(t, s, k=3)
    assert ld.spread > 0 and ld.stderr == pytest.approx(ld.spread / np.sqrt(ld.n))
    assert abs(ld.zeta_med - 2e-3) < 4 * ld.stderr + 1e-5


def test_bad_arguments():
    t, s = _damped(2e-3, duration=1.0)
    with pytest.raises(ValueError, match="k must be a positive integer"):
        log_decrement(t, s, k=0)
    with pytest.raises(ValueError, match="cycles"):
        log_decrement(t, s, k=5, n=2)
    rec = Record(t, s, np.zeros_like(t), source="flat.csv")
    with pytest.raises(ValueError, match=r"flat\.csv: channel 'y'"):
        record_log_decrement(rec, k=2)
    with pytest.raises(ValueError, match="unknown channel"):
        record_log_decrement(rec, channels=("z",))


@pytest.mark.parametrize("g", [1e-6, 9.80665])
def test_weakly_nonlinear_free_decay_of_the_wire_gives_the_known_zeta(g):
    """The rig of section 7 at omega = 0 (coupled model, eq. 18): a 0.4 mm displacement about
    the static sag (u ~ 0.035: frequency shift ~ 0.05 %) in x and y, zeta_e + zeta_i = 2.5e-3
    (at omega = 0 both act alike), 1 % noise. Without weight (g ~ 0) eq. (30) gives zeta itself;
    with it the sag stiffens the wire and eq. (30) refers zeta to the observed frequency, so
    the decay rate zeta_med * frequency is zeta * omega0."""
    from rotorjax import synthesize

    omega0 = np.sqrt(2 * 170 / (0.4 * 0.3))
    sag = -3.25e-3 if g > 1 else 0.0
    t = np.arange(0.0, 4.0, 1.0 / 1000)
    rec = synthesize(
        "coupled",
        t,
        dict(zeta_e=1.5e-3, zeta_i=1.0e-3, T0=170.0, g=g, u0=4e-4, v0=sag + 4e-4),
        omega=0.0,
        noise=4e-6,
        seed=7,
    )
    out = record_log_decrement(rec, k=5)
    for c in ("x", "y"):
        ld = out[c]
        assert ld.n >= 5
        assert ld.decay_rate / omega0 == pytest.approx(2.5e-3, rel=0.03), c
        assert abs(ld.decay_rate / omega0 - 2.5e-3) < 4 * ld.stderr * ld.frequency / omega0 + 2e-5
        if g < 1:
            assert ld.zeta_med == pytest.approx(2.5e-3, rel=0.03), c
            assert ld.frequency == pytest.approx(omega0, rel=3e-3)
        else:
            assert ld.frequency > 1.02 * omega0  # the sag stiffens the wire

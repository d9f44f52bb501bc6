"""RMS spectra: analytic signals, Parseval, batching, bad input, and the paper's case (28)."""

import numpy as np
import pytest
import scipy.signal

import rotorjax as rj
from rotorjax._analysis.spectra import (
    WINDOWS,
    rms_spectrum,
    spectral_window,
    spectrum_orders,
    spectrum_peaks,
    trajectory_spectra,
)

S = 16  # samples per cycle
K = 40  # cycles: order resolution 1/40


def _tau(cycles=K, s=S):
    return 2 * np.pi * np.arange(cycles * s) / s


def _at(orders, rms, order):
    return np.asarray(rms)[..., int(np.argmin(np.abs(np.asarray(orders) - order)))]


@pytest.mark.parametrize("name", sorted(WINDOWS))
def test_windows_match_scipy(name):
    np.testing.assert_allclose(spectral_window(name, 96), scipy.signal.get_window(name, 96))


def test_orders_axis():
    o = spectrum_orders(K * S, S)
    assert o.shape == (K * S // 2 + 1,)
    assert o[1] == pytest.approx(1 / K)
    assert o[-1] == pytest.approx(S / 2)


@pytest.mark.parametrize("window", ["hann", "boxcar", "flattop", "blackman"])
def test_sinusoids_on_the_grid_read_amplitude_over_sqrt2(window):
    """Integer and fractional (1/2, 3/2, 2.3) orders, phases arbitrary, plus a mean."""
    tau = _tau()
    lines = {1.0: 3.0, 0.5: 0.7, 1.5: 0.4, 2.3: 0.2}
    x = 5.0 + sum(a * np.cos(q * tau + 0.3 * q) for q, a in lines.items())
    orders, rms = rms_spectrum(x, S, window=window)
    for q, a in lines.items():
        assert _at(orders, rms, q) == pytest.approx(a / np.sqrt(2), rel=1e-10)
    assert _at(orders, rms, 0.0) < 1e-12  # mean removed


def test_off_grid_sinusoid_flattop_and_hann_scalloping():
    tau = _tau()
    q, a = 0.5 + 0.5 / K, 1.3  # half-way between two bins: the worst case
    x = a * np.sin(q * tau)
    orders, rms = rms_spectrum(x, S, window="flattop")
    assert np.max(rms) == pytest.approx(a / np.sqrt(2), rel=2e-3)
    orders, rms = rms_spectrum(x, S, window="hann")
    assert 0.84 * a / np.sqrt(2) < np.max(rms) < a / np.sqrt(2)  # Hann's 1.42 dB loss
    assert abs(orders[np.argmax(rms)] - q) <= 0.5 / K + 1e-12


def test_nyquist_line():
    x = 0.8 * np.cos(_tau() * S / 2)  # alternating +-0.8: RMS 0.8
    orders, rms = rms_spectrum(x, S, window="boxcar")
    assert orders[-1] == S / 2
    assert rms[-1] == pytest.approx(0.8, rel=1e-12)


@pytest.mark.parametrize("n", [K * S, K * S + 7])
def test_parseval_boxcar(rng, n):
    x = rng.standard_normal((3, n)) + 2.0
    _, rms = rms_spectrum(x, S, window=None)
    np.testing.assert_allclose(np.sum(np.asarray(rms) ** 2, axis=-1), np.var(x, axis=-1))


def test_batched_shapes_and_lanes_independent(rng):
    x = rng.standard_normal((2, 3, K * S))
    orders, rms = rms_spectrum(x, S)
    assert orders.shape == (K * S // 2 + 1,)
    assert rms.shape == (2, 3, K * S // 2 + 1)
    _, one = rms_spectrum(x[1, 2], S)
    np.testing.assert_allclose(rms[1, 2], one, rtol=1e-13)
    x[0, 0, 5] = np.nan
    _, rms = rms_spectrum(x, S)
    assert np.all(np.isnan(rms[0, 0])) and np.all(np.isfinite(rms[0, 1]))
    peaks = spectrum_peaks(orders, rms, num_peaks=4)
    assert peaks.shape == (2, 3, 4, 2)
    assert np.all(np.isnan(peaks[0, 0]))


def test_peaks_sorted_padded_and_thresholded():
    tau = _tau()
    x = 1.0 * np.cos(tau) + 2.0 * np.cos(0.5 * tau) + 0.5 * np.cos(3 * tau) + 0.01 * np.cos(2 * tau)
    orders, rms = rms_spectrum(x, S)
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=5, min_rel=0.05))
    np.testing.assert_allclose(peaks[:3, 0], [0.5, 1.0, 3.0])
    np.testing.assert_allclose(peaks[:3, 1], np.array([2.0, 1.0, 0.5]) / np.sqrt(2))
    assert np.all(np.isnan(peaks[3:]))  # the 0.01 line is below 5% of the largest
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=2, min_rel=0.0))
    assert peaks.shape == (2, 2)
    np.testing.assert_allclose(peaks[:, 0], [0.5, 1.0])
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=5, min_rel=0.001))
    assert peaks[3, 0] == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(samples_per_cycle=0), "samples_per_cycle"),
        (dict(samples_per_cycle=1), "samples_per_cycle"),
        (dict(samples_per_cycle=2.5), "samples_per_cycle"),
        (dict(samples_per_cycle=True), "samples_per_cycle"),
        (dict(samples_per_cycle=S, window="kaiser"), "window"),
        (dict(samples_per_cycle=S, window=np.ones(3)), "window"),
    ],
)
def test_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        rms_spectrum(np.zeros(K * S), **kwargs)


def test_too_short():
    with pytest.raises(ValueError, match="too short"):
        rms_spectrum(np.zeros(2 * S - 1), S)
    with pytest.raises(ValueError, match="x"):
        rms_spectrum(np.float64(1.0), S)


def test_bad_peak_arguments():
    orders, rms = rms_spectrum(np.cos(_tau()), S)
    with pytest.raises(ValueError, match="num_peaks"):
        spectrum_peaks(orders, rms, num_peaks=0)
    with pytest.raises(ValueError, match="min_rel"):
        spectrum_peaks(orders, rms, min_rel=2.0)
    with pytest.raises(ValueError, match="orders"):
        spectrum_peaks(orders[:-1], rms)


def test_trajectory_spectra_needs_samples(case28):
    tr = rj.simulate("coupled", case28, record_cycles=3)
    with pytest.raises(ValueError, match="samples"):
        trajectory_spectra(tr)


def test_trajectory_spectra_batched(case28):
    params = rj.Params(r=np.array([2.16, 2.3]), he=0.0015, hi=0.002, B0=0.029, B1=0.02)
    tr = rj.simulate("coupled", params, record_cycles=4, samples_per_cycle=8)
    orders, rms = trajectory_spectra(tr, components=(0, 1, 2))
    assert rms.shape == (2, 3, 4 * 8 // 2 + 1)
    _, ref = rms_spectrum(np.asarray(tr.samples)[1, :, :, 2].reshape(-1), 8)
    np.testing.assert_allclose(rms[1, 2], ref, rtol=1e-13)
    with pytest.raises(ValueError, match="components"):
        trajectory_spectra(tr, components=(4,))


def test_case28_half_order_dominates(case28):
    """Section 7 of the seed paper: for case (28) a component near order 1/2, stronger than
    the fundamental, dominates. Over the paper's horizon (2000 + 2000 cycles from rest) it
    shows in both u (at 0.488) and v (at 0.512): two lines symmetric about 1/2, the
    quasi-periodic motion's pair of frequencies."""
    tr = rj.simulate(
        "coupled", case28, transient_cycles=2000, record_cycles=2000, samples_per_cycle=16
    )
    assert int(tr.status) == rj.Status.ok
    orders, rms = trajectory_spectra(tr)
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=3))
    fundamental = _at(orders, rms, 1.0)
    for axis in (0, 1):  # u, v
        order, strongest = peaks[axis, 0]
        assert abs(order - 0.5) < 0.03
        assert strongest > 2 * fundamental[axis]
    # not on 1/2 itself: a pair of lines 1/2 -+ 0.012 whose orders add up to 1
    (order_u, order_v) = peaks[:, 0, 0]
    assert abs(order_u - 0.5) > 0.005 and abs(order_v - 0.5) > 0.005
    assert order_u + order_v == pytest.approx(1.0, abs=2e-3)

import numpy as np
import pytest

from rotorjax._analysis.sections import (
    PERIOD_FLOOR,
    candidate_period,
    find_period,
    integration_resolution,
    recurrence_errors,
    section_dimension,
    section_spread,
    settling_rate,
)

GOLDEN = (np.sqrt(5) - 1) / 2


def cycle_points(n, K, rng, noise=1e-12):
    """A period-``n`` section: ``n`` distinct points visited in turn, plus tiny noise."""
    sites = rng.uniform(-1, 1, (n, 4))
    return sites[np.arange(K) % n] + noise * rng.standard_normal((K, 4))


def circle_points(K, radius=0.3, centre=(0.1, 0.0, -0.4, 0.0)):
    """A quasi-periodic section: an irrational rotation on a closed curve in 4-D."""
    th = 2 * np.pi * GOLDEN * np.arange(K)
    pts = np.stack([np.cos(th), np.sin(th), 0.5 * np.cos(th + 1), 0.5 * np.sin(th + 1)], -1)
    return np.asarray(centre) + radius * pts


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8, 13, 32])
def test_find_period_recovers_the_minimal_period(n, rng):
    x = cycle_points(n, 96, rng)
    period, residual = find_period(x)
    assert period == n
    assert residual < 1e-9


def test_period_one_with_integration_noise_is_synchronous(rng):
    # a fixed point seen with 1e-9 noise (the integrator's error), far from the origin
    x = np.array([0.4, -0.1, -0.2, 0.3]) + 1e-9 * rng.standard_normal((200, 4))
    period, residual = find_period(x)
    assert period == 1 and residual < 1e-5


def test_batch_shape_and_nan_lanes(rng):
    x = np.stack([cycle_points(n, 64, rng) for n in (1, 2, 3, 6)]).reshape(2, 2, 64, 4)
    x[1, 1, 10, 2] = np.nan  # a failed lane
    period, residual = find_period(x)
    assert period.shape == (2, 2) and residual.shape == (2, 2)
    np.testing.assert_array_equal(period, [[1, 2], [3, 0]])
    assert np.isnan(residual[1, 1]) and np.all(np.isfinite(residual.ravel()[:3]))
    assert np.isnan(section_spread(x)[1, 1]) and np.isnan(section_dimension(x)[1, 1])


def test_max_period_bounds(rng):
    x = cycle_points(5, 100, rng)
    assert find_period(x, max_period=4)[0] == 0
    assert find_period(x, max_period=5)[0] == 5
    # the residual reported without a period is the best shift's error: not small
    assert find_period(x, max_period=4)[1] > 1e-2
    # a shift is only tested when every phase recurs (K >= 2 n)
    short = cycle_points(5, 9, rng)
    assert find_period(short)[0] == 0
    assert find_period(cycle_points(5, 10, rng))[0] == 5
    errs = recurrence_errors(short, max_period=6)
    assert errs.shape == (6,) and np.all(np.isinf(errs[4:]))
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="max_period"):
            find_period(x, max_period=bad)
    with pytest.raises(ValueError, match="rtol"):
        find_period(x, rtol=0.0)
    with pytest.raises(ValueError, match="section"):
        find_period(np.zeros(4))
    with pytest.raises(ValueError, match="section has no points"):
        find_period(np.zeros((0, 4)))


def test_rtol_decides_a_perturbed_period(rng):
    x = cycle_points(2, 64, rng, noise=0.0)
    x[[3, 20, 41]] += 1e-4  # a recurrence error ~1e-4 of the spread, at no regular interval
    p_loose, r = find_period(x, rtol=1e-3)
    assert p_loose == 2 and 1e-5 < r < 1e-3
    assert find_period(x, rtol=1e-5)[0] == 0
    # ... while a perturbation every 7th cycle is a genuine recurrence after lcm(2, 7) = 14
    x = cycle_points(2, 64, rng, noise=0.0)
    x[::7] += 1e-4
    assert find_period(x, rtol=1e-5)[0] == 14


def test_quasi_periodic_and_random_sections_have_no_period(rng):
    assert find_period(circle_points(400))[0] == 0
    assert find_period(rng.uniform(size=(400, 4)))[0] == 0


def test_section_at_rest_is_period_one():
    period, residual = find_period(np.zeros((20, 4)))
    assert period == 1 and residual == 0.0


def test_spread_is_the_largest_peak_to_peak_range(rng):
    x = rng.uniform(size=(50, 4)) * np.array([1.0, 3.0, 0.5, 2.0])
    np.testing.assert_allclose(section_spread(x), np.max(np.ptp(x, axis=0)))
    assert section_spread(np.ones((10, 4))) == 0.0


@pytest.mark.parametrize(
    "make,lo,hi",
    [
        (lambda rng: cycle_points(3, 400, rng, noise=1e-10), -0.05, 0.05),  # points: 0
        (lambda rng: circle_points(400), 0.85, 1.2),  # a closed curve: 1
        (lambda rng: np.c_[rng.uniform(size=(400, 2)), np.zeros((400, 2))], 1.7, 2.2),  # square
        (lambda rng: np.c_[rng.uniform(size=(400, 3)), np.zeros((400, 1))], 2.4, 3.2),  # cube
    ],
)
def test_correlation_dimension_of_known_sets(make, lo, hi, rng):
    d = section_dimension(make(rng))
    assert lo < d < hi


def test_henon_attractor_has_a_fractal_dimension():
    # The Henon map's attractor: correlation dimension 1.21 (Grassberger and Procaccia 1983).
    x, y = 0.1, 0.1
    pts = []
    for k in range(1100):
        x, y = 1 - 1.4 * x * x + y, 0.3 * x
        if k >= 100:
            pts.append((x, y, 0.0, 0.0))
    d = section_dimension(np.array(pts), max_points=1000)
    assert 1.05 < d < 1.4


def test_dimension_edge_cases(rng):
    assert np.isnan(section_dimension(rng.uniform(size=(5, 4))))
    with pytest.raises(ValueError, match="eps_range"):
        section_dimension(rng.uniform(size=(50, 4)), eps_range=(0.2, 0.1))
    with pytest.raises(ValueError, match="max_points"):
        section_dimension(rng.uniform(size=(50, 4)), max_points=3)
    d = section_dimension(rng.uniform(size=(3, 70, 4)))
    assert d.shape == (3,) and np.all(d > 2.5)


def _spiral(K, n, rate, rng, noise=0.0):
    """A period-n orbit approached along a spiral whose distance shrinks as exp(2 pi rate k)."""
    k = np.arange(K)
    centres = rng.normal(size=(n, 4))
    d = 1e-3 * np.exp(2 * np.pi * rate * k)
    phase = 0.3 * k
    offset = np.stack([np.cos(phase), np.sin(phase), -np.sin(phase), np.cos(phase)], -1)
    return centres[k % n] + d[:, None] * offset + noise * rng.normal(size=(K, 4))


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("rate", [-2e-4, -1e-3])
def test_settling_rate_measures_the_convergence_onto_an_orbit(n, rate, rng):
    x = _spiral(2000, n, rate, rng)
    assert find_period(x, 8, 1e-5)[0] == 0  # not settled to period_rtol
    cand = candidate_period(x, 8)
    assert cand == n
    np.testing.assert_allclose(settling_rate(x, cand), rate, rtol=0.02)


def test_settling_rate_of_settled_motions_is_zero(rng):
    K = 2000
    k = np.arange(K)
    theta = 2 * np.pi * 0.5 * (np.sqrt(5) - 1) * k  # a torus: a circle, irrational rotation
    torus = np.stack([np.cos(theta), np.sin(theta), 0.5 * np.cos(theta), 0 * theta], -1)
    cloud = rng.normal(size=(K, 4))  # no recurrence at all
    for x in (torus, cloud):
        assert abs(settling_rate(x, candidate_period(x, 16))) < 1e-5
    assert np.isnan(settling_rate(torus, 0))  # no candidate
    assert np.isnan(settling_rate(torus[:20], 8))  # record too short for the shift


def test_candidate_period_prefers_the_smallest_of_equal_recurrences(rng):
    x = _spiral(400, 2, 0.0, rng, noise=1e-9)  # settled: 2, 4, 6 ... recur equally well
    assert candidate_period(x, 8) == 2
    bad = x.copy()
    bad[5, 0] = np.nan
    assert candidate_period(bad, 8) == 0


def test_find_period_takes_one_tolerance_per_lane(rng):
    x = np.stack([_spiral(400, 2, 0.0, rng, noise=1e-7)] * 2)
    period, _ = find_period(x, 8, np.array([1e-9, 1e-3]))
    assert period.tolist() == [0, 2]
    with pytest.raises(ValueError, match="rtol"):
        find_period(x, 8, np.array([1e-3, -1.0]))


def test_integration_resolution_follows_the_tolerances(rng):
    sync = np.ones((100, 4)) + 1e-12 * rng.normal(size=(100, 4))
    # a synchronous section: the recurrence scale is PERIOD_FLOOR times its magnitude
    r = integration_resolution(sync, rtol=1e-5, atol=1e-10)
    np.testing.assert_allclose(r, (1e-5 + 1e-10) / PERIOD_FLOOR, rtol=1e-6)
    assert integration_resolution(sync, 1e-8, 1e-10) < 1e-5  # the default: period_rtol rules


@pytest.mark.parametrize("P", [10, 11, 64, 301])
def test_correlation_sums_count_every_pair_once(P, rng):
    """The pair counts behind the dimension equal a brute-force count over every pair
    i < j (numpy, the same max-norm distance over the same scale), for odd and even point
    counts, with repeated points (ties at the same distance) and a lane with a NaN point."""
    import jax.numpy as jnp

    from rotorjax._analysis.sections import (
        DIMENSION_FLOOR,
        _batched_log_correlation_sums,
        recurrence_scale,
    )

    pts = rng.uniform(-1, 1, (4, P, 4))
    pts[1] = np.round(pts[1], 1)  # many equal distances
    pts[2, ::2] = pts[2, 0]  # a point visited every other cycle
    pts[3, P // 3, 2] = np.nan
    scale = np.asarray(recurrence_scale(jnp.asarray(pts), DIMENSION_FLOOR))
    eps = np.geomspace(0.02, 0.2, 8)
    logc = np.asarray(_batched_log_correlation_sums(pts, scale, jnp.asarray(eps)))
    total = P * (P - 1) // 2
    i, j = np.triu_indices(P, k=1)
    for lane in range(4):
        d = np.max(np.abs(pts[lane, i] - pts[lane, j]), axis=-1) / scale[lane]
        want = (d[None, :] < eps[:, None]).sum(axis=1)
        with np.errstate(divide="ignore"):
            got = np.rint(np.exp(logc[lane]) * total).astype(int)
        np.testing.assert_array_equal(got, want)


def test_read_periods_is_find_period_and_candidate_period_in_one_pass(rng):
    """Periodic, unsettled, NaN and too-short sections, a per-lane tolerance."""
    from rotorjax._analysis.sections import candidate_period, find_period, read_periods

    K = 40
    base = rng.standard_normal((3, 4))
    periodic = np.tile(base, (K // 3 + 1, 1))[:K]  # period 3
    settling = periodic + np.exp(-0.2 * np.arange(K))[:, None] * rng.standard_normal((K, 4))
    noisy = rng.standard_normal((K, 4))
    nan = periodic.copy()
    nan[7, 2] = np.nan
    sections = np.stack([periodic, settling, noisy, nan])
    rtol = np.array([1e-9, 1e-3, 1e-5, 1e-5])
    for x, max_period in ((sections, 8), (sections[:, :3], 8), (sections, 1)):
        period, residual, candidate = read_periods(x, max_period, rtol)
        p_ref, r_ref = find_period(x, max_period, rtol)
        np.testing.assert_array_equal(period, p_ref)
        np.testing.assert_array_equal(residual, r_ref)
        np.testing.assert_array_equal(
            candidate, np.where(p_ref > 0, 0, candidate_period(x, max_period))
        )
    assert read_periods(sections, 8, rtol)[0][0] == 3
    with pytest.raises(ValueError, match="floor"):
        read_periods(sections, 8, 1e-5, floor=-1.0)

import numpy as np
import pytest

from rotorjax._analysis.classify import (
    FLAG_REASONS,
    INCONSISTENT,
    MOTION_LABELS,
    ClassifierSettings,
    Flag,
    Motion,
    classify,
    flag_reasons,
    motion_label,
    motion_labels,
)
from rotorjax._engine import Status

NAN = np.nan
OK = Status.ok

# (period, residual, lambda1, transient_max, status, dimension) -> (motion, sign of margin)
TABLE = [
    # with exponents
    ((1, 1e-9, -0.025, 0.003, OK, 0.0), Motion.synchronous, +1),
    ((2, 1e-9, -0.030, 0.001, OK, 0.0), Motion.periodic, +1),
    ((3, 1e-9, -0.017, NAN, OK, 0.0), Motion.periodic, +1),
    ((1, 1e-9, -0.026, 0.07, OK, 0.0), Motion.synchronous_after_chaotic_transient, +1),
    ((0, 0.07, -3e-5, 0.0008, OK, 1.06), Motion.quasi_periodic, +1),
    ((0, 0.8, 0.035, 0.05, OK, 2.4), Motion.chaotic, +1),
    # no period but a clearly negative exponent: still converging onto a periodic orbit (no
    # torus has l1 < 0), not quasi-periodic
    ((0, 0.05, -0.01, 0.001, OK, 0.3), Motion.unsettled, +1),
    # the tests disagree: labels kept, margins negative
    ((0, 0.07, -3e-5, 0.0008, OK, 0.02), Motion.quasi_periodic, -1),  # a "curve" of dim 0
    ((4, 1e-9, 0.02, 0.001, OK, 0.0), Motion.chaotic, -1),  # periodic section, l1 > 0
    # without exponents: periodicity and dimension
    ((1, 1e-9, NAN, NAN, OK, 0.0), Motion.synchronous, +1),
    ((8, 1e-9, NAN, NAN, OK, 0.0), Motion.periodic, +1),
    ((0, 0.07, NAN, NAN, OK, 1.06), Motion.quasi_periodic, +1),
    ((0, 0.8, NAN, NAN, OK, 2.4), Motion.chaotic, +1),
    ((1, 1e-9, NAN, 0.05, OK, 0.0), Motion.synchronous_after_chaotic_transient, +1),
    # failures
    ((0, NAN, NAN, NAN, Status.unbounded, NAN), Motion.unbounded, 0),
    ((0, NAN, NAN, NAN, Status.max_steps, NAN), Motion.failed, 0),
    ((0, NAN, NAN, NAN, Status.nonfinite, NAN), Motion.failed, 0),
    ((1, 1e-9, -0.02, 0.0, Status.max_steps, 0.0), Motion.failed, 0),
    ((0, NAN, -0.02, 0.0, OK, NAN), Motion.failed, 0),  # no usable section
    ((0, 0.5, NAN, NAN, OK, NAN), Motion.failed, 0),  # undecidable without exponents
]


@pytest.mark.parametrize("inputs,motion,sign", TABLE)
def test_rules(inputs, motion, sign):
    m, margin, _ = classify(*inputs)
    assert int(m) == motion
    if sign == 0:
        assert np.isnan(margin)
    else:
        assert np.sign(margin) == sign


def test_batched_equals_elementwise():
    cols = [np.array(c) for c in zip(*[row[0] for row in TABLE], strict=True)]
    shaped = [c.reshape(1, -1) for c in cols]
    m, margin, _ = classify(*shaped)
    assert m.shape == (1, len(TABLE))
    for i, (inputs, motion, _) in enumerate(TABLE):
        mi, gi, _ = classify(*inputs)
        assert m[0, i] == motion == mi
        np.testing.assert_equal(margin[0, i], gi)


def test_margin_values_are_the_nearest_threshold():
    s = ClassifierSettings()
    # chaotic: l1 = 3 thresholds above -> margin 2 (periodicity is far: residual 0.8)
    _, g, _ = classify(0, 0.8, 3 * s.chaos_threshold, 0.05, OK, 2.4, s)
    np.testing.assert_allclose(g, 2.0)
    # synchronous: 3 decades below period_rtol, far from chaos -> margin 3
    _, g, _ = classify(1, s.period_rtol * 1e-3, -0.05, NAN, OK, 0.0, s)
    np.testing.assert_allclose(g, 3.0)
    # ... unless the transient came close to the chaotic-transient threshold
    _, g, _ = classify(1, s.period_rtol * 1e-3, -0.05, 0.9 * s.transient_chaos_threshold, OK, 0, s)
    np.testing.assert_allclose(g, 0.1)
    # quasi-periodic: l1 at half the band -> margin 0.5
    _, g, _ = classify(0, 0.07, 0.5 * s.quasi_periodic_band, 0.0, OK, 1.0, s)
    np.testing.assert_allclose(g, 0.5)
    # a label chosen right at a threshold has margin ~0
    m, g, _ = classify(0, 0.8, s.chaos_threshold * (1 + 1e-9), 0.0, OK, 2.0, s)
    assert m == Motion.chaotic and abs(g) < 1e-6


def test_settings_move_the_decision():
    inputs = (0, 0.8, 0.004, 0.0, OK, 2.0)
    assert classify(*inputs, lyapunov_stderr=2e-3)[0] == Motion.quasi_periodic  # 2 sigma
    loose = ClassifierSettings(significance=1.5)
    assert classify(*inputs, loose, lyapunov_stderr=2e-3)[0] == Motion.chaotic
    assert classify(*inputs)[0] == Motion.chaotic  # no standard error: the floor alone
    assert classify(*inputs, ClassifierSettings(chaos_threshold=0.005))[0] != Motion.chaotic
    sync = (1, 1e-9, -0.02, 0.04, OK, 0.0)
    assert classify(*sync)[0] == Motion.synchronous_after_chaotic_transient
    loose = ClassifierSettings(transient_chaos_threshold=0.05)
    assert classify(*sync, loose)[0] == Motion.synchronous


@pytest.mark.parametrize(
    "field",
    [
        "period_rtol",
        "chaos_threshold",
        "quasi_periodic_band",
        "transient_chaos_threshold",
        "quasi_periodic_dimension_max",
        "quasi_periodic_dimension_min",
        "settling_threshold",
        "sum_rule_tol",
        "resolution_factor",
    ],
)
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "x", True])
def test_settings_validation(field, bad):
    with pytest.raises(ValueError, match=field):
        ClassifierSettings(**{field: bad})


def test_band_must_sit_inside_the_chaos_threshold():
    with pytest.raises(ValueError, match="quasi_periodic_band"):
        ClassifierSettings(chaos_threshold=0.001, quasi_periodic_band=0.002)


def test_labels():
    assert motion_label(Motion.synchronous) == "synchronous"
    assert motion_label(Motion.periodic, 3) == "period-3"
    assert motion_label(2, 16) == "period-16"
    assert (
        motion_label(Motion.synchronous_after_chaotic_transient)
        == "synchronous-after-chaotic-transient"
    )
    assert motion_label(Motion.quasi_periodic) == "quasi-periodic"
    assert [MOTION_LABELS[m] for m in (5, 6, 7, 8)] == [
        "chaotic",
        "unbounded",
        "failed",
        "unsettled",
    ]
    with pytest.raises(ValueError, match="period"):
        motion_label(Motion.periodic, 1)
    with pytest.raises(ValueError, match="motion code"):
        motion_label(0)
    labels = motion_labels(np.array([[1, 2], [5, 7]]), np.array([[1, 4], [0, 0]]))
    assert labels.shape == (2, 2)
    assert labels.tolist() == [["synchronous", "period-4"], ["chaotic", "failed"]]


def test_a_section_still_converging_is_unsettled_not_quasi_periodic():
    # the slowly converging period-3 orbit of issue 13 (r = 3.5, he = 0.005, hi = 0.01,
    # B0 = 0.02, B1 = 0.1): l1 inside the quasi-periodic band, recurrence error shrinking
    inputs = (0, 1.25e-3, -1.6e-4, 0.03, OK, 0.0)
    assert classify(*inputs).motion == Motion.quasi_periodic  # without the settling signal
    v = classify(*inputs, settling_rate=-1.9e-4)
    assert v.motion == Motion.unsettled and v.margin > 0 and v.flags == 0
    # the same settling seen without exponents
    assert classify(0, 1.25e-3, NAN, NAN, OK, 0.9, settling_rate=-1.9e-4).motion == 8
    # a torus recurs equally in both halves: quasi-periodic, settling test passed
    v = classify(0, 0.07, -3e-5, 0.0008, OK, 1.06, settling_rate=1e-6)
    assert v.motion == Motion.quasi_periodic and v.margin > 0


def test_settling_enters_the_quasi_periodic_margin():
    s = ClassifierSettings()
    near = classify(0, 0.07, 0.0, 0.0, OK, 1.0, s, settling_rate=-0.9 * s.settling_threshold)
    assert near.motion == Motion.quasi_periodic
    np.testing.assert_allclose(near.margin, 0.1)


def test_a_dimensionless_section_without_exponents_is_unsettled():
    v = classify(0, 0.01, NAN, NAN, OK, 0.05)
    assert v.motion == Motion.unsettled and v.margin > 0


def test_flags_mark_disagreement_sum_rule_and_resolution():
    s = ClassifierSettings()
    # a chaotic exponent on a periodic section: the tests disagree
    v = classify(4, 1e-9, 0.02, 0.001, OK, 0.0)
    assert v.motion == Motion.chaotic and v.flags & Flag.disagree
    assert flag_reasons(v.flags) == [FLAG_REASONS[Flag.disagree]]
    # the exponents miss the sum rule
    v = classify(1, 1e-9, -0.02, 0.0, OK, 0.0, sum_residual=0.19)
    assert v.flags == Flag.sum_rule and v.flags & INCONSISTENT
    assert classify(1, 1e-9, -0.02, 0.0, OK, 0.0, sum_residual=-2e-10).flags == 0
    # a loose integration: the period test ran at 1e-3 and the label is measured against it
    v = classify(1, 1.5e-4, -0.0094, 0.0, OK, 0.0, period_tolerance=1e-3)
    assert v.motion == Motion.synchronous and v.flags == Flag.resolution
    np.testing.assert_allclose(v.margin, np.log10(1e-3 / 1.5e-4))
    assert not (v.flags & INCONSISTENT)
    # same residual at the default tolerance: no period, clearly negative exponent
    assert classify(1 * 0, 1.5e-4, -0.0094, 0.0, OK, 0.0, s).motion == Motion.unsettled


def test_dimension_bounds_must_be_ordered():
    with pytest.raises(ValueError, match="quasi_periodic_dimension_min"):
        ClassifierSettings(quasi_periodic_dimension_min=2.0)


def test_chaos_and_tori_are_decided_by_the_standard_error():
    s = ClassifierSettings()
    # issue 34: l1 = +0.0031 with a 2000-cycle scatter of 5e-4: 6 standard errors above zero,
    # above the floor, but below the old fixed threshold of 0.005: chaos
    m, g, f = classify(0, 0.8, 0.0031, 0.0, OK, 1.8, s, lyapunov_stderr=5e-4)
    assert m == Motion.chaotic and f == 0
    # the margin: in units of the threshold, here the floor (z s = 0.0015 is below it) ...
    np.testing.assert_allclose(g, 0.0031 / s.chaos_threshold - 1)
    # ... and in z standard errors where the statistic decides
    _, g, _ = classify(0, 0.8, 0.0031, 0.0, OK, 1.8, s, lyapunov_stderr=8e-4)
    np.testing.assert_allclose(g, 0.0031 / (s.significance * 8e-4) - 1)
    # the same estimate with a scatter of 2e-3 is not significantly positive: a torus whose
    # margin says how close it is
    m, g, _ = classify(0, 0.07, 0.0031, 0.0, OK, 1.0, s, lyapunov_stderr=2e-3)
    assert m == Motion.quasi_periodic
    np.testing.assert_allclose(g, (3 * 2e-3 - 0.0031) / (3 * 2e-3))
    # above z standard errors but below the floor: not chaos
    assert classify(0, 0.07, 0.0015, 0.0, OK, 1.0, s, lyapunov_stderr=1e-4)[0] != Motion.chaotic
    # a clearly negative exponent is converging only beyond z standard errors
    assert classify(0, 0.07, -0.004, 0.0, OK, 1.0, s, lyapunov_stderr=1e-4)[0] == Motion.unsettled
    m, _, _ = classify(0, 0.07, -0.004, 0.0, OK, 1.0, s, lyapunov_stderr=2e-3)
    assert m == Motion.quasi_periodic


def test_significance_is_a_setting():
    assert ClassifierSettings().significance == 3.0
    loose = ClassifierSettings(significance=1.0)
    assert classify(0, 0.8, 0.0031, 0.0, OK, 1.8, loose, lyapunov_stderr=2e-3)[0] == Motion.chaotic
    with pytest.raises(ValueError, match="significance"):
        ClassifierSettings(significance=0.0)

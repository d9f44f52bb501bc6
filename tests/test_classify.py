import numpy as np
import pytest

from rotorjax._classify import (
    MOTION_LABELS,
    ClassifierSettings,
    Motion,
    classify,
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
    # the tests disagree: labels kept, margins negative
    ((0, 0.05, -0.01, 0.001, OK, 0.3), Motion.quasi_periodic, -1),  # no period, l1 < 0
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
    m, margin = classify(*inputs)
    assert int(m) == motion
    if sign == 0:
        assert np.isnan(margin)
    else:
        assert np.sign(margin) == sign


def test_batched_equals_elementwise():
    cols = [np.array(c) for c in zip(*[row[0] for row in TABLE], strict=True)]
    shaped = [c.reshape(1, -1) for c in cols]
    m, margin = classify(*shaped)
    assert m.shape == (1, len(TABLE))
    for i, (inputs, motion, _) in enumerate(TABLE):
        mi, gi = classify(*inputs)
        assert m[0, i] == motion == mi
        np.testing.assert_equal(margin[0, i], gi)


def test_margin_values_are_the_nearest_threshold():
    s = ClassifierSettings()
    # chaotic: l1 = 3 thresholds above -> margin 2 (periodicity is far: residual 0.8)
    _, g = classify(0, 0.8, 3 * s.chaos_threshold, 0.05, OK, 2.4, s)
    np.testing.assert_allclose(g, 2.0)
    # synchronous: 3 decades below period_rtol, far from chaos -> margin 3
    _, g = classify(1, s.period_rtol * 1e-3, -0.05, NAN, OK, 0.0, s)
    np.testing.assert_allclose(g, 3.0)
    # ... unless the transient came close to the chaotic-transient threshold
    _, g = classify(1, s.period_rtol * 1e-3, -0.05, 0.9 * s.transient_chaos_threshold, OK, 0, s)
    np.testing.assert_allclose(g, 0.1)
    # quasi-periodic: l1 at half the band -> margin 0.5
    _, g = classify(0, 0.07, 0.5 * s.quasi_periodic_band, 0.0, OK, 1.0, s)
    np.testing.assert_allclose(g, 0.5)
    # a label chosen right at a threshold has margin ~0
    m, g = classify(0, 0.8, s.chaos_threshold * (1 + 1e-9), 0.0, OK, 2.0, s)
    assert m == Motion.chaotic and abs(g) < 1e-6


def test_settings_move_the_decision():
    inputs = (0, 0.8, 0.004, 0.0, OK, 2.0)
    assert classify(*inputs)[0] == Motion.quasi_periodic
    assert classify(*inputs, ClassifierSettings(chaos_threshold=0.003))[0] == Motion.chaotic
    sync = (1, 1e-9, -0.02, 0.03, OK, 0.0)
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
    assert [MOTION_LABELS[m] for m in (5, 6, 7)] == ["chaotic", "unbounded", "failed"]
    with pytest.raises(ValueError, match="period"):
        motion_label(Motion.periodic, 1)
    with pytest.raises(ValueError, match="motion code"):
        motion_label(0)
    labels = motion_labels(np.array([[1, 2], [5, 7]]), np.array([[1, 4], [0, 0]]))
    assert labels.shape == (2, 2)
    assert labels.tolist() == [["synchronous", "period-4"], ["chaotic", "failed"]]

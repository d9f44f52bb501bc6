"""Verdicts checked against the integration tolerance (rotorjax/_analysis/convergence.py)."""

import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax._analysis.convergence import MIN_RERUN, check_tolerance, merge_lanes

SYNC, PERIODIC, AFTER, QP, CHAOS, FAILED, UNSETTLED = (
    rj.Motion.synchronous, rj.Motion.periodic, rj.Motion.synchronous_after_chaotic_transient,
    rj.Motion.quasi_periodic, rj.Motion.chaotic, rj.Motion.failed, rj.Motion.unsettled,
)  # fmt: skip


def verdicts(motion, period, margin, flags=None, tag=0.0):
    """An Analysis of 1-D lanes with the given verdicts; every other field ``tag``."""
    n = len(motion)
    f = lambda v=tag: jnp.full(n, v)
    return rj.Analysis(
        motion=jnp.asarray(motion), period=jnp.asarray(period), period_residual=f(),
        margin=jnp.asarray(margin, float),
        flags=jnp.asarray(np.zeros(n, int) if flags is None else flags), settling_rate=f(),
        period_tolerance=f(), lyapunov=jnp.full((n, 1), tag), lyapunov_stderr=jnp.full((n, 1), tag),
        lyapunov_transient_max=f(), sum_residual=f(), spread=f(), dimension=f(),
        section=jnp.full((n, 2, 4), tag), final_state=jnp.full((n, 4), tag),
        status=jnp.zeros(n, int), num_steps=jnp.zeros(n, int), spectrum_peaks=None,
    )  # fmt: skip


class Reruns:
    """A rerun that answers from a table of verdicts per tolerance factor, and records
    which lanes it was asked for."""

    def __init__(self, by_rtol):
        self.by_rtol, self.calls = by_rtol, []

    def __call__(self, lanes, cfg):
        self.calls.append((cfg.rtol, lanes.copy()))
        table = self.by_rtol[cfg.rtol]
        m, p = (np.asarray(x)[lanes] for x in table)
        return verdicts(m, p, np.full(lanes.size, 5.0), tag=cfg.rtol)


def test_only_weak_verdicts_are_rerun_and_a_converged_label_stays():
    base = verdicts(
        [SYNC, AFTER, CHAOS, UNSETTLED, FAILED, SYNC],
        [1, 1, 0, 0, 0, 1],
        [5.0, 3.0, 0.2, 2.0, -1.0, 2.0],
        flags=[0, 0, 0, 0, 0, int(rj.Flag.disagree)],
    )
    same = ([SYNC, AFTER, CHAOS, UNSETTLED, FAILED, SYNC], [1, 1, 0, 0, 0, 1])
    rerun = Reruns({1e-9: same})
    out = check_tolerance(base, rerun, None, rj.ToleranceCheck())
    ((rtol, lanes),) = rerun.calls
    assert rtol == pytest.approx(1e-9)
    # after a transient, unsettled, near a threshold, inconsistent; not clean or failed
    assert sorted(set(lanes.tolist())) == [1, 2, 3, 5]
    assert lanes.size == MIN_RERUN  # padded to a shared program width
    assert out is base  # nothing moved: the verdicts of the one run


def test_a_moved_label_takes_the_tighter_pair_or_is_flagged():
    base = verdicts([AFTER, PERIODIC, CHAOS], [1, 16, 0], [3.0, 0.1, 0.2])
    rerun = Reruns({
        1e-10: ([PERIODIC, PERIODIC, QP], [4, 2, 0]),
        1e-12: ([PERIODIC, PERIODIC, CHAOS], [4, 2, 0]),
    })  # fmt: skip
    out = check_tolerance(base, rerun, None, rj.ToleranceCheck(factor=0.01))
    assert [c[0] for c in rerun.calls] == [pytest.approx(1e-10), pytest.approx(1e-12)]
    np.testing.assert_array_equal(out.motion, [PERIODIC, PERIODIC, CHAOS])
    np.testing.assert_array_equal(out.period, [4, 2, 0])
    flags = np.asarray(out.flags)
    assert flags[0] & rj.Flag.tolerance_tightened and not flags[0] & rj.Flag.tolerance
    assert flags[2] & rj.Flag.tolerance  # three tolerances, three verdicts
    np.testing.assert_array_equal(out.consistent, [True, True, False])
    # every field of a moved lane is the run that gave its label
    assert float(out.spread[0]) == pytest.approx(1e-10) and float(out.spread[2]) == pytest.approx(
        1e-12
    )
    assert float(out.section[1, 0, 0]) == pytest.approx(1e-10)
    assert "tolerance" in " ".join(rj.flag_reasons(int(flags[2])))


def test_merge_keeps_what_is_not_per_lane_and_the_batch_shape():
    a = {
        "x": jnp.zeros((2, 3)),
        "y": jnp.zeros((2, 3, 4)),
        "whole": jnp.arange(5.0),
        "none": jnp.zeros((2, 3, 0)),
    }  # lyapunov="none": no exponents
    part = {
        "x": jnp.ones(2),
        "y": jnp.ones((2, 4)),
        "whole": jnp.full(5, 7.0),
        "none": jnp.zeros((2, 0)),
    }
    out = merge_lanes(a, (2, 3), np.array([1, 4]), part)
    assert np.asarray(out["x"]).reshape(-1).tolist() == [0, 1, 0, 0, 1, 0]
    assert np.asarray(out["y"])[1, 1].tolist() == [1, 1, 1, 1]
    np.testing.assert_array_equal(out["whole"], np.arange(5.0))
    assert out["none"].shape == (2, 3, 0)


def test_tolerance_check_settings_are_validated():
    with pytest.raises(ValueError, match="factor"):
        rj.ToleranceCheck(factor=1.5)
    with pytest.raises(ValueError, match="margin"):
        rj.ToleranceCheck(margin=-1.0)
    with pytest.raises(ValueError, match="tolerance_check"):
        rj.analyse("coupled", rj.Params(3.5, 0.05, 0.0, 0.04, 0.1), tolerance_check=0.01)


def test_analyse_reruns_its_weak_verdicts_at_the_tighter_tolerance():
    """End to end on short records, where the Fig. 4c rotors are still unsettled (always
    checked): every checked lane's label is the one a direct run at 1/100 of the tolerance
    gives (or carries Flag.tolerance), and the unchecked lanes are the one run's, bit for
    bit."""
    p = rj.Params(3.5, 0.005, 0.005, np.array([0.03, 0.05]), np.array([0.1, 0.18]))
    kw = dict(transient_cycles=60, record_cycles=60)
    checked = rj.analyse("coupled", p, **kw)
    plain = rj.analyse("coupled", p, tolerance_check=None, **kw)
    tight = rj.analyse(
        "coupled", p, tolerance_check=None, integrator=rj.Integrator(rtol=1e-9, atol=1e-11),
        **kw,
    )  # fmt: skip
    picked = rj.ToleranceCheck().selects(plain.motion, plain.margin, plain.flags)
    assert picked.any()
    flagged = (np.asarray(checked.flags) & int(rj.Flag.tolerance)) != 0
    agree = np.asarray(checked.labels) == np.asarray(tight.labels)
    assert np.all(agree[picked] | flagged[picked])
    np.testing.assert_array_equal(
        np.asarray(checked.section)[~picked], np.asarray(plain.section)[~picked]
    )

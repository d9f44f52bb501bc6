"""Classification of a rotor's motion into the kinds of the seed paper's Fig. 4.

The symbols of Fig. 4: synchronous orbit (period ``T_s``), periodic orbit of period ``n T_s``
(subharmonic), synchronous orbit after a chaotic transient, quasi-periodic orbit, chaotic
behaviour; plus ``unbounded`` / ``failed`` for lanes the engine flagged. The decision uses the
periodicity of the Poincare section (:func:`rotorjax._sections.find_period`) and the Lyapunov
exponents (:func:`rotorjax.lyapunov`) together; every threshold is a named field of
:class:`ClassifierSettings` and every label comes with a margin.
"""

from __future__ import annotations

import enum
import math

import equinox as eqx
import numpy as np

from ._engine import Status


class Motion(enum.IntEnum):
    """The kind of motion of one rotor (the symbols of the seed paper's Fig. 4)."""

    synchronous = 1
    periodic = 2
    synchronous_after_chaotic_transient = 3
    quasi_periodic = 4
    chaotic = 5
    unbounded = 6
    failed = 7


#: Motion code -> base label (``periodic`` becomes ``period-N`` in :func:`motion_label`).
MOTION_LABELS = {
    Motion.synchronous.value: "synchronous",
    Motion.periodic.value: "periodic",
    Motion.synchronous_after_chaotic_transient.value: "synchronous-after-chaotic-transient",
    Motion.quasi_periodic.value: "quasi-periodic",
    Motion.chaotic.value: "chaotic",
    Motion.unbounded.value: "unbounded",
    Motion.failed.value: "failed",
}


def motion_label(code, period=0) -> str:
    """motion_label(code, period=0) -> str

    The label of one motion code: ``synchronous``, ``period-N`` (``N = period``),
    ``synchronous-after-chaotic-transient``, ``quasi-periodic``, ``chaotic``, ``unbounded``
    or ``failed``. A ``periodic`` code needs a period >= 2.
    """
    code = int(code)
    if code not in MOTION_LABELS:
        raise ValueError(f"unknown motion code {code!r}: expected one of {sorted(MOTION_LABELS)}")
    if code == Motion.periodic:
        period = int(period)
        if period < 2:
            raise ValueError(f"a periodic motion needs a period >= 2, got period={period}")
        return f"period-{period}"
    return MOTION_LABELS[code]


def motion_labels(codes, periods) -> np.ndarray:
    """motion_labels(codes, periods) -> labels (...,) of str

    :func:`motion_label` applied elementwise (``codes`` and ``periods`` broadcast).
    """
    codes, periods = np.broadcast_arrays(np.asarray(codes), np.asarray(periods))
    out = [motion_label(c, p) for c, p in zip(codes.ravel(), periods.ravel(), strict=True)]
    return np.asarray(out, dtype=object).reshape(codes.shape).astype(str)


class ClassifierSettings(eqx.Module):
    """ClassifierSettings(period_rtol=1e-5, chaos_threshold=0.005, quasi_periodic_band=0.002,
    transient_chaos_threshold=0.02, quasi_periodic_dimension_max=1.5)

    The thresholds of :func:`classify` (exponents in units of ``1/tau``):

    - ``period_rtol``: the section recurs after ``n`` cycles when its relative recurrence
      error is at most this (the ``rtol`` of :func:`rotorjax._sections.find_period`);
    - ``chaos_threshold``: a largest exponent above this is chaos. It must sit above the
      finite-time error of the estimate of a zero exponent (about ``1e-4``-``1e-3`` after
      1000-2000 recorded cycles) and below chaotic exponents (case (26) of the seed paper:
      about ``0.035``);
    - ``quasi_periodic_band``: a motion with no period is quasi-periodic when its largest
      exponent is within ``+-`` this of zero (a torus has a zero exponent);
    - ``transient_chaos_threshold``: a synchronous motion whose largest finite-time exponent
      over a window of the transient (``LyapunovResult.transient_max``) exceeds this came
      after a chaotic transient. It must sit above the transient growth seen on the way to a
      stable orbit (up to about ``0.014`` near case (26) of the seed paper, e.g. ``B0 = 0.045,
      B1 = 0.22``; ``0.003`` in case (26) with ``he = 0, hi = 0.05``; window 50 cycles) and
      below the values of a chaotic transient (``0.03``-``0.09``);
    - ``quasi_periodic_dimension_max``: without exponents, a section with no period and a
      correlation dimension up to this is a closed curve (quasi-periodic), above it chaos.

    Validated on construction (``ValueError`` naming the field).
    """

    period_rtol: float = eqx.field(default=1e-5, static=True)
    chaos_threshold: float = eqx.field(default=0.005, static=True)
    quasi_periodic_band: float = eqx.field(default=0.002, static=True)
    transient_chaos_threshold: float = eqx.field(default=0.02, static=True)
    quasi_periodic_dimension_max: float = eqx.field(default=1.5, static=True)

    def __check_init__(self):
        for name in (
            "period_rtol",
            "chaos_threshold",
            "quasi_periodic_band",
            "transient_chaos_threshold",
            "quasi_periodic_dimension_max",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not (
                isinstance(v, int | float) and math.isfinite(v) and v > 0
            ):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if self.quasi_periodic_band > self.chaos_threshold:
            raise ValueError(
                f"quasi_periodic_band ({self.quasi_periodic_band}) must not exceed "
                f"chaos_threshold ({self.chaos_threshold})"
            )


def classify(
    period,
    residual,
    lyapunov_largest,
    transient_max,
    status,
    dimension,
    settings: ClassifierSettings | None = None,
):
    """classify(period, residual, lyapunov_largest, transient_max, status, dimension,
    settings=ClassifierSettings()) -> (motion, margin)

    Classify every lane (all inputs broadcast to the batch shape) into a :class:`Motion`.

    Inputs: ``period`` and ``residual`` from :func:`rotorjax._sections.find_period` (run with
    ``rtol = settings.period_rtol``); ``lyapunov_largest`` and ``transient_max`` from
    :func:`rotorjax.lyapunov` (NaN when not computed); the engine ``status``; ``dimension``
    from :func:`rotorjax._sections.section_dimension`.

    Rules, in order (issue 3, section 3; the symbols of the seed paper's Fig. 4):

    1. status ``unbounded`` -> ``unbounded``; any other engine failure, or a section with no
       usable points (NaN residual) -> ``failed``;
    2. with a finite largest exponent ``l1``:

       - ``l1 > chaos_threshold`` -> ``chaotic``;
       - else a period ``n`` found: ``n = 1`` and ``transient_max > transient_chaos_threshold``
         -> ``synchronous_after_chaotic_transient``; ``n = 1`` -> ``synchronous``;
         ``n >= 2`` -> ``periodic`` (period ``n``);
       - else -> ``quasi_periodic``;
    3. without exponents (``l1`` NaN), periodicity and section dimension alone: a period
       ``n`` -> ``synchronous`` / ``periodic`` (a chaotic transient is then detected only if
       a finite ``transient_max`` is given); no period and ``dimension <=
       quasi_periodic_dimension_max`` -> ``quasi_periodic``, above -> ``chaotic``; no
       period and no dimension -> ``failed`` (undecidable).

    The margin: each test that decided the label has a signed normalised distance to its
    threshold, positive on the side the label took:

    - periodicity: ``log10(period_rtol / residual)`` in decades (``+`` periodic);
    - chaos: ``(l1 - chaos_threshold) / chaos_threshold`` (``+`` chaotic);
    - quasi-periodic band: ``(quasi_periodic_band - |l1|) / quasi_periodic_band``;
    - chaotic transient: ``(transient_max - t) / t``, ``t = transient_chaos_threshold``;
    - dimension: ``(d - d_max) / d_max``, ``d_max = quasi_periodic_dimension_max``
      (``+`` chaotic);

    and ``margin`` is the smallest of them (with the sign flipped for the tests the label
    took the negative side of). ``0`` is on a threshold, ``1`` is one decade (periodicity)
    or one threshold's worth (the others) away. A negative margin says the tests disagree,
    e.g. a chaotic exponent on a periodic section, or no period although the largest
    exponent is clearly negative (a period above ``max_period``, or an unsettled transient:
    the label is then ``quasi_periodic`` by rule 2 but flagged). ``unbounded`` and
    ``failed`` have a NaN margin; a section that recurs exactly (residual 0, e.g. a rotor at
    rest) can give ``+inf``.

    Returns ``motion (...,)`` (int codes of :class:`Motion`) and ``margin (...,)``.
    """
    s = ClassifierSettings() if settings is None else settings
    arrays = np.broadcast_arrays(
        np.asarray(period),
        np.asarray(residual, float),
        np.asarray(lyapunov_largest, float),
        np.asarray(transient_max, float),
        np.asarray(status),
        np.asarray(dimension, float),
    )
    period, residual, l1, tmax, status, dim = (np.array(a) for a in arrays)
    period = period.astype(int)

    with np.errstate(divide="ignore", invalid="ignore"):
        m_per = np.log10(s.period_rtol / residual)  # + periodic
        m_chaos = (l1 - s.chaos_threshold) / s.chaos_threshold  # + chaotic
        m_band = (s.quasi_periodic_band - np.abs(l1)) / s.quasi_periodic_band  # + in band
        m_tr = (tmax - s.transient_chaos_threshold) / s.transient_chaos_threshold  # + chaotic tr.
        m_dim = (dim - s.quasi_periodic_dimension_max) / s.quasi_periodic_dimension_max
    # A test that was not made (NaN input) does not limit the margin.
    lim = lambda m: np.where(np.isnan(m), np.inf, m)

    has_l = np.isfinite(l1)
    has_t = np.isfinite(tmax)
    found = period >= 1
    chaos = has_l & (l1 > s.chaos_threshold)
    transient = has_t & (tmax > s.transient_chaos_threshold)

    motion = np.full(period.shape, Motion.failed.value, int)
    margin = np.full(period.shape, np.nan)

    def put(mask, code, m):
        nonlocal motion, margin
        motion = np.where(mask, code, motion)
        margin = np.where(mask, m, margin)

    decided = np.zeros(period.shape, bool)

    def rule(mask, code, m):
        nonlocal decided
        mask = mask & ~decided
        put(mask, code, m)
        decided = decided | mask

    rule(status == Status.unbounded, Motion.unbounded, np.nan)
    rule(status != Status.ok, Motion.failed, np.nan)
    rule(np.isnan(residual), Motion.failed, np.nan)
    # 2. with exponents
    rule(has_l & chaos, Motion.chaotic, np.minimum(lim(m_chaos), lim(-m_per)))
    not_chaos = np.minimum(lim(m_per), lim(-m_chaos))
    rule(
        has_l & found & (period == 1) & transient,
        Motion.synchronous_after_chaotic_transient,
        np.minimum(not_chaos, lim(m_tr)),
    )
    rule(has_l & found & (period == 1), Motion.synchronous, np.minimum(not_chaos, lim(-m_tr)))
    rule(has_l & found, Motion.periodic, not_chaos)
    rule(
        has_l,
        Motion.quasi_periodic,
        np.minimum(np.minimum(lim(-m_per), lim(-m_chaos)), lim(m_band)),
    )
    # 3. without exponents
    rule(
        found & (period == 1) & transient,
        Motion.synchronous_after_chaotic_transient,
        np.minimum(lim(m_per), lim(m_tr)),
    )
    rule(found & (period == 1), Motion.synchronous, np.minimum(lim(m_per), lim(-m_tr)))
    rule(found, Motion.periodic, lim(m_per))
    has_d = np.isfinite(dim)
    rule(
        has_d & (dim <= s.quasi_periodic_dimension_max),
        Motion.quasi_periodic,
        np.minimum(lim(-m_per), lim(-m_dim)),
    )
    rule(has_d, Motion.chaotic, np.minimum(lim(-m_per), lim(m_dim)))
    return motion, margin

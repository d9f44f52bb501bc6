"""Classification of a rotor's motion into the kinds of the seed paper's Fig. 4.

The symbols of Fig. 4: synchronous orbit (period ``T_s``), periodic orbit of period ``n T_s``
(subharmonic), synchronous orbit after a chaotic transient, quasi-periodic orbit, chaotic
behaviour; plus ``unsettled`` for an orbit still converging at the end of the record, and
``unbounded`` / ``failed`` for lanes the engine flagged. The decision uses every signal a run
has: the periodicity of the Poincare section (:func:`rotorjax._sections.find_period`), whether
its recurrence error is still shrinking (:func:`rotorjax._sections.settling_rate`), its
dimension, and the Lyapunov exponents (:func:`rotorjax.lyapunov`) with their sum rule. Every
threshold is a named field of :class:`ClassifierSettings`; every label comes with a margin
that combines the tests bearing on it, and with :class:`Flag` bits saying where those tests
disagree.
"""

from __future__ import annotations

import enum
import functools
import math
from typing import NamedTuple

import equinox as eqx
import numpy as np

from .._engine import Status


class Motion(enum.IntEnum):
    """The kind of motion of one rotor (the symbols of the seed paper's Fig. 4, and
    ``unsettled``: still converging at the end of the record, see :func:`classify`)."""

    synchronous = 1
    periodic = 2
    synchronous_after_chaotic_transient = 3
    quasi_periodic = 4
    chaotic = 5
    unbounded = 6
    failed = 7
    unsettled = 8


#: Motion code -> base label (``periodic`` becomes ``period-N`` in :func:`motion_label`).
MOTION_LABELS = {
    Motion.synchronous.value: "synchronous",
    Motion.periodic.value: "periodic",
    Motion.synchronous_after_chaotic_transient.value: "synchronous-after-chaotic-transient",
    Motion.quasi_periodic.value: "quasi-periodic",
    Motion.chaotic.value: "chaotic",
    Motion.unbounded.value: "unbounded",
    Motion.failed.value: "failed",
    Motion.unsettled.value: "unsettled",
}


class Flag(enum.IntFlag):
    """What a verdict of :func:`classify` is worth: bits of ``Analysis.flags``.

    - ``disagree``: the label's own tests disagree (a negative margin);
    - ``sum_rule``: the full spectrum misses the sum rule by more than ``sum_rule_tol`` (the
      exponents, and so the label, are not to be trusted: tighten the integration);
    - ``resolution``: the integration tolerance, not ``period_rtol``, set the tolerance of
      the period test (a loose ``rtol``): periods are resolved only to that tolerance;
    - ``shooting``: the label was settled by Newton shooting (an ``unsettled`` section whose
      candidate period converged to a stable periodic orbit).

    ``disagree`` and ``sum_rule`` make a verdict inconsistent (:data:`INCONSISTENT`); the
    others are information.
    """

    disagree = 1
    sum_rule = 2
    resolution = 4
    shooting = 8


#: The flags that make a verdict inconsistent (``Analysis.consistent`` is False).
INCONSISTENT = Flag.disagree | Flag.sum_rule

#: One sentence per flag, as shown by ``rotorjax simulate`` and :func:`flag_reasons`.
FLAG_REASONS = {
    Flag.disagree: "the label's own tests disagree (negative margin)",
    Flag.sum_rule: "the exponents miss the sum rule (sum - contraction beyond sum_rule_tol)",
    Flag.resolution: "the integration tolerance limits the period test's resolution",
    Flag.shooting: "settled by Newton shooting onto a stable periodic orbit",
}


def flag_reasons(flags) -> list[str]:
    """flag_reasons(flags) -> list of str

    The sentences of :data:`FLAG_REASONS` for the bits set in one lane's ``flags``."""
    f = int(flags)
    return [text for bit, text in FLAG_REASONS.items() if f & int(bit)]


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
    transient_chaos_threshold=0.02, quasi_periodic_dimension_max=1.5,
    quasi_periodic_dimension_min=0.5, settling_threshold=5e-5, sum_rule_tol=1e-4,
    resolution_factor=1.0)

    The thresholds of :func:`classify` (exponents and rates in units of ``1/tau``):

    - ``period_rtol``: the section recurs after ``n`` cycles when its relative recurrence
      error is at most this (the ``rtol`` of :func:`rotorjax._sections.find_period`). The
      test never asks for more than the integration can give: :func:`rotorjax.analyse` uses
      ``max(period_rtol, resolution_factor * resolution)`` per lane, with ``resolution`` the
      integrator's error scale relative to the recurrence scale
      (:func:`rotorjax._sections.integration_resolution`), and flags ``Flag.resolution``
      where the second term decides;
    - ``chaos_threshold``: a largest exponent above this is chaos. It must sit above the
      finite-time error of the estimate of a zero exponent (about ``1e-4``-``1e-3`` after
      1000-2000 recorded cycles) and below chaotic exponents (case (26) of the seed paper:
      about ``0.035``);
    - ``quasi_periodic_band``: a motion with no period is quasi-periodic when its largest
      exponent is within ``+-`` this of zero (a torus has a zero exponent); below ``-band``
      it is converging to a periodic orbit (``unsettled``);
    - ``transient_chaos_threshold``: a synchronous motion whose largest finite-time exponent
      over a window of the transient (``LyapunovResult.transient_max``) exceeds this came
      after a chaotic transient. It must sit above the transient growth seen on the way to a
      stable orbit (up to about ``0.014`` near case (26) of the seed paper, e.g. ``B0 = 0.045,
      B1 = 0.22``; ``0.003`` in case (26) with ``he = 0, hi = 0.05``; window 50 cycles) and
      below the values of a chaotic transient (``0.03``-``0.09``);
    - ``quasi_periodic_dimension_max``: without exponents, a section with no period and a
      correlation dimension up to this is a closed curve (quasi-periodic), above it chaos;
    - ``quasi_periodic_dimension_min``: a closed curve has dimension ~1; a section with no
      period and a dimension below this is not one (points still clustering onto a periodic
      orbit). With exponents it is a consistency test of a quasi-periodic label; without, it
      makes the label ``unsettled``;
    - ``settling_threshold``: a section whose recurrence error still shrinks faster than this
      rate (:func:`rotorjax._sections.settling_rate`, below ``-settling_threshold``) is still
      converging: ``unsettled``, not quasi-periodic. Tori and chaotic sets of the Fig. 4
      maps read ``|rate| <= 1.2e-5`` (2000 recorded cycles); the slowly converging period-3
      orbit at r = 3.5, he = 0.005, hi = 0.01, B0 = 0.02, B1 = 0.1 reads ``-1.9e-4``;
    - ``sum_rule_tol``: a full spectrum whose sum misses the contraction rate by more than
      this is flagged ``Flag.sum_rule`` (about ``1e-10`` at the default tolerances; a
      residual of this size is 5% of ``quasi_periodic_band``);
    - ``resolution_factor``: the safety factor on the integration resolution (see
      ``period_rtol``).

    Validated on construction (``ValueError`` naming the field).
    """

    period_rtol: float = eqx.field(default=1e-5, static=True)
    chaos_threshold: float = eqx.field(default=0.005, static=True)
    quasi_periodic_band: float = eqx.field(default=0.002, static=True)
    transient_chaos_threshold: float = eqx.field(default=0.02, static=True)
    quasi_periodic_dimension_max: float = eqx.field(default=1.5, static=True)
    quasi_periodic_dimension_min: float = eqx.field(default=0.5, static=True)
    settling_threshold: float = eqx.field(default=5e-5, static=True)
    sum_rule_tol: float = eqx.field(default=1e-4, static=True)
    resolution_factor: float = eqx.field(default=1.0, static=True)

    def __check_init__(self):
        for name in (
            "period_rtol",
            "chaos_threshold",
            "quasi_periodic_band",
            "transient_chaos_threshold",
            "quasi_periodic_dimension_max",
            "quasi_periodic_dimension_min",
            "settling_threshold",
            "sum_rule_tol",
            "resolution_factor",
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
        if self.quasi_periodic_dimension_min >= self.quasi_periodic_dimension_max:
            raise ValueError(
                f"quasi_periodic_dimension_min ({self.quasi_periodic_dimension_min}) must be "
                f"below quasi_periodic_dimension_max ({self.quasi_periodic_dimension_max})"
            )


class Verdict(NamedTuple):
    """The result of :func:`classify`: ``motion`` codes, ``margin`` and :class:`Flag` bits
    ``flags``, each of the batch shape."""

    motion: np.ndarray
    margin: np.ndarray
    flags: np.ndarray


def classify(
    period,
    residual,
    lyapunov_largest,
    transient_max,
    status,
    dimension,
    settings: ClassifierSettings | None = None,
    *,
    settling_rate=np.nan,
    sum_residual=np.nan,
    period_tolerance=None,
) -> Verdict:
    """classify(period, residual, lyapunov_largest, transient_max, status, dimension,
    settings=ClassifierSettings(), *, settling_rate=nan, sum_residual=nan,
    period_tolerance=None) -> Verdict(motion, margin, flags)

    Classify every lane (all inputs broadcast to the batch shape) into a :class:`Motion`,
    with the margin of the verdict and the :class:`Flag` bits that qualify it.

    **Arguments:** ``period`` and ``residual`` from :func:`rotorjax._sections.find_period`;
    ``lyapunov_largest`` and ``transient_max`` from :func:`rotorjax.lyapunov` (NaN when not
    computed); the engine ``status``; ``dimension`` from
    :func:`rotorjax._sections.section_dimension`; ``settling_rate`` from
    :func:`rotorjax._sections.settling_rate` at the candidate period (NaN: not measured);
    ``sum_residual`` of a full spectrum (NaN: none); ``period_tolerance``: the tolerance
    ``find_period`` was run with, per lane (``None``: ``settings.period_rtol``; larger where
    the integration cannot resolve ``period_rtol``, which sets ``Flag.resolution``).

    **Rules**, in order (the symbols of the seed paper's Fig. 4):

    1. status ``unbounded`` -> ``unbounded``; any other engine failure, or a section with no
       usable points (NaN residual) -> ``failed``;
    2. with a finite largest exponent ``l1``:

       - ``l1 > chaos_threshold`` -> ``chaotic``;
       - else a period ``n`` found: ``n = 1`` and ``transient_max > transient_chaos_threshold``
         -> ``synchronous_after_chaotic_transient``; ``n = 1`` -> ``synchronous``;
         ``n >= 2`` -> ``periodic`` (period ``n``);
       - else, ``l1 < -quasi_periodic_band`` or ``settling_rate < -settling_threshold`` ->
         ``unsettled``: no torus has a clearly negative exponent, and a recurrence error that
         still shrinks is an orbit still converging (onto a periodic orbit of a period the
         record does not resolve yet, as a rule). Two independent damped oscillators, e.g.
         the ``uncoupled`` and ``high_speed`` models, have no quasi-periodic attractor at all;
       - else -> ``quasi_periodic``;
    3. without exponents (``l1`` NaN), periodicity, settling and section dimension: a period
       ``n`` -> ``synchronous`` / ``periodic`` (a chaotic transient is then detected only if
       a finite ``transient_max`` is given); no period and a shrinking recurrence error, or a
       dimension below ``quasi_periodic_dimension_min`` -> ``unsettled``; no period and
       ``dimension <= quasi_periodic_dimension_max`` -> ``quasi_periodic``, above ->
       ``chaotic``; no period and no dimension -> ``failed`` (undecidable).

    **The margin** combines every test that bears on the label: each has a signed normalised
    distance to its threshold, positive on the side the label needs, and ``margin`` is the
    smallest of them:

    - periodicity: ``log10(period_tolerance / residual)`` in decades (``+`` periodic);
    - chaos: ``(l1 - chaos_threshold) / chaos_threshold`` (``+`` chaotic);
    - quasi-periodic band: ``(quasi_periodic_band - |l1|) / quasi_periodic_band``;
    - settling: ``(-rate - settling_threshold) / settling_threshold`` (``+`` converging);
      for ``unsettled`` with exponents, the better of this and the clearly-negative-exponent
      test ``(-l1 - band) / band`` (either shows convergence);
    - chaotic transient: ``(transient_max - t) / t``, ``t = transient_chaos_threshold``;
    - dimension: ``(d - d_max) / d_max`` (``+`` chaotic), and for a curve
      ``(d - d_min) / d_min`` (``+`` at least a curve).

    ``0`` is on a threshold, ``1`` is one decade (periodicity) or one threshold's worth (the
    others) away. A test that was not made (NaN input) does not limit the margin.
    ``unbounded`` and ``failed`` have a NaN margin; a section that recurs exactly (residual
    0, e.g. a rotor at rest) can give ``+inf``.

    **Inconsistent verdicts.** Where the tests disagree (negative margin: e.g. a chaotic
    exponent on a periodic section, or a quasi-periodic label on a section of dimension ~0)
    the label is the one the rules above give, in their order of evidence (a positive
    exponent over a recurring section over the rest): the label stays comparable across
    runs and with the paper's categories, and ``Flag.disagree`` marks it, as
    ``Flag.sum_rule`` marks exponents that miss the sum rule. ``rotorjax simulate`` prints
    the reason, ``atlas info`` counts such lanes, the Fig. 4 maps circle them.

    Returns a :class:`Verdict` ``(motion, margin, flags)``: int codes of :class:`Motion`,
    floats, and int :class:`Flag` bits.
    """
    s = ClassifierSettings() if settings is None else settings
    arrays = np.broadcast_arrays(
        np.asarray(period),
        np.asarray(residual, float),
        np.asarray(lyapunov_largest, float),
        np.asarray(transient_max, float),
        np.asarray(status),
        np.asarray(dimension, float),
        np.asarray(settling_rate, float),
        np.asarray(sum_residual, float),
        np.asarray(s.period_rtol if period_tolerance is None else period_tolerance, float),
    )
    period, residual, l1, tmax, status, dim, rate, sres, ptol = (np.array(a) for a in arrays)
    period = period.astype(int)

    with np.errstate(divide="ignore", invalid="ignore"):
        m_per = np.log10(ptol / residual)  # + periodic
        m_chaos = (l1 - s.chaos_threshold) / s.chaos_threshold  # + chaotic
        m_band = (s.quasi_periodic_band - np.abs(l1)) / s.quasi_periodic_band  # + in band
        m_neg = (-l1 - s.quasi_periodic_band) / s.quasi_periodic_band  # + clearly negative
        m_settle = (-rate - s.settling_threshold) / s.settling_threshold  # + converging
        m_tr = (tmax - s.transient_chaos_threshold) / s.transient_chaos_threshold  # + chaotic tr.
        m_dim = (dim - s.quasi_periodic_dimension_max) / s.quasi_periodic_dimension_max
        m_curve = (dim - s.quasi_periodic_dimension_min) / s.quasi_periodic_dimension_min
    # A test that was not made (NaN input) does not limit the margin (nor support a label).
    lim = lambda m: np.where(np.isnan(m), np.inf, m)
    sup = lambda m: np.where(np.isnan(m), -np.inf, m)
    low = lambda *ms: functools.reduce(np.minimum, [lim(m) for m in ms])

    has_l = np.isfinite(l1)
    has_t = np.isfinite(tmax)
    found = period >= 1
    chaos = has_l & (l1 > s.chaos_threshold)
    transient = has_t & (tmax > s.transient_chaos_threshold)
    settling = np.isfinite(rate) & (rate < -s.settling_threshold)

    motion = np.full(period.shape, Motion.failed.value, int)
    margin = np.full(period.shape, np.nan)
    decided = np.zeros(period.shape, bool)

    def rule(mask, code, m):
        nonlocal motion, margin, decided
        mask = mask & ~decided
        motion = np.where(mask, code, motion)
        margin = np.where(mask, m, margin)
        decided = decided | mask

    rule(status == Status.unbounded, Motion.unbounded, np.nan)
    rule(status != Status.ok, Motion.failed, np.nan)
    rule(np.isnan(residual), Motion.failed, np.nan)
    # 2. with exponents
    rule(has_l & chaos, Motion.chaotic, low(m_chaos, -m_per))
    not_chaos = low(m_per, -m_chaos)
    rule(
        has_l & found & (period == 1) & transient,
        Motion.synchronous_after_chaotic_transient,
        np.minimum(not_chaos, lim(m_tr)),
    )
    rule(has_l & found & (period == 1), Motion.synchronous, np.minimum(not_chaos, lim(-m_tr)))
    rule(has_l & found, Motion.periodic, not_chaos)
    converging = np.maximum(sup(m_neg), sup(m_settle))
    rule(
        has_l & ((l1 < -s.quasi_periodic_band) | settling),
        Motion.unsettled,
        np.minimum(low(-m_per, -m_chaos), converging),
    )
    rule(has_l, Motion.quasi_periodic, low(-m_per, -m_chaos, m_band, -m_settle, m_curve))
    # 3. without exponents
    rule(
        found & (period == 1) & transient,
        Motion.synchronous_after_chaotic_transient,
        low(m_per, m_tr),
    )
    rule(found & (period == 1), Motion.synchronous, low(m_per, -m_tr))
    rule(found, Motion.periodic, lim(m_per))
    has_d = np.isfinite(dim)
    rule(settling, Motion.unsettled, np.minimum(lim(-m_per), m_settle))
    rule(has_d & (dim < s.quasi_periodic_dimension_min), Motion.unsettled, low(-m_per, -m_curve))
    rule(
        has_d & (dim <= s.quasi_periodic_dimension_max),
        Motion.quasi_periodic,
        low(-m_per, -m_dim, m_curve, -m_settle),
    )
    rule(has_d, Motion.chaotic, low(-m_per, m_dim))

    flags = np.zeros(period.shape, int)
    flags |= np.where(margin < 0, int(Flag.disagree), 0)
    flags |= np.where(np.abs(sres) > s.sum_rule_tol, int(Flag.sum_rule), 0)
    limited = (ptol > s.period_rtol) & (status == Status.ok)
    flags |= np.where(limited, int(Flag.resolution), 0)
    return Verdict(motion, margin, flags)

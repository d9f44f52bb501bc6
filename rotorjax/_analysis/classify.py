"""Classification of a rotor's motion into the kinds of the seed paper's Fig. 4.

The symbols of Fig. 4: synchronous orbit (period ``T_s``), periodic orbit of period ``n T_s``
(subharmonic), synchronous orbit after a chaotic transient, quasi-periodic orbit, chaotic
behaviour; plus ``unsettled`` for an orbit still converging at the end of the record, and
``unbounded`` / ``failed`` for lanes the engine flagged. The decision uses every signal a run
has: the periodicity of the Poincare section (:func:`rotorjax.find_period`), whether
its recurrence error is still shrinking (:func:`rotorjax._analysis.sections.settling_rate`), its
dimension, and the Lyapunov exponents (:func:`rotorjax.lyapunov`) with their sum rule. Every
threshold is a named field of :class:`ClassifierSettings`; every label comes with a margin
that combines the tests bearing on it, and with :class:`Flag` bits saying where those tests
disagree.

The decision reads one signal at a time: each test's margin has its own function
(``_periodicity_margin``, ``_exponent_margins``, ``_settling_margin``, ``_transient_margin``,
``_dimension_margins``), and the rules run in three groups in their order of evidence
(``_engine_rules``, ``_exponent_rules``, ``_section_rules``), the first rule that holds
deciding a lane.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from typing import NamedTuple

import equinox as eqx
import numpy as np

from .._engine import Status


class Motion(enum.IntEnum):
    """The codes of the kinds of motion a rotor can settle to, as :func:`classify` gives them.

    The symbols of the seed paper's Fig. 4 (``synchronous``, ``periodic`` (period ``n T_s``,
    ``n >= 2``), ``synchronous_after_chaotic_transient``, ``quasi_periodic``, ``chaotic``),
    ``unsettled`` (still converging at the end of the record), and ``unbounded`` /
    ``failed`` for lanes the engine flagged. :func:`motion_label` names them.
    """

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
    """The bits that qualify a verdict of :func:`classify`, as in ``Analysis.flags``.

    - ``disagree``: the label's own tests disagree (a negative margin);
    - ``sum_rule``: the full spectrum misses the sum rule by more than ``sum_rule_tol`` (the
      exponents, and so the label, are not to be trusted: tighten the integration);
    - ``resolution``: the integration tolerance, not ``period_rtol``, set the tolerance of
      the period test (a loose ``rtol``): periods are resolved only to that tolerance;
    - ``shooting``: the label was settled by Newton shooting (an ``unsettled`` section whose
      candidate period converged to a stable periodic orbit);
    - ``tolerance``: the label moved with the integration tolerance and did not settle
      within the tolerances checked (:class:`rotorjax.ToleranceCheck`): it is the
      tightest run's, and a property of the tolerance as much as of the rotor;
    - ``tolerance_tightened``: the label at the requested tolerance differed from a tighter
      run's; the label given is the one two tighter runs agree on.

    ``disagree``, ``sum_rule`` and ``tolerance`` make a verdict inconsistent
    (:data:`INCONSISTENT`); the others are information.
    """

    disagree = 1
    sum_rule = 2
    resolution = 4
    shooting = 8
    tolerance = 16
    tolerance_tightened = 32


#: The flags that make a verdict inconsistent (``Analysis.consistent`` is False).
INCONSISTENT = Flag.disagree | Flag.sum_rule | Flag.tolerance

#: One sentence per flag, as shown by ``rotorjax simulate`` and :func:`flag_reasons`.
FLAG_REASONS = {
    Flag.disagree: "the label's own tests disagree (negative margin)",
    Flag.sum_rule: "the exponents miss the sum rule (sum - contraction beyond sum_rule_tol)",
    Flag.resolution: "the integration tolerance limits the period test's resolution",
    Flag.shooting: "settled by Newton shooting onto a stable periodic orbit",
    Flag.tolerance: "the label moves with the integration tolerance (three tolerances, "
    "three verdicts): not converged",
    Flag.tolerance_tightened: "the label is the one two tighter integrations agree on (the "
    "requested tolerance reached another)",
}


def flag_reasons(flags) -> list[str]:
    """The sentences that explain one lane's flags, to print beside its label.

    **Arguments:** ``flags``: one lane's :class:`Flag` bits (an int).

    **Returns:** the sentences of :data:`FLAG_REASONS` for the bits set, in bit order."""
    f = int(flags)
    return [text for bit, text in FLAG_REASONS.items() if f & int(bit)]


def motion_label(code, period=0) -> str:
    """The printed label of one motion code, as atlases, tables and the CLI show it.

    **Arguments:** ``code``: a :class:`Motion` code; ``period``: its period (used by
    ``periodic`` only).

    **Returns:** ``synchronous``, ``period-N`` (``N = period``),
    ``synchronous-after-chaotic-transient``, ``quasi-periodic``, ``chaotic``, ``unbounded``,
    ``failed`` or ``unsettled``.

    **Raises:** ``ValueError`` for an unknown code, or a ``periodic`` code with a period
    below 2.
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
    """The printed labels of a batch of motion codes: :func:`motion_label` elementwise.

    **Arguments:** ``codes``, ``periods``: arrays that broadcast together.

    **Returns:** an array of ``str`` of the broadcast shape.

    **Raises:** ``ValueError`` as :func:`motion_label`.
    """
    codes, periods = np.broadcast_arrays(np.asarray(codes), np.asarray(periods))
    out = [motion_label(c, p) for c, p in zip(codes.ravel(), periods.ravel(), strict=True)]
    return np.asarray(out, dtype=object).reshape(codes.shape).astype(str)


class ClassifierSettings(eqx.Module):
    """The thresholds :func:`classify` decides by, one named field each.

    The fields (exponents and rates in units of ``1/tau``):

    - ``period_rtol``: the section recurs after ``n`` cycles when its relative recurrence
      error is at most this (the ``rtol`` of :func:`rotorjax.find_period`). The
      test never asks for more than the integration can give: :func:`rotorjax.analyse` uses
      ``max(period_rtol, resolution_factor * resolution)`` per lane, with ``resolution`` the
      integrator's error scale relative to the recurrence scale
      (:func:`rotorjax._analysis.sections.integration_resolution`), and flags ``Flag.resolution``
      where the second term decides;
    - ``significance``: ``z``, how many standard errors an exponent must be from zero to
      count as non-zero. With the standard error ``s`` of the largest exponent ``l1``
      (:attr:`rotorjax.LyapunovResult.stderr`, batch means of the record itself), the chaos
      threshold is ``max(chaos_threshold, z s)`` and the quasi-periodic band
      ``max(quasi_periodic_band, z s)``: chaos needs ``l1`` significantly positive, a torus
      ``|l1|`` within ``z s`` of zero (or within the band). ``3``: a one-sided false alarm
      of about 0.1% for a normal estimate; the chaotic set of issue 34 (``r = 3.5, he =
      0.05, hi = 0, B0 = 0.08, B1 = 0.14``, ``l1 = 0.0031``, 2000-cycle scatter ``5e-4``)
      is 6 standard errors above zero. Without a standard error (NaN) the fixed thresholds
      alone decide;
    - ``chaos_threshold``: the floor of the chaos threshold: a largest exponent must exceed
      it, and ``z`` standard errors, to be chaos. It guards against a standard error that
      is too small (a record too short to show the scatter) and must sit below chaotic
      exponents (case (26) of the seed paper: about ``0.035``; the issue-34 set above:
      ``0.0031``) and above the bias of a finite-time estimate of a zero exponent (about
      ``1e-4`` after 2000 recorded cycles);
    - ``quasi_periodic_band``: the floor of the quasi-periodic band: a motion with no period
      is quasi-periodic when its largest exponent is within ``+-max(band, z s)`` of zero (a
      torus has a zero exponent); below it is converging to a periodic orbit
      (``unsettled``);
    - ``transient_chaos_threshold``: a synchronous motion whose transient's largest
      finite-time growth of the whole tangent space (``LyapunovResult.transient_max``,
      independent of coordinates and tangent seed) exceeds this came after a chaotic
      transient. (``transient_max`` is ``log sigma_max`` of a window's propagator per unit
      time, from the full tangent basis.) Measured on the three Fig. 4 grids (252 rotors
      from rest, 1000 transient + 200 recorded cycles, window 50, rtol 1e-8): the 172
      period-1 lanes read -0.022 to 0.089, and the widest gap between 0.005 and 0.08 lies
      between 0.0319 and 0.0398
      (22% wide; the next is 15%); the threshold sits in it, so that the 22 lanes above
      (4 of Fig. 4a, 1 of 4b, 17 of 4c) are 14% or more above it and the rest 9% or more
      below. The old measure, the growth of one tangent vector, had no gap there (issue 34:
      plain synchronous points to 0.0189, the first "after transient" at 0.0204, one point
      0.0105-0.0231 over 12 seeds). A synchronous approach reads more than that vector did
      (the growth of the best direction, not of the one the seed gave);
    - ``quasi_periodic_dimension_max``: without exponents, a section with no period and a
      correlation dimension up to this is a closed curve (quasi-periodic), above it chaos;
    - ``quasi_periodic_dimension_min``: a closed curve has dimension ~1; a section with no
      period and a dimension below this is not one (points still clustering onto a periodic
      orbit). With exponents it is a consistency test of a quasi-periodic label; without, it
      makes the label ``unsettled``;
    - ``settling_threshold``: a section whose recurrence error still shrinks faster than this
      rate (:func:`rotorjax._analysis.sections.settling_rate`, below
      ``-settling_threshold``) is still converging: ``unsettled``, not quasi-periodic. Tori
      and chaotic sets of the Fig. 4 maps read ``|rate| <= 1.2e-5`` (2000 recorded cycles);
      the slowly converging period-3 orbit at r = 3.5, he = 0.005, hi = 0.01, B0 = 0.02,
      B1 = 0.1 reads ``-1.9e-4``;
    - ``sum_rule_tol``: a full spectrum whose sum misses the contraction rate by more than
      this is flagged ``Flag.sum_rule`` (about ``1e-10`` at the default tolerances; a
      residual of this size is 5% of ``quasi_periodic_band``);
    - ``resolution_factor``: the safety factor on the integration resolution (see
      ``period_rtol``).

    **Raises:** ``ValueError`` naming the field when one is not a positive finite number,
    when ``quasi_periodic_band > chaos_threshold``, or when
    ``quasi_periodic_dimension_min >= quasi_periodic_dimension_max``.
    """

    period_rtol: float = eqx.field(default=1e-5, static=True)
    significance: float = eqx.field(default=3.0, static=True)
    chaos_threshold: float = eqx.field(default=0.002, static=True)
    quasi_periodic_band: float = eqx.field(default=0.002, static=True)
    transient_chaos_threshold: float = eqx.field(default=0.035, static=True)
    quasi_periodic_dimension_max: float = eqx.field(default=1.5, static=True)
    quasi_periodic_dimension_min: float = eqx.field(default=0.5, static=True)
    settling_threshold: float = eqx.field(default=5e-5, static=True)
    sum_rule_tol: float = eqx.field(default=1e-4, static=True)
    resolution_factor: float = eqx.field(default=1.0, static=True)

    def __check_init__(self):
        for name in (f.name for f in dataclasses.fields(self)):  # every one a threshold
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
    """The verdict of :func:`classify` on every lane: ``motion`` codes, ``margin`` and
    :class:`Flag` bits ``flags``, each of the batch shape."""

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
    lyapunov_stderr=np.nan,
) -> Verdict:
    """Tell the kind of motion of every lane from what its run measured (Fig. 4's symbols).

    All inputs broadcast to the batch shape; each lane gets a :class:`Motion`, the margin of
    the verdict and the :class:`Flag` bits that qualify it.

    **Arguments:**

    - ``period``, ``residual``: from :func:`rotorjax.find_period`;
    - ``lyapunov_largest``, ``transient_max``: from :func:`rotorjax.lyapunov` (NaN when not
      computed);
    - ``status``: the engine's :class:`~rotorjax.Status` codes;
    - ``dimension``: from :func:`rotorjax.section_dimension`;
    - ``settings``: the thresholds (:class:`ClassifierSettings`; ``None``: the defaults);
    - ``settling_rate``: from :func:`rotorjax._analysis.sections.settling_rate` at the
      candidate period (NaN: not measured);
    - ``sum_residual``: of a full spectrum (NaN: none);
    - ``period_tolerance``: the tolerance ``find_period`` was run with, per lane (``None``:
      ``settings.period_rtol``; larger where the integration cannot resolve ``period_rtol``,
      which sets ``Flag.resolution``);
    - ``lyapunov_stderr``: the standard error of ``lyapunov_largest``
      (:attr:`rotorjax.LyapunovResult.stderr`; NaN: unknown, the fixed thresholds decide).

    **Returns:** a :class:`Verdict` ``(motion, margin, flags)``: int codes of
    :class:`Motion`, floats, and int :class:`Flag` bits, each of the batch shape.

    **Raises:** ``ValueError`` when the inputs do not broadcast together.

    **Rules**, in order (the symbols of the seed paper's Fig. 4):

    1. status ``unbounded`` -> ``unbounded``; any other engine failure, or a section with no
       usable points (NaN residual) -> ``failed``;
    2. with a finite largest exponent ``l1`` of standard error ``s``, the chaos threshold
       ``c = max(chaos_threshold, z s)`` and the band ``b = max(quasi_periodic_band, z s)``
       (``z = significance``; ``s`` NaN counts as 0):

       - ``l1 > c`` -> ``chaotic`` (significantly positive, and above the floor);
       - else a period ``n`` found: ``n = 1`` and ``transient_max > transient_chaos_threshold``
         -> ``synchronous_after_chaotic_transient``; ``n = 1`` -> ``synchronous``;
         ``n >= 2`` -> ``periodic`` (period ``n``);
       - else, ``l1 < -b`` or ``settling_rate < -settling_threshold`` ->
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
    - chaos: ``(l1 - c) / c`` (``+`` chaotic); where the statistic decides (``c = z s``)
      this is ``l1 / (z s) - 1``: ``0`` at ``z`` standard errors, ``1`` at ``2 z``;
    - quasi-periodic band: ``(b - |l1|) / b``, in the same units;
    - settling: ``(-rate - settling_threshold) / settling_threshold`` (``+`` converging);
      for ``unsettled`` with exponents, the better of this and the clearly-negative-exponent
      test ``(-l1 - b) / b`` (either shows convergence);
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
    """
    s = ClassifierSettings() if settings is None else settings
    x = _lanes(
        period, residual, lyapunov_largest, transient_max, status, dimension,
        settling_rate, sum_residual,
        s.period_rtol if period_tolerance is None else period_tolerance, lyapunov_stderr,
    )  # fmt: skip
    m = _margins(x, s)
    rules = _Rules(x.period.shape)
    _engine_rules(rules, x)
    _exponent_rules(rules, x, m, s)
    _section_rules(rules, x, m, s)
    return Verdict(rules.motion, rules.margin, _flags(x, rules.margin, s))


class _Lanes(NamedTuple):
    """The inputs of :func:`classify`, broadcast to the batch shape (``l1``: the largest
    exponent, ``tmax``: the transient's largest, ``dim``: the section's dimension, ``rate``:
    its settling rate, ``sres``: the sum-rule residual, ``ptol``: the period test's
    tolerance, ``se``: the standard error of ``l1``)."""

    period: np.ndarray
    residual: np.ndarray
    l1: np.ndarray
    tmax: np.ndarray
    status: np.ndarray
    dim: np.ndarray
    rate: np.ndarray
    sres: np.ndarray
    ptol: np.ndarray
    se: np.ndarray


def _lanes(period, residual, l1, tmax, status, dim, rate, sres, ptol, se) -> _Lanes:
    arrays = np.broadcast_arrays(
        np.asarray(period),
        np.asarray(residual, float),
        np.asarray(l1, float),
        np.asarray(tmax, float),
        np.asarray(status),
        np.asarray(dim, float),
        np.asarray(rate, float),
        np.asarray(sres, float),
        np.asarray(ptol, float),
        np.asarray(se, float),
    )
    x = _Lanes(*(np.array(a) for a in arrays))
    return x._replace(period=x.period.astype(int))


class _Margins(NamedTuple):
    """Every test's signed normalised distance to its threshold, positive on the side its
    name says (see :func:`classify`); NaN where the test was not made."""

    periodic: np.ndarray
    chaotic: np.ndarray
    in_band: np.ndarray  # the largest exponent within the quasi-periodic band
    negative: np.ndarray  # the largest exponent clearly negative
    converging: np.ndarray  # the recurrence error still shrinking
    transient: np.ndarray  # a chaotic transient
    dimension: np.ndarray  # above the dimension of a curve: chaotic
    curve: np.ndarray  # at least a curve


def _periodicity_margin(x: _Lanes) -> np.ndarray:
    """The period test, in decades: ``log10(period_tolerance / residual)``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log10(x.ptol / x.residual)


def exponent_thresholds(l1_stderr, s: ClassifierSettings):
    """The chaos threshold and the quasi-periodic band of lanes whose largest exponent has
    the standard error ``l1_stderr``: ``max(floor, significance * stderr)`` each (the floor
    alone where the standard error is NaN).

    **Arguments:** ``l1_stderr``: an array of standard errors; ``s``: the settings.

    **Returns:** ``(chaos, band)``, arrays of the shape of ``l1_stderr``."""
    zs = s.significance * np.nan_to_num(np.asarray(l1_stderr, float), nan=0.0)
    return np.maximum(s.chaos_threshold, zs), np.maximum(s.quasi_periodic_band, zs)


def _exponent_margins(x: _Lanes, s: ClassifierSettings):
    """The largest exponent against the chaos threshold and the quasi-periodic band, both
    in units of themselves (``z`` standard errors where the statistic decides):
    ``(chaotic, in_band, negative)``."""
    c, b = exponent_thresholds(x.se, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        chaotic = (x.l1 - c) / c
        in_band = (b - np.abs(x.l1)) / b
        negative = (-x.l1 - b) / b
    return chaotic, in_band, negative


def _settling_margin(x: _Lanes, s: ClassifierSettings) -> np.ndarray:
    """The settling rate against ``-settling_threshold`` (``+``: still converging)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return (-x.rate - s.settling_threshold) / s.settling_threshold


def _transient_margin(x: _Lanes, s: ClassifierSettings) -> np.ndarray:
    """The transient's largest exponent against ``transient_chaos_threshold``."""
    t = s.transient_chaos_threshold
    with np.errstate(divide="ignore", invalid="ignore"):
        return (x.tmax - t) / t


def _dimension_margins(x: _Lanes, s: ClassifierSettings):
    """The section's dimension against a curve's bounds: ``(dimension, curve)``."""
    d_max, d_min = s.quasi_periodic_dimension_max, s.quasi_periodic_dimension_min
    with np.errstate(divide="ignore", invalid="ignore"):
        return (x.dim - d_max) / d_max, (x.dim - d_min) / d_min


def _margins(x: _Lanes, s: ClassifierSettings) -> _Margins:
    chaotic, in_band, negative = _exponent_margins(x, s)
    dimension, curve = _dimension_margins(x, s)
    return _Margins(
        periodic=_periodicity_margin(x),
        chaotic=chaotic,
        in_band=in_band,
        negative=negative,
        converging=_settling_margin(x, s),
        transient=_transient_margin(x, s),
        dimension=dimension,
        curve=curve,
    )


# A test that was not made (NaN input) does not limit the margin (nor support a label).
def _limit(m):
    return np.where(np.isnan(m), np.inf, m)


def _support(m):
    return np.where(np.isnan(m), -np.inf, m)


def _lowest(*ms):
    return functools.reduce(np.minimum, [_limit(m) for m in ms])


class _Rules:
    """The verdicts so far: the first rule whose mask holds decides a lane."""

    def __init__(self, shape):
        self.motion = np.full(shape, Motion.failed.value, int)
        self.margin = np.full(shape, np.nan)
        self.decided = np.zeros(shape, bool)

    def rule(self, mask, code, margin):
        mask = mask & ~self.decided
        self.motion = np.where(mask, code, self.motion)
        self.margin = np.where(mask, margin, self.margin)
        self.decided = self.decided | mask


def _engine_rules(rules: _Rules, x: _Lanes):
    """Rule 1: lanes the engine flagged, and sections with no usable points."""
    rules.rule(x.status == Status.unbounded, Motion.unbounded, np.nan)
    rules.rule(x.status != Status.ok, Motion.failed, np.nan)
    rules.rule(np.isnan(x.residual), Motion.failed, np.nan)


def _exponent_rules(rules: _Rules, x: _Lanes, m: _Margins, s: ClassifierSettings):
    """Rule 2: lanes with a finite largest exponent."""
    has_l = np.isfinite(x.l1)
    found = x.period >= 1
    transient = np.isfinite(x.tmax) & (x.tmax > s.transient_chaos_threshold)
    settling = np.isfinite(x.rate) & (x.rate < -s.settling_threshold)
    c, b = exponent_thresholds(x.se, s)
    chaos = has_l & (x.l1 > c)
    rules.rule(has_l & chaos, Motion.chaotic, _lowest(m.chaotic, -m.periodic))
    not_chaos = _lowest(m.periodic, -m.chaotic)
    rules.rule(
        has_l & found & (x.period == 1) & transient,
        Motion.synchronous_after_chaotic_transient,
        np.minimum(not_chaos, _limit(m.transient)),
    )
    rules.rule(
        has_l & found & (x.period == 1),
        Motion.synchronous,
        np.minimum(not_chaos, _limit(-m.transient)),
    )
    rules.rule(has_l & found, Motion.periodic, not_chaos)
    converging = np.maximum(_support(m.negative), _support(m.converging))
    rules.rule(
        has_l & ((x.l1 < -b) | settling),
        Motion.unsettled,
        np.minimum(_lowest(-m.periodic, -m.chaotic), converging),
    )
    rules.rule(
        has_l,
        Motion.quasi_periodic,
        _lowest(-m.periodic, -m.chaotic, m.in_band, -m.converging, m.curve),
    )


def _section_rules(rules: _Rules, x: _Lanes, m: _Margins, s: ClassifierSettings):
    """Rule 3: without exponents, periodicity, settling and the section's dimension."""
    found = x.period >= 1
    transient = np.isfinite(x.tmax) & (x.tmax > s.transient_chaos_threshold)
    settling = np.isfinite(x.rate) & (x.rate < -s.settling_threshold)
    rules.rule(
        found & (x.period == 1) & transient,
        Motion.synchronous_after_chaotic_transient,
        _lowest(m.periodic, m.transient),
    )
    rules.rule(found & (x.period == 1), Motion.synchronous, _lowest(m.periodic, -m.transient))
    rules.rule(found, Motion.periodic, _limit(m.periodic))
    has_d = np.isfinite(x.dim)
    rules.rule(settling, Motion.unsettled, np.minimum(_limit(-m.periodic), m.converging))
    rules.rule(
        has_d & (x.dim < s.quasi_periodic_dimension_min),
        Motion.unsettled,
        _lowest(-m.periodic, -m.curve),
    )
    rules.rule(
        has_d & (x.dim <= s.quasi_periodic_dimension_max),
        Motion.quasi_periodic,
        _lowest(-m.periodic, -m.dimension, m.curve, -m.converging),
    )
    rules.rule(has_d, Motion.chaotic, _lowest(-m.periodic, m.dimension))


def _flags(x: _Lanes, margin, s: ClassifierSettings):
    """The :class:`Flag` bits of every lane's verdict."""
    flags = np.zeros(x.period.shape, int)
    flags |= np.where(margin < 0, int(Flag.disagree), 0)
    flags |= np.where(np.abs(x.sres) > s.sum_rule_tol, int(Flag.sum_rule), 0)
    limited = (x.ptol > s.period_rtol) & (x.status == Status.ok)
    flags |= np.where(limited, int(Flag.resolution), 0)
    return flags

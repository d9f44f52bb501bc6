"""Poincare sections: minimal period, spread and dimension of the stroboscopic points.

The section of a forced rotor is its state at ``tau = 2 pi k`` (what :func:`rotorjax.simulate`
returns as ``Trajectory.section``). A periodic motion of period ``n T_s`` shows ``n`` distinct
points, a quasi-periodic one a closed invariant curve, a chaotic one a fractal cloud: the kinds
of motion of the seed paper's Fig. 4, read from its Poincare sections (section 4, Figs. 5e-f,
7 and 10).

Every function takes sections of shape ``(..., K, n)`` (any leading batch axes, ``K`` points
of an ``n``-dimensional state) and returns one value per lane. A lane with a NaN anywhere in
its section (a lane the engine flagged) gets period 0 and NaN residual, spread and dimension.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._engine import bucket_width
from .._io import check_memory

#: Relative floor of the recurrence scale of :func:`find_period`: a period-1 section has no
#: spread, so its recurrence error is measured against this fraction of the orbit's magnitude.
PERIOD_FLOOR = 1e-2
#: Relative floor of the length scale of :func:`section_dimension` (small: a small invariant
#: curve must keep its shape; a synchronous section's integration noise stays far below it).
DIMENSION_FLOOR = 1e-4
#: Absolute floor of the recurrence scale (a section resting at the origin).
PERIOD_ATOL = 1e-12


def _as_sections(section) -> np.ndarray:
    x = np.asarray(section, dtype=float)
    if x.ndim < 2:
        raise ValueError(
            f"section must have shape (..., K, n) (K points of an n-dimensional state), "
            f"got shape {x.shape}"
        )
    if x.shape[-2] == 0:
        raise ValueError(f"section has no points (shape {x.shape}): record at least one cycle")
    return x


def section_spread(section) -> np.ndarray:
    """The extent of the section points: how far a motion is from synchronous.

    The largest peak-to-peak range of one state component over the ``K`` points (the side of
    the bounding box in the max-norm).

    **Arguments:** ``section``: the sections ``(..., K, n)``.

    **Returns:** the spread ``(...,)``: about zero for a synchronous motion; NaN for a lane
    with a NaN point (and for ``K = 0``).

    **Raises:** ``ValueError`` when ``section`` has fewer than 2 axes.
    """
    x = _as_sections(section)
    if x.shape[-2] == 0:
        return np.full(x.shape[:-2], np.nan)
    return np.max(np.max(x, axis=-2) - np.min(x, axis=-2), axis=-1)


def recurrence_scale(section, floor: float = PERIOD_FLOOR, atol: float = PERIOD_ATOL):
    """The length a section's recurrences are measured against, one per lane ``(...,)``.

    The length that :func:`find_period` and :func:`section_dimension` measure distances
    against: ``spread + floor * magnitude + atol``, with ``spread`` from
    :func:`section_spread` and ``magnitude`` the largest max-norm of a section point.
    """
    x = _as_sections(section)
    magnitude = np.max(np.abs(x), axis=(-2, -1)) if x.shape[-2] else np.nan
    return section_spread(x) + floor * magnitude + atol


def integration_resolution(section, rtol: float, atol: float, floor: float = PERIOD_FLOOR):
    """How finely a period test can resolve a section integrated at ``rtol``, ``atol``.

    Returns ``(...,)``: the smallest recurrence error :func:`find_period` can resolve in a
    section integrated at tolerances ``rtol``, ``atol``: the solver's error scale at the
    section's magnitude, ``rtol * magnitude + atol``, relative to the recurrence scale
    (:func:`recurrence_scale`). A period test asked for less than this reads integration
    error as the lack of a period (a synchronous orbit integrated at ``rtol = 1e-5`` recurs
    only to ``~1e-4`` of its scale).
    """
    x = _as_sections(section)
    magnitude = np.max(np.abs(x), axis=(-2, -1)) if x.shape[-2] else np.nan
    return (rtol * magnitude + atol) / recurrence_scale(x, floor)


def _check_max_period(max_period) -> int:
    if isinstance(max_period, bool) or not isinstance(max_period, int | np.integer):
        raise ValueError(f"max_period must be a positive integer, got {max_period!r}")
    if max_period < 1:
        raise ValueError(f"max_period must be a positive integer, got {max_period!r}")
    return int(max_period)


def _testable(x: np.ndarray, max_period) -> int:
    """The shifts worth computing: up to ``max_period`` and ``K // 2`` (at least 1)."""
    return max(1, min(_check_max_period(max_period), x.shape[-2] // 2))


def recurrence_errors(section, max_period: int = 32, floor: float = PERIOD_FLOOR):
    """How far the section is from recurring after each shift: ``errors (..., max_period)``.

    ``errors[..., n-1] = max_k |x_{k+n} - x_k|_inf / scale`` for ``n = 1..max_period``, over
    all available pairs, with ``scale`` from :func:`recurrence_scale`. A shift ``n`` is only
    tested when every phase of the cycle recurs at least once (``K >= 2 n``); others are
    ``inf``. NaN for a lane with a NaN point.
    """
    x = _as_sections(section)
    _check_max_period(max_period)
    K = x.shape[-2]
    scale = recurrence_scale(x, floor)
    check_memory("max_period", "the recurrence errors", 8.0 * x[..., 0, 0].size * max_period)
    errs = np.full((*x.shape[:-2], int(max_period)), np.inf)
    for n in range(1, min(int(max_period), K // 2) + 1):
        d = np.max(np.abs(x[..., n:, :] - x[..., :-n, :]), axis=(-2, -1))
        errs[..., n - 1] = d / scale
    bad = ~np.all(np.isfinite(x), axis=(-2, -1))
    errs[bad] = np.nan
    return errs


def _check_rtol(rtol) -> np.ndarray:
    r = np.asarray(rtol, dtype=float) if not isinstance(rtol, bool) else np.asarray(np.nan)
    if r.size == 0 or not np.all(np.isfinite(r) & (r > 0)):
        raise ValueError(f"rtol must be a positive finite number (or array of them), got {rtol!r}")
    return r


def _check_floor(floor) -> float:
    if not (isinstance(floor, int | float) and math.isfinite(floor) and floor >= 0):
        raise ValueError(f"floor must be a finite number >= 0, got {floor!r}")
    return floor


def find_period(section, max_period: int = 32, rtol=1e-5, floor: float = PERIOD_FLOOR):
    """The minimal period of a Poincare section, in forcing cycles: ``T = n T_s``.

    The smallest ``n`` in ``1..max_period`` (and ``K >= 2 n``) whose relative recurrence
    error (see :func:`recurrence_errors`) is at most ``rtol``.

    **Arguments:**

    - ``section``: the stroboscopic sections ``(..., K, n)``;
    - ``max_period``: the largest period tested (a positive integer);
    - ``rtol``: the tolerance of the recurrence error: a number, or an array broadcasting
      against the batch shape (one tolerance per lane);
    - ``floor``: the relative floor of the recurrence scale (>= 0).

    **Returns:** ``(period, residual)``: ``period (...,)`` (int; ``0`` when there is none)
    and ``residual (...,)``, the recurrence error of the period found, or the smallest error
    over all tested shifts when none was found (how far the section is from periodic: the
    margin of the periodicity test). NaN sections give period 0 and residual NaN.

    **Raises:** ``ValueError`` for a bad ``max_period``, ``rtol``, ``floor`` or section shape.

    The recurrence error is ``max_k |x_{k+n} - x_k|_inf`` over the section, relative to the
    section's spread plus ``floor`` times its magnitude (the floor makes a synchronous
    section, whose spread is only the integration error, measurable). Section 4 of the seed
    paper (the periods ``T = n T_s`` of its Figs. 4 and 6).
    """
    rtol, floor = _check_rtol(rtol), _check_floor(floor)
    # shifts beyond K // 2 are never tested: no need to hold them (max_period may be huge)
    x = _as_sections(section)
    return _period_of(recurrence_errors(x, _testable(x, max_period), floor), rtol)


def _period_of(errs, rtol):
    """:func:`find_period` of the recurrence errors ``errs`` and the checked ``rtol``."""
    if errs.shape[-1] == 0:
        return np.zeros(errs.shape[:-1], int), np.full(errs.shape[:-1], np.nan)
    ok = errs <= rtol[..., None]
    found = np.any(ok, axis=-1)
    first = np.argmax(ok, axis=-1)
    period = np.where(found, first + 1, 0)
    with np.errstate(invalid="ignore"):
        best = np.min(np.where(np.isnan(errs), np.inf, errs), axis=-1)
    at_first = np.take_along_axis(errs, first[..., None], axis=-1)[..., 0]
    residual = np.where(found, at_first, best)
    nan_lane = np.any(np.isnan(errs), axis=-1)
    residual = np.where(nan_lane | ~np.isfinite(residual), np.nan, residual)
    return period.astype(int), residual


#: A shift whose recurrence error is within this factor of the smallest one is a candidate
#: period (:func:`candidate_period`): the smallest such shift is taken, so a period's
#: multiples, which recur as well, do not win on noise.
CANDIDATE_FACTOR = 1.5


def candidate_period(section, max_period: int = 32, floor: float = PERIOD_FLOOR) -> np.ndarray:
    """The period a section that has not settled comes closest to, one per lane ``(...,)``.

    The shift that comes closest to a recurrence: the smallest ``n`` whose recurrence error
    (:func:`recurrence_errors`) is within ``CANDIDATE_FACTOR`` of the smallest error. It is
    the period a section that has not yet settled is converging to (if it converges to a
    periodic orbit at all); 0 for a lane with a NaN point.
    """
    x = _as_sections(section)
    return _candidate_of(recurrence_errors(x, _testable(x, max_period), floor))


def _candidate_of(errs):
    """:func:`candidate_period` of the recurrence errors ``errs``."""
    if errs.shape[-1] == 0:
        return np.zeros(errs.shape[:-1], int)
    with np.errstate(invalid="ignore"):
        clean = np.where(np.isnan(errs), np.inf, errs)
        best = np.min(clean, axis=-1, keepdims=True)
        close = np.isfinite(clean) & (clean <= CANDIDATE_FACTOR * best)
    out = np.where(np.any(close, axis=-1), np.argmax(close, axis=-1) + 1, 0)
    return np.where(np.any(np.isnan(errs), axis=-1), 0, out).astype(int)


def read_periods(section, max_period: int = 32, rtol=1e-5, floor: float = PERIOD_FLOOR):
    """:func:`find_period` and :func:`candidate_period` of the same section from one pass
    over its recurrence errors: ``(period, residual, candidate)``, ``candidate`` 0 where a
    period was found."""
    rtol, floor = _check_rtol(rtol), _check_floor(floor)
    x = _as_sections(section)
    errs = recurrence_errors(x, _testable(x, max_period), floor)
    period, residual = _period_of(errs, rtol)
    return period, residual, np.where(period > 0, 0, _candidate_of(errs))


def settling_rate(section, periods) -> np.ndarray:
    """How fast a section still converges onto a recurrence: ``rate (...,)`` in ``1/tau``.

    How fast the section is still converging onto a recurrence of period ``periods``
    (``(...,)`` integers, e.g. :func:`candidate_period`): with ``e_k = |x_{k+n} - x_k|_inf``,
    the median ``e_2`` of ``e_k`` over the second half of the record against the median
    ``e_1`` over the first half, ``rate = ln(e_2 / e_1) / (2 pi K / 2)`` (medians, not
    maxima: robust to the few close approaches of a chaotic set).

    A section converging onto a periodic orbit has ``e_k ~ exp(2 pi lambda_1 k)``, so the
    rate is its leading (negative) exponent; a torus (quasi-periodic) or a chaotic set recurs
    equally in both halves, rate ``~ 0``. NaN where ``periods < 1``, where the record is too
    short (``K < 4 n``), for a NaN lane, or where both halves recur exactly. Complements the
    Lyapunov exponent: it is measured on the orbit itself, needs no tangents, and sees an
    orbit that is still settling although its exponent lies in the quasi-periodic band.
    """
    x = _as_sections(section)
    K = x.shape[-2]
    n = np.broadcast_to(np.asarray(periods, dtype=int), x.shape[:-2])
    out = np.full(x.shape[:-2], np.nan)
    for p in np.unique(n):
        if p < 1 or K < 4 * p:
            continue
        lanes = n == p  # only the lanes of this period (not every lane once per period)
        xp = x[lanes]
        e = np.max(np.abs(xp[:, p:, :] - xp[:, :-p, :]), axis=-1)  # (lanes, K - p)
        half = e.shape[-1] // 2
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.log(np.median(e[:, half:], axis=-1) / np.median(e[:, :half], axis=-1))
        out[lanes] = r / (2 * math.pi * half)
    return np.where(np.isfinite(out), out, np.nan)


#: A divisor ``d`` of a recurrence period ``n`` is the period a section converges to when its
#: recurrence error at ``d`` shrinks at least this fraction as fast as the error at ``n``
#: (:func:`converging_divisors`): both measure the same deviation from the period-``d``
#: orbit; for a true period-``n`` orbit the error at ``d`` tends to the distance between
#: its distinct points and does not shrink.
DIVISOR_RATE_FRACTION = 0.5


def converging_divisors(section, periods, threshold: float):
    """The proper divisors that a section of recurrence period ``n`` is still converging to.

    A slowly converging orbit of period ``d`` whose deviation rotates by nearly a whole turn
    in ``n / d`` periods (Floquet multipliers of ``P^d`` near ``exp(2 pi i d / n)``) recurs
    after ``n`` cycles much better than after ``d``: the recurrence test alone reads period
    ``n``. Its recurrence error at ``d`` still shrinks (:func:`settling_rate` below
    ``-threshold``), at the rate of the error at ``n``; a true period-``n`` orbit's does not.

    **Arguments:** ``section``: ``(..., K, n)``; ``periods``: ``(...,)`` the recurrence
    periods found (``< 2``: nothing to test); ``threshold``: the settling threshold, ``1/tau``.

    **Returns:** ``(divisor, residual, rate)``, each ``(...,)``: the least proper divisor
    ``d`` of the period whose recurrence error shrinks faster than ``-threshold`` and at
    least :data:`DIVISOR_RATE_FRACTION` as fast as at the period (0: none), its recurrence
    error (:func:`recurrence_errors`) and its settling rate (NaN where ``divisor`` is 0).
    """
    x = _as_sections(section)
    n = np.broadcast_to(np.asarray(periods, dtype=int), x.shape[:-2])
    divisor = np.zeros(n.shape, int)
    residual, rate = np.full(n.shape, np.nan), np.full(n.shape, np.nan)
    for p in np.unique(n[n >= 2]):
        lanes = n == p
        xp = x[lanes]
        r_p = settling_rate(xp, p)
        found = np.zeros(xp.shape[:-2], int)
        found_res, found_rate = np.full(found.shape, np.nan), np.full(found.shape, np.nan)
        for d in (d for d in range(1, p) if p % d == 0):
            r_d = settling_rate(xp, d)
            with np.errstate(invalid="ignore"):
                fast = (r_d < -threshold) & (np.isnan(r_p) | (r_d <= DIVISOR_RATE_FRACTION * r_p))
            new = fast & (found == 0)
            if np.any(new):
                found = np.where(new, d, found)
                found_res = np.where(new, recurrence_errors(xp, d)[..., d - 1], found_res)
                found_rate = np.where(new, r_d, found_rate)
        divisor[lanes], residual[lanes], rate[lanes] = found, found_res, found_rate
    return divisor, residual, rate


# ---------------------------------------------------------------------------------------------
# Correlation dimension (Grassberger and Procaccia 1983).
# ---------------------------------------------------------------------------------------------


def _log_correlation_sums(points, scale, eps):
    """``log C(eps)`` for one lane: the fraction of point pairs closer than ``eps * scale``.

    Each unordered pair is met once, as ``(i, (i + s) mod P)`` for the shifts
    ``s = 1 .. P // 2`` (at ``s = P / 2``, P even, only ``i < P / 2``): half the distances
    of the full ``P x P`` matrix, one shift a loop iteration on ``P`` points that stay in
    cache, and no index arrays. ``|x_i - x_j|`` and ``|x_j - x_i|`` are the same float, so the
    counts, integers, are those of every pair ``i < j`` (about 4x faster than the masked
    matrix this replaced, the same bits)."""
    P, n = points.shape
    H = P // 2
    ring = jnp.concatenate([points, points[:-1]], axis=0)  # ring[i + s] = points[(i+s) % P]
    first_half = jnp.arange(P) < H

    def shift(s, counts):
        other = jax.lax.dynamic_slice_in_dim(ring, s, P, axis=0)
        d = jnp.max(jnp.abs(points - other), axis=-1) / scale
        if P % 2 == 0:  # the shift P / 2 meets each of its pairs twice: keep one
            d = jnp.where((s < H) | first_half, d, jnp.inf)
        return counts + jnp.sum(d[None, :] < eps[:, None], axis=1)

    counts = jax.lax.fori_loop(1, H + 1, shift, jnp.zeros(eps.shape[0], int))
    return jnp.log(counts / (P * (P - 1) // 2))


@jax.jit
def _batched_log_correlation_sums(points, scale, eps):
    """:func:`_log_correlation_sums` of a batch of lanes, one lane after the other
    (``lax.map``): each lane's points stay in cache (the counts are integers: the same bits
    as a ``vmap``)."""
    return jax.lax.map(lambda ps: _log_correlation_sums(ps[0], ps[1], eps), (points, scale))


def section_dimension(
    section,
    max_points: int = 400,
    eps_range: tuple[float, float] = (0.02, 0.2),
    num_eps: int = 8,
    floor: float = DIMENSION_FLOOR,
    chunk_size: int = 64,
):
    """A correlation dimension of the section: ~0 periodic, ~1 a curve, more for chaos.

    The estimate of Grassberger and Procaccia (1983): the slope of ``log C(eps)`` against
    ``log eps``, where ``C(eps)`` is the fraction of pairs of section points closer than
    ``eps`` (max-norm), fitted by least squares at ``num_eps`` log-spaced ``eps`` in
    ``eps_range``, measured in units of the section's scale (its spread plus ``floor`` times
    its magnitude, cf. :func:`find_period`). The last ``max_points`` points are used
    (``P (P-1) / 2`` pairs per lane; lanes are processed ``chunk_size`` at a time).

    It reads ``~0`` for periodic points (every pair is either much closer or much farther
    than any ``eps``), ``~1`` for points on a closed invariant curve (quasi-periodic motion),
    and a larger, usually non-integer value for a chaotic (fractal) cloud.

    Limits: it is a coarse-scale estimate from a few hundred points. A curve needs points
    spaced below ``eps_range[0]`` times the spread (a few hundred points on a simple curve);
    the slope of a fractal set is biased low at these sizes and depends on ``eps_range``; a
    section that is still drifting (an unsettled transient) looks like a curve. NaN for a lane
    with a NaN point or with fewer than 10 points, or when fewer than two ``eps`` have a pair
    below them (an ``eps`` with no pair below it is left out of the fit).

    **Arguments:**

    - ``section``: the sections ``(..., K, n)``;
    - ``max_points``: how many of the last points to use (an integer >= 10);
    - ``eps_range``: ``(lo, hi)``, ``0 < lo < hi``, in units of the section's scale;
    - ``num_eps``: how many ``eps`` (an integer >= 2);
    - ``floor``: the relative floor of the scale;
    - ``chunk_size``: lanes per compiled call.

    **Returns:** the dimension ``(...,)`` (NaN as said above).

    **Raises:** ``ValueError`` naming a bad argument, or for a section of fewer than 2 axes.
    """
    x = _as_sections(section)
    lo, hi = eps_range
    if not (0 < lo < hi):
        raise ValueError(f"eps_range must be (lo, hi) with 0 < lo < hi, got {eps_range!r}")
    for name, v, least in (("max_points", max_points, 10), ("num_eps", num_eps, 2)):
        if isinstance(v, bool) or not isinstance(v, int) or v < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {v!r}")
    batch = x.shape[:-2]
    K, n = x.shape[-2:]
    if K < 10:
        return np.full(batch, np.nan)
    pts = x[..., -min(K, max_points) :, :].reshape(-1, min(K, max_points), n)
    scale = recurrence_scale(pts, floor)
    eps = np.geomspace(lo, hi, num_eps)  # a NumPy argument of the jitted call
    logc = []
    lanes = pts.shape[0]
    width = min(chunk_size, bucket_width(lanes))
    for start in range(0, lanes, width):
        # every call ``width`` lanes wide (the last padded with copies of its first lane),
        # so one program serves them all, and a batch of another size in the same bucket
        idx = np.arange(start, start + width)
        idx = np.where(idx < lanes, idx, start)
        out = _batched_log_correlation_sums(np.asarray(pts)[idx], np.asarray(scale)[idx], eps)
        logc.append(np.asarray(out)[: min(width, lanes - start)])
    logc = np.concatenate(logc, axis=0) if logc else np.zeros((0, num_eps))
    loge = np.broadcast_to(np.log(np.asarray(eps)), logc.shape)
    w = np.isfinite(logc)  # an eps below every pair distance gives log 0: left out of the fit
    cnt = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        xm = np.where(w, loge, 0.0).sum(axis=1) / cnt
        ym = np.where(w, logc, 0.0).sum(axis=1) / cnt
        dx = np.where(w, loge - xm[:, None], 0.0)
        dy = np.where(w, logc - ym[:, None], 0.0)
        slope = (dx * dy).sum(axis=1) / (dx * dx).sum(axis=1)
    usable = (cnt >= 2) & np.all(np.isfinite(pts), axis=(-2, -1))
    slope = np.where(usable, slope, np.nan)
    return slope.reshape(batch)

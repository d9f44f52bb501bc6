"""The logarithmic-decrement damping estimate of eq. (30) of the seed paper.

The classical baseline of section 7: record the free oscillations ``x(t)``, ``y(t)`` at
``omega = 0`` after an initial displacement, measure the amplitude ``a_j`` of each cycle and
compute, over ``n`` windows of ``k`` cycles::

    zeta_i = ln(a_{1,i} / a_{k+1,i}) / (2 pi k),      zeta_med = (1/n) sum_i zeta_i      (30)

It assumes viscous damping and a linear oscillator. On the wire the free decay is hardening
(the frequency grows with amplitude), so the estimate carries a relative bias growing as
``a^2`` (``a`` the starting amplitude in the scaled units of eq. (15)): measured with
``scripts/logdec_bias.py`` (the u equation from ``u = a`` at rest, ``zeta = 0.002``, two
windows of 5 cycles) it is ``-0.55 a^2`` (``-5.6%`` at ``a = 0.32``, ``-0.6%`` at ``0.1``), more
than the ``-3 a^2 / 8`` of the frequency shift alone, because the cycle amplitudes of the
non-harmonic waveform are read from its peaks; and at ``omega = 0`` the
internal damping acts like external damping (the cross terms ``hi v`` of eq. (18) scale with
the spin speed), so the estimate is of ``zeta_e + zeta_i``. Eq. (30) measures the decay per
cycle of the *observed* frequency: under the disk weight the wire sags and stiffens (by
``1 + v_s^2`` horizontally, ``1 + 3 v_s^2`` vertically, ``v_s`` the scaled sag), so the paper's
``zeta`` (relative to ``omega0 = sqrt(2 T0 / (m L))``, eq. (7)) is
``zeta_med * frequency / omega0``, i.e. ``LogDecrement.decay_rate / omega0``. That removes the
frequency shift but not all of the amplitude bias: the same measurement leaves ``-0.25 a^2``
(``-2.6%`` at ``a = 0.32``). Start the windows where the amplitude is small, or fit the model
(:func:`rotorjax.identify`), for a damping ratio free of it.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from .._io import Record


class LogDecrement(eqx.Module):
    """The damping ratio of one channel's free decay by eq. (30), with what it was read from.

    The result of :func:`log_decrement`:

    - ``zeta``: ``(n,)`` the per-window estimates ``zeta_i`` of eq. (30);
    - ``zeta_med``: their mean; ``spread``: their sample standard deviation (0 when ``n = 1``);
      ``stderr``: ``spread / sqrt(n)``;
    - ``k``: cycles per estimate; ``amplitudes``, ``peak_times``: ``(J,)`` the cycle amplitudes
      (half peak-to-peak) and the times of the maxima;
    - ``frequency``: the mean angular frequency ``2 pi / period`` of the peaks (per time unit).
    """

    zeta: np.ndarray
    zeta_med: float
    spread: float
    k: int = eqx.field(static=True)
    amplitudes: np.ndarray
    peak_times: np.ndarray
    frequency: float

    @property
    def n(self) -> int:
        """The number of windows."""
        return int(self.zeta.shape[0])

    @property
    def decay_rate(self) -> float:
        """The exponential decay rate ``zeta_med * frequency`` (per time unit): ``zeta omega_n``
        for a viscous oscillator, whatever frequency the damping ratio is referred to."""
        return float(self.zeta_med * self.frequency)

    @property
    def stderr(self) -> float:
        """The standard error of ``zeta_med``, ``spread / sqrt(n)``."""
        return float(self.spread / np.sqrt(self.n))


def _refine(t, s, i, h: int):
    """Extrema at samples ``i`` refined by a least-squares parabola over ``i - h .. i + h``.

    Returns (times, values). Fitting over a sixth of a period averages the measurement noise
    that would otherwise bias the largest sample upwards.
    """
    i = np.clip(i, h, len(s) - 1 - h)
    k = np.arange(-h, h + 1)
    basis = np.stack([np.ones_like(k), k, k * k], axis=-1).astype(float)
    coef = np.linalg.pinv(basis) @ s[i[:, None] + k[None, :]].T  # (3, n)
    c0, c1, c2 = coef
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(c2 != 0, -c1 / (2 * c2), 0.0)
    off = np.clip(off, -h, h)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    return t[i] + off * dt, c0 + c1 * off + c2 * off * off


def _period_estimate(t, s) -> float:
    """The dominant period from the FFT of a (nearly) uniformly sampled signal."""
    n = len(s)
    dt = (t[-1] - t[0]) / (n - 1)
    spec = np.abs(np.fft.rfft((s - s.mean()) * np.hanning(n)))
    spec[0] = 0.0
    j = int(np.argmax(spec))
    if j == 0:
        raise ValueError("no oscillation found in the signal")
    return n * dt / j


def cycle_amplitudes(t, s) -> tuple[np.ndarray, np.ndarray]:
    """The amplitude of each cycle of a free decay, what eq. (30) divides.

    The amplitude of each cycle of a decaying oscillation ``s(t)``: the maxima are found one
    per cycle (the largest sample in each window of about one period, windows from the
    FFT's dominant period, refined by a least-squares parabola over a sixth of a period; the
    record should be uniformly sampled) and each amplitude is half the
    distance from the maximum to the mean of the neighbouring minima, so a static offset (the
    sag under the disk weight) drops out. Returns ``(peak_times, amplitudes)``.
    """
    t = np.asarray(t, float)
    s = np.asarray(s, float)
    period = _period_estimate(t, s)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    w = max(int(round(0.5 * period / dt)), 1)
    x = s - np.median(s)
    maxima, minima = [], []
    for idx, sign in ((maxima, 1.0), (minima, -1.0)):
        y = sign * x
        # a sample that is the largest within +-half a period is one extremum per cycle
        for i in range(1, len(y) - 1):
            lo, hi = max(0, i - w), min(len(y), i + w + 1)
            if y[i] > 0 and y[i] == y[lo:hi].max() and i - w >= 0 and i + w < len(y):
                idx.append(i)
    maxima, minima = np.asarray(maxima, int), np.asarray(minima, int)
    if len(maxima) < 2 or len(minima) < 2:
        raise ValueError(f"too few cycles found ({len(maxima)} maxima, {len(minima)} minima)")
    h = max(int(round(period / (12 * dt))), 1)
    tM, M = _refine(t, s, maxima, h)
    tm, m = _refine(t, s, minima, h)
    # the minimum at each maximum's time: the mean of the minima just before and after it
    j = np.searchsorted(tm, tM)
    keep = (j >= 1) & (j < len(tm))
    tM, M, j = tM[keep], M[keep], j[keep]
    base = 0.5 * (m[j - 1] + m[j])
    return tM, 0.5 * (M - base)


def log_decrement(t, s, *, k: int = 5, n: int | None = None, start: int = 0) -> LogDecrement:
    """The damping ratio of a free oscillation by the log decrement, eq. (30) of the seed paper.

    ``zeta_i = ln(a_1/a_{k+1}) / (2 pi k)`` in each of ``n`` consecutive windows of ``k``
    cycles, their mean and spread (the cycle amplitudes from :func:`cycle_amplitudes`).

    **Arguments:**

    - ``t``, ``s``: the record, uniformly sampled times and the signal;
    - ``k``: cycles per window (a positive integer);
    - ``n``: the number of windows (``None``: as many as the record holds);
    - ``start``: the first cycle used (a non-negative integer).

    **Returns:** a :class:`LogDecrement`.

    **Raises:** ``ValueError`` for a bad ``k``, ``n`` or ``start``, when the record holds
    fewer than ``start + n k + 1`` cycles, or when no oscillation is found in it.
    """
    if not (isinstance(k, int | np.integer) and k >= 1):
        raise ValueError(f"k must be a positive integer, got {k!r}")
    if n is not None and not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n must be a positive integer or None, got {n!r}")
    if not (isinstance(start, int | np.integer) and start >= 0):
        raise ValueError(f"start must be a non-negative integer, got {start!r}")
    tp, a = cycle_amplitudes(t, s)
    available = (len(a) - 1 - start) // k
    if n is None:
        n = available
    if n < 1 or n > available:
        raise ValueError(
            f"the record holds {len(a)} cycles: {start} + n*k + 1 = "
            f"{start + max(n, 1) * k + 1} needed for k={k}, n={max(n, 1)}"
        )
    i0 = start + k * np.arange(n)
    zeta = np.log(a[i0] / a[i0 + k]) / (2 * np.pi * k)
    spread = float(np.std(zeta, ddof=1)) if n > 1 else 0.0
    freq = 2 * np.pi * (len(tp) - 1) / (tp[-1] - tp[0])
    return LogDecrement(
        zeta=zeta,
        zeta_med=float(np.mean(zeta)),
        spread=spread,
        k=int(k),
        amplitudes=a,
        peak_times=tp,
        frequency=float(freq),
    )


def record_log_decrement(
    record: Record, *, k: int = 5, n: int | None = None, start: int = 0, channels=("x", "y")
) -> dict[str, LogDecrement]:
    """Eq. (30) of the seed paper for each motion channel of a free-oscillation record.

    As the paper reported ``zeta_med`` for the horizontal and the vertical motion.

    **Arguments:**

    - ``record``: a :class:`~rotorjax.Record` of a free decay;
    - ``k``, ``n``, ``start``: as in :func:`log_decrement`;
    - ``channels``: which of ``"x"`` and ``"y"`` (the first and second channel, also for a
      scaled ``u, v`` record).

    **Returns:** ``{channel: LogDecrement}``.

    **Raises:** ``ValueError`` for an unknown channel, or naming the file and the channel
    when :func:`log_decrement` fails on it.
    """
    out = {}
    for c in channels:
        if c not in ("x", "y"):
            raise ValueError(f"unknown channel {c!r}: choose 'x' or 'y'")
        try:
            out[c] = log_decrement(record.time, getattr(record, c), k=k, n=n, start=start)
        except ValueError as err:
            raise ValueError(f"{record.source}: channel {c!r}: {err}") from None
    return out

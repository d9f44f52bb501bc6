"""RMS amplitude spectra of the motion, on a frequency axis in orders of the rotation speed.

The seed paper (section 5, Figs. 5g-h and 9g-h) reads the character of a motion off the RMS
amplitude spectra of ``u(tau)`` and ``v(tau)``: a broad band for chaos (case 26), discrete
lines with a dominant "1/2 order harmonic" for the quasi-periodic case (28). One forcing
cycle is ``2 pi`` in ``tau``, so with ``S`` samples per cycle a component at ``order`` ``q``
oscillates ``q`` times per cycle: order 1 is the synchronous (once-per-revolution) line.

Everything here is batched over leading axes and written with ``jax.numpy``, so it also runs
inside ``jit``/``vmap``; the array sizes are static.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._engine import require_x64
from .._model import DISPLACEMENTS

#: Cosine-sum coefficients of the named windows (periodic form, for spectral analysis);
#: ``flattop`` is the coefficient set of ``scipy.signal.windows.flattop``.
WINDOWS = {
    "boxcar": (1.0,),
    "hann": (0.5, 0.5),
    "hamming": (0.54, 0.46),
    "blackman": (0.42, 0.5, 0.08),
    "flattop": (0.21557895, 0.41663158, 0.277263158, 0.083578947, 0.006947368),
}


def _check_int(name: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


def spectral_window(window, n: int) -> np.ndarray:
    """The weights of a spectral window, by name or given.

    The ``n`` weights of ``window``: a name in :data:`WINDOWS` (periodic cosine sums,
    equal to ``scipy.signal.get_window(name, n)``), ``None`` (the same as ``"boxcar"``) or an
    array of ``n`` non-negative weights.
    """
    if window is None:
        window = "boxcar"
    if isinstance(window, str):
        if window not in WINDOWS:
            raise ValueError(f"unknown window {window!r}: choose one of {', '.join(WINDOWS)}")
        phase = 2.0 * math.pi * np.arange(n) / n
        w = np.zeros(n)
        for j, a in enumerate(WINDOWS[window]):
            w += (-1) ** j * a * np.cos(j * phase)
        return w
    w = np.asarray(window, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.sum(w) > 0:
        raise ValueError(
            f"window must be a name, None or {n} finite non-negative weights (not all zero), "
            f"got an array of shape {w.shape}"
        )
    return w


def spectrum_orders(num_samples: int, samples_per_cycle: int) -> np.ndarray:
    """The frequency axis of :func:`rms_spectrum`, in orders of the rotation speed.

    The frequency axis of :func:`rms_spectrum`: ``M = num_samples // 2 + 1`` orders
    ``k S / N`` from 0 to the Nyquist order ``S / 2``, spaced by one over the number of cycles.
    """
    n = _check_int("num_samples", num_samples, 1)
    s = _check_int("samples_per_cycle", samples_per_cycle, 2)
    return np.arange(n // 2 + 1) * (s / n)


def rms_spectrum(
    x: Float[Array, "... N"], samples_per_cycle: int, window="hann"
) -> tuple[Float[Array, " M"], Float[Array, "... M"]]:
    """The RMS amplitude spectrum of a signal, on an axis of orders of the rotation speed.

    The one-sided spectrum of ``N`` equally spaced samples. Implements the RMS amplitude
    spectra of the seed paper's Figs. 5(g, h) and 9(g, h).

    - The mean of each signal is removed first, so the static sag of the disk under gravity
      (``B0``) does not swamp the spectrum. The order-0 bin is then exactly zero with the
      ``"boxcar"`` window; with a tapered window it holds the leakage of lines that are not a
      whole number of periods in the record, not an offset (measured: ``1.1e-4`` for a line of
      amplitude 0.3 at order 0.4877 over 40 cycles with ``"hann"`` or ``"flattop"``, beside
      ``0.707`` at the fundamental).
    - ``window``: ``"hann"`` (default), ``"flattop"``, ``"hamming"``, ``"blackman"``,
      ``"boxcar"``/``None`` or an array of ``N`` weights (see :func:`spectral_window`).
    - Amplitudes are RMS values with the window's coherent gain corrected: a sinusoid of
      amplitude ``A`` at an order on the grid reads ``A / sqrt(2)`` there (with ``"flattop"``
      to ~0.1% at any order between grid points; ``"hann"`` loses up to 15% between them).
      With ``"boxcar"`` Parseval holds exactly: ``sum(rms**2) == var(x)``.

    **Arguments:**

    - ``x``: the samples ``(..., N)``, the last axis time;
    - ``samples_per_cycle``: how many samples per forcing cycle (>= 2);
    - ``window``: the window, as above.

    **Returns:** ``(orders, rms)``:

    - ``orders (M,)``, ``M = N // 2 + 1``: frequency in orders of the rotation speed (order
      1 = once per forcing cycle, so a half-order subharmonic reads 0.5); the resolution is
      one over the number of cycles ``N / samples_per_cycle``;
    - ``rms (..., M)``: the same leading axes as ``x``; a lane with NaN samples gives NaN.

    **Raises:** ``ValueError`` unless the record holds at least two forcing cycles
    (``N >= 2 samples_per_cycle``, so that order 1/2 is resolved) and
    ``samples_per_cycle >= 2``, or for a bad ``window``; ``RuntimeError`` without float64.
    """
    s = _check_int("samples_per_cycle", samples_per_cycle, 2)
    require_x64()
    x = jnp.asarray(x, dtype=float)
    if x.ndim < 1:
        raise ValueError("x must have a time axis (its last), got a scalar")
    n = x.shape[-1]
    if n < 2 * s:
        raise ValueError(
            f"x is too short: {n} samples along its last axis, at least 2 cycles "
            f"(2 * samples_per_cycle = {2 * s}) are needed"
        )
    w = spectral_window(window, n)
    orders = spectrum_orders(n, s)
    x = x - jnp.mean(x, axis=-1, keepdims=True)
    mag = jnp.abs(jnp.fft.rfft(x * jnp.asarray(w), axis=-1)) / np.sum(w)
    # A line at 0 < k < N/2 is split between +k and -k: its amplitude is 2|X_k|/sum(w), its RMS
    # sqrt(2)|X_k|/sum(w). The order-0 and Nyquist bins are not split.
    factor = np.full(orders.shape, math.sqrt(2.0))
    factor[0] = 1.0
    if n % 2 == 0:
        factor[-1] = 1.0
    return jnp.asarray(orders), mag * jnp.asarray(factor)


def spectrum_peaks(
    orders: Float[Array, " M"],
    rms: Float[Array, "... M"],
    num_peaks: int = 5,
    min_rel: float = 0.05,
) -> Float[Array, "... P 2"]:
    """The dominant lines of RMS spectra: the orders to list beside a spectrum.

    The local maxima (a bin above its left neighbour and not below its right one),
    strongest first, keeping those of at least ``min_rel`` times the lane's largest value:
    the dominant orders listed with the spectra of section 5 of the seed paper (e.g. its
    "1/2 order harmonic" of case 28).

    **Arguments:**

    - ``orders (M,)``, ``rms (..., M)``: spectra from :func:`rms_spectrum`;
    - ``num_peaks``: how many rows per lane (an integer >= 1);
    - ``min_rel``: the smallest line kept, relative to the lane's largest (in ``[0, 1]``).

    **Returns:** ``peaks (..., num_peaks, 2)``, rows ``[order, rms]``. Rows beyond the peaks
    found are NaN; a lane with NaN values gives only NaN rows.

    **Raises:** ``ValueError`` for a bad ``num_peaks`` or ``min_rel``, or shapes that do not
    match.
    """
    p = _check_int("num_peaks", num_peaks, 1)
    if isinstance(min_rel, bool) or not (
        isinstance(min_rel, int | float) and 0 <= min_rel <= 1 and math.isfinite(min_rel)
    ):
        raise ValueError(f"min_rel must be a number in [0, 1], got {min_rel!r}")
    orders = jnp.asarray(orders, dtype=float)
    rms = jnp.asarray(rms, dtype=float)
    if orders.ndim != 1 or rms.ndim < 1 or rms.shape[-1] != orders.shape[0]:
        raise ValueError(
            f"orders must be (M,) and rms (..., M): got orders {orders.shape}, rms {rms.shape}"
        )
    m = orders.shape[0]
    pad = jnp.full((*rms.shape[:-1], 1), -jnp.inf)
    padded = jnp.concatenate([pad, rms, pad], axis=-1)
    left, mid, right = padded[..., :-2], padded[..., 1:-1], padded[..., 2:]
    top = jnp.max(rms, axis=-1, keepdims=True)
    is_peak = (mid > left) & (mid >= right) & (mid >= min_rel * top) & (mid > 0)
    score = jnp.where(is_peak, rms, -jnp.inf)
    k = min(p, m)
    idx = jnp.argsort(-score, axis=-1, stable=True)[..., :k]
    found = jnp.take_along_axis(is_peak, idx, axis=-1)
    rows = jnp.stack([orders[idx], jnp.take_along_axis(rms, idx, axis=-1)], axis=-1)
    rows = jnp.where(found[..., None], rows, jnp.nan)
    if k < p:
        rows = jnp.concatenate([rows, jnp.full((*rows.shape[:-2], p - k, 2), jnp.nan)], axis=-2)
    return rows


def trajectory_spectra(
    trajectory, components=DISPLACEMENTS, window="hann"
) -> tuple[Float[Array, " M"], Float[Array, "... C M"]]:
    """The RMS spectra of a simulated motion: the seed paper's Figs. 5(g, h) and 9(g, h).

    :func:`rms_spectrum` of state components over all the recorded cycles.

    **Arguments:**

    - ``trajectory``: a :class:`~rotorjax.Trajectory` recorded with samples
      (``samples_per_cycle >= 2``);
    - ``components``: the state indices (default ``(0, 2)``: ``u`` and ``v``);
    - ``window``: as in :func:`rms_spectrum`.

    **Returns:** ``(orders, rms)``: ``orders (M,)`` and ``rms (*batch, C, M)``, one spectrum
    per component.

    **Raises:** ``ValueError`` for a trajectory without samples or a bad component index (and
    as :func:`rms_spectrum`).
    """
    samples = getattr(trajectory, "samples", None)
    if samples is None:
        raise ValueError(
            "trajectory has no samples: simulate with samples_per_cycle >= 2 to get spectra"
        )
    s = trajectory.samples_per_cycle
    n_state = samples.shape[-1]
    comps = tuple(components)
    if not comps or any(
        isinstance(c, bool) or not isinstance(c, int | np.integer) or not 0 <= c < n_state
        for c in comps
    ):
        raise ValueError(f"components must be indices in [0, {n_state}), got {components!r}")
    k = samples.shape[-3]
    x = samples[..., list(comps)]  # (*batch, K, S, C)
    x = jnp.moveaxis(x, -1, -3).reshape(*samples.shape[:-3], len(comps), k * s)
    return rms_spectrum(x, s, window=window)

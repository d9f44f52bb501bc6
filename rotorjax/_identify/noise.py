"""The noise of a record, as the fit's residual shows it: an autoregressive model of each
channel's residual, whose autocovariance makes the fit's standard errors hold under
correlated (coloured) noise, and whose draws make the parametric bootstrap's noise.

**Why an autoregressive model and a sandwich covariance.** Least squares stays unbiased
under correlated noise, but its Gauss-Newton covariance ``s^2 (J^T J)^-1`` assumes white
noise: with AR(1) noise of lag-1 correlation 0.8 the stated errors of a rotor fit are about
2.5x too small. The covariance of the least-squares estimate under noise of covariance
``Sigma`` is the sandwich ``(J^T J)^-1 J^T Sigma J (J^T J)^-1``. The choice is how to
estimate ``Sigma`` from one record:

- a HAC (Newey-West) estimate of the scores' long-run covariance needs a bandwidth, is
  biased low by the kernel at the bandwidths a record of a few hundred samples allows (by
  ~20 % at lag-1 correlation 0.8 with the Andrews rule), and does not use what is known
  here: the Jacobian is deterministic and the noise of a probe is stationary;
- a block bootstrap refits the model once per block draw (tens of fits, each as costly as
  the fit);
- a stationary noise model fitted to the residual uses both facts: ``Sigma`` is the
  Toeplitz matrix of the noise's autocovariance, estimated once from all the residual's
  samples. An autoregressive model of order ``p`` (Yule-Walker, Levinson-Durbin) chosen by
  Akaike's criterion up to ``10 log10 N`` (the order bound of R's ``ar``) is the classical
  autoregressive spectral estimate: exact for AR(p) noise, consistent for any linear
  stationary noise as the order grows (Berk 1974; Shibata 1980 for the order by AIC), and
  for white noise it selects order 0 (or a small order with coefficients ~ ``1/sqrt(N)``),
  which gives back the Gauss-Newton covariance.

Each channel (``x``, ``y``) gets its own model; the channels are taken to be independent of
each other (separate probes). A residual that is structured because the model cannot
represent the record is fitted by a high-order model too: its errors grow accordingly, and
the adequacy check (:mod:`.diagnostics`) says that the residual is not white.
"""

from __future__ import annotations

import math

import numpy as np


def autocovariance(e, max_lag: int) -> np.ndarray:
    """The biased sample autocovariance ``gamma(l) = sum_t e_t e_{t+l} / N``, ``l = 0 ..
    max_lag`` of the mean-removed series ``e`` (positive semi-definite, as Yule-Walker needs)."""
    e = np.asarray(e, float) - np.mean(e)
    n = e.shape[0]
    f = np.fft.rfft(e, 2 * n)
    acov = np.fft.irfft(f * np.conj(f), 2 * n)[: max_lag + 1] / n
    return acov


def levinson(gamma, order: int):
    """Yule-Walker by the Levinson-Durbin recursion: the coefficients ``a_1 .. a_order`` of
    ``e_t = sum_k a_k e_{t-k} + w_t`` and the innovation variance of every order ``0 ..
    order`` (the first ``gamma[0]``)."""
    a = np.zeros(0)
    var = [float(gamma[0])]
    for k in range(1, order + 1):
        if not var[-1] > 0:
            break
        refl = (gamma[k] - a @ gamma[1:k][::-1]) / var[-1]
        a = np.concatenate([a - refl * a[::-1], [refl]])
        var.append(var[-1] * (1 - refl * refl))
    return a, np.asarray(var)


class NoiseModel:
    """An autoregressive model of one channel's noise (see the module docstring).

    **Arguments:** ``coefficients`` ``a_1 .. a_p`` of ``e_t = sum_k a_k e_{t-k} + w_t``;
    ``variance`` the noise's variance (the residual's, with the fit's degrees of freedom);
    ``autocorrelation`` ``rho(0 .. p)``; ``innovation`` the innovation's share of the
    variance, ``var(w) / var(e)``.
    """

    def __init__(self, coefficients, variance: float, autocorrelation, innovation: float):
        self.coefficients = np.asarray(coefficients, float)
        self.variance = float(variance)
        self.rho = np.asarray(autocorrelation, float)
        self.innovation = float(innovation)

    @property
    def order(self) -> int:
        """The model's order ``p`` (0: white)."""
        return int(self.coefficients.shape[0])

    def autocovariance(self, n: int) -> np.ndarray:
        """The model's autocovariance at lags ``0 .. n - 1``: ``rho(0 .. p)`` as fitted, then
        the recursion ``rho(l) = sum_k a_k rho(l - k)``, times ``variance``."""
        p = self.order
        rho = np.zeros(max(n, p + 1))
        rho[: p + 1] = self.rho[: p + 1]
        for lag in range(p + 1, n):
            rho[lag] = self.coefficients @ rho[lag - p : lag][::-1]
        return self.variance * rho[:n]

    def inflation(self) -> float:
        """The noise's spectrum at frequency zero over that of white noise of the same
        variance, ``innovation / (1 - sum a_k)^2`` (``(1 + phi) / (1 - phi)`` for AR(1)): how
        much the variance of a slowly varying quantity's estimate grows."""
        den = (1 - float(np.sum(self.coefficients))) ** 2
        return self.innovation / den if den > 0 else math.inf

    def draw(self, rng, n: int) -> np.ndarray:
        """``n`` samples of the noise from ``rng`` (a burn-in of ``10 p + 50`` discarded)."""
        p = self.order
        sd = math.sqrt(self.variance * self.innovation)
        if p == 0:
            return sd * rng.standard_normal(n)
        burn = 10 * p + 50
        w = sd * rng.standard_normal(n + burn)
        out = np.zeros(n + burn)
        for t in range(n + burn):
            k = min(t, p)
            out[t] = w[t] + (self.coefficients[:k] @ out[t - k : t][::-1] if k else 0.0)
        return out[burn:]

    def as_dict(self) -> dict:
        """``{"order", "coefficients", "lag1", "inflation"}`` (JSON-ready)."""
        return {
            "order": self.order,
            "coefficients": [float(c) for c in self.coefficients],
            "lag1": float(self.rho[1]) if self.rho.shape[0] > 1 else 0.0,
            "inflation": self.inflation(),
        }


def fit_noise(e, variance: float, max_order: int | None = None) -> NoiseModel:
    """The autoregressive model of a channel's residual ``e`` (time order), its order by
    Akaike's criterion ``N log sigma_p^2 + 2 p`` over ``p = 0 .. max_order`` (default
    ``min(10 log10 N, N / 5)``); ``variance`` the noise's variance to carry (the fit's
    ``s^2``).

    **Returns:** a :class:`NoiseModel` (white for fewer than 10 samples or a zero residual).
    """
    e = np.asarray(e, float)
    n = e.shape[0]
    if max_order is None:
        max_order = int(min(10 * math.log10(max(n, 1)), n // 5))
    gamma = autocovariance(e, max(max_order, 1))
    if n < 10 or not gamma[0] > 0:
        return NoiseModel(np.zeros(0), variance, [1.0], 1.0)
    _, var = levinson(gamma, max_order)
    aic = n * np.log(np.maximum(var, 1e-300)) + 2 * np.arange(var.shape[0])
    p = int(np.argmin(aic))
    a, var_p = levinson(gamma, p)
    return NoiseModel(a, variance, gamma[: p + 1] / gamma[0], var_p[-1] / gamma[0])


def toeplitz_product(acov, x) -> np.ndarray:
    """``Sigma x`` for the symmetric Toeplitz ``Sigma_ij = acov(|i - j|)`` and ``x`` ``(N,
    k)``, by FFT (``O(N log N)`` per column)."""
    x = np.asarray(x, float)
    n = x.shape[0]
    kernel = np.concatenate([acov[:n][::-1], acov[1:n]])  # lags -(n-1) .. n-1
    size = 1 << int(math.ceil(math.log2(3 * n)))
    fk = np.fft.rfft(kernel, size)
    fx = np.fft.rfft(x, size, axis=0)
    full = np.fft.irfft(fk[:, None] * fx, size, axis=0)
    return full[n - 1 : 2 * n - 1]

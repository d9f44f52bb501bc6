"""Is the fit to be trusted? Residual diagnostics (is the residual the record's noise?), the
comparison with a fit of the exact model (does the approximate model move the estimates by
more than their errors?) and parametric-bootstrap intervals (the noise drawn from the fit's
noise model, :mod:`.noise`) (errors that do not lean on the
Gauss-Newton linearisation). Plain numpy on a finished fit; the refits are the caller's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .result import FitResult

#: A fit's residual is structured (the model cannot represent the data) when, on a channel,
#: its RMS exceeds the record's noise level by this factor ...
ADEQUACY_RATIO = 1.3
#: ... or its lag-1 autocorrelation exceeds this many of white noise's standard deviations
#: ``1/sqrt(N)`` while the RMS is above the noise level (a smooth model error reads close to 1).
ADEQUACY_AUTOCORRELATION = 5.0


def noise_level(x) -> float:
    """The standard deviation of white noise on a smooth, densely sampled signal, from its fourth
    differences: ``sqrt(mean(d4^2) / 70)`` (``70 = C(8, 4)``, the variance of the fourth
    difference of unit white noise). A motion sampled at ``n`` points per period contributes
    ``(2 pi / n)^4`` of its amplitude, below 1e-4 for ``n >= 60``: the estimate is the
    noise's wherever the noise is at least that."""
    x = np.asarray(x, float)
    if x.shape[0] < 10:
        return math.nan
    d4 = np.diff(x, n=4)
    return float(np.sqrt(np.mean(d4 * d4) / 70.0))


def residual_diagnostics(residual, data) -> dict:
    """Is the fit's residual the record's noise? Per channel (``residual``, ``data``: ``(N, C)``
    in record units): ``rms`` of the residual, ``noise`` (:func:`noise_level` of the data),
    ``ratio = rms / noise``, ``autocorrelation`` (lag 1) and ``adequate``: ``ratio <=
    ADEQUACY_RATIO`` and not (``autocorrelation > ADEQUACY_AUTOCORRELATION / sqrt(N)`` with
    ``ratio > 1.05``). A model that can represent the data leaves white noise: ratio ~1, correlation
    ~0; a structured residual says the model cannot (another model, a missing parameter).

    **Returns:** ``{channel index: {"rms", "noise", "ratio", "autocorrelation",
    "adequate"}}``.
    """
    r = np.asarray(residual, float)
    d = np.asarray(data, float)
    out = {}
    for c in range(r.shape[1]):
        rc = r[:, c] - np.mean(r[:, c])
        rms = float(np.sqrt(np.mean(r[:, c] ** 2)))
        noise = noise_level(d[:, c])
        den = float(rc @ rc)
        rho = float(rc[1:] @ rc[:-1] / den) if den > 0 else math.nan
        ratio = rms / noise if noise > 0 else math.inf
        limit = ADEQUACY_AUTOCORRELATION / math.sqrt(max(r.shape[0], 1))
        bad = ratio > ADEQUACY_RATIO or (rho > limit and ratio > 1.05)
        out[c] = dict(rms=rms, noise=noise, ratio=ratio, autocorrelation=rho, adequate=not bad)
    return out


#: A free parameter that moves by more than this many of its standard errors when the exact
#: model is fitted instead shows a model error (:func:`compare_models`).
MODEL_SHIFT_SIGMA = 2.0


def compare_models(fit: FitResult, reference: FitResult, name: str = "exact") -> dict:
    """How far ``fit``'s estimates are from the ``reference`` fit of the same record, in the
    reference's standard errors: ``{"reference", "shifts": {param: sigma}, "max_shift",
    "reference_estimates", "adequate"}`` (``adequate``: every shift within
    :data:`MODEL_SHIFT_SIGMA`; parameters the reference cannot determine are left out)."""
    shifts = {}
    for n in fit.names:
        err = reference.stderr.get(n, math.nan)
        if n in reference.estimates and math.isfinite(err) and err > 0:
            shifts[n] = (fit.estimates[n] - reference.estimates[n]) / err
    worst = max((abs(v) for v in shifts.values()), default=0.0)
    return {
        "reference": name,
        "shifts": shifts,
        "max_shift": worst,
        "reference_estimates": dict(reference.estimates),
        "adequate": bool(worst <= MODEL_SHIFT_SIGMA),
    }


def bootstrap_intervals(
    prediction, draw: Callable, n: int, seed: int, refit: Callable, names: Sequence[str]
) -> dict:
    """95% intervals of a parametric bootstrap: ``n`` refits of the fitted motion plus fresh
    noise of the fit's noise model.

    **Arguments:** ``prediction`` ``(N, 2)`` the fitted motion at the record's samples (record
    units); ``draw(rng, shape)`` a draw of the noise (white, or each channel's
    autoregressive model, :mod:`.noise`); ``n`` the number of refits; ``seed``: refit ``b``
    draws its noise from ``default_rng(seed + 1 + b)``; ``refit(x, y)`` fits the record with
    channels ``x, y`` and returns its estimates ``{name: value}``; ``names`` the free
    parameters.

    **Returns:** ``{name: (lo, hi)}``: the 2.5 and 97.5 percentiles of each parameter's
    estimates.
    """
    runs = {name: [] for name in names}
    for b in range(n):
        noisy = prediction + draw(np.random.default_rng(seed + 1 + b), prediction.shape)
        estimates = refit(noisy[:, 0], noisy[:, 1])
        for name in names:
            runs[name].append(estimates[name])
    return {
        name: tuple(float(q) for q in np.percentile(v, [2.5, 97.5])) for name, v in runs.items()
    }

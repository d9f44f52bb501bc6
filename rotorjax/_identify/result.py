"""The result of a fit (:class:`FitResult`): the estimates and their errors, what the data do
not determine, and whether the model represents the record, with the warnings that say so.
"""

from __future__ import annotations

import math

import equinox as eqx
import numpy as np

from .fit import REL_STDERR_LIMIT

#: The built-in models that approximate the exact one (eq. 11): by default a physical record
#: fitted with one of them is fitted with the exact model too (``check_model``), and a
#: structured residual suggests that check only for them.
APPROXIMATE_MODELS = ("coupled", "uncoupled", "high_speed")


class FitResult(eqx.Module):
    """What a fit found: the estimates, their errors, and how far to trust them (returned by
    :func:`rotorjax.identify` and :func:`rotorjax.identify_features`).

    **Arguments:** (the fields, as the fits fill them)

    - ``names``: the free parameters, in the order of ``covariance``;
    - ``estimates``, ``stderr``: ``{name: float}`` for the free parameters (standard errors
      from the Gauss-Newton covariance ``s^2 (J^T J)^-1``, ``s^2`` the residual variance; for a
      trajectory fit its sandwich form under the residual's correlation, see ``noise``);
    - ``values``: every parameter of the fit (free, fixed, and the fitted initial state) at
      the estimate;
    - ``covariance``: ``(p, p)`` of the free parameters, in the order of ``names``;
    - ``residual``: RMS of the data residual in the record's units; ``cost``: half the sum of
      the squared (normalised) residuals the optimiser minimised;
    - ``iterations``, ``converged``: of the best start (``converged``: Levenberg-Marquardt met
      its tolerances, which a local minimum does too: compare ``residual`` with the noise);
      ``start_costs``: every start's cost;
    - ``segment_states``: ``(segments, 4)`` the initial state of each shooting segment in the
      model's scaled units; ``max_defect``: the largest mismatch at a join, relative to the
      record's amplitude;
    - ``identifiable``: ``{name: bool}``: whether the data determine the parameter: false
      where its standard error is ``inf`` and where it exceeds
      :data:`~rotorjax._identify.fit.REL_STDERR_LIMIT` of the estimate (practically
      unidentifiable); ``condition_number``: of the Jacobian in relative
      units (``inf`` when rank deficient); ``null_space``: the parameter directions the data
      do not see, each ``{name: weight}`` in natural units (largest weight 1);
      ``combinations``: what the data do determine about the unidentifiable parameters, each
      ``{"kind", "parameter", "expression", "value", "stderr"}``: ``"exact"`` for a null
      direction (e.g. ``zeta_e + zeta_i``, :func:`~rotorjax._identify.fit.gauss_newton`),
      ``"practical"`` for a practically unidentifiable ``parameter`` (the best-determined
      combination with unit weight on it,
      :func:`~rotorjax._identify.fit.practical_combinations`);
    - ``adequacy``: ``{channel: {...}}`` whether the residual is the record's noise
      (:func:`~rotorjax._identify.diagnostics.residual_diagnostics`; trajectory fits only);
    - ``model_check``: the comparison with a fit of the exact model
      (:func:`~rotorjax._identify.diagnostics.compare_models`; empty when not made);
    - ``intervals``: ``{name: (lo, hi)}`` 95% parametric-bootstrap intervals (empty when not
      made);
    - ``noise``: ``{channel: {"order", "coefficients", "lag1", "inflation"}}`` the
      autoregressive model of each channel's residual the standard errors allow for
      (:mod:`~rotorjax._identify.noise`; order 0: white; trajectory fits only);
    - ``model``: the fitted model's name; ``state_from_record``: the components of the
      initial state held at the record's first samples (``initial_state="record"``).

    **Returns:** (its properties) ``adequate``, ``warnings`` and :meth:`as_dict`.
    """

    names: tuple[str, ...] = eqx.field(static=True)
    estimates: dict
    stderr: dict
    values: dict
    covariance: np.ndarray
    residual: float
    cost: float
    iterations: int
    converged: bool
    start_costs: np.ndarray
    segment_states: np.ndarray
    max_defect: float
    identifiable: dict = eqx.field(default_factory=dict)
    condition_number: float = math.nan
    null_space: tuple = ()
    combinations: tuple = ()
    adequacy: dict = eqx.field(default_factory=dict)
    model_check: dict = eqx.field(default_factory=dict)
    intervals: dict = eqx.field(default_factory=dict)
    noise: dict = eqx.field(default_factory=dict)
    model: str = eqx.field(default="", static=True)
    state_from_record: tuple = eqx.field(default=(), static=True)

    @property
    def adequate(self) -> bool:
        """Whether the model represents the record: the residual is the record's noise on
        every channel (``adequacy``) and, where the exact model was fitted beside it, the
        estimates agree with its (``model_check``). True when not measured."""
        ok = all(d["adequate"] for d in self.adequacy.values())
        return ok and bool(self.model_check.get("adequate", True))

    @property
    def warnings(self) -> list[str]:
        """One sentence per thing the record does not tell or the fit cannot vouch for, each
        with what would help: the parameters the data do not determine (exactly, or
        practically), a residual that is not white noise, a model error the exact model
        shows, an initial state held at the record's first samples."""
        out = []
        lost = [n for n, e in self.stderr.items() if not math.isfinite(e)]
        if lost:
            out.append(
                f"not identifiable from this record: {', '.join(lost)} (standard error inf); "
                "a record with another excitation (a forced run, another speed) separates them"
            )
        for c in self.combinations:
            out.append(_combination_warning(self, c))
        for ch, d in self.adequacy.items():
            if not d["adequate"]:
                out.append(_adequacy_warning(self, ch, d))
        mc = self.model_check
        if mc and not mc["adequate"]:
            worst = max(mc["shifts"], key=lambda n: abs(mc["shifts"][n]))
            out.append(
                f"model error: the {mc['reference']} model (eq. 11) moves {worst} by "
                f"{mc['shifts'][worst]:+.3g} standard errors "
                f"(to {mc['reference_estimates'][worst]:.8g}): at this record's amplitude the "
                f"{self.model} model's approximation changes the estimates by more than their "
                f"errors; fit the {mc['reference']} model"
            )
        if self.state_from_record:
            out.append(
                f"the initial state ({', '.join(self.state_from_record)}) is held at the "
                "record's first samples and finite-difference velocities: their noise biases "
                "every estimate; fit it (initial_state='fit', the default) or fix it at "
                "known values"
            )
        return out

    def as_dict(self) -> dict:
        """A JSON-ready summary (the keys of ``rotorjax identify --json``)."""
        return {
            "estimates": dict(self.estimates),
            "stderr": dict(self.stderr),
            "values": dict(self.values),
            "residual": self.residual,
            "cost": self.cost,
            "iterations": self.iterations,
            "converged": self.converged,
            "start_costs": [float(c) for c in self.start_costs],
            "max_defect": self.max_defect,
            "identifiable": dict(self.identifiable),
            "condition_number": self.condition_number,
            "null_space": [dict(v) for v in self.null_space],
            "combinations": [dict(c) for c in self.combinations],
            "adequate": self.adequate,
            "adequacy": {k: dict(v) for k, v in self.adequacy.items()},
            "model_check": dict(self.model_check),
            "intervals": {k: list(v) for k, v in self.intervals.items()},
            "noise": {k: dict(v) for k, v in self.noise.items()},
            "warnings": self.warnings,
        }


def _combination_warning(fit: FitResult, c: dict) -> str:
    """The warning of one determined combination (:attr:`FitResult.combinations`)."""
    head = f"only {c['expression']} is determined: {c['value']:.8g} +- {c['stderr']:.3g}"
    if c.get("kind", "exact") == "exact":
        return head + " (another excitation, a forced run or another speed, separates them)"
    p = c["parameter"]
    est, err = fit.estimates[p], fit.stderr[p]
    rel = err / abs(est) if est else math.inf
    what = (
        f"{p} is not determined by this record: {est:.4g} +- {err:.3g} (relative error "
        f"{rel:.3g} > {REL_STDERR_LIMIT}; condition number {fit.condition_number:.3g})"
    )
    fix = f"fix {p} if it is known"
    if c["expression"] == p:  # no partner: the record hardly depends on it
        return (
            f"{what}: the record hardly depends on it; a longer record or another excitation "
            f"(a transient from another start, another speed or unbalance) would determine "
            f"it; {fix}"
        )
    return (
        f"{what}: it trades off with the other parameters; {head}; another excitation (a "
        f"transient from another start, another speed or unbalance) separates them; {fix}"
    )


def _adequacy_warning(fit: FitResult, ch: str, d: dict) -> str:
    """The warning of a channel whose residual is not white noise (coloured noise, or a
    model that cannot represent the record), with what would tell and help."""
    noise = fit.noise.get(ch, {})
    colour = (
        f"an AR({noise['order']}) noise model of the residual, lag-1 {noise['lag1']:.2f}"
        if noise.get("order")
        else "the residual's correlation"
    )
    if fit.state_from_record:  # the likeliest cause: a start the model cannot follow
        model = "fit the initial state, held at the record's first samples (initial_state='fit')"
    elif fit.model in APPROXIMATE_MODELS and not fit.model_check:
        model = f"fit the exact model (eq. 11) beside this {fit.model} fit (check_model=True)"
    elif fit.model_check.get("adequate"):
        model = "the exact model agrees with this fit, so look for a parameter held fixed"
    else:
        model = "free a parameter held fixed (B0, phase, the damping) or try another model"
    return (
        f"the {ch} residual is not white noise: {d['ratio']:.3g}x the record's white-noise "
        f"level, lag-1 autocorrelation {d['autocorrelation']:.2f}. Either the noise is "
        f"coloured (the standard errors allow for it: {colour}) or the model cannot "
        f"represent the record: {model}; a residual that follows the motion's frequencies is "
        "a model error, one spread over all frequencies coloured noise"
    )

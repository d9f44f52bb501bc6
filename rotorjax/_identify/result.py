"""The result of a fit (:class:`FitResult`): the estimates and their errors, what the data do
not determine, and whether the model represents the record, with the warnings that say so.
"""

from __future__ import annotations

import math

import equinox as eqx
import numpy as np


class FitResult(eqx.Module):
    """What a fit found: the estimates, their errors, and how far to trust them (returned by
    :func:`rotorjax.identify` and :func:`rotorjax.identify_features`).

    **Arguments:** (the fields, as the fits fill them)

    - ``names``: the free parameters, in the order of ``covariance``;
    - ``estimates``, ``stderr``: ``{name: float}`` for the free parameters (standard errors
      from the Gauss-Newton covariance ``s^2 (J^T J)^-1``, ``s^2`` the residual variance);
    - ``values``: every parameter of the fit (free and fixed) at the estimate;
    - ``covariance``: ``(p, p)`` of the free parameters, in the order of ``names``;
    - ``residual``: RMS of the data residual in the record's units; ``cost``: half the sum of
      the squared (normalised) residuals the optimiser minimised;
    - ``iterations``, ``converged``: of the best start (``converged``: Levenberg-Marquardt met
      its tolerances, which a local minimum does too: compare ``residual`` with the noise);
      ``start_costs``: every start's cost;
    - ``segment_states``: ``(segments, 4)`` the initial state of each shooting segment in the
      model's scaled units; ``max_defect``: the largest mismatch at a join, relative to the
      record's amplitude;
    - ``identifiable``: ``{name: bool}``: whether the data determine the parameter (its
      standard error is ``inf`` where not); ``condition_number``: of the Jacobian in relative
      units (``inf`` when rank deficient); ``null_space``: the parameter directions the data
      do not see, each ``{name: weight}`` in natural units (largest weight 1);
      ``combinations``: what the data do determine among the unidentifiable parameters, each
      ``{"expression", "value", "stderr"}`` (e.g. ``zeta_e + zeta_i``); see
      :func:`~rotorjax._identify.fit.gauss_newton`;
    - ``adequacy``: ``{channel: {...}}`` whether the residual is the record's noise
      (:func:`~rotorjax._identify.diagnostics.residual_diagnostics`; trajectory fits only);
    - ``model_check``: the comparison with a fit of the exact model
      (:func:`~rotorjax._identify.diagnostics.compare_models`; empty when not made);
    - ``intervals``: ``{name: (lo, hi)}`` 95% parametric-bootstrap intervals (empty when not
      made).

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

    @property
    def adequate(self) -> bool:
        """Whether the model represents the record: the residual is the record's noise on
        every channel (``adequacy``) and, where the exact model was fitted beside it, the
        estimates agree with its (``model_check``). True when not measured."""
        ok = all(d["adequate"] for d in self.adequacy.values())
        return ok and bool(self.model_check.get("adequate", True))

    @property
    def warnings(self) -> list[str]:
        """One sentence per parameter (or combination) the data do not determine."""
        out = []
        lost = [n for n, ok in self.identifiable.items() if not ok]
        if lost:
            text = ", ".join(lost)
            out.append(f"not identifiable from this record: {text} (standard error inf)")
        for ch, d in self.adequacy.items():
            if not d["adequate"]:
                out.append(
                    f"the model does not represent the record: the {ch} residual is "
                    f"{d['ratio']:.3g}x the noise level, lag-1 autocorrelation "
                    f"{d['autocorrelation']:.2f} (structured, not noise); the estimates and "
                    "their errors are not to be trusted (another model, e.g. exact?)"
                )
        mc = self.model_check
        if mc and not mc["adequate"]:
            worst = max(mc["shifts"], key=lambda n: abs(mc["shifts"][n]))
            out.append(
                f"model error: the {mc['reference']} model (eq. 11) moves {worst} by "
                f"{mc['shifts'][worst]:+.3g} standard errors "
                f"(to {mc['reference_estimates'][worst]:.8g}): at this record's amplitude the "
                "approximate model changes the estimates by more than their errors; for a "
                f"physical rotor fit the {mc['reference']} model"
            )
        for c in self.combinations:
            out.append(
                f"only {c['expression']} is determined: {c['value']:.8g} +- {c['stderr']:.3g}"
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
            "warnings": self.warnings,
        }

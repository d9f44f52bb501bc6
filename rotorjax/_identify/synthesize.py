"""Synthetic records: the forward map of the fit, for tests, notebooks and planning a
measurement (what would this rotor's record look like, with this much noise?)."""

from __future__ import annotations

from collections.abc import Mapping

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._engine import require_x64
from .._io import Record
from .._model import VectorField, get_model
from .fit import FitSettings
from .parameters import STATE_NAMES, complete_values, parameter_names
from .problem import solve_segments
from .scaling import check_omega, initial_state, setup, time_origin


def synthesize(
    model: str | VectorField,
    time,
    values: Mapping[str, float],
    *,
    units: str = "physical",
    omega: float | None = None,
    noise: float = 0.0,
    seed: int = 0,
    settings: FitSettings | None = None,
) -> Record:
    """Make the record a fit would predict: the exact forward map of :func:`rotorjax.identify`,
    so a fit of a noise-free synthetic record returns ``values``.

    **Arguments:**

    - ``model``: a model name (``"coupled"``, eq. (18); ``"exact"``, eq. (11) of the seed
      paper; ...) or any ``f(tau, y, params)``;
    - ``time``: the sampling times (``t`` [s] of a physical record, ``tau`` of a scaled one);
    - ``values``: ``{name: value}`` in the names of a fit of a ``units`` record (model
      parameters and the initial state ``u0, up0, v0, vp0``); unset ones at their defaults
      (:data:`rotorjax.PAPER_RIG` for a physical record), the initial state at rest;
    - ``units``: ``"physical"`` (``t, x, y``) or ``"scaled"`` (``tau, u, v``);
    - ``omega``: the spin speed [rad/s] of a physical record (0: a free oscillation); omitted
      for a scaled one;
    - ``noise``: the standard deviation of Gaussian noise added to each channel (record
      units), drawn from ``numpy.random.default_rng(seed)``;
    - ``settings``: the ODE solve (:class:`rotorjax.FitSettings`; its defaults).

    **Returns:** a :class:`rotorjax.Record` (source ``"<synthetic>"``).

    **Raises:** ``ValueError`` for an unknown parameter name, a value out of range, a
    missing or superfluous ``omega``, or a simulation that fails (non-finite states).
    """
    require_x64()
    settings = FitSettings() if settings is None else settings
    field = get_model(model)
    omega = check_omega(units, omega)
    time = np.asarray(time, float)
    for n in values:
        if n not in parameter_names(units):
            raise ValueError(
                f"unknown parameter {n!r} for a {units} record: choose from "
                f"{', '.join(parameter_names(units))}"
            )
    vals = complete_values(units, {**dict.fromkeys(STATE_NAMES, 0.0), **values})
    st = setup({n: jnp.asarray(v) for n, v in vals.items()}, units, omega)
    y0 = initial_state(vals, st)
    tau = st.tau0 + st.tau_per_t * (jnp.asarray(time) - time_origin(units, time[0]))
    ys = eqx.filter_jit(solve_segments)(field, st.params, tau[None], y0[None], settings)[0]
    xy = np.asarray(ys[:, jnp.array([0, 2])] / st.u_per_x)
    if not np.all(np.isfinite(xy)):
        raise ValueError("synthesize: the simulation failed (non-finite states)")
    if noise:
        xy = xy + noise * np.random.default_rng(seed).standard_normal(xy.shape)
    return Record(time, xy[:, 0], xy[:, 1], units=units, source="<synthetic>")

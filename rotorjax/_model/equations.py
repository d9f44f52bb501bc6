"""The rotor's equations of motion, written once as pure functions ``f(tau, state, params)``.

The state is ``(u, u', v, v')`` in the scaled coordinates of eq. (15) of the seed paper, with
``' = d/dtau`` and ``tau = omega t``. Every model shares that state (the exact model of
eq. (11) too: it is written in the same scaled variables), so every analysis and plot works
with any of them, and with any user vector field of the same signature. The names of the
state components are written here once (:data:`STATE_NAMES`, :data:`STATE_LABELS`) for
everything that prints, plots, stores or parses them.
"""

from __future__ import annotations

from collections.abc import Callable

import jax.numpy as jnp
from jaxtyping import Array, Float

from .params import Params
from .trig import sincos

#: A vector field: ``f(tau, state, params) -> d state / d tau``.
VectorField = Callable[[Float[Array, ""], Float[Array, " n"], Params], Float[Array, " n"]]

#: The identifiers of the state components ``(u, u', v, v')`` of every model, in state order
#: (``up`` is ``u' = du/dtau``): names for files, fields and parameters (``up0``: ``u'(0)``).
STATE_NAMES = ("u", "up", "v", "vp")
#: The printed labels of the same components, in the same order.
STATE_LABELS = ("u", "u'", "v", "v'")
#: Printed label -> index into the state.
STATE_COMPONENTS = {label: i for i, label in enumerate(STATE_LABELS)}
#: The indices of the displacements ``u`` and ``v`` in the state (the components whose
#: spectra, orbits and whirl amplitude the paper reads).
DISPLACEMENTS = (STATE_COMPONENTS["u"], STATE_COMPONENTS["v"])


def _rotor(tau, y, p: Params, ku, kv, cross: bool):
    """Assemble ``(u', u'', v', v'')`` from the restoring forces ``ku``, ``kv``.

    Damping ``(he + hi)``, the internal-damping cross terms ``+hi v`` / ``-hi u`` (when
    ``cross``), the unbalance ``B1 (cos tau, sin tau)`` and the weight ``-B0`` are common to
    eqs. (11) and (16)-(22) of the seed paper.
    """
    up, vp = y[1], y[3]
    h = p.he + p.hi
    sin, cos = sincos(tau)  # vectorisable sin/cos (XLA's CPU ones run element by element)
    upp = p.B1 * cos - h * up - ku
    vpp = p.B1 * sin - p.B0 - h * vp - kv
    if cross:
        upp = upp - p.hi * y[2]
        vpp = vpp + p.hi * y[0]
    return jnp.stack([up, upp, vp, vpp])


def coupled(tau, y, p: Params):
    """The coupled Duffing pair, eq. (18) of the seed paper: the default model.

    ::

        u'' + (he + hi) u' + hi v + u^3 + (1/r^2 + v^2) u = B1 cos(tau)
        v'' + (he + hi) v' - hi u + v^3 + (1/r^2 + u^2) v = B1 sin(tau) - B0

    **Arguments:**

    - ``tau``: the forcing phase ``tau = omega t`` (a scalar);
    - ``y``: the state ``(u, u', v, v')`` (see :data:`STATE_LABELS`);
    - ``p``: the :class:`~rotorjax.Params` of one rotor (or of a batch, inside ``vmap``).

    **Returns:** ``(u', u'', v', v'')``, an array of the shape of ``y``.
    """
    u, v = y[0], y[2]
    k = 1.0 / p.r**2 + u * u + v * v
    return _rotor(tau, y, p, k * u, k * v, cross=True)


def exact(tau, y, p: Params):
    """The exact wire force, eq. (11) of the seed paper: no small-amplitude expansion.

    Written in the scaled variables of eq. (15) (``u_bar = r u / sqrt(mu)``) so that it
    shares the state of the other models. Multiplying eq. (11) by ``sqrt(mu) / r`` gives::

        u'' + (he + hi) u' + hi v + k u = B1 cos(tau)
        v'' + (he + hi) v' - hi u + k v = B1 sin(tau) - B0
        k = (1/r^2) [ (1 - 2 mu) / sqrt(1 + (r^2/mu)(u^2 + v^2)) + 2 mu ]

    For small amplitudes ``k -> 1/r^2 + (1 - 1/(2 mu)) (u^2 + v^2)``: the coupled model (18)
    up to the paper's approximation ``1 - EA/T0 ~ -EA/T0``.

    **Arguments:**

    - ``tau``: the forcing phase ``tau = omega t`` (a scalar);
    - ``y``: the state ``(u, u', v, v')`` (see :data:`STATE_LABELS`);
    - ``p``: the :class:`~rotorjax.Params` of one rotor (or of a batch, inside ``vmap``).

    **Returns:** ``(u', u'', v', v'')``, an array of the shape of ``y``.
    """
    u, v = y[0], y[2]
    rho2 = (p.r**2 / p.mu) * (u * u + v * v)
    k = ((1.0 - 2.0 * p.mu) / jnp.sqrt(1.0 + rho2) + 2.0 * p.mu) / p.r**2
    return _rotor(tau, y, p, k * u, k * v, cross=True)


def uncoupled(tau, y, p: Params):
    """Two independent Duffing equations, eqs. (19)-(20) of the seed paper.

    The coupling terms of (18), internal-damping cross terms included, are dropped::

        u'' + (he + hi) u' + u / r^2 + u^3 = B1 cos(tau)
        v'' + (he + hi) v' + v / r^2 + v^3 = B1 sin(tau) - B0

    **Arguments:**

    - ``tau``: the forcing phase ``tau = omega t`` (a scalar);
    - ``y``: the state ``(u, u', v, v')`` (see :data:`STATE_LABELS`);
    - ``p``: the :class:`~rotorjax.Params` of one rotor (or of a batch, inside ``vmap``).

    **Returns:** ``(u', u'', v', v'')``, an array of the shape of ``y``.
    """
    u, v = y[0], y[2]
    return _rotor(tau, y, p, u / p.r**2 + u**3, v / p.r**2 + v**3, cross=False)


def high_speed(tau, y, p: Params):
    """The high-speed limit ``r -> infinity`` of eqs. (19)-(20): Ueda's Duffing pair.

    Eqs. (21)-(22) of the seed paper::

        u'' + (he + hi) u' + u^3 = B1 cos(tau)
        v'' + (he + hi) v' + v^3 = B1 sin(tau) - B0

    **Arguments:**

    - ``tau``: the forcing phase ``tau = omega t`` (a scalar);
    - ``y``: the state ``(u, u', v, v')`` (see :data:`STATE_LABELS`);
    - ``p``: the :class:`~rotorjax.Params` of one rotor (or of a batch, inside ``vmap``).

    **Returns:** ``(u', u'', v', v'')``, an array of the shape of ``y``.
    """
    u, v = y[0], y[2]
    return _rotor(tau, y, p, u**3, v**3, cross=False)


#: The built-in models by name: what a ``model`` argument given as a string may be.
MODELS: dict[str, VectorField] = {
    "coupled": coupled,
    "exact": exact,
    "uncoupled": uncoupled,
    "high_speed": high_speed,
}


def get_model(model: str | VectorField) -> VectorField:
    """Resolve a ``model`` argument to its vector field, so names and callables work alike.

    **Arguments:**

    - ``model``: a name in :data:`MODELS` or a vector field ``f(tau, state, params)``.

    **Returns:** the vector field: the built-in one of that name, or ``model`` itself when it
    is callable (user vector fields work everywhere a name does).

    **Raises:** ``ValueError`` for an unknown name (or anything else that is not callable).
    """
    if callable(model):
        return model
    if isinstance(model, str) and model in MODELS:
        return MODELS[model]
    raise ValueError(
        f"unknown model {model!r}: choose one of {', '.join(MODELS)} "
        "or pass a callable f(tau, state, params)"
    )


def model_name(model: str | VectorField) -> str:
    """A printable name for a model (its registry name, or the function's qualified name)."""
    if isinstance(model, str):
        return model
    for name, f in MODELS.items():
        if f is model:
            return name
    return getattr(model, "__qualname__", repr(model))

"""From what a user passes to flat lanes: the state size of a model, the broadcast of
parameters against initial states, and the number of lanes before anything is built.

The engine works on flat batches (lanes first, one rotor a lane); the entry points
(:func:`rotorjax.simulate`, :func:`rotorjax.lyapunov`, shooting) broadcast ``params`` and
``y0`` here and reshape their results back to the batch shape.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._model import MODELS, PARAM_NAMES, Params


def flatten_batch(params: Params, y0, n_state: int):
    """Broadcast parameters and initial states together and flatten them to lanes.

    **Arguments:** ``params`` (:class:`rotorjax.Params`), ``y0`` ``(..., n_state)``.

    **Returns:** ``(batch, flat_params, flat_y0)``: the broadcast batch shape, the
    parameters with fields ``(B,)`` and the states ``(B, n_state)``, ``B = prod(batch)``, as
    NumPy arrays (JAX arrays given are copied to the host).

    **Raises:** ``ValueError`` when ``y0``'s last axis is not the state or the two do not
    broadcast.
    """
    y0 = np.asarray(y0, float)  # host arrays: the chunks are cut from them on the host
    if y0.ndim == 0 or y0.shape[-1] != n_state:
        raise ValueError(
            f"y0 must have a last axis of length {n_state} (the state), got shape {tuple(y0.shape)}"
        )
    try:
        batch = np.broadcast_shapes(tuple(params.batch_shape), y0.shape[:-1])
    except ValueError as err:
        raise ValueError(
            f"params (batch shape {params.batch_shape}) and y0 (batch shape "
            f"{y0.shape[:-1]}) do not broadcast together"
        ) from err
    n = int(np.prod(batch)) if batch else 1
    # NumPy's broadcasts, not JAX's: an eager JAX op compiles a program for every new shape
    flat_p = Params(
        **{
            name: np.broadcast_to(np.asarray(getattr(params, name), float), batch).reshape(n)
            for name in PARAM_NAMES
        }
    )
    flat_y = np.broadcast_to(y0, (*batch, n_state)).reshape(n, n_state)
    return batch, flat_p, flat_y


def state_size(field, params: Params, y0) -> int:
    """The state size of a vector field, checked against the initial states.

    **Arguments:** the vector field ``field(tau, y, params)`` (a built-in model has 4
    states; a user field takes ``y0``'s last axis), ``params``, ``y0`` ``(..., n)``.

    **Returns:** ``n``.

    **Raises:** ``ValueError`` when ``y0`` has the wrong last axis, or the field cannot be
    evaluated on such a state or does not return one.
    """
    y0 = np.asarray(y0, float)
    builtin = any(field is f for f in MODELS.values())
    n = 4 if builtin or y0.ndim == 0 else y0.shape[-1]
    if y0.ndim == 0 or y0.shape[-1] != n:
        raise ValueError(
            f"y0 must have a last axis of length {n} (the state), got shape {tuple(y0.shape)}"
        )
    # abstract values only: no eager op on the parameters (each would compile a program)
    scalar = jax.ShapeDtypeStruct((), jnp.result_type(float))
    p0 = jax.tree_util.tree_map(lambda x: scalar, params)  # not broadcast: no eager op
    try:
        out = jax.eval_shape(field, scalar, jax.ShapeDtypeStruct((n,), scalar.dtype), p0)
    except Exception as err:  # a user field that cannot be traced
        raise ValueError(
            f"the vector field could not be evaluated on a state of size {n}: {err}"
        ) from err
    if getattr(out, "shape", None) != (n,):
        shape = getattr(out, "shape", None)
        hint = (
            f" (a model of {shape[0]} states needs y0 of {shape[0]} components; without y0"
            " the state is the rotor's four)"
            if not builtin and shape is not None and len(shape) == 1
            else ""
        )
        raise ValueError(
            f"the vector field must return a state of shape ({n},), "
            f"got {getattr(out, 'shape', out)}{hint}"
        )
    return n


def batch_lanes(params: Params, y0) -> int:
    """The number of lanes ``params`` and ``y0`` broadcast to (0 when they do not: the caller's
    own broadcasting then names the problem), without materialising them."""
    try:
        shape = np.broadcast_shapes(tuple(params.batch_shape), tuple(np.shape(y0)[:-1]))
    except ValueError:
        return 0
    return int(np.prod(shape, dtype=float)) if shape else 1

"""The map between a record and the model: the time variable, the units, and the model's
parameters at the fitted values (traceable, so the fit differentiates through it).

The models are written in ``tau = omega t`` with ``r = omega / omega0``, which is singular at
``omega = 0``. A record is either

- ``"scaled"`` (columns ``tau, u, v``): simulated as it is, parameters ``r, he, hi, B0, B1,
  mu``;
- ``"physical"`` (columns ``t, x, y`` in s and m) of the rotor ``L, d, m, E, T0, e, zeta_e,
  zeta_i, g`` spinning at ``omega`` [rad/s]: for ``omega > 0``, ``tau = omega (t - t_0) +
  phase`` (``phase`` the unbalance phase at the first sample) and the parameters are those of
  :meth:`rotorjax.PhysicalRotor.params`; for a free oscillation at ``omega = 0`` the time
  scale is ``omega0`` instead: ``tau = omega0 (t - t_0)``, ``r = 1``, ``B1 = 0`` (no unbalance
  force), ``B0 = sqrt(mu) g / (omega0^2 L)`` (the disk weight), and since the
  internal-damping cross terms of eq. (9) scale with the spin speed they vanish: ``hi = 0``,
  ``he = 2 (zeta_e + zeta_i)``. A free decay therefore identifies only ``zeta_e + zeta_i``; a
  forced record separates them. Motion maps by eq. (15): ``u = sqrt(mu) x / (r L)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp

from .._model import Params, damping_coefficient
from .parameters import SCALED_NAMES

Array = jax.Array


class Setup(eqx.Module):
    """The model's parameters and the maps between the record and the model's state."""

    params: Params
    tau_per_t: Array
    tau0: Array  # tau at the record's first sample
    u_per_x: Array  # model position per record position
    up_per_xdot: Array  # model velocity per record velocity


def setup(values: dict, units: str, omega: float | None) -> Setup:
    """The model's parameters and the record-to-model maps at the parameter ``values`` of a
    ``units`` record spinning at ``omega`` (traceable: jnp only; see the module docstring)."""
    one = jnp.asarray(1.0)
    if units == "scaled":
        p = Params(**{n: values[n] for n in SCALED_NAMES})
        return Setup(p, one, jnp.asarray(0.0), one, one)
    v = values
    area = jnp.pi / 4 * v["d"] ** 2
    mu = v["E"] * area / (2 * v["T0"])
    omega0 = jnp.sqrt(2 * v["T0"] / (v["m"] * v["L"]))
    sqmu = jnp.sqrt(mu)
    if omega is not None and omega > 0:
        r = omega / omega0
        p = Params(
            r=r,
            he=damping_coefficient(v["zeta_e"], r),
            hi=damping_coefficient(v["zeta_i"], r),
            B0=sqmu / r * v["g"] / (omega**2 * v["L"]),
            B1=sqmu / r * v["e"] / v["L"],
            mu=mu,
        )
        tau_per_t, tau0 = jnp.asarray(float(omega)), v["phase"] + 0.0 * omega0
    else:
        r = one
        p = Params(
            r=r,
            he=2 * (v["zeta_e"] + v["zeta_i"]),  # eq. (17) at r = 1, the damping of both
            hi=0.0 * v["zeta_i"],
            B0=sqmu * v["g"] / (omega0**2 * v["L"]),
            B1=0.0 * v["e"],
            mu=mu,
        )
        tau_per_t, tau0 = omega0, 0.0 * omega0
    u_per_x = sqmu / (r * v["L"])
    return Setup(p, tau_per_t, tau0, u_per_x, u_per_x / tau_per_t)


def initial_state(v: Mapping, st: Setup):
    """The initial state ``u0, up0, v0, vp0`` (record units) in the model's units."""
    return jnp.stack(
        [
            v["u0"] * st.u_per_x,
            v["up0"] * st.up_per_xdot,
            v["v0"] * st.u_per_x,
            v["vp0"] * st.up_per_xdot,
        ]
    )


def time_origin(units: str, first_time):
    """The record time at which ``tau = tau0``: a scaled record's ``tau`` is absolute (the
    forcing is ``cos tau``); a physical record's time starts at its first sample."""
    return 0.0 * first_time if units == "scaled" else first_time


def check_omega(units: str, omega) -> float | None:
    """The spin speed of a ``units`` record as a float (``None`` for a scaled record).

    **Raises:** ``ValueError`` for ``omega`` given with a scaled record, missing for a
    physical one, or not finite and ``>= 0``.
    """
    if units == "scaled":
        if omega is not None:
            raise ValueError("omega: a scaled (tau, u, v) record carries its own time; omit omega")
        return None
    if omega is None:
        raise ValueError(
            "omega: a physical (t, x, y) record needs the spin speed omega [rad/s] "
            "(0 for a free oscillation)"
        )
    omega = float(omega)
    if not (math.isfinite(omega) and omega >= 0):
        raise ValueError(f"omega must be finite and >= 0, got {omega!r}")
    return omega

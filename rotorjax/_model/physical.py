"""The physical rotor (a disk on a taut piano wire) and its dimensionless parameters.

Implements eqs. (7), (14), (15) and (17) of the seed paper and the conversion factors of its
section 7 between the scaled state ``(u, u', tau)`` and the disk-centre motion ``(x, xdot, t)``.
:class:`PhysicalRotor` holds the rig (SI units) and gives the :class:`~rotorjax.Params` and
:class:`Scales` at any speed; :func:`fixed_rotor_path` moves one rotor's parameters to another
speed without the rig.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .params import Params, _check, damping_coefficient

#: Standard gravity, m/s^2.
G_STANDARD = 9.80665


class PhysicalRotor(eqx.Module):
    """A physical rig in SI units, to get the dimensionless parameters at any speed.

    A disk of mass ``m`` [kg] at the middle of a wire of diameter ``d`` [m] and Young's
    modulus ``E`` [Pa], with half-span ``L`` [m], reference tension ``T0`` [N], mass
    eccentricity ``e`` [m] and damping fractions ``zeta_e``, ``zeta_i`` of the critical
    damping (eq. 7 of the seed paper), under gravity ``g`` [m/s^2]. The speed ``omega``
    [rad/s] is given per call (:meth:`params`, :meth:`scales`), so one rotor serves a whole
    run-up. Scalars or arrays (they broadcast).

    **Raises:** ``ValueError`` naming the field when a value is not positive (``L``, ``d``,
    ``m``, ``E``, ``T0``, ``g``) or negative (``e``, ``zeta_e``, ``zeta_i``).
    """

    L: float
    d: float
    m: float
    E: float
    T0: float
    e: float = 0.0
    zeta_e: float = 0.0
    zeta_i: float = 0.0
    g: float = G_STANDARD

    def __check_init__(self):
        for name in ("L", "d", "m", "E", "T0", "g"):
            _check(name, getattr(self, name), positive=True)
        for name in ("e", "zeta_e", "zeta_i"):
            _check(name, getattr(self, name), nonnegative=True)

    @property
    def area(self):
        """Wire cross-section ``A = pi d^2 / 4`` [m^2]."""
        return math.pi / 4 * np.asarray(self.d) ** 2

    @property
    def mu(self):
        """``mu = EA / (2 T0)``, eq. (14)."""
        return self.E * self.area / (2 * np.asarray(self.T0))

    @property
    def omega0(self):
        """Linearised natural frequency ``omega0 = sqrt(2 T0 / (m L))``, eq. (7), rad/s."""
        return np.sqrt(2 * np.asarray(self.T0) / (np.asarray(self.m) * self.L))

    def speed_ratio(self, omega):
        """``r = omega / omega0`` (eq. 10) at ``omega`` [rad/s]; ``ValueError`` unless
        ``omega > 0``."""
        _check("omega", omega, positive=True)
        return np.asarray(omega) / self.omega0

    def params(self, omega) -> Params:
        """The dimensionless parameters of this rotor at one speed (or an array of them).

        Eqs. (14) and (17) of the seed paper::

            r = omega/omega0,  mu = EA/(2 T0),  he = 2 zeta_e / r,  hi = 2 zeta_i / r,
            B0 = (sqrt(mu)/r) g/(omega^2 L),   B1 = (sqrt(mu)/r) e/L

        **Arguments:** ``omega``: the spin speed [rad/s] (> 0).

        **Returns:** the :class:`~rotorjax.Params`.

        **Raises:** ``ValueError`` naming ``omega`` unless it is positive.
        """
        r = self.speed_ratio(omega)
        s = np.sqrt(self.mu) / r
        omega = np.asarray(omega)
        return Params(
            r=r,
            he=damping_coefficient(self.zeta_e, r),
            hi=damping_coefficient(self.zeta_i, r),
            B0=s * self.g / (omega**2 * self.L),
            B1=s * np.asarray(self.e) / self.L,
            mu=self.mu,
        )

    def scales(self, omega) -> Scales:
        """The factors between the scaled state and the disk-centre motion at one speed.

        **Arguments:** ``omega``: the spin speed [rad/s] (> 0).

        **Returns:** the :class:`Scales` (``u/x = sqrt(mu)/(r L)``, eqs. (8), (15)).

        **Raises:** ``ValueError`` naming ``omega`` unless it is positive.
        """
        r = self.speed_ratio(omega)
        u_per_x = np.sqrt(self.mu) / (r * self.L)
        return Scales(
            u_per_x=u_per_x,
            uprime_per_xdot=u_per_x / np.asarray(omega),
            tau_per_t=np.asarray(omega),
        )


class Scales(eqx.Module):
    """The factors between the scaled state and the disk-centre motion at one speed.

    The conversion factors of section 7 of the seed paper: ``u = u_per_x x`` (the same for
    ``v``, ``y``), ``u' = uprime_per_xdot xdot``, ``tau = tau_per_t t``. From eqs. (8), (15):
    ``u/x = sqrt(mu)/(r L)`` and ``u'/xdot = u/x / omega``. Made by
    :meth:`PhysicalRotor.scales`; the figures take one for their dimensional axes.
    """

    u_per_x: float
    uprime_per_xdot: float
    tau_per_t: float

    def to_physical(self, state):
        """Map a state ``(..., 4)`` = ``(u, u', v, v')`` (state order, see
        :data:`~rotorjax._model.equations.STATE_LABELS`) to ``(x, xdot, y, ydot)`` in m, m/s."""
        state = np.asarray(state)
        factors = np.array([self.u_per_x, self.uprime_per_xdot, self.u_per_x, self.uprime_per_xdot])
        return state / factors

    def to_scaled(self, physical):
        """Map ``(x, xdot, y, ydot)`` in m, m/s to the scaled state ``(u, u', v, v')``."""
        physical = np.asarray(physical)
        factors = np.array([self.u_per_x, self.uprime_per_xdot, self.u_per_x, self.uprime_per_xdot])
        return physical * factors


def fixed_rotor_path(r, reference: Params) -> Params:
    """The parameters of one physical rotor run at other speeds, from its parameters at one.

    By eq. (17) of the seed paper ``he, hi, B1 ~ 1/r`` and ``B0 ~ 1/r^3`` (``mu`` is fixed).
    With ``reference = Params(3.5, 0.05, 0, 0.045, 0.179)`` this is eq. (27) of the seed
    paper, the path of its Fig. 6.

    **Arguments:**

    - ``r``: the speed ratio(s) to go to (> 0; an array gives a batch);
    - ``reference``: the :class:`~rotorjax.Params` at the reference speed ratio
      ``reference.r``.

    **Returns:** the :class:`~rotorjax.Params` at ``r``. Traceable in ``r``, so it can be
    differentiated along.

    **Raises:** ``ValueError`` naming ``r`` unless a concrete ``r`` is positive.
    """
    _check("r", r, positive=True)
    r = jnp.asarray(r, float)
    q = jnp.asarray(reference.r) / r
    return Params(
        r=r,
        he=reference.he * q,
        hi=reference.hi * q,
        B0=reference.B0 * q**3,
        B1=reference.B1 * q,
        mu=reference.mu,
    )

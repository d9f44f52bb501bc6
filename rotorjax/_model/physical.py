"""The physical rotor (a disk on a taut piano wire) and its dimensionless parameters.

Implements eqs. (7), (14), (15) and (17) of the seed paper and the conversion factors of its
section 7 between the scaled state ``(u, u', tau)`` and the disk-centre motion ``(x, xdot, t)``.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .params import Params, _check

#: Standard gravity, m/s^2.
G_STANDARD = 9.80665


class PhysicalRotor(eqx.Module):
    """PhysicalRotor(L, d, m, E, T0, e, zeta_e=0, zeta_i=0, g=G_STANDARD)

    A disk of mass ``m`` [kg] at the middle of a wire of diameter ``d`` [m] and Young's
    modulus ``E`` [Pa], with half-span ``L`` [m], reference tension ``T0`` [N], mass
    eccentricity ``e`` [m] and damping fractions ``zeta_e``, ``zeta_i`` of the critical
    damping (eq. 7 of the seed paper). The speed ``omega`` [rad/s] is given per call, so one
    rotor serves a whole run-up. Scalars or arrays (they broadcast).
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
        """``r = omega / omega0`` (eq. 10)."""
        _check("omega", omega, positive=True)
        return np.asarray(omega) / self.omega0

    def params(self, omega) -> Params:
        """params(omega)

        The dimensionless parameters at speed ``omega`` [rad/s], eqs. (14) and (17)::

            r = omega/omega0,  mu = EA/(2 T0),  he = 2 zeta_e / r,  hi = 2 zeta_i / r,
            B0 = (sqrt(mu)/r) g/(omega^2 L),   B1 = (sqrt(mu)/r) e/L
        """
        r = self.speed_ratio(omega)
        s = np.sqrt(self.mu) / r
        omega = np.asarray(omega)
        return Params(
            r=r,
            he=2 * np.asarray(self.zeta_e) / r,
            hi=2 * np.asarray(self.zeta_i) / r,
            B0=s * self.g / (omega**2 * self.L),
            B1=s * np.asarray(self.e) / self.L,
            mu=self.mu,
        )

    def scales(self, omega) -> Scales:
        """The factors between the scaled state and the disk-centre motion at ``omega``."""
        r = self.speed_ratio(omega)
        u_per_x = np.sqrt(self.mu) / (r * self.L)
        return Scales(
            u_per_x=u_per_x,
            uprime_per_xdot=u_per_x / np.asarray(omega),
            tau_per_t=np.asarray(omega),
        )


class Scales(eqx.Module):
    """Scales(u_per_x, uprime_per_xdot, tau_per_t)

    Conversion factors of section 7 of the seed paper: ``u = u_per_x x`` (the same for
    ``v``, ``y``), ``u' = uprime_per_xdot xdot``, ``tau = tau_per_t t``. From eqs. (8), (15):
    ``u/x = sqrt(mu)/(r L)`` and ``u'/xdot = u/x / omega``.
    """

    u_per_x: float
    uprime_per_xdot: float
    tau_per_t: float

    def to_physical(self, state):
        """Map a state ``(..., 4)`` = ``(u, u', v, v')`` to ``(x, xdot, y, ydot)`` in m, m/s."""
        state = np.asarray(state)
        factors = np.array([self.u_per_x, self.uprime_per_xdot, self.u_per_x, self.uprime_per_xdot])
        return state / factors

    def to_scaled(self, physical):
        """Map ``(x, xdot, y, ydot)`` in m, m/s to the scaled state ``(u, u', v, v')``."""
        physical = np.asarray(physical)
        factors = np.array([self.u_per_x, self.uprime_per_xdot, self.u_per_x, self.uprime_per_xdot])
        return physical * factors


def fixed_rotor_path(r, reference: Params) -> Params:
    """fixed_rotor_path(r, reference)

    The parameters of one physical rotor run at another speed ratio ``r``, given its
    parameters at a reference speed: by eq. (17) ``he, hi, B1 ~ 1/r`` and ``B0 ~ 1/r^3``
    (``mu`` is fixed). Traceable, so it can be differentiated along. With
    ``reference = Params(3.5, 0.05, 0, 0.045, 0.179)`` this is eq. (27) of the seed paper,
    the path of its Fig. 6.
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

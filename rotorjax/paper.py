"""The seed paper's cases, rig and laws as named constants.

"Non-Periodic Motions of a Jeffcott Rotor with Non-Linear Elastic Restoring Forces",
Nonlinear Dynamics (1996). Scripts, tests, notebooks and the library's defaults take the
paper's numbers from here, so each is written once.

Scaled parameters are :class:`rotorjax.Params` keyword dictionaries (``Params(**CASE_26)``)
so they can be edited with ``dict(CASE_26, B1=0.2)``; the rig is a dictionary of
:class:`rotorjax.PhysicalRotor` arguments.
"""

from __future__ import annotations

from ._model import G_STANDARD, Params, PhysicalRotor

#: Case (26): the chaotic motion of Figs. 5 and 8 (external damping only).
CASE_26 = dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
#: Case (26) with the damping moved to the internal term (the comparison of section 5).
CASE_26_INTERNAL = dict(r=3.5, he=0.0, hi=0.05, B0=0.045, B1=0.179)
#: Case (28): the quasi-periodic motion of Figs. 9 and 10, the rig's operating point.
CASE_28 = dict(r=2.16, he=0.0015, hi=0.002, B0=0.029, B1=0.02)

#: The damping of the three panels of Fig. 4: ``(he, hi)``.
FIG4_DAMPING = {"a": (0.05, 0.0), "b": (0.0, 0.05), "c": (0.005, 0.005)}

#: The rig of sections 6-7, eqs. (29) and (31) (SI units); ``E`` of piano wire (not given
#: in the text). Arguments of :class:`rotorjax.PhysicalRotor`.
RIG = dict(L=0.3, d=1.2e-3, m=0.4, E=206e9, T0=170.0, e=0.5e-3)
#: The rig's spin speed in section 7 [rad/s], at which it runs at case (28).
RIG_OMEGA = 115.2
#: The rig as the identification's defaults: :data:`RIG`, no damping, standard gravity, zero
#: unbalance phase (the arguments :func:`rotorjax.identify` fills in for a physical record).
PAPER_RIG = dict(RIG, zeta_e=0.0, zeta_i=0.0, g=G_STANDARD, phase=0.0)

#: The paper's printed numbers of eq. (32) and section 7: ``(value, last printed digit)``.
PAPER_CONVERSION = {
    "r": (2.16, 0.01),
    "B0": (0.029, 0.001),
    "B1": (0.02, 0.01),
    "omega0": (53.3, 0.1),
    "sqrt_mu": (26.177, 0.001),
    "u_per_x": (40.4, 0.1),
    "uprime_per_xdot": (0.351, 0.001),
}


def case(name: str) -> Params:
    """The scaled parameters of a named case: ``"26"``, ``"26_internal"`` or ``"28"``.

    **Raises:** ``ValueError`` naming the known cases for any other name.
    """
    cases = {"26": CASE_26, "26_internal": CASE_26_INTERNAL, "28": CASE_28}
    if name not in cases:
        raise ValueError(f"unknown case {name!r}; the paper's cases are {sorted(cases)}")
    return Params(**cases[name])


def rig() -> PhysicalRotor:
    """The paper's rig (:data:`RIG`) as a :class:`rotorjax.PhysicalRotor`."""
    return PhysicalRotor(**RIG)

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

#: The horizon of sections 4 and 5: 2000 transient and 2000 recorded cycles, from rest.
PAPER_CYCLES = (2000, 2000)

#: Eq. (23): Ueda's Duffing equation (22) is chaotic here (section 4; no initial state given).
EQ23 = dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.16)
#: Eq. (24): the second chaotic point of eq. (22) in section 4.
EQ24 = dict(r=3.5, he=0.05, hi=0.0, B0=0.03, B1=0.16)
#: Ueda's chaotic forcing of eq. (21) (``B1 = 7.5`` at ``h = 0.05``), the "rather high B1"
#: of section 4, against the small ``B1`` of eqs. (23)-(24).
UEDA_B1 = 7.5

#: The reference rotor of eq. (27), the path of Fig. 6: case (26) run at other ``r``.
EQ27_REFERENCE = CASE_26

#: The damping of the three panels of Fig. 4: ``(he, hi)``.
FIG4_DAMPING = {"a": (0.05, 0.0), "b": (0.0, 0.05), "c": (0.005, 0.005)}
#: The grid of Fig. 4 and eq. (25) at ``r = 3.5``: ``B0`` from 0.02 to 0.08 by 0.01 ...
FIG4_B0 = dict(start=0.02, stop=0.08, step=0.01)
#: ... and ``B1`` from 0.02 to 0.24 by 0.02.
FIG4_B1 = dict(start=0.02, stop=0.24, step=0.02)
#: Section 4: 7 x 12 = 84 integrations per panel and initial set, 756 in all (9 sets).
FIG4_ROTORS = 84

#: Fig. 5 (a, b): the window of ``tau`` it shows, about 20 cycles after the first 2000.
FIG5_WINDOW = (12765.0, 12915.0)

#: Fig. 6: ``r`` from 0.5 to 10 by 0.25 (39 values) along eq. (27).
FIG6_R = dict(start=0.5, stop=10.0, step=0.25)
#: Fig. 6: 2000 transient cycles, then 200 section points per initial set.
FIG6_CYCLES = (2000, 200)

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


def eq27(r):
    """Eq. (27) as printed: the parameters of case (26)'s rotor run at speed ratio ``r``.

    An independent writing of the law that :func:`rotorjax.fixed_rotor_path` implements, to
    check it against.

    **Arguments:**

    - ``r``: the speed ratio(s), a float or a NumPy array.

    **Returns:** a dictionary ``{"he": 0.05 * 3.5 / r, "B0": 0.045 * (3.5 / r) ** 3,
    "B1": 0.179 * 3.5 / r}`` of arrays shaped like ``r``.
    """
    c = EQ27_REFERENCE
    return dict(he=c["he"] * c["r"] / r, B0=c["B0"] * (c["r"] / r) ** 3, B1=c["B1"] * c["r"] / r)


def grid_axis(axis: dict) -> list[float]:
    """The values of one of the paper's evenly spaced grid axes (:data:`FIG4_B0`, ...).

    **Arguments:**

    - ``axis``: a ``dict(start=, stop=, step=)``, both ends included.

    **Returns:** the list ``[start + step * i for i in range(n)]``, ``n`` the number of steps
    from ``start`` to ``stop`` plus one.
    """
    n = round((axis["stop"] - axis["start"]) / axis["step"]) + 1
    return [axis["start"] + axis["step"] * i for i in range(n)]


def case(name: str) -> Params:
    """The scaled parameters of one of the paper's named cases, ready to integrate.

    **Arguments:**

    - ``name``: ``"26"`` (:data:`CASE_26`), ``"26_internal"`` (:data:`CASE_26_INTERNAL`) or
      ``"28"`` (:data:`CASE_28`).

    **Returns:** a :class:`rotorjax.Params`.

    **Raises:** ``ValueError`` naming the known cases for any other name.
    """
    cases = {"26": CASE_26, "26_internal": CASE_26_INTERNAL, "28": CASE_28}
    if name not in cases:
        raise ValueError(f"unknown case {name!r}; the paper's cases are {sorted(cases)}")
    return Params(**cases[name])


def rig() -> PhysicalRotor:
    """The paper's rig of sections 6-7, eqs. (29) and (31), ready to convert.

    **Returns:** :data:`RIG` as a :class:`rotorjax.PhysicalRotor` (no damping).
    """
    return PhysicalRotor(**RIG)

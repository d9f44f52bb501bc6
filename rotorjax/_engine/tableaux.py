"""The Butcher tableaux of the fused engine's solvers, as plain numbers.

They are diffrax's own (``diffrax.Tsit5``, ``Dopri5``, ``Dopri8``: nodes, stage weights,
solution and error weights, error order), written out here so that the fused loop, and so
every ``rotorjax`` command that integrates, runs without importing diffrax (0.36 s of a
process's start-up; diffrax is imported where it is used: the ``diffeqsolve`` reference
backend and identification). :func:`from_diffrax` derives them from diffrax, and
``tests/engine/test_tableaux.py`` checks that both agree exactly, float for float.
"""

from __future__ import annotations

import equinox as eqx


class Tableau(eqx.Module):
    """A diffrax Butcher tableau as plain numbers, so the stages unroll at trace time."""

    c: tuple = eqx.field(static=True)
    a: tuple = eqx.field(static=True)
    b: tuple = eqx.field(static=True)
    e: tuple = eqx.field(static=True)
    fsal: bool = eqx.field(static=True)
    order: int = eqx.field(static=True)


def _fsal(c, a, e, order: int) -> Tableau:
    """A first-same-as-last tableau: its solution weights are its last stage's row (the
    last stage is the solution), with no weight on that stage itself."""
    return Tableau(c=c, a=a, b=(*a[-1], 0.0), e=e, fsal=True, order=order)


#: The tableau of every solver name of :data:`rotorjax._engine.SOLVERS`.
TABLEAUX = {
    "tsit5": _fsal(
        c=(0.161, 0.327, 0.9, 0.9800255409045097, 1.0, 1.0),
        a=(
            (0.161,),
            (-0.008480655492356989, 0.335480655492357),
            (2.8971530571054935, -6.359448489975075, 4.3622954328695815),
            (5.325864828439257, -11.748883564062828, 7.4955393428898365, -0.09249506636175525),
            (
                5.86145544294642,
                -12.92096931784711,
                8.159367898576159,
                -0.071584973281401,
                -0.028269050394068383,
            ),
            (
                0.09646076681806523,
                0.01,
                0.4798896504144996,
                1.379008574103742,
                -3.290069515436081,
                2.324710524099774,
            ),
        ),
        e=(
            0.0017800110522257773,
            0.0008164344596567463,
            -0.007880878010261994,
            0.1447110071732629,
            -0.5823571654525552,
            0.45808210592918686,
            -0.015151515151515152,
        ),
        order=5,
    ),
    "dopri5": _fsal(
        c=(0.2, 0.3, 0.8, 0.8888888888888888, 1.0, 1.0),
        a=(
            (0.2,),
            (0.075, 0.225),
            (0.9777777777777777, -3.7333333333333334, 3.5555555555555554),
            (2.9525986892242035, -11.595793324188385, 9.822892851699436, -0.2908093278463649),
            (
                2.8462752525252526,
                -10.757575757575758,
                8.906422717743473,
                0.2784090909090909,
                -0.2735313036020583,
            ),
            (
                0.09114583333333333,
                0.0,
                0.44923629829290207,
                0.6510416666666666,
                -0.322376179245283,
                0.13095238095238096,
            ),
        ),
        e=(
            0.0008217592592592582,
            0.0,
            -0.002835180193670739,
            0.024652777777777746,
            -0.03390919811320753,
            0.02793650793650794,
            -0.016666666666666666,
        ),
        order=5,
    ),
    "dopri8": _fsal(
        c=(
            0.05555555555555555,
            0.08333333333333333,
            0.125,
            0.3125,
            0.375,
            0.1475,
            0.465,
            0.5648654513822595,
            0.65,
            0.9246562776405044,
            1.0,
            1.0,
            1.0,
        ),
        a=(
            (0.05555555555555555,),
            (0.020833333333333332, 0.0625),
            (0.03125, 0.0, 0.09375),
            (0.3125, 0.0, -1.171875, 1.171875),
            (0.0375, 0.0, 0.0, 0.1875, 0.15),
            (
                0.04791013711111111,
                0.0,
                0.0,
                0.11224871277777777,
                -0.02550567377777778,
                0.012846823888888888,
            ),
            (
                0.01691798978729228,
                0.0,
                0.0,
                0.3878482784860432,
                0.03597736985150033,
                0.19697021421566607,
                -0.17271385234050185,
            ),
            (
                0.0690957533591923,
                0.0,
                0.0,
                -0.6342479767288541,
                -0.16119757522460407,
                0.13865030945882525,
                0.9409286140357562,
                0.21163632648194397,
            ),
            (
                0.1835569968390454,
                0.0,
                0.0,
                -2.4687680843155926,
                -0.29128688781630047,
                -0.026473020233117376,
                2.8478387641928005,
                0.2813873314698498,
                0.12374489986331466,
            ),
            (
                -1.2154248173958881,
                0.0,
                0.0,
                16.672608665945774,
                0.915741828416818,
                -6.056605804357471,
                -16.00357359415618,
                14.849303086297663,
                -13.371575735289849,
                5.134182648179638,
            ),
            (
                0.25886091643826425,
                0.0,
                0.0,
                -4.774485785489205,
                -0.4350930137770325,
                -3.0494833320722416,
                5.5779200399360995,
                6.15583158986104,
                -5.062104586736939,
                2.193926173180679,
                0.13462799865933495,
            ),
            (
                0.8224275996265075,
                0.0,
                0.0,
                -11.658673257277664,
                -0.7576221166909362,
                0.7139735881595816,
                12.075774986890057,
                -2.127659113920403,
                1.9901662070489554,
                -0.23428647154404028,
                0.17589857770794226,
                0.0,
            ),
            (
                0.041747491141530244,
                0.0,
                0.0,
                0.0,
                0.0,
                -0.05545232861123931,
                0.2393128072011801,
                0.703510669403443,
                -0.7597596138144609,
                0.6605630309222863,
                0.15818748251012332,
                -0.2381095387528628,
                0.25,
            ),
        ),
        e=(
            0.012194277465176744,
            0.0,
            0.0,
            0.0,
            0.0,
            0.7731539478765578,
            -0.07192809284993823,
            -1.763834521196444,
            1.787182038027448,
            -0.7829855527544889,
            0.07877188662899604,
            -0.28255398319730723,
            0.25,
            0.0,
        ),
        order=8,
    ),
}


def from_diffrax(name: str) -> Tableau:
    """The :class:`Tableau` of the solver ``SOLVERS[name]``, read from diffrax itself."""
    import diffrax

    from .settings import SOLVERS

    solver = SOLVERS[name]()
    tab = solver.tableau
    order = solver.error_order(diffrax.ODETerm(lambda t, y, a: y))
    return Tableau(
        c=tuple(float(x) for x in tab.c),
        a=tuple(tuple(float(x) for x in row) for row in tab.a_lower),
        b=tuple(float(x) for x in tab.b_sol),
        e=tuple(float(x) for x in tab.b_error),
        fsal=bool(tab.fsal),
        order=int(order),
    )

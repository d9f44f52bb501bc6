"""The paper's claims as data: one record per claim of sections 4, 5 and 8 and of the figure
captions, with the stages it needs, the check that decides it and the files it points to.

A check is ``check(results, ctx) -> (produced, verdict, why)``: it reads the stages' measured
numbers (``results[stage]``), says what rotorjax produced, and decides against the paper's
value (the checks take those from :mod:`rotorjax.paper` or from their arguments here, e.g.
``range_check(5, 5.5, ("S1", "S2"), is_label("period-3"))``). The table keeps the paper's
order; ``REPRODUCTION.md`` has one row per record.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from .atlas import c_4_symbols, c_4a_chaos, c_4a_qp, c_4b, c_4c, c_grid
from .bifurcation import c_6_r4_segments, c_6_r425, c_6_setup, c_27, is_label, range_check
from .cases import (
    c_26_broadband,
    c_26_chaotic,
    c_26_internal,
    c_26_nonperiodic,
    c_26_projections,
    c_26_window,
    c_28_half,
    c_28_qp,
    c_fig7,
    c_fig8,
    c_fig10,
)
from .conversion import c_conversion, c_scales
from .duffing import c_eq21, c_exact, duffing_check
from .rig import c_rig_no_chaos, c_rig_qp


class Claim(NamedTuple):
    """One claim of the paper and how it is checked."""

    #: A short, unique name: the table's first column.
    id: str
    #: Where the paper says it: section, equation, figure.
    where: str
    #: What the paper says, with its values.
    text: str
    #: The stages whose results the check reads (none: decided from the text alone).
    stages: tuple[str, ...]
    #: ``check(results, ctx) -> (produced, verdict, why)``.
    check: Callable
    #: The figures and data files that show it.
    files: tuple[str, ...]


#: Every claim, in the paper's order.
CLAIMS = [
    Claim(
        "conv-32",
        "§7, eqs. (29)-(32)",
        "The rig (29), (31) gives r = 2.16, B0 = 0.029, B1 = 0.02, "
        "omega0 = 53.3 rad/s; sqrt(mu) = 26.177; u/x = 40.4 1/m, u'/xdot = 0.351 s/m",
        ("conversion",),
        c_conversion,
        ("conversion.md",),
    ),
    Claim(
        "s4-eq23",
        "§4, eq. (23)",
        "Eq. (22) is chaotic for h = 0.05, B0 = 0.045, B1 = 0.16 (no initial state given)",
        ("duffing",),
        duffing_check("eq23"),
        (),
    ),
    Claim(
        "s4-eq24",
        "§4, eq. (24)",
        "Eq. (22) is chaotic for h = 0.05, B0 = 0.03, B1 = 0.16 (no initial state given)",
        ("duffing",),
        duffing_check("eq24"),
        (),
    ),
    Claim(
        "s4-eq21",
        "§4",
        "Eq. (21) is chaotic only for rather high B1 (Ueda); the B1 of (23)-(24) is small",
        ("duffing",),
        c_eq21,
        (),
    ),
    Claim(
        "s4-grid",
        "§4, eq. (25)",
        "0.02 <= B0 <= 0.08 (step 0.01), 0.02 <= B1 <= 0.24 (step "
        "0.02): 84 integrations per set, 756 in all",
        ("fig4a",),
        c_grid,
        ("fig4a.h5",),
    ),
    Claim(
        "s4-exact",
        "§4",
        "Where (18) is chaotic, the exact equations (11) with different mu give "
        "results not essentially different",
        ("duffing",),
        c_exact,
        (),
    ),
    Claim(
        "s5-4a-qp",
        "§5 (1), Fig. 4a",
        "With hi = 0, he = 0.05 the motion is quasi-periodic",
        ("fig4a",),
        c_4a_qp(True),
        ("fig4a_motion.png",),
    ),
    Claim(
        "s5-4a-chaos",
        "§5 (1), Fig. 4a",
        "Eq. (18) is chaotic for B0, B1 not very different from those making eq. (22) chaotic",
        ("fig4a",),
        c_4a_chaos,
        ("fig4a_motion.png", "fig4a_lyapunov.png"),
    ),
    Claim(
        "s5-26-chaos",
        "§5, eq. (26), Fig. 5",
        "Case (26) is chaotic",
        ("cases",),
        c_26_chaotic,
        ("fig5_case26_eight_panel.png",),
    ),
    Claim(
        "fig5-window",
        "§5, Fig. 5(a, b)",
        "12765 < tau < 12915 is about 20 cycles after the initial 2000",
        (),
        c_26_window,
        ("fig5_case26_eight_panel.png",),
    ),
    Claim(
        "fig5-1",
        "§5, Fig. 5 (1)",
        "5a, 5b: u(tau), v(tau) non-periodic",
        ("cases",),
        c_26_nonperiodic,
        ("fig5_case26_eight_panel.png",),
    ),
    Claim(
        "fig5-2",
        "§5, Fig. 5 (2)",
        "5c, 5d: the apparent chaotic nature of the motions",
        ("cases",),
        c_26_chaotic,
        ("fig5_case26_eight_panel.png",),
    ),
    Claim(
        "fig5-3",
        "§5, Fig. 5 (3)",
        "5e, 5f: the section's vv' projection is fractal, the uu' one of a different shape",
        ("cases",),
        c_26_projections,
        ("fig5_case26_eight_panel.png",),
    ),
    Claim(
        "fig5-4",
        "§5, Fig. 5 (4)",
        "5g, 5h: a broad band with irregular fluctuations of frequency components",
        ("cases",),
        c_26_broadband,
        ("fig5_case26_eight_panel.png",),
    ),
    Claim(
        "fig6-setup",
        "§5, Fig. 6",
        "Bifurcation diagrams for 0.5 <= r <= 10 step 0.25, three IC "
        "sets, 200 points after 2000 cycles, along eq. (27)",
        ("fig6",),
        c_6_setup,
        ("fig6_bifurcation.png", "fig6.h5"),
    ),
    Claim(
        "eq27",
        "§5, eq. (27)",
        "h(r) = 0.05 * 3.5/r, B0(r) = 0.045 (3.5/r)^3, B1(r) = 0.179 * 3.5/r",
        ("fig6",),
        c_27,
        (),
    ),
    Claim(
        "fig6-S3",
        "§5, Fig. 6",
        "With S3 the motion is synchronous for all r but 8.5",
        ("fig6",),
        range_check(0.5, 10, ("S3",), is_label("synchronous"), except_r=(8.5,)),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-S3-8.5",
        "§5, Fig. 6",
        "With S3, r = 8.5 is quasi-periodic",
        ("fig6",),
        range_check(8.5, 8.5, ("S3",), is_label("quasi-periodic")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-low",
        "§5, Fig. 6",
        "For 0.5 <= r <= 2.75, S1 and S2 give the synchronous solutions of S3",
        ("fig6",),
        range_check(0.5, 2.75, ("S1", "S2"), is_label("synchronous"), same_as="S3"),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-r3-S1",
        "§5, Fig. 6",
        "r = 3: S1 is subharmonic with period 2",
        ("fig6",),
        range_check(3, 3, ("S1",), is_label("period-2")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-r3-S2",
        "§5, Fig. 6",
        "r = 3: S2 is synchronous, coinciding with S3",
        ("fig6",),
        range_check(3, 3, ("S2",), is_label("synchronous"), same_as="S3"),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-3.25",
        "§5, Fig. 6",
        "r = 3.25: S1, S2 period 4",
        ("fig6",),
        range_check(3.25, 3.25, ("S1", "S2"), is_label("period-4")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-3.5",
        "§5, Fig. 6",
        "r = 3.5: S1, S2 chaotic",
        ("fig6",),
        range_check(3.5, 3.5, ("S1", "S2"), is_label("chaotic")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-3.75",
        "§5, Fig. 6",
        "r = 3.75: S1, S2 period 8",
        ("fig6",),
        range_check(3.75, 3.75, ("S1", "S2"), is_label("period-8")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-4",
        "§5, Fig. 6",
        "r = 4: S1, S2 chaotic, the v points gathering on two segments",
        ("fig6",),
        c_6_r4_segments,
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-4.25",
        "§5, Fig. 6",
        "r = 4.25: S1 gives a 2-point section, S2 a 4-point one",
        ("fig6",),
        c_6_r425,
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-4.5",
        "§5, Fig. 6",
        "r = 4.5: S1, S2 period 2",
        ("fig6",),
        range_check(4.5, 4.5, ("S1", "S2"), is_label("period-2")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-4.75",
        "§5, Fig. 6",
        "r = 4.75: S1, S2 synchronous",
        ("fig6",),
        range_check(4.75, 4.75, ("S1", "S2"), is_label("synchronous")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-5",
        "§5, Fig. 6",
        "5 <= r <= 5.5: S1, S2 period 3",
        ("fig6",),
        range_check(5, 5.5, ("S1", "S2"), is_label("period-3")),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-qp",
        "§5, Fig. 6",
        "5.75 < r <= 7.75: S1, S2 quasi-periodic",
        ("fig6",),
        range_check(5.75, 7.75, ("S1", "S2"), is_label("quasi-periodic"), lo_open=True),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-S1-high",
        "§5, Fig. 6",
        "8 <= r <= 10: S1 synchronous, distinct from S3's synchronous solutions",
        ("fig6",),
        range_check(8, 10, ("S1",), is_label("synchronous"), differ_from="S3"),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-S2-high",
        "§5, Fig. 6",
        "8 <= r <= 10: S2 quasi-periodic except at 9.25 and 9.5",
        ("fig6",),
        range_check(8, 10, ("S2",), is_label("quasi-periodic"), except_r=(9.25, 9.5)),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-S2-9.25",
        "§5, Fig. 6",
        "r = 9.25, 9.5: S2 synchronous, coinciding with S1",
        ("fig6",),
        range_check(9.25, 9.5, ("S2",), is_label("synchronous"), same_as="S1"),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig6-S2-8.5",
        "§5, Fig. 6",
        "r = 8.5: S2's quasi-periodic response is the same as S3's",
        ("fig6",),
        range_check(8.5, 8.5, ("S2",), is_label("quasi-periodic"), same_as="S3"),
        ("fig6_bifurcation.png",),
    ),
    Claim(
        "fig7",
        "§5, Fig. 7",
        "Chaotic orbits of case (26) in the uv plane after 2000 "
        "revolutions, in sequential groups of three, section points numbered",
        ("cases",),
        c_fig7,
        ("fig7_case26_orbits.png",),
    ),
    Claim(
        "fig8",
        "§5, Fig. 8",
        "The Lyapunov exponents of case (26) (one positive: chaos)",
        ("cases",),
        c_fig8,
        ("fig8_case26_lyapunov.png",),
    ),
    Claim(
        "s5-2-case",
        "§5 (2)",
        "With he = 0, hi = 0.05 and the other values of (26) the motion is periodic",
        ("cases",),
        c_26_internal,
        (),
    ),
    Claim(
        "s5-2-4b",
        "§5 (2), Fig. 4b",
        "With he = 0, hi = 0.05 the motion is always periodic and generally synchronous",
        ("fig4b",),
        c_4b,
        ("fig4b_motion.png",),
    ),
    Claim(
        "s5-3-4c",
        "§5 (3), Fig. 4c",
        "Small damping of either type: generally periodic, at most "
        "quasi-periodic for limited ranges, never chaotic",
        ("fig4c",),
        c_4c,
        ("fig4c_motion.png",),
    ),
    Claim(
        "fig4-symbols",
        "Fig. 4 caption",
        "The kinds of motion: synchronous, period 2, 4, 8, "
        "synchronous after a chaotic transient, quasi-periodic, chaotic",
        ("fig4a", "fig4b", "fig4c"),
        c_4_symbols,
        ("fig4a_motion.png", "fig4b_motion.png", "fig4c_motion.png"),
    ),
    Claim(
        "s5-28-qp",
        "§5 (3), eq. (28), Fig. 9",
        "Case (28) is quasi-periodic",
        ("cases",),
        c_28_qp,
        ("fig9_case28_eight_panel.png",),
    ),
    Claim(
        "fig9-axes",
        "Fig. 9, §7",
        "Fig. 9 carries dimensional axes x, y, t, xdot, ydot of the rig "
        "(u/x = 40.4 1/m, u'/xdot = 0.351 s/m)",
        ("cases",),
        c_scales,
        ("fig9_case28_eight_panel.png",),
    ),
    Claim(
        "fig9-half",
        "Fig. 9 (g, h), §7",
        "A 1/2-order harmonic, stronger than the fundamental, in the theoretical spectra",
        ("cases",),
        c_28_half,
        ("fig9_case28_eight_panel.png",),
    ),
    Claim(
        "fig10",
        "Fig. 10",
        "Orbits of case (28) in the uv plane; the section a closed curve (quasi-periodic)",
        ("cases",),
        c_fig10,
        ("fig10_case28_orbits.png",),
    ),
    Claim(
        "s8-1-often",
        "§8 (1), Fig. 4a",
        "With hi = 0, he = 0.05 the motion is often quasi-periodic",
        ("fig4a",),
        c_4a_qp(False),
        ("fig4a_motion.png",),
    ),
    Claim(
        "s8-1-chaos",
        "§8 (1), Fig. 4a",
        "For B0, B1 near those making (22) chaotic, (18) is chaotic",
        ("fig4a",),
        c_4a_chaos,
        ("fig4a_motion.png",),
    ),
    Claim(
        "s8-2",
        "§8 (2), Fig. 4b",
        "he = 0, hi = 0.05: only periodic, generally synchronous",
        ("fig4b",),
        c_4b,
        ("fig4b_motion.png",),
    ),
    Claim(
        "s8-3",
        "§8 (3), Fig. 4c",
        "Small damping of both origins: generally periodic, at most quasi-periodic, never chaotic",
        ("fig4c",),
        c_4c,
        ("fig4c_motion.png",),
    ),
    Claim(
        "s8-rig-chaos",
        "§8",
        "The small damping of the real system makes chaotic motion "
        "impossible by varying T0 and the unbalance",
        ("rig",),
        c_rig_no_chaos,
        ("sec8_rig_motion.png",),
    ),
    Claim(
        "s8-rig-qp",
        "§8",
        "Quasi-periodic motion for several T0 with relatively small unbalance",
        ("rig",),
        c_rig_qp,
        ("sec8_rig_motion.png",),
    ),
]

"""The sizes of each mode (``full``, ``--quick``, ``--tiny``) and every file the run writes."""

from __future__ import annotations

from rotorjax.paper import PAPER_CYCLES, RIG_OMEGA

#: Sizes: cycles, grids and r values of each mode.
SIZES = {
    "full": dict(
        atlas_grid=None,
        atlas_cycles=None,
        sweep_values=None,
        sweep_cycles=None,
        case_cycles=PAPER_CYCLES,
        check_cycles=PAPER_CYCLES,
        rig_grid=dict(
            T0=[100.0, 140.0, 170.0, 210.0, 250.0],
            e=[0.2e-3, 0.5e-3, 0.8e-3, 1.1e-3],
            omega=[90.0, RIG_OMEGA, 140.0],
        ),
        rig_cycles=PAPER_CYCLES,
    ),
    "quick": dict(
        atlas_grid=dict(B0=[0.02, 0.045, 0.07], B1=[0.04, 0.10, 0.16, 0.18, 0.24]),
        atlas_cycles=(500, 500),
        sweep_values=[1.0, 2.5, 3.0, 3.25, 3.5, 3.75, 4.0, 4.25, 4.5, 4.75, 5.25, 6.5, 8.5, 9.25],
        sweep_cycles=(800, 100),
        case_cycles=(800, 1000),
        check_cycles=(500, 500),
        rig_grid=dict(T0=[120.0, 170.0, 250.0], e=[0.1e-3, 0.3e-3, 0.5e-3, 0.8e-3, 1.1e-3]),
        rig_cycles=(500, 500),
    ),
    "tiny": dict(
        atlas_grid=dict(B0=[0.03, 0.045], B1=[0.10, 0.18]),
        atlas_cycles=(100, 100),
        sweep_values=[2.5, 3.0, 3.5, 8.5],
        sweep_cycles=(150, 40),
        case_cycles=(150, 200),
        check_cycles=(100, 100),
        rig_grid=dict(T0=[120.0, 170.0], e=[0.3e-3, 0.8e-3]),
        rig_cycles=(100, 100),
    ),
}


#: Every file the script writes into ``--out`` (the test checks them all).
FIGURES = (
    "fig4a_motion.png",
    "fig4a_lyapunov.png",
    "fig4b_motion.png",
    "fig4b_lyapunov.png",
    "fig4c_motion.png",
    "fig4c_lyapunov.png",
    "fig5_case26_eight_panel.png",
    "fig6_bifurcation.png",
    "fig7_case26_orbits.png",
    "fig8_case26_lyapunov.png",
    "fig9_case28_eight_panel.png",
    "fig10_case28_orbits.png",
    "sec8_rig_motion.png",
)
DATA_FILES = (
    "conversion.json",
    "conversion.md",
    "fig4a.h5",
    "fig4b.h5",
    "fig4c.h5",
    "fig6.h5",
    "cases.h5",
    "sec8_rig.h5",
    "claims.json",
    "REPRODUCTION.md",
)

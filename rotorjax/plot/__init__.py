"""The figures: matplotlib ``Figure`` objects for trajectories (the paper's Figs. 5, 7, 8),
atlases (Fig. 4), sweeps (Fig. 6), basins, run-ups and branches.

Only the names below are used by other subpackages; everything else here is internal.
"""

from ._atlas import plot_lyapunov_map as plot_lyapunov_map
from ._atlas import plot_motion_map as plot_motion_map
from ._curves import overlay_curves as overlay_curves
from ._curves import plot_curves as plot_curves
from ._orbits import plot_branches as plot_branches
from ._span import keep_span as keep_span
from ._span import motion_scale as motion_scale
from ._sweeps import plot_basins as plot_basins
from ._sweeps import plot_bifurcation as plot_bifurcation
from ._sweeps import plot_frequency_response as plot_frequency_response
from ._sweeps import plot_runup as plot_runup
from ._trajectory import eight_panel as eight_panel
from ._trajectory import lyapunov_plot as lyapunov_plot
from ._trajectory import orbit_plot as orbit_plot

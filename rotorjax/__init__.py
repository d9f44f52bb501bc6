"""rotorjax: batched, differentiable nonlinear dynamics of a Jeffcott rotor on a taut wire.

Set ``jax.config.update("jax_enable_x64", True)`` before use: rotorjax computes in float64
and refuses to run in float32.
"""

__version__ = "0.1.0"

from ._analysis import Analysis as Analysis
from ._analysis import analyse as analyse
from ._basins import Basins as Basins
from ._basins import basins as basins
from ._basins import identify_attractors as identify_attractors
from ._basins import read_basins as read_basins
from ._classify import MOTION_LABELS as MOTION_LABELS
from ._classify import ClassifierSettings as ClassifierSettings
from ._classify import Motion as Motion
from ._classify import classify as classify
from ._classify import motion_label as motion_label
from ._classify import motion_labels as motion_labels
from ._continuation import BifurcationPoint as BifurcationPoint
from ._continuation import Branch as Branch
from ._continuation import ParameterPath as ParameterPath
from ._continuation import continue_orbit as continue_orbit
from ._continuation import read_branch as read_branch
from ._continuation import write_branch as write_branch
from ._engine import STATUS_LABELS as STATUS_LABELS
from ._engine import Integrator as Integrator
from ._engine import Status as Status
from ._engine import Trajectory as Trajectory
from ._engine import simulate as simulate
from ._lyapunov import LyapunovResult as LyapunovResult
from ._lyapunov import lyapunov as lyapunov
from ._models import MODELS as MODELS
from ._models import coupled as coupled
from ._models import exact as exact
from ._models import get_model as get_model
from ._models import high_speed as high_speed
from ._models import uncoupled as uncoupled
from ._orbit_plot import plot_branches as plot_branches
from ._orbits import ShootingResult as ShootingResult
from ._orbits import ShootStatus as ShootStatus
from ._orbits import confirm_periods as confirm_periods
from ._orbits import floquet_multipliers as floquet_multipliers
from ._orbits import poincare_map as poincare_map
from ._orbits import shoot as shoot
from ._params import DEFAULT_MU as DEFAULT_MU
from ._params import Params as Params
from ._physical import PhysicalRotor as PhysicalRotor
from ._physical import Scales as Scales
from ._physical import fixed_rotor_path as fixed_rotor_path
from ._plotting import eight_panel as eight_panel
from ._plotting import lyapunov_plot as lyapunov_plot
from ._plotting import orbit_plot as orbit_plot
from ._runup import RunUp as RunUp
from ._runup import SpeedProfile as SpeedProfile
from ._runup import run_up as run_up
from ._sections import find_period as find_period
from ._sections import section_dimension as section_dimension
from ._sections import section_spread as section_spread
from ._spectra import rms_spectrum as rms_spectrum
from ._spectra import spectrum_peaks as spectrum_peaks
from ._spectra import trajectory_spectra as trajectory_spectra
from ._storage import read_run as read_run
from ._storage import write_run as write_run
from ._sweep_plot import plot_basins as plot_basins
from ._sweep_plot import plot_bifurcation as plot_bifurcation
from ._sweep_plot import plot_frequency_response as plot_frequency_response
from ._sweep_plot import plot_runup as plot_runup
from ._sweeps import Sweep as Sweep
from ._sweeps import SweepPath as SweepPath
from ._sweeps import backbone_folds as backbone_folds
from ._sweeps import bifurcation as bifurcation
from ._sweeps import frequency_response as frequency_response
from ._sweeps import load_sweep_spec as load_sweep_spec
from ._sweeps import open_sweep as open_sweep
from ._sweeps import run_sweep as run_sweep
from ._sweeps import whirl_branches as whirl_branches

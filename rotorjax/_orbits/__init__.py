"""Periodic orbits: shooting and Floquet multipliers on the Poincare return map, and
pseudo-arclength continuation of branches with their bifurcations, all solved by one Newton
(``newton.py``). Depends on ``_model`` (the parameter paths), ``_engine`` and ``_io``.

- ``newton.py``: the vmappable Newton solver every solve here uses;
- ``shooting.py``: the Poincare map, ``shoot``, ``confirm_periods``;
- ``floquet.py``: Floquet multipliers and the bifurcation they signal;
- ``corrector.py``: the points of a branch (``G``, ``DG``, the correctors, the tangent);
- ``bifurcations.py``: detection, location and labels of bifurcations on a branch;
- ``continuation.py``: ``continue_orbit``, the predictor-corrector walk;
- ``branch.py``: ``Branch``, ``BifurcationPoint`` and the branch file;
- ``augmented.py``: the minimally augmented fold / PD / NS systems in a ``ParameterPlane``;
- ``curves.py``: ``continue_curve``, two-parameter bifurcation curves and their codim-2 points;
- ``curve_file.py``: ``BifurcationCurve``, ``Codim2Point`` and the curve file.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .augmented import CURVE_KINDS as CURVE_KINDS
from .augmented import ParameterPlane as ParameterPlane
from .branch import BRANCH_FORMAT as BRANCH_FORMAT
from .branch import BifurcationPoint as BifurcationPoint
from .branch import Branch as Branch
from .branch import read_branch as read_branch
from .branch import write_branch as write_branch
from .continuation import continue_orbit as continue_orbit
from .curve_file import CODIM2_TYPES as CODIM2_TYPES
from .curve_file import CURVE_FORMAT as CURVE_FORMAT
from .curve_file import BifurcationCurve as BifurcationCurve
from .curve_file import Codim2Point as Codim2Point
from .curve_file import read_curve as read_curve
from .curve_file import write_curve as write_curve
from .curves import continue_curve as continue_curve
from .curves import curve_from_branch as curve_from_branch
from .floquet import floquet_multipliers as floquet_multipliers
from .shooting import SHOOT_STATUS_LABELS as SHOOT_STATUS_LABELS
from .shooting import SHOOTING_INTEGRATOR as SHOOTING_INTEGRATOR
from .shooting import ShootingResult as ShootingResult
from .shooting import ShootStatus as ShootStatus
from .shooting import confirm_periods as confirm_periods
from .shooting import poincare_map as poincare_map
from .shooting import shoot as shoot

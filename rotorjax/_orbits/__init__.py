"""Periodic orbits: shooting and Floquet multipliers on the Poincare return map, and
pseudo-arclength continuation of branches with their bifurcations. Depends on ``_model``,
``_engine`` and ``_io``.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .continuation import BifurcationPoint as BifurcationPoint
from .continuation import Branch as Branch
from .continuation import ParameterPath as ParameterPath
from .continuation import continue_orbit as continue_orbit
from .continuation import continue_spec as continue_spec
from .continuation import load_spec as load_spec
from .continuation import read_branch as read_branch
from .continuation import write_branch as write_branch
from .shooting import SHOOT_STATUS_LABELS as SHOOT_STATUS_LABELS
from .shooting import ShootingResult as ShootingResult
from .shooting import ShootStatus as ShootStatus
from .shooting import confirm_periods as confirm_periods
from .shooting import floquet_multipliers as floquet_multipliers
from .shooting import poincare_map as poincare_map
from .shooting import shoot as shoot

"""Periodic orbits: shooting and Floquet multipliers on the Poincare return map, and
pseudo-arclength continuation of branches with their bifurcations, all solved by one Newton
(``newton.py``). Depends on ``_model`` (the parameter paths), ``_engine`` and ``_io``.

- ``newton.py``: the vmappable Newton solver every solve here uses;
- ``shooting.py``: the Poincare map, ``shoot``, ``confirm_periods``;
- ``floquet.py``: Floquet multipliers and the bifurcation they signal;
- ``corrector.py``: the points of a branch (``G``, ``DG``, the correctors, the tangent);
- ``bifurcations.py``: detection, location and labels of bifurcations on a branch;
- ``continuation.py``: ``continue_orbit``, the predictor-corrector walk;
- ``branch.py``: ``Branch``, ``BifurcationPoint`` and the branch file.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .branch import BifurcationPoint as BifurcationPoint
from .branch import Branch as Branch
from .branch import read_branch as read_branch
from .branch import write_branch as write_branch
from .continuation import continue_orbit as continue_orbit
from .floquet import floquet_multipliers as floquet_multipliers
from .shooting import SHOOT_STATUS_LABELS as SHOOT_STATUS_LABELS
from .shooting import SHOOTING_INTEGRATOR as SHOOTING_INTEGRATOR
from .shooting import ShootingResult as ShootingResult
from .shooting import ShootStatus as ShootStatus
from .shooting import confirm_periods as confirm_periods
from .shooting import poincare_map as poincare_map
from .shooting import shoot as shoot

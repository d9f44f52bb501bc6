"""Studies of many rotors: atlases (grids of parameters and initial states), bifurcation and
frequency-response sweeps, basins of attraction, run-ups. Depends on everything below it.

``atlas/`` and ``sweeps/`` are packages of one concept per module (see their docstrings);
``basins.py`` and ``runup.py`` are one concept each.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .atlas import AtlasReport as AtlasReport
from .atlas import ClusterError as ClusterError
from .atlas import atlas_info as atlas_info
from .atlas import make_cluster as make_cluster
from .atlas import open_atlas as open_atlas
from .atlas import run_atlas as run_atlas
from .atlas import splits_chunks as splits_chunks
from .basins import BASINS_FORMAT as BASINS_FORMAT
from .basins import BASINS_REFERENCE as BASINS_REFERENCE
from .basins import COMPONENTS as COMPONENTS
from .basins import Basins as Basins
from .basins import basins as basins
from .basins import identify_attractors as identify_attractors
from .basins import parse_basins_spec as parse_basins_spec
from .basins import read_basins as read_basins
from .basins import write_basins as write_basins
from .runup import RunUp as RunUp
from .runup import SpeedProfile as SpeedProfile
from .runup import run_up as run_up
from .runup import static_sag as static_sag
from .sweeps import SWEEP_REFERENCE as SWEEP_REFERENCE
from .sweeps import Sweep as Sweep
from .sweeps import backbone_folds as backbone_folds
from .sweeps import bifurcation as bifurcation
from .sweeps import directions_of as directions_of
from .sweeps import frequency_response as frequency_response
from .sweeps import load_sweep_spec as load_sweep_spec
from .sweeps import open_sweep as open_sweep
from .sweeps import run_sweep as run_sweep
from .sweeps import whirl_branches as whirl_branches

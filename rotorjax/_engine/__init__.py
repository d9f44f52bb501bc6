"""Integration: the settings (:class:`Integrator`), the fused adaptive Runge-Kutta loop over
batches of lanes, the diffrax reference path, chunks and devices, and the run file. Depends on
``_model`` and ``_io``.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .devices import lane_mesh as lane_mesh
from .devices import mesh_devices as mesh_devices
from .devices import shard_lanes as shard_lanes
from .engine import SOLVERS as SOLVERS
from .engine import STATUS_LABELS as STATUS_LABELS
from .engine import TWO_PI as TWO_PI
from .engine import Integrator as Integrator
from .engine import Status as Status
from .engine import Trajectory as Trajectory
from .engine import batch_lanes as batch_lanes
from .engine import check_cycles as check_cycles
from .engine import check_output_memory as check_output_memory
from .engine import flatten_batch as flatten_batch
from .engine import init_lane as init_lane
from .engine import init_lanes as init_lanes
from .engine import lane_steps as lane_steps
from .engine import map_chunks as map_chunks
from .engine import require_x64 as require_x64
from .engine import run_cycles as run_cycles
from .engine import run_lanes as run_lanes
from .engine import simulate as simulate
from .engine import state_size as state_size
from .runfile import read_run as read_run
from .runfile import write_run as write_run

"""Integration: every rotor of a batch, cycle by cycle, by an adaptive Runge-Kutta loop over
lanes. Depends on ``_model`` and ``_io``.

One forcing cycle is ``2 pi`` in ``tau``. The engine integrates a vector field
``f(tau, state, params)`` for a batch of (parameters, initial state) with an adaptive
explicit Runge-Kutta method taken from diffrax (its Butcher tableaux, its PID controller
semantics), landing exactly on every ``tau = 2 pi k`` (and on ``samples_per_cycle`` equally
spaced points inside each recorded cycle). The core is ONE ``while`` loop over steps on a
batch of lanes stored lanes last (state ``(n, B)``): each lane carries its own cycle and
sub-interval counters, records its landing points into preallocated buffers, applies the
per-cycle observer (QR re-orthonormalisation of tangent vectors) when it completes a cycle
and goes straight on, so lanes wait for each other only at the end of the run. Long runs
are compacted: as rotors finish, the running ones are gathered into batches of half the
width, so finished rotors stop costing lane-steps. Failures are values: a lane that
exhausts its step budget, produces a non-finite state or leaves the ``bound`` is frozen and
flagged in ``status``; the other lanes finish.

The modules, lowest first, one concept each (a module imports only those above it in this
list), so that each can be read alone:

- ``settings``: :class:`Integrator`, :class:`Status`, the solvers and backends, the checks
  run before any work (no tracing);
- ``trajectory``: :class:`Trajectory`, what :func:`simulate` returns, and the lockstep
  efficiency measure;
- ``step``: one lane (``Lane``), the tableau, the RK step, the starting step and the step
  controller: the floating-point core, whose operation order is the engine's contract;
- ``recording``: what a run records (``Recording``, diffrax's ``SaveAt`` in spirit) and
  what it hands back (``LaneOutputs``);
- ``chunks``: chunk sizes, the chunk-by-chunk (and device-by-device) driver and the memory
  check; ``devices``: the local devices a chunk is split over;
- ``reference``: the ``diffeqsolve`` backend; ``loop``: the fused loop and its compaction
  stages, as small functions over named state (``Loop``, ``Clock``, ``Arrival``,
  ``Buffers``);
- ``lanes``: the runs of lanes other analyses drive themselves (:func:`run_lanes`,
  :func:`run_cycles`), picking the backend;
- ``batch``: from user inputs to flat lanes (state size, broadcasting);
- ``segments``: a run of one rotor cut into segments of cycles (to report its progress),
  the same bits as in one call;
- ``simulate``: :func:`simulate`; ``runfile``: its HDF5 file.

The split follows the data: settings and results are plain values; the step is pure
arithmetic on lanes; the loop and the reference only schedule steps; chunks and devices only
schedule compiled calls. Only the names below are used by other subpackages; everything
else here is internal.
"""

from .batch import batch_lanes as batch_lanes
from .batch import flatten_batch as flatten_batch
from .batch import state_size as state_size
from .chunks import bucket_width as bucket_width
from .chunks import check_output_memory as check_output_memory
from .chunks import map_chunks as map_chunks
from .devices import lane_mesh as lane_mesh
from .devices import mesh_devices as mesh_devices
from .devices import shard_lanes as shard_lanes
from .devices import share_targets as share_targets
from .devices import to_device as to_device
from .lanes import init_lanes as init_lanes
from .lanes import lane_steps as lane_steps
from .lanes import run_cycles as run_cycles
from .lanes import run_lanes as run_lanes
from .recording import LaneOutputs as LaneOutputs
from .recording import Recording as Recording
from .runfile import RUN_FORMAT as RUN_FORMAT
from .runfile import read_run as read_run
from .runfile import write_run as write_run
from .segments import run_segments as run_segments
from .segments import segmentable as segmentable
from .settings import SOLVERS as SOLVERS
from .settings import STATUS_LABELS as STATUS_LABELS
from .settings import TWO_PI as TWO_PI
from .settings import Integrator as Integrator
from .settings import Status as Status
from .settings import check_cycles as check_cycles
from .settings import require_x64 as require_x64
from .simulate import simulate as simulate
from .step import init_lane as init_lane
from .trajectory import Trajectory as Trajectory

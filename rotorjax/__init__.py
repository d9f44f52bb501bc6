"""rotorjax: batched, differentiable nonlinear dynamics of a Jeffcott rotor on a taut wire.

Set ``jax.config.update("jax_enable_x64", True)`` before use: rotorjax computes in float64
and refuses to run in float32.
"""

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
from ._params import DEFAULT_MU as DEFAULT_MU
from ._params import Params as Params
from ._physical import PhysicalRotor as PhysicalRotor
from ._physical import Scales as Scales
from ._physical import fixed_rotor_path as fixed_rotor_path

__version__ = "0.1.0"

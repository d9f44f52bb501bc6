"""The rotor itself: its parameters (eq. 15 scaling), the four models' equations of motion
(eqs. 11, 18, 19-22), the physical rig and its conversion, and the vectorisable trigonometry
the equations use. Depends on nothing else in rotorjax.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .equations import MODELS as MODELS
from .equations import VectorField as VectorField
from .equations import coupled as coupled
from .equations import exact as exact
from .equations import get_model as get_model
from .equations import high_speed as high_speed
from .equations import model_name as model_name
from .equations import uncoupled as uncoupled
from .params import DEFAULT_MU as DEFAULT_MU
from .params import PARAM_NAMES as PARAM_NAMES
from .params import Params as Params
from .params import damping_from_zeta as damping_from_zeta
from .physical import G_STANDARD as G_STANDARD
from .physical import PhysicalRotor as PhysicalRotor
from .physical import Scales as Scales
from .physical import fixed_rotor_path as fixed_rotor_path
from .trig import sincos as sincos

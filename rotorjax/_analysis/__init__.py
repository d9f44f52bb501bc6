"""What a trajectory is: Poincare sections and periods, Lyapunov spectra, RMS spectra, the
classification of the motion, the log-decrement of a decay. Depends on ``_model``,
``_engine``, ``_orbits`` and ``_io``.

``analyse(shoot=True)`` confirms the periodic labels by Newton shooting and settles the
``unsettled`` ones (:func:`rotorjax.confirm_periods`): that is why this layer sits above
``_orbits``. Shooting is a tool on the return map that knows nothing of analyses, so the
arrow runs one way: ``_orbits`` never imports from here.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .analyse import Analysis as Analysis
from .analyse import analyse as analyse
from .classify import FLAG_REASONS as FLAG_REASONS
from .classify import INCONSISTENT as INCONSISTENT
from .classify import MOTION_LABELS as MOTION_LABELS
from .classify import ClassifierSettings as ClassifierSettings
from .classify import Flag as Flag
from .classify import Motion as Motion
from .classify import classify as classify
from .classify import flag_reasons as flag_reasons
from .classify import motion_label as motion_label
from .classify import motion_labels as motion_labels
from .convergence import ToleranceCheck as ToleranceCheck
from .logdec import LogDecrement as LogDecrement
from .logdec import log_decrement as log_decrement
from .logdec import record_log_decrement as record_log_decrement
from .lyapunov import LyapunovResult as LyapunovResult
from .lyapunov import lyapunov as lyapunov
from .sections import find_period as find_period
from .sections import section_dimension as section_dimension
from .sections import section_spread as section_spread
from .spectra import rms_spectrum as rms_spectrum
from .spectra import spectrum_peaks as spectrum_peaks
from .spectra import trajectory_spectra as trajectory_spectra

"""Identification: fitting a model's parameters to a measured record, by trajectory matching
or steady-state features. Depends on ``_model``, ``_engine`` and ``_io``.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .identify import PAPER_RIG as PAPER_RIG
from .identify import Features as Features
from .identify import FitResult as FitResult
from .identify import FitSettings as FitSettings
from .identify import identify as identify
from .identify import identify_features as identify_features
from .identify import synthesize as synthesize

"""The TOML layer: the validators every spec parser uses, and the atlas spec. Depends on
``_model``, ``_engine``, ``_analysis`` and ``_io``.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .cluster import CLUSTER_KINDS as CLUSTER_KINDS
from .cluster import ClusterSpec as ClusterSpec
from .cluster import load_cluster as load_cluster
from .cluster import parse_cluster as parse_cluster
from .continuation import ContinuationSpec as ContinuationSpec
from .continuation import continue_spec as continue_spec
from .continuation import load_continuation_spec as load_continuation_spec
from .continuation import parse_continuation_spec as parse_continuation_spec
from .spec import AtlasSpec as AtlasSpec
from .spec import check_choice as check_choice
from .spec import check_integer as check_integer
from .spec import check_number as check_number
from .spec import check_table as check_table
from .spec import load_spec as load_spec
from .spec import params_from_table as params_from_table
from .spec import parse_analysis as parse_analysis
from .spec import parse_grid as parse_grid
from .spec import parse_initial_conditions as parse_initial_conditions
from .spec import parse_integration as parse_integration
from .spec import parse_model as parse_model
from .spec import parse_spec as parse_spec
from .spec import parse_title as parse_title
from .spec import parse_values as parse_values
from .spec import reject_unknown as reject_unknown
from .spec import scalar_params as scalar_params
from .spec import spec_difference as spec_difference
from .spec import spec_error as spec_error

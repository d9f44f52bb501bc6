"""The TOML layer: the validators every spec parser uses and the error collector they share
(every problem of a spec reported at once), the key tables they check against (from which the
spec reference is generated), the atlas, continuation, curve and cluster specs, and the
example specs shipped in the package. Depends on ``_io``, ``_model``, ``_engine``,
``_orbits`` and ``_analysis``.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .cluster import CLUSTER_KINDS as CLUSTER_KINDS
from .cluster import CLUSTER_REFERENCE as CLUSTER_REFERENCE
from .cluster import ClusterSpec as ClusterSpec
from .cluster import load_cluster as load_cluster
from .cluster import parse_cluster as parse_cluster
from .continuation import CONTINUATION_REFERENCE as CONTINUATION_REFERENCE
from .continuation import ContinuationSpec as ContinuationSpec
from .continuation import continue_spec as continue_spec
from .continuation import load_continuation_spec as load_continuation_spec
from .continuation import parse_continuation_spec as parse_continuation_spec
from .curve import CURVE_REFERENCE as CURVE_REFERENCE
from .curve import CurveSpec as CurveSpec
from .curve import curve_spec as curve_spec
from .curve import load_curve_spec as load_curve_spec
from .curve import parse_curve_spec as parse_curve_spec
from .errors import SpecError as SpecError
from .errors import checked as checked
from .errors import checking as checking
from .errors import report as report
from .errors import reports_all as reports_all
from .errors import spec_error as spec_error
from .errors import stop_if_errors as stop_if_errors
from .examples import EXAMPLE_KINDS as EXAMPLE_KINDS
from .examples import Example as Example
from .examples import example_file as example_file
from .examples import example_text as example_text
from .examples import list_examples as list_examples
from .examples import load_example as load_example
from .reference import NO_DEFAULT as NO_DEFAULT
from .reference import REQUIRED as REQUIRED
from .reference import Key as Key
from .reference import Section as Section
from .reference import SpecReference as SpecReference
from .reference import names as names
from .reference import reference_markdown as reference_markdown
from .spec import ANALYSIS_SECTION as ANALYSIS_SECTION
from .spec import ATLAS_REFERENCE as ATLAS_REFERENCE
from .spec import CLASSIFIER_SECTION as CLASSIFIER_SECTION
from .spec import GRID_PHYSICAL as GRID_PHYSICAL
from .spec import GRID_PHYSICAL_SECTION as GRID_PHYSICAL_SECTION
from .spec import GRID_SECTION as GRID_SECTION
from .spec import INITIAL_CONDITIONS_SECTION as INITIAL_CONDITIONS_SECTION
from .spec import INTEGRATION_SECTION as INTEGRATION_SECTION
from .spec import PARAMS_TABLE as PARAMS_TABLE
from .spec import RANGE_SECTION as RANGE_SECTION
from .spec import AtlasSpec as AtlasSpec
from .spec import check_bool as check_bool
from .spec import check_choice as check_choice
from .spec import check_integer as check_integer
from .spec import check_number as check_number
from .spec import check_numbers as check_numbers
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
from .spec import rename_key as rename_key
from .spec import scalar_params as scalar_params
from .spec import spec_difference as spec_difference

"""Files: durable writes, one writer per output, checked opening, paths validated up front.

Every file rotorjax writes goes through this layer (data flows one way: the analyses produce
arrays, the atlas/sweep/basin/branch modules lay them out, this package puts them on disk):

- :func:`atomic_h5` writes one HDF5 file completely under a temporary name, ``fsync``\\ s it
  and renames it into place (then ``fsync``\\ s the directory): the name shows either the old
  content or the whole new one, whatever moment a process is killed at;
- :class:`PieceStore` holds a long job that commits its work piece by piece (atlas chunks,
  sweep steps): each piece is an :func:`atomic_h5` file of its own in ``<out>.parts/``, and
  the final file is assembled from them and renamed into place at the end;
- :class:`WriterLock` lets one process at a time write an output;
- :func:`check_output` and :func:`check_input_file` refuse bad paths before any work;
- :func:`open_checked` opens a rotorjax file (or an unfinished job's pieces) and checks its
  format and version by one policy (:func:`check_format`), one wording per refusal;
- :func:`write_netcdf_view` adds the netCDF-4 view of a file (root variables over the
  stored datasets, with dimension scales) that ``xarray.open_dataset`` reads;
- :class:`Profile` and :func:`span` tell where a job's wall time goes, stage by stage
  (start-up, trace, compile, loop, analysis, write);
- :class:`Progress` shows how far a long job is: a tqdm bar on a terminal, plain lines in a
  pipe, nothing when quiet.
"""

from .atomic import atomic_h5 as atomic_h5
from .atomic import fsync_dir as fsync_dir
from .budget import MAX_COUNT as MAX_COUNT
from .budget import MAX_CYCLES as MAX_CYCLES
from .budget import check_count as check_count
from .budget import check_disk as check_disk
from .budget import check_memory as check_memory
from .environment import environment_attrs as environment_attrs
from .lock import WriterBusy as WriterBusy
from .lock import WriterLock as WriterLock
from .netcdf import Variable as NetcdfVariable  # noqa: F401 (the name others use)
from .netcdf import write_netcdf_view as write_netcdf_view
from .opening import check_format as check_format
from .opening import open_checked as open_checked
from .opening import open_result as open_result
from .paths import check_figure as check_figure
from .paths import check_input_file as check_input_file
from .paths import check_output as check_output
from .paths import open_h5 as open_h5
from .paths import same_path as same_path
from .pieces import PieceStore as PieceStore
from .pieces import check_done as check_done
from .pieces import copy_layout as copy_layout
from .progress import Progress as Progress
from .records import Record as Record
from .records import pulse_times as pulse_times
from .records import read_record as read_record
from .records import write_csv as write_csv
from .records import write_hdf5 as write_hdf5
from .timing import STAGES as STAGES
from .timing import Profile as Profile
from .timing import format_profile as format_profile
from .timing import process_start_time as process_start_time
from .timing import span as span
from .toml import load_toml as load_toml

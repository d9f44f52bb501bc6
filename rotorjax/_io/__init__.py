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
  :func:`open_checked` opens a rotorjax file and checks its format and version.
"""

from ._atomic import atomic_h5 as atomic_h5
from ._atomic import fsync_dir as fsync_dir
from ._lock import WriterBusy as WriterBusy
from ._lock import WriterLock as WriterLock
from ._paths import check_input_file as check_input_file
from ._paths import check_output as check_output
from ._paths import open_checked as open_checked
from ._paths import open_h5 as open_h5
from ._pieces import PieceStore as PieceStore
from ._pieces import copy_layout as copy_layout
from ._pieces import open_result as open_result

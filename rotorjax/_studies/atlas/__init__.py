"""Atlases: every point of a parameter grid integrated, analysed, classified and stored.

The paper's Fig. 4 (section 5 of the seed paper) made a batch job. A spec
(:mod:`rotorjax._specs`) gives the grid; the grid is flattened to lanes (C order over the
dimensions, ``ic`` last) and cut into equal chunks; each chunk is one vmapped call of
``rotorjax.analyse``; chunks run concurrently on the local devices (or as tasks of a Dask
cluster) and are committed to one HDF5 file as they finish.

File schema (``format = "rotorjax-atlas"``, ``format_version = 2``)::

    /                 attrs: format, format_version, spec (canonical JSON), spec_source (the
                      TOML text, if any), title, model, kind, dims, shape (JSON), num_lanes,
                      chunk_size, num_chunks, complete, motion_labels, status_labels (JSON
                      code -> label), fields (JSON), created, rotorjax/jax/diffrax versions,
                      device, profile (JSON: the wall time of the run that finished the file
                      by stage, rotorjax._io.Profile.summary; files of older versions lack it)
    /coords/<name>    one per grid axis member (attr dim = its axis); zipped axes also get
                      /coords/<axis> (labels "he=0.05,hi=0"); /coords/ic (names), /coords/y0
    /params/<p>       r, he, hi, B0, B1, mu on the grid (shape without ic): the dimensionless
                      values; physical grids add /grid/<key> (L, d, m, E, T0, e, omega, ...)
    /results/<field>  (num_lanes, ...) per lane: motion, period, period_residual, margin,
                      flags, settling_rate, period_tolerance (the verdict's qualifiers,
                      see rotorjax.Flag), lyapunov (k, largest first),
                      lyapunov_stderr (k: the standard error of each exponent, batch
                      means of the record; files written before it lack it),
                      lyapunov_transient_max, sum_residual, spread, dimension,
                      section (K, 4), final_state (4), status, num_steps, spectrum_peaks
                      (P, 3) if computed
    /done             (num_chunks,) uint8: 1 once the chunk's results are on disk
    /<variable>       the netCDF-4 view (:mod:`.cf`, rotorjax._io.netcdf): one virtual
                      dataset per variable of open_atlas over the datasets above, in the
                      grid's shape, with HDF5 dimension scales and CF attributes, so that
                      ``xarray.open_dataset(path, engine="h5netcdf")`` reads the atlas

Datasets of more than 4096 elements are chunked along their first axis (128 KiB chunks) and
gzip-compressed with the byte shuffle, so a slice reads only its chunks; ``open_atlas``
reads a large file lazily (dask-backed).

Crash safety (:mod:`rotorjax._io`): nothing committed is modified in place. While a run
goes, its layout and each finished chunk are separate files in ``<out>.parts/``, each
written whole under a temporary name and renamed; at the end the atlas is assembled into
``<out>.part`` and renamed over ``<out>``. A process killed at any system call (``kill -9``
included) loses at most the chunk in flight: ``open_atlas`` and ``atlas info`` read an
unfinished run from its pieces, ``--resume`` computes the rest, and ``<out>`` exists only
complete. ``--force`` keeps the previous ``<out>`` until the new one replaces it. One process
at a time writes an output (a ``flock`` on ``<out>.lock``, released by the kernel when the
process dies); a second is refused at once.

The modules, one concept each:

- :mod:`.lanes`: the grid as lanes and chunks, and one chunk analysed;
- :mod:`.runners`: where chunks run (threads over the local devices, or Dask) and progress;
- :mod:`.cluster`: Dask clusters built from a ``[cluster]`` table (dask-jobqueue or local);
- :mod:`.file`: the file's layout, its assembly from the pieces, its checks;
- :mod:`.cf`: the file as netCDF-4: the variables of its view and their CF attributes;
- :mod:`.run`: :func:`run_atlas`, deciding what is left to do and doing it;
- :mod:`.read`: :func:`open_atlas` and :func:`atlas_info`.
"""

from .cluster import make_cluster as make_cluster
from .file import FORMAT as FORMAT
from .file import FORMAT_VERSION as FORMAT_VERSION
from .lanes import RESULT_FIELDS as RESULT_FIELDS
from .lanes import auto_chunk_size as auto_chunk_size
from .lanes import chunk_bounds as chunk_bounds
from .lanes import compute_chunk as compute_chunk
from .lanes import lane_inputs as lane_inputs
from .read import atlas_info as atlas_info
from .read import open_atlas as open_atlas
from .run import AtlasReport as AtlasReport
from .run import run_atlas as run_atlas
from .runners import ClusterError as ClusterError
from .runners import splits_chunks as splits_chunks

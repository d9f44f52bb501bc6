"""The netCDF-4 view of a rotorjax file: what ``xarray.open_dataset(path, engine="h5netcdf")``
(and other netCDF-4 readers) read, written beside the file's own layout.

A rotorjax file keeps its datasets where its readers expect them (an atlas's
``/results/<field>`` per lane, ``/coords``, ``/params``); netCDF-4 wants the variables of
the root group, each axis of each variable attached to an HDF5 dimension scale. The view
adds, at the root, one *virtual dataset* (HDF5's VDS, in the same file) per variable, which
reads the stored dataset in the variable's shape: an atlas's ``(num_lanes, ...)`` results
are read as ``(*grid, ic, ...)`` without a second copy of the data. It follows netCDF-4's
conventions as netCDF-C and h5netcdf write them:

- a dimension with a coordinate is its coordinate variable, made a dimension scale of its
  own name; a dimension without one is an empty dimension-scale dataset whose ``NAME`` says
  ``"This is a netCDF dimension but not a netCDF variable."``;
- every scale carries ``_Netcdf4Dimid`` (its dimension's number, in order) and every
  variable ``_Netcdf4Coordinates`` (the numbers of its dimensions) and a ``DIMENSION_LIST``;
- byte-string variables carry ``_Encoding = "utf-8"`` (read as text), and are copies, not
  virtual datasets (netCDF-C 4.10 crashes closing a file with a virtual text dataset);
  they are labels, a few bytes each;
- CF attributes (``long_name``, ``units``, ``flag_values``/``flag_meanings``, ...) are the
  caller's.

Nothing of the file's own layout changes: the view only adds root objects, so a reader of
the layout reads the file as before. Readers that do not follow virtual datasets (HDF5
before 1.10) see the rotorjax layout and not the view.
"""

from __future__ import annotations

from typing import NamedTuple

import h5py
import numpy as np

#: What netCDF-4 writes as the ``NAME`` of a dimension that has no coordinate variable.
NOT_A_VARIABLE = "This is a netCDF dimension but not a netCDF variable."


class Variable(NamedTuple):
    """One variable of the view: ``name`` (at the root), the stored dataset it reads
    (``source``, an absolute path in the same file; the variable's own path: the dataset
    itself, already at the root), its ``dims`` and its ``attrs`` (``None``: none)."""

    name: str
    source: str
    dims: tuple[str, ...]
    attrs: dict | None = None


def write_netcdf_view(f: h5py.File, variables, sizes: dict[str, int]) -> None:
    """Add the netCDF-4 view of ``variables`` to the open file ``f``.

    **Arguments:**

    - `f`: the file, open for writing, holding every ``source``.
    - `variables`: the :class:`Variable`\\ s; one named as a dimension, over that dimension
      alone, is its coordinate variable.
    - `sizes`: every dimension -> its length, in the order of their numbers.

    **Raises:**

    ``ValueError`` naming the variable when its source does not hold as many elements as
    its dimensions give, when it names a dimension not in ``sizes``, or when its name is
    already taken at the root by another object.
    """
    variables = list(variables)
    datasets = {v.name: _variable(f, v, sizes) for v in variables}
    coordinates = {v.name for v in variables if v.dims == (v.name,)}
    scales = {}
    for dimid, (dim, size) in enumerate(sizes.items()):
        if dim in coordinates:
            coordinate = datasets[dim]
            coordinate.make_scale(dim)
        else:
            coordinate = f.create_dataset(dim, shape=(int(size),), dtype="f4")
            coordinate.make_scale(f"{NOT_A_VARIABLE}{int(size):10d}")
        coordinate.attrs["_Netcdf4Dimid"] = np.int32(dimid)
        scales[dim] = coordinate
    ids = {dim: i for i, dim in enumerate(sizes)}
    for v in variables:
        ds = datasets[v.name]
        if v.name in coordinates:
            ds.attrs["_Netcdf4Coordinates"] = np.array([ids[v.name]], np.int32)
            continue  # a coordinate variable is its own dimension's scale
        for axis, dim in enumerate(v.dims):
            ds.dims[axis].attach_scale(scales[dim])
        ds.attrs["_Netcdf4Coordinates"] = np.array([ids[d] for d in v.dims], np.int32)


def _variable(f: h5py.File, v: Variable, sizes: dict) -> h5py.Dataset:
    """The dataset of one variable: the source itself when it is at its place, else a
    virtual dataset reading the source (C order) in the variable's shape (a copy of a text
    source)."""
    missing = [d for d in v.dims if d not in sizes]
    if missing:
        raise ValueError(f"netCDF view: variable {v.name!r} has unknown dimensions {missing}")
    shape = tuple(int(sizes[d]) for d in v.dims)
    source = f[v.source]
    if source.size != int(np.prod(shape, dtype=np.int64)):
        raise ValueError(
            f"netCDF view: variable {v.name!r} has dims {v.dims} = {shape}, but "
            f"{v.source} holds {source.shape}"
        )
    if source.name == f"/{v.name}":
        ds = source
    elif v.name in f:
        raise ValueError(f"netCDF view: the name {v.name!r} is taken at the root")
    elif source.dtype.kind in "SO":  # netCDF-C crashes closing a file with a text VDS
        ds = f.create_dataset(v.name, data=np.asarray(source[()]).reshape(shape))
    else:
        layout = h5py.VirtualLayout(shape=shape, dtype=source.dtype)
        layout[...] = h5py.VirtualSource(".", source.name, shape=source.shape, dtype=source.dtype)
        ds = f.create_virtual_dataset(v.name, layout, fillvalue=source.fillvalue)
    if source.dtype.kind == "S":
        ds.attrs["_Encoding"] = "utf-8"
    for k, value in (v.attrs or {}).items():
        ds.attrs[k] = value
    return ds

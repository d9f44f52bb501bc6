"""An atlas as netCDF-4: the variables of its view (:func:`rotorjax._io.write_netcdf_view`)
and the CF attributes (``long_name``, ``units``, ``flag_values``/``flag_meanings``) that
both the view and :func:`~.read.open_atlas` give them.

The view's variables are :func:`~.read.open_atlas`'s, by name, dimensions and values: the
grid's coordinates (a zipped axis: its labels, and one coordinate per member), ``ic``,
``y0``, every result field over ``(*grid, ic, ...)``, the parameters and physical grid keys
over the grid, and in addition ``done (chunk)``, the flags of the chunks computed. What
:func:`~.read.open_atlas` derives is not stored: ``motion_label`` (from ``motion`` and
``period``), and its attributes ``complete``, ``chunks_done``, ``source_file``, ``lazy``.
"""

from __future__ import annotations

import json
import re

import h5py
import numpy as np

from ..._analysis import Flag
from ..._io import NetcdfVariable
from ..._model import PARAM_NAMES
from ..._specs import GRID_PHYSICAL, GRID_SECTION
from .lanes import FIELD_SCHEMA

#: The result fields' ``long_name``; all are dimensionless (``units = "1"``: the time is
#: ``tau``, rates are per unit ``tau``) except the codes, which carry flag attributes.
FIELD_NAMES = {
    "motion": "motion code",
    "period": "minimal period of the Poincare section, in forcing cycles (0: none found)",
    "period_residual": "relative recurrence error of the period",
    "margin": "distance of the label to the nearest deciding threshold (< 0: tests disagree)",
    "flags": "bits qualifying the verdict",
    "settling_rate": "rate at which the section still converges onto its candidate period",
    "period_tolerance": "tolerance of the period test",
    "lyapunov": "Lyapunov exponents, largest first",
    "lyapunov_stderr": "standard error of each Lyapunov exponent",
    "lyapunov_transient_max": "largest finite-time growth rate of the tangent space",
    "sum_residual": "sum of the Lyapunov exponents minus the contraction rate",
    "spread": "spread of the Poincare section",
    "dimension": "dimension of the Poincare section",
    "section": "last Poincare section points (u, u', v, v')",
    "final_state": "state at the end of the integration (u, u', v, v')",
    "status": "integration status code",
    "num_steps": "accepted integration steps",
    "spectrum_peaks": "RMS spectrum peaks, rows (order, axis 0 = u / 1 = v, rms)",
    "y0": "initial state (u, u', v, v')",
}
#: Fields that count, not measure (no ``units``).
COUNTS = ("motion", "status", "flags", "num_steps", "period")


def _grid_names() -> dict[str, tuple[str, str]]:
    """Grid key -> (``long_name``, ``units``), from the spec's key tables (a ``[unit]`` in
    the meaning gives the units, else ``"1"``)."""
    out = {}
    for key in (*GRID_SECTION.keys, *GRID_PHYSICAL):
        meaning = key.meaning
        unit = re.search(r"\[([^\]]+)\]", meaning)
        meaning = re.sub(r"\s*\[[^\]]*\]", "", meaning)
        meaning = re.sub(r"\s*\((?:[^()]|\([^()]*\))*\)$", "", meaning).replace("`", "")
        out[key.name] = (meaning.strip(), unit.group(1) if unit else "1")
    return out


def _flag_words(labels: dict) -> str:
    return " ".join(re.sub(r"\s+", "_", str(v)) for _, v in sorted(labels.items()))


def variable_attrs(name: str, motion_labels: dict, status_labels: dict) -> dict:
    """The CF attributes of one variable or coordinate of an atlas.

    **Arguments:**

    - `name`: a result field, ``y0``, a parameter or a grid key.
    - `motion_labels`, `status_labels`: the file's code -> label tables.

    **Returns:**

    A dict (empty for a name not described), with the ``labels`` JSON that
    :func:`~.read.open_atlas` has always given ``motion`` and ``status``.
    """
    grid = _grid_names()
    if name in grid:
        long_name, units = grid[name]
        dimensionless = name in PARAM_NAMES or units == "1"
        return {"long_name": long_name, "units": "1" if dimensionless else units}
    if name not in FIELD_NAMES:
        return {}
    attrs: dict = {"long_name": FIELD_NAMES[name]}
    if name not in COUNTS:
        attrs["units"] = "1"
    tables = {"motion": motion_labels, "status": status_labels}
    if name in tables:
        table = {int(k): v for k, v in tables[name].items()}
        attrs["flag_values"] = np.array(sorted(table), dtype=FIELD_SCHEMA[name][0])
        attrs["flag_meanings"] = _flag_words(table)
        attrs["labels"] = json.dumps(tables[name])
    if name == "flags":
        attrs["flag_masks"] = np.array([int(b) for b in Flag], dtype=FIELD_SCHEMA[name][0])
        attrs["flag_meanings"] = " ".join(b.name for b in Flag)
    return attrs


def file_labels(f: h5py.File) -> tuple[dict, dict]:
    """The motion and status code -> label tables stored in an atlas file."""
    return (
        json.loads(f.attrs.get("motion_labels", "{}")),
        json.loads(f.attrs.get("status_labels", "{}")),
    )


def netcdf_variables(f: h5py.File, spec) -> tuple[list[NetcdfVariable], dict[str, int]]:
    """The variables of an atlas's netCDF-4 view, and its dimensions' sizes in order (the
    grid's, ``ic``, the result fields' own, ``chunk``).

    **Arguments:**

    - `f`: the assembled atlas (its ``coords``, ``params``, ``results`` and ``done``).
    - `spec`: its :class:`~rotorjax._specs.AtlasSpec`.
    """
    sizes = dict(zip(spec.dims, spec.shape, strict=True))
    labels = file_labels(f)
    coords: list[NetcdfVariable] = []
    for axis in spec.axes:
        if axis.zipped:
            coords.append(NetcdfVariable(axis.name, f"/coords/{axis.name}", (axis.name,)))
        for m in axis.members:
            attrs = variable_attrs(m, *labels)
            coords.append(NetcdfVariable(m, f"/coords/{m}", (axis.name,), attrs))
    coords.append(NetcdfVariable("ic", "/coords/ic", ("ic",)))
    others = " ".join(c.name for c in coords if c.dims != (c.name,))
    out = list(coords)
    sizes["state"] = f["coords/y0"].shape[-1]
    out.append(NetcdfVariable("y0", "/coords/y0", ("ic", "state"), variable_attrs("y0", *labels)))
    for name, ds in f["results"].items():
        if name not in FIELD_SCHEMA:
            continue
        tail = FIELD_SCHEMA[name][2]
        sizes.update(zip(tail, ds.shape[1:], strict=True))
        attrs = variable_attrs(name, *labels) | ({"coordinates": others} if others else {})
        out.append(NetcdfVariable(name, ds.name, (*spec.dims, *tail), attrs))
    taken = {v.name for v in coords}
    for group in ("params", "grid"):
        for k, ds in f[group].items() if group in f else ():
            if k not in taken:
                attrs = variable_attrs(k, *labels) | ({"coordinates": others} if others else {})
                out.append(NetcdfVariable(k, ds.name, spec.dims[:-1], attrs))
    sizes["chunk"] = f["done"].shape[0]
    out.append(NetcdfVariable("done", "/done", ("chunk",), {"long_name": "chunk computed"}))
    return out, sizes

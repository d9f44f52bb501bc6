"""Measured records of the disk-centre motion: CSV and HDF5 readers, validation, writers.

A record is what the rig of section 7 of the seed paper measures: the disk-centre motion on two
orthogonal capacitive probes, ``x(t)`` and ``y(t)``, with the sampling times, and optionally the
once-per-revolution pulse used to phase the Poincare section. Two unit systems:

- ``"physical"``: columns ``t`` [s], ``x``, ``y`` [m] (free oscillations at ``omega = 0`` or
  forced runs at a constant ``omega``; the rotor itself is described to the fit);
- ``"scaled"``: columns ``tau`` (``= omega t``), ``u``, ``v``: the dimensionless coordinates of
  eq. (15), the state of every model in :mod:`rotorjax._models`.

An optional ``pulse`` column holds the pulse signal sampled with the motion (see
:func:`pulse_times`). Bad files raise a ``ValueError`` naming the file and the column.
"""

from __future__ import annotations

import csv
import math
import os

import equinox as eqx
import numpy as np

#: The columns of each unit system: (time, first channel, second channel).
COLUMNS = {"physical": ("t", "x", "y"), "scaled": ("tau", "u", "v")}
PULSE = "pulse"
MIN_SAMPLES = 3


class Record(eqx.Module):
    """One measured (or synthetic) record of the disk's motion, the input of identification.

    One record: ``time`` ``(N,)`` strictly increasing, the two motion
    channels ``x``, ``y`` ``(N,)`` (``u``, ``v`` for a ``"scaled"`` record) and optionally the
    ``pulse`` signal ``(N,)``. ``units`` is ``"physical"`` (t, x, y in s, m) or ``"scaled"``
    (tau, u, v of eq. (15) of the seed paper). ``source`` names the file in error messages.
    Arrays are float64 numpy arrays; construction validates them like the readers do.

    **Arguments:** ``time``, ``x``, ``y`` (and ``pulse``): the columns; ``units``:
    ``"physical"`` or ``"scaled"``; ``source``: the name used in error messages.

    **Raises:** ``ValueError`` naming the source and the column for too few samples,
    mismatched lengths, non-finite values or times that do not increase.
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    units: str = eqx.field(default="physical", static=True)
    pulse: np.ndarray | None = None
    source: str = eqx.field(default="<array>", static=True)

    def __init__(self, time, x, y, units="physical", pulse=None, source="<array>"):
        if units not in COLUMNS:
            raise ValueError(f"units must be one of {', '.join(COLUMNS)}, got {units!r}")
        self.units = units
        self.source = str(source)
        names = COLUMNS[units]
        cols = {}
        for name, value in zip(names, (time, x, y), strict=True):
            cols[name] = _column(value, name, self.source)
        if pulse is not None:
            cols[PULSE] = _column(pulse, PULSE, self.source)
        n = {len(v) for v in cols.values()}
        if len(n) != 1:
            lengths = ", ".join(f"{k}: {len(v)}" for k, v in cols.items())
            raise ValueError(f"{self.source}: columns have different lengths ({lengths})")
        _validate(cols, names[0], self.source)
        self.time, self.x, self.y = (cols[k] for k in names)
        self.pulse = cols.get(PULSE)

    @property
    def columns(self) -> tuple[str, str, str]:
        """The column names of this record's unit system."""
        return COLUMNS[self.units]

    @property
    def data(self) -> np.ndarray:
        """The two motion channels as one ``(N, 2)`` array."""
        return np.stack([self.x, self.y], axis=-1)

    @property
    def dt(self) -> float:
        """The mean sampling interval."""
        return float((self.time[-1] - self.time[0]) / (len(self.time) - 1))

    def __len__(self) -> int:
        return len(self.time)

    def is_uniform(self, rtol: float = 1e-6) -> bool:
        """Whether the sampling interval is constant to ``rtol`` (relative to the mean)."""
        return _uniform_violation(self.time, rtol) is None

    def require_uniform(self, rtol: float = 1e-6) -> Record:
        """Return self, or raise a ValueError naming the file when times are not uniform."""
        bad = _uniform_violation(self.time, rtol)
        if bad is not None:
            raise ValueError(
                f"{self.source}: column {self.columns[0]!r} is not uniformly sampled "
                f"(interval {bad[1]:.6g} at sample {bad[0]} vs mean {self.dt:.6g})"
            )
        return self

    def slice(self, start: int = 0, stop: int | None = None) -> Record:
        """The samples ``start:stop`` as a new record."""
        s = slice(start, stop)
        return Record(
            self.time[s],
            self.x[s],
            self.y[s],
            units=self.units,
            pulse=None if self.pulse is None else self.pulse[s],
            source=self.source,
        )


def _column(value, name: str, source: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{source}: column {name!r} is not numeric") from None
    if arr.ndim != 1:
        raise ValueError(f"{source}: column {name!r} must be one-dimensional, got {arr.shape}")
    return arr


def _validate(cols: dict[str, np.ndarray], time_name: str, source: str) -> None:
    for name, arr in cols.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(
                f"{source}: column {name!r} has {bad.size} NaN/infinite value(s), first at "
                f"sample {bad[0]}"
            )
    t = cols[time_name]
    if len(t) < MIN_SAMPLES:
        raise ValueError(f"{source}: a record needs at least {MIN_SAMPLES} samples, got {len(t)}")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        raise ValueError(
            f"{source}: column {time_name!r} is not strictly increasing (sample {bad[0] + 1}: "
            f"{float(t[bad[0] + 1])!r} after {float(t[bad[0]])!r})"
        )


def _uniform_violation(t: np.ndarray, rtol: float):
    steps = np.diff(t)
    mean = (t[-1] - t[0]) / (len(t) - 1)
    dev = np.abs(steps - mean)
    i = int(np.argmax(dev))
    if dev[i] > rtol * mean:
        return i + 1, float(steps[i])
    return None


def _units_of(names, source: str, units: str | None) -> str:
    if units is not None:
        if units not in COLUMNS:
            raise ValueError(f"units must be one of {', '.join(COLUMNS)}, got {units!r}")
        missing = [c for c in COLUMNS[units] if c not in names]
        if missing:
            raise ValueError(
                f"{source}: missing column(s) {', '.join(map(repr, missing))} "
                f"(a {units} record has columns {', '.join(COLUMNS[units])})"
            )
        return units
    found = [u for u, cols in COLUMNS.items() if cols[0] in names]
    if len(found) == 2:
        raise ValueError(
            f"{source}: both 't' and 'tau' columns present: pass units='physical' or 'scaled'"
        )
    if not found:
        raise ValueError(
            f"{source}: missing time column: a record needs 't' (with 'x', 'y') or 'tau' "
            f"(with 'u', 'v'); found columns {', '.join(map(repr, names)) or 'none'}"
        )
    units = found[0]
    missing = [c for c in COLUMNS[units] if c not in names]
    if missing:
        raise ValueError(
            f"{source}: missing column(s) {', '.join(map(repr, missing))} "
            f"(a {units} record has columns {', '.join(COLUMNS[units])})"
        )
    return units


def read_csv(path: str | os.PathLike, *, units: str | None = None) -> Record:
    """Read a record from a CSV file.

    The first row is a header naming the columns: ``t, x, y``
    (physical) or ``tau, u, v`` (scaled), any order, optionally ``pulse``; other columns are
    ignored. ``units`` (default: inferred from the time column) forces one system. Lines
    starting with ``#`` are comments. Missing columns, non-numeric cells, NaNs and unsorted times
    raise a ``ValueError`` naming the file and the column.

    **Returns:** the :class:`Record`.

    **Raises:** ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file and
    the column for a bad one.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"record file not found: {path}")
    from . import check_input_file

    check_input_file(path, "record file")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [row for row in csv.reader(fh) if row and not row[0].lstrip().startswith("#")]
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not UTF-8 text, so not a CSV record ({err.reason})") from None
    if not rows:
        raise ValueError(f"{path}: empty file (a header row naming the columns is required)")
    header = [h.strip() for h in rows[0]]
    if all(_is_number(h) for h in header):
        raise ValueError(f"{path}: the first row must be a header naming the columns")
    if len(set(header)) != len(header):
        raise ValueError(f"{path}: duplicate column names in the header {header}")
    units = _units_of(header, path, units)
    wanted = list(COLUMNS[units]) + ([PULSE] if PULSE in header else [])
    cols: dict[str, list[float]] = {c: [] for c in wanted}
    index = {c: header.index(c) for c in wanted}
    for lineno, row in enumerate(rows[1:], start=2):
        for c in wanted:
            j = index[c]
            cell = row[j].strip() if j < len(row) else ""
            try:
                cols[c].append(float(cell) if cell else math.nan)
            except ValueError:
                raise ValueError(
                    f"{path}: column {c!r} row {lineno}: not a number: {cell!r}"
                ) from None
    t, a, b = COLUMNS[units]
    return Record(
        cols[t], cols[a], cols[b], units=units, pulse=cols.get(PULSE), source=os.fspath(path)
    )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_hdf5(path: str | os.PathLike, *, group: str = "/", units: str | None = None) -> Record:
    """Read a record from an HDF5 file.

    The record is the one-dimensional datasets named like the CSV columns (``t, x, y`` or
    ``tau, u, v``, optionally ``pulse``) in ``group``; ``units`` forces one system.

    **Returns:** the :class:`Record`.

    **Raises:** ``FileNotFoundError`` for a missing file; ``ValueError`` naming the file for a
    file that is not HDF5, a missing group or missing columns.
    """
    import h5py

    from . import open_h5

    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"record file not found: {path}")
    with open_h5(path) as f:
        if group not in f:
            raise ValueError(f"{path}: no group {group!r}")
        g = f[group]
        names = [k for k in g.keys() if isinstance(g[k], h5py.Dataset)]
        units = _units_of(names, path, units)
        wanted = list(COLUMNS[units]) + ([PULSE] if PULSE in names else [])
        cols = {c: np.asarray(g[c][()], dtype=float) for c in wanted}
    t, a, b = COLUMNS[units]
    return Record(cols[t], cols[a], cols[b], units=units, pulse=cols.get(PULSE), source=path)


def read_record(path: str | os.PathLike, *, units: str | None = None, **kwargs) -> Record:
    """Read a measured record, CSV or HDF5 by the file's suffix.

    **Arguments:** ``path`` (``.csv``, ``.txt``, ``.dat``: :func:`read_csv`; ``.h5``,
    ``.hdf5``: :func:`read_hdf5`); ``units`` to force ``"physical"`` or ``"scaled"``; for HDF5,
    ``group``.

    **Returns:** the :class:`Record`.

    **Raises:** ``ValueError`` for an unknown suffix, an option that does not apply, or a bad
    file (naming it and the column).
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext in (".h5", ".hdf5", ".hdf"):
        return read_hdf5(path, units=units, **kwargs)
    if ext in (".csv", ".txt", ".dat", ""):
        if kwargs:
            raise ValueError(f"unexpected option(s) for a CSV record: {', '.join(kwargs)}")
        return read_csv(path, units=units)
    raise ValueError(f"{path}: unknown record format {ext!r} (use .csv or .h5)")


def write_csv(path: str | os.PathLike, record: Record) -> None:
    """Write a record as CSV: a header row, then full float precision (what
    :func:`read_csv` reads back exactly).

    **Arguments:** ``path``, the file (replaced); ``record``, the :class:`Record`.
    """
    names = list(record.columns)
    cols = [record.time, record.x, record.y]
    if record.pulse is not None:
        names.append(PULSE)
        cols.append(record.pulse)
    data = np.stack(cols, axis=-1)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(v)) for v in row])


def write_hdf5(path: str | os.PathLike, record: Record, *, group: str = "/") -> None:
    """Add a record to an HDF5 file: its columns as datasets of ``group`` (the file is
    created if needed, and kept otherwise: a measurement file may hold several records).

    **Arguments:** ``path``; ``record``, the :class:`Record`; ``group``, where to put it.

    **Raises:** ``ValueError`` (from h5py) if the group already holds these columns.
    """
    import h5py

    with h5py.File(path, "a") as f:
        g = f.require_group(group)
        for name, arr in zip(record.columns, (record.time, record.x, record.y), strict=True):
            g.create_dataset(name, data=arr)
        if record.pulse is not None:
            g.create_dataset(PULSE, data=record.pulse)
        g.attrs["units"] = record.units


def pulse_times(record: Record, *, threshold: float | None = None) -> np.ndarray:
    """The times of the rising edges of the once-per-revolution pulse (section 6 of the seed
    paper): where the ``pulse`` signal crosses ``threshold`` (default: half-way between its
    minimum and maximum) upwards, linearly interpolated between samples. Sampling the motion
    at these times gives the experimental Poincare section.

    **Returns:** the edge times, ``(P,)``.

    **Raises:** ``ValueError`` naming the record if it has no ``pulse`` column.
    """
    if record.pulse is None:
        raise ValueError(f"{record.source}: the record has no 'pulse' column")
    p = record.pulse
    if threshold is None:
        threshold = 0.5 * (p.min() + p.max())
    below = p[:-1] < threshold
    above = p[1:] >= threshold
    i = np.flatnonzero(below & above)
    frac = (threshold - p[i]) / (p[i + 1] - p[i])
    return record.time[i] + frac * (record.time[i + 1] - record.time[i])

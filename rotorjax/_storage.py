"""HDF5 files of single runs: written to a temporary name and renamed when complete."""

from __future__ import annotations

import json
import os

import h5py
import numpy as np

from ._engine import STATUS_LABELS, Trajectory
from ._params import Params

FORMAT = "rotorjax-run"
FORMAT_VERSION = 1


def environment_attrs() -> dict[str, str]:
    """Versions and device, stored with every file rotorjax writes."""
    import diffrax
    import jax

    from . import __version__

    return {
        "rotorjax_version": __version__,
        "jax_version": jax.__version__,
        "diffrax_version": diffrax.__version__,
        "device": str(jax.devices()[0].device_kind),
        "num_devices": str(jax.device_count()),
    }


def write_run(
    path: str, traj: Trajectory, params: Params, *, model: str, extra: dict | None = None
) -> None:
    """write_run(path, traj, params, *, model, extra=None)

    Write one :class:`Trajectory` (any batch shape) and its parameters to ``path``. The file
    appears under its name only once complete (written as ``path + ".part"``, then renamed).
    """
    tmp = f"{path}.part"
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["model"] = model
        f.attrs["transient_cycles"] = traj.transient_cycles
        f.attrs["samples_per_cycle"] = traj.samples_per_cycle
        f.attrs["status_labels"] = json.dumps(STATUS_LABELS)
        f.attrs["extra"] = json.dumps(extra or {})
        for k, v in environment_attrs().items():
            f.attrs[k] = v
        g = f.create_group("params")
        for k, v in params.broadcast().as_dict().items():
            g.create_dataset(k, data=np.asarray(v))
        f.create_dataset("section", data=np.asarray(traj.section), compression="gzip")
        f.create_dataset("tau", data=traj.tau)
        if traj.samples is not None:
            f.create_dataset("samples", data=np.asarray(traj.samples), compression="gzip")
        for name in ("final_state", "status", "num_steps", "num_rejected"):
            f.create_dataset(name, data=np.asarray(getattr(traj, name)))
    os.replace(tmp, path)


def open_checked(path: str, fmt: str, version: int, what: str) -> h5py.File:
    """open_checked(path, fmt, version, what) -> h5py.File (read-only)

    Open a rotorjax HDF5 file, checking that it exists, is HDF5, has ``format == fmt`` and a
    ``format_version`` (if stored) no newer than ``version``; each failure is an error naming
    the file and what is wrong (``what`` names the kind, e.g. ``"run"``).
    """
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise ValueError(f"{path}: not an HDF5 file ({err})") from None
    if f.attrs.get("format") != fmt:
        f.close()
        raise ValueError(f"{path}: not a rotorjax {what} file")
    stored = int(f.attrs.get("format_version", version))
    if stored > version:
        f.close()
        raise ValueError(f"{path}: written by a newer rotorjax (format {stored})")
    return f


def read_run(path: str) -> tuple[Trajectory, Params, dict]:
    """read_run(path) -> (trajectory, params, attrs): the inverse of :func:`write_run`."""
    with open_checked(path, FORMAT, FORMAT_VERSION, "run") as f:
        params = Params(**{k: np.asarray(f["params"][k]) for k in f["params"]})
        traj = Trajectory(
            section=np.asarray(f["section"]),
            samples=np.asarray(f["samples"]) if "samples" in f else None,
            final_state=np.asarray(f["final_state"]),
            status=np.asarray(f["status"]),
            num_steps=np.asarray(f["num_steps"]),
            num_rejected=np.asarray(f["num_rejected"]),
            transient_cycles=int(f.attrs["transient_cycles"]),
            samples_per_cycle=int(f.attrs["samples_per_cycle"]),
        )
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    return traj, params, attrs

"""HDF5 files of single runs, written whole or not at all (:func:`rotorjax._io.atomic_h5`)."""

from __future__ import annotations

import json

import numpy as np

from .._io import atomic_h5, environment_attrs, open_checked
from .._model import Params
from .settings import STATUS_LABELS
from .trajectory import Trajectory

FORMAT = "rotorjax-run"
#: The name the package uses for it.
RUN_FORMAT = FORMAT
FORMAT_VERSION = 1


def write_run(
    path: str, traj: Trajectory, params: Params, *, model: str, extra: dict | None = None
) -> None:
    """Save one run (a :class:`~rotorjax.Trajectory` of any batch shape) with its parameters.

    The file appears under its name only once complete (``rotorjax._io.atomic_h5``); it also
    records the model, the software versions and the device.

    **Arguments:**

    - ``path``: the HDF5 file to write (replaced if it exists);
    - ``traj``: the trajectory, from :func:`rotorjax.simulate`;
    - ``params``: its :class:`~rotorjax.Params` (broadcast to the batch shape when stored);
    - ``model``: the model's name (``"coupled"``, ...);
    - ``extra``: a JSON-serialisable dictionary stored alongside (e.g. the command line).

    **Raises:** ``OSError`` when the file cannot be written.
    """
    with atomic_h5(path) as f:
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


def read_run(path: str) -> tuple[Trajectory, Params, dict]:
    """Load a run written by :func:`write_run`.

    **Arguments:** ``path``, a run file.

    **Returns:** ``(trajectory, params, attrs)``: the :class:`~rotorjax.Trajectory`, its
    :class:`~rotorjax.Params` and the file's attributes (model, versions, ``extra``).

    **Raises:** ``ValueError`` naming the file when it is missing, not HDF5, not a run file,
    or written by a newer rotorjax.
    """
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

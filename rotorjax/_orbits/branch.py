"""A continued branch of periodic orbits and its file.

:class:`Branch` holds what :func:`rotorjax.continue_orbit` found (the points, their
multipliers and stability, the located :class:`BifurcationPoint` s, why it stopped);
:func:`write_branch` and :func:`read_branch` store it as HDF5 (format ``rotorjax-branch``,
version 1): written whole or not at all, read through the package's one opener and version
policy (:func:`rotorjax._io.open_checked`).
"""

from __future__ import annotations

import json

import equinox as eqx
import h5py
import numpy as np
from jaxtyping import Array, Bool, Complex, Float

from .._io import atomic_h5, environment_attrs, open_checked
from .._model import ParameterPath, Params

BRANCH_FORMAT = "rotorjax-branch"
BRANCH_FORMAT_VERSION = 1


class BifurcationPoint(eqx.Module):
    """A located and labelled bifurcation on a :class:`Branch`.

    **Fields:**

    - `kind`: ``"fold"``, ``"period_doubling"``, ``"neimark_sacker"`` or ``"branch_point"``.
    - `value`: the continuation parameter there; `state`: the orbit's section point.
    - `period`: the period of the orbit that bifurcates (``n/2`` where a period-``n``
      branch ends on a period doubling of the half-period orbit).
    - `multipliers`: that orbit's Floquet multipliers at the point (one at ``+1``, ``-1``
      or a complex pair on the unit circle).
    - `index`: the branch point after which it lies; `test`: the test function's residual
      at the located point.
    - `ends_branch`: the branch stops here.
    """

    kind: str = eqx.field(static=True)
    value: float
    state: Float[Array, "4"]
    period: int = eqx.field(static=True)
    multipliers: Complex[Array, "4"]
    index: int = eqx.field(static=True)
    test: float
    ends_branch: bool = eqx.field(default=False, static=True)

    @property
    def critical(self) -> complex:
        """The multiplier closest to the unit circle."""
        mu = np.asarray(self.multipliers)
        return complex(mu[np.argmin(np.abs(np.abs(mu) - 1.0))])


class Branch(eqx.Module):
    """A continued branch of period-``n`` orbits (``N`` points), as
    :func:`rotorjax.continue_orbit` returns it.

    **Fields:**

    - `values`: ``(N,)`` the continuation parameter; `params`: the :class:`Params` there.
    - `states`: ``(N, 4)`` the orbit's point on the section ``tau = 0 mod 2 pi``.
    - `orbits`: ``(N, n, 4)`` all its section points.
    - `multipliers`: ``(N, 4)`` complex Floquet multipliers (largest modulus first).
    - `stable`: ``(N,)``; `arclength`: ``(N,)`` in the ``(y, lam)`` space.
    - `bifurcations`: the located :class:`BifurcationPoint` s, in branch order.
    - `end`: why the continuation stopped (``"stop_reached"``, ``"max_points"``,
      ``"step_failed"``, ``"period_doubling"``, ``"closed"``).
    - `model`, `period`, `parameter`, `law`, `path`: what was continued (`path` a
      :class:`rotorjax.ParameterPath`).
    """

    values: Float[Array, " N"]
    states: Float[Array, "N 4"]
    orbits: Float[Array, "N n 4"]
    multipliers: Complex[Array, "N 4"]
    stable: Bool[Array, " N"]
    arclength: Float[Array, " N"]
    params: Params
    bifurcations: tuple
    end: str = eqx.field(static=True)
    model: str = eqx.field(static=True)
    period: int = eqx.field(static=True)
    parameter: str = eqx.field(static=True)
    law: str = eqx.field(static=True)
    path: ParameterPath | None = None

    @property
    def amplitude(self) -> np.ndarray:
        """``sqrt(u^2 + v^2)`` of the section point, ``(N,)``."""
        s = np.asarray(self.states)
        return np.hypot(s[:, 0], s[:, 2])

    def bifurcations_of(self, kind: str) -> list[BifurcationPoint]:
        """The located bifurcations of one kind."""
        return [b for b in self.bifurcations if b.kind == kind]


def write_branch(path: str, branch: Branch, *, extra: dict | None = None) -> None:
    """Write a :class:`Branch` to an HDF5 file, whole or not at all
    (:func:`rotorjax._io.atomic_h5`), with the environment it was computed in.

    **Arguments:**

    - `path`: the file to write.
    - `branch`: the branch.
    - `extra`: a JSON-able dictionary stored with it (the CLI stores its spec file).

    **Raises:**

    `OSError` when the file cannot be written (nothing is left behind).
    """
    with atomic_h5(path) as f:
        f.attrs["format"] = BRANCH_FORMAT
        f.attrs["format_version"] = BRANCH_FORMAT_VERSION
        for key in ("model", "period", "parameter", "law", "end"):
            f.attrs[key] = getattr(branch, key)
        f.attrs["path"] = json.dumps(branch.path.describe() if branch.path is not None else None)
        f.attrs["extra"] = json.dumps(extra or {})
        for k, v in environment_attrs().items():
            f.attrs[k] = v
        for name in ("values", "states", "orbits", "stable", "arclength"):
            f.create_dataset(name, data=np.asarray(getattr(branch, name)))
        mult = np.asarray(branch.multipliers)
        f.create_dataset("multipliers_re", data=mult.real)
        f.create_dataset("multipliers_im", data=mult.imag)
        g = f.create_group("params")
        for k, v in branch.params.as_dict().items():
            g.create_dataset(k, data=np.broadcast_to(np.asarray(v), branch.values.shape))
        _write_bifurcations(f.create_group("bifurcations"), branch.bifurcations)


def _write_bifurcations(b, bifs) -> None:
    b.create_dataset("kind", data=np.array([x.kind for x in bifs], dtype=h5py.string_dtype()))
    b.create_dataset("value", data=np.array([float(x.value) for x in bifs], float))
    b.create_dataset(
        "state", data=np.array([np.asarray(x.state) for x in bifs], float).reshape(-1, 4)
    )
    bm = np.array([np.asarray(x.multipliers) for x in bifs], complex).reshape(-1, 4)
    b.create_dataset("multipliers_re", data=bm.real)
    b.create_dataset("multipliers_im", data=bm.imag)
    for name in ("period", "index"):
        b.create_dataset(name, data=np.array([getattr(x, name) for x in bifs], int))
    b.create_dataset("test", data=np.array([float(x.test) for x in bifs], float))
    b.create_dataset("ends_branch", data=np.array([x.ends_branch for x in bifs], bool))


def _read_bifurcations(b) -> tuple[BifurcationPoint, ...]:
    bm = b["multipliers_re"][()] + 1j * b["multipliers_im"][()]
    return tuple(
        BifurcationPoint(
            kind=str(b["kind"][i].decode() if isinstance(b["kind"][i], bytes) else b["kind"][i]),
            value=float(b["value"][i]),
            state=np.asarray(b["state"][i]),
            period=int(b["period"][i]),
            multipliers=bm[i],
            index=int(b["index"][i]),
            test=float(b["test"][i]),
            ends_branch=bool(b["ends_branch"][i]),
        )
        for i in range(len(b["value"]))
    )


def read_branch(path: str) -> Branch:
    """Read a :class:`Branch` written by :func:`write_branch`.

    **Arguments:**

    - `path`: the branch file.

    **Returns:**

    The :class:`Branch`, its :class:`rotorjax.ParameterPath` rebuilt from the stored
    description.

    **Raises:**

    `FileNotFoundError` for a missing file; `ValueError` for a file that is not a branch
    file of this format version (the checks of :func:`rotorjax._io.open_checked`).
    """
    with open_checked(path, BRANCH_FORMAT, BRANCH_FORMAT_VERSION, "branch") as f:
        desc = json.loads(f.attrs["path"])
        return Branch(
            values=f["values"][()],
            states=f["states"][()],
            orbits=f["orbits"][()],
            multipliers=f["multipliers_re"][()] + 1j * f["multipliers_im"][()],
            stable=f["stable"][()],
            arclength=f["arclength"][()],
            params=Params(**{k: f["params"][k][()] for k in f["params"]}),
            bifurcations=_read_bifurcations(f["bifurcations"]),
            end=str(f.attrs["end"]),
            model=str(f.attrs["model"]),
            period=int(f.attrs["period"]),
            parameter=str(f.attrs["parameter"]),
            law=str(f.attrs["law"]),
            path=None if desc is None else ParameterPath.from_description(desc),
        )

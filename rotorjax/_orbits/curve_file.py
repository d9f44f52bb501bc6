"""A continued two-parameter bifurcation curve and its file.

:class:`BifurcationCurve` holds what :func:`rotorjax.continue_curve` found (the points in the
parameter plane, the orbit's state and multipliers there, the labelled
:class:`Codim2Point` s, why each end stopped); :func:`write_curve` and :func:`read_curve`
store it as HDF5 (format ``rotorjax-curve``, version 1), written whole or not at all
(:func:`rotorjax._io.atomic_h5`) and read through the package's one opener and version policy
(:func:`rotorjax._io.open_checked`).
"""

from __future__ import annotations

import json

import equinox as eqx
import h5py
import numpy as np
from jaxtyping import Array, Bool, Complex, Float

from .._io import atomic_h5, environment_attrs, open_checked
from .._model import ParameterPath

CURVE_FORMAT = "rotorjax-curve"
CURVE_FORMAT_VERSION = 1

#: A fold curve of a period-``2d`` orbit that ends on the period-doubling curve of the
#: period-``d`` orbit it is born from (its flip's normal-form coefficient vanishes there).
GENERALIZED_PD = "generalized_period_doubling"

#: The codimension-two points labelled on the curves: ``cusp`` (two fold branches meet),
#: ``1:1`` (a double multiplier +1: a fold or a Neimark-Sacker curve meets a neutral saddle),
#: ``1:2`` (a double multiplier -1), ``fold_flip`` (+1 and -1 at once), and
#: :data:`GENERALIZED_PD`.
CODIM2_TYPES = ("cusp", "1:1", "1:2", "fold_flip", GENERALIZED_PD)


class Codim2Point(eqx.Module):
    """A located codimension-two point on a :class:`BifurcationCurve`.

    **Fields:**

    - `type`: one of :data:`CODIM2_TYPES`.
    - `p1`, `p2`: where it lies in the parameter plane; `state`: the orbit's section point.
    - `multipliers`: the orbit's Floquet multipliers there.
    - `index`: the curve point after which it lies.
    """

    type: str = eqx.field(static=True)
    p1: float
    p2: float
    state: Float[Array, "4"]
    multipliers: Complex[Array, "4"]
    index: int = eqx.field(static=True)


class BifurcationCurve(eqx.Module):
    """A curve of fold, period-doubling or Neimark-Sacker points of a period-``n`` orbit in a
    plane of two parameters, as :func:`rotorjax.continue_curve` returns it (``N`` points).

    **Fields:**

    - `kind`: ``"fold"``, ``"period_doubling"`` or ``"neimark_sacker"``.
    - `parameters`: the two names ``(p1, p2)``; `points`: ``(N, 2)`` their values.
    - `states`: ``(N, 4)`` the orbit's section point; `multipliers`: ``(N, 4)`` complex.
    - `neutral`: ``(N,)`` the critical pair is real (``mu, 1/mu``): a neutral saddle, not a
      Neimark-Sacker point (only on ``neimark_sacker`` curves).
    - `codim2`: the :class:`Codim2Point` s, in curve order.
    - `ends`: why each end stopped: ``"bounds"`` (left the parameter box), ``"orbit_lost"``
      (no corrected point even at the smallest step), ``"max_points"``, ``"closed"`` (the
      curve came back to its start, on any phase of its orbit), ``"collapsed"`` (its orbit
      collapsed onto the half-period orbit it is born from: the curve's last point, a
      ``generalized_period_doubling`` on a fold curve); ``status`` joins them.
    - `model`, `period`, `path`: what was continued (`path` the
      :class:`rotorjax.ParameterPath` of ``p1``; ``p2`` a field of its base).
    """

    kind: str = eqx.field(static=True)
    parameters: tuple[str, str] = eqx.field(static=True)
    points: Float[Array, "N 2"]
    states: Float[Array, "N 4"]
    multipliers: Complex[Array, "N 4"]
    neutral: Bool[Array, " N"]
    codim2: tuple
    ends: tuple[str, str] = eqx.field(static=True)
    model: str = eqx.field(static=True)
    period: int = eqx.field(static=True)
    path: ParameterPath | None = None

    @property
    def status(self) -> str:
        """The two ends' reasons, ``"bounds"`` when both left the box (``"a/b"`` otherwise)."""
        a, b = self.ends
        return a if a == b else f"{a}/{b}"

    def codim2_of(self, kind: str) -> list[Codim2Point]:
        """The codimension-two points of one type."""
        return [c for c in self.codim2 if c.type == kind]


def write_curve(path: str, curve: BifurcationCurve, *, extra: dict | None = None) -> None:
    """Write a :class:`BifurcationCurve` to an HDF5 file, whole or not at all, with the
    environment it was computed in.

    **Arguments:**

    - `path`: the file to write.
    - `curve`: the curve.
    - `extra`: a JSON-able dictionary stored with it (the CLI stores its spec file).

    **Raises:**

    `OSError` when the file cannot be written (nothing is left behind).
    """
    with atomic_h5(path) as f:
        f.attrs["format"] = CURVE_FORMAT
        f.attrs["format_version"] = CURVE_FORMAT_VERSION
        for key in ("kind", "model", "period", "status"):
            f.attrs[key] = getattr(curve, key)
        f.attrs["parameters"] = json.dumps(list(curve.parameters))
        f.attrs["ends"] = json.dumps(list(curve.ends))
        f.attrs["path"] = json.dumps(curve.path.describe() if curve.path is not None else None)
        f.attrs["extra"] = json.dumps(extra or {})
        for k, v in environment_attrs().items():
            f.attrs[k] = v
        for name in ("points", "states", "neutral"):
            f.create_dataset(name, data=np.asarray(getattr(curve, name)))
        mult = np.asarray(curve.multipliers)
        f.create_dataset("multipliers_re", data=mult.real)
        f.create_dataset("multipliers_im", data=mult.imag)
        _write_codim2(f.create_group("codim2"), curve.codim2)


def _write_codim2(g, points) -> None:
    g.create_dataset("type", data=np.array([c.type for c in points], dtype=h5py.string_dtype()))
    g.create_dataset("p", data=np.array([[c.p1, c.p2] for c in points], float).reshape(-1, 2))
    g.create_dataset("state", data=np.array([c.state for c in points], float).reshape(-1, 4))
    mult = np.array([c.multipliers for c in points], complex).reshape(-1, 4)
    g.create_dataset("multipliers_re", data=mult.real)
    g.create_dataset("multipliers_im", data=mult.imag)
    g.create_dataset("index", data=np.array([c.index for c in points], int))


def _read_codim2(g) -> tuple[Codim2Point, ...]:
    mult = g["multipliers_re"][()] + 1j * g["multipliers_im"][()]
    types = [t.decode() if isinstance(t, bytes) else str(t) for t in g["type"][()]]
    return tuple(
        Codim2Point(
            type=t,
            p1=float(g["p"][i, 0]),
            p2=float(g["p"][i, 1]),
            state=np.asarray(g["state"][i]),
            multipliers=mult[i],
            index=int(g["index"][i]),
        )
        for i, t in enumerate(types)
    )


def read_curve(path: str) -> BifurcationCurve:
    """Read a :class:`BifurcationCurve` written by :func:`write_curve`.

    **Arguments:**

    - `path`: the curve file.

    **Returns:**

    The :class:`BifurcationCurve`.

    **Raises:**

    `FileNotFoundError` for a missing file; `ValueError` for a file that is not a curve file
    of this format version (the checks of :func:`rotorjax._io.open_checked`).
    """
    with open_checked(path, CURVE_FORMAT, CURVE_FORMAT_VERSION, "curve") as f:
        desc = json.loads(f.attrs["path"])
        return BifurcationCurve(
            kind=str(f.attrs["kind"]),
            parameters=tuple(json.loads(f.attrs["parameters"])),
            points=f["points"][()],
            states=f["states"][()],
            multipliers=f["multipliers_re"][()] + 1j * f["multipliers_im"][()],
            neutral=f["neutral"][()],
            codim2=_read_codim2(f["codim2"]),
            ends=tuple(json.loads(f.attrs["ends"])),
            model=str(f.attrs["model"]),
            period=int(f.attrs["period"]),
            path=None if desc is None else ParameterPath.from_description(desc),
        )

"""One-parameter families of rotor parameters: ``value -> Params``, the path a sweep or a
continuation walks along.

One concept, :class:`ParameterPath`, with three laws:

- ``"parameter"``: one field of :class:`Params` varied, the others those of ``base``;
- ``"fixed_rotor"``: one physical rotor at speed ratio ``r``, ``base`` its parameters at a
  reference speed (eq. (17) of the seed paper, :func:`fixed_rotor_path`; eq. (27) with
  ``base = Params(3.5, 0.05, 0, 0.045, 0.179)``);
- ``"physical"``: a :class:`PhysicalRotor` run at speed ``omega`` [rad/s].

A path is evaluated two ways: traced at one value (``path(lam)``, which ``jax.jacfwd``
differentiates through: the continuation) and on the host for a batch of values
(``path.params(values)``, broadcast to their shape: the sweeps). :class:`SweepPath` is the
same class with the sweeps' constructor, ``SweepPath(parameter, law="none", base, rotor)``,
where ``"none"`` is the sweep spelling of the ``"parameter"`` law (kept as spelled).
"""

from __future__ import annotations

from dataclasses import fields

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .params import PARAM_NAMES, Params
from .physical import PhysicalRotor, fixed_rotor_path

#: The laws of a path.
LAWS = ("parameter", "fixed_rotor", "physical")
#: Other spellings of a law, kept as given: the sweeps call the one-field law ``"none"``.
LAW_SPELLINGS = {"none": "parameter"}


def _scalar_params(p: Params, what: str) -> Params:
    if p.batch_shape != ():
        raise ValueError(f"{what} params must be scalars, got batch shape {p.batch_shape}")
    return Params(**{k: jnp.asarray(v, float) for k, v in p.as_dict().items()})


class ParameterPath(eqx.Module):
    """A one-parameter family of rotor parameters ``value -> Params``, the path of a sweep
    or of a continuation (see the module docstring for the laws).

    **Arguments:**

    - `base`: the scalar :class:`Params` of the path: the fixed fields (law
      ``"parameter"``) or the reference point of eq. (17) (law ``"fixed_rotor"``); unused by
      the ``"physical"`` law.
    - `name`: the field that varies (`parameter` reads it too): any field of
      :class:`Params` for the ``"parameter"`` law, ``"r"`` for ``"fixed_rotor"``,
      ``"omega"`` for ``"physical"``.
    - `law`: ``"parameter"`` (or its sweep spelling ``"none"``), ``"fixed_rotor"`` or
      ``"physical"``.
    - `rotor`: the :class:`PhysicalRotor` of the ``"physical"`` law.

    Use :meth:`single`, :meth:`fixed_rotor` and :meth:`physical` to build one.

    **Raises:**

    `ValueError` for an unknown law or field, a field the law does not vary, a missing or
    batched `base`, or a ``"physical"`` law without a rotor.
    """

    base: Params | None = None
    name: str = eqx.field(default="r", static=True)
    law: str = eqx.field(default="parameter", static=True)
    rotor: PhysicalRotor | None = None

    def __check_init__(self):
        if self.law not in LAWS and self.law not in LAW_SPELLINGS:
            raise ValueError(f"unknown path law {self.law!r}: choose one of {LAWS}")
        if self.kind == "physical":
            if self.name != "omega":
                raise ValueError("the physical law varies omega: parameter must be 'omega'")
            if self.rotor is None:
                raise ValueError("the physical law needs a rotor")
            return
        if self.name not in PARAM_NAMES:
            raise ValueError(
                f"unknown parameter {self.name!r}: choose one of {', '.join(PARAM_NAMES)}"
            )
        if self.base is None:
            raise ValueError(f"the {self.law} law needs base parameters")
        if self.base.batch_shape != ():
            raise ValueError(
                f"the base parameters of a path must be scalars, got batch shape "
                f"{self.base.batch_shape}"
            )
        if self.kind == "fixed_rotor" and self.name != "r":
            raise ValueError("the fixed_rotor law varies r: parameter must be 'r'")

    @property
    def kind(self) -> str:
        """The law, one of :data:`LAWS` (``"none"`` reads ``"parameter"``)."""
        return LAW_SPELLINGS.get(self.law, self.law)

    @property
    def parameter(self) -> str:
        """The field that varies (the same as `name`)."""
        return self.name

    @classmethod
    def single(cls, base: Params, name: str) -> ParameterPath:
        """The path that varies the field `name` of the scalar `base` (law ``"parameter"``)."""
        return cls(base=_scalar_params(base, "base"), name=name, law="parameter")

    @classmethod
    def fixed_rotor(cls, reference: Params) -> ParameterPath:
        """The fixed-rotor path through the scalar `reference` (eq. (27) of the seed paper
        for its case 26), varying ``r``."""
        return cls(base=_scalar_params(reference, "reference"), name="r", law="fixed_rotor")

    @classmethod
    def physical(cls, rotor: PhysicalRotor) -> ParameterPath:
        """The path of `rotor` run at speed ``omega`` [rad/s]."""
        return cls(name="omega", law="physical", rotor=rotor)

    def __call__(self, lam) -> Params:
        """The parameters at one value `lam`; traceable for the ``"parameter"`` and
        ``"fixed_rotor"`` laws (``"physical"`` converts on the host)."""
        b = self.base
        if self.kind == "parameter":
            values = b.as_dict()
            values[self.name] = lam
            return Params(**values)
        if self.kind == "fixed_rotor":
            return fixed_rotor_path(lam, b)
        return self.rotor.params(lam)

    def params(self, values) -> Params:
        """The parameters at each of `values` (on the host), broadcast to their shape."""
        values = np.asarray(values, float)
        if self.kind == "physical":
            return self.rotor.params(values)
        if self.kind == "fixed_rotor":
            return fixed_rotor_path(values, self.base)
        table = {n: np.asarray(getattr(self.base, n), float) for n in PARAM_NAMES}
        table[self.name] = values
        return Params(**table).broadcast(values.shape)

    def describe(self) -> dict:
        """A JSON-able description (stored with a branch); :meth:`from_description` reads it."""
        out = {
            "law": self.law,
            "parameter": self.name,
            "base": None
            if self.base is None
            else {k: float(v) for k, v in self.base.as_dict().items()},
        }
        if self.rotor is not None:
            out["rotor"] = {f.name: float(getattr(self.rotor, f.name)) for f in fields(self.rotor)}
        return out

    @classmethod
    def from_description(cls, desc: dict) -> ParameterPath:
        """The path a :meth:`describe` dictionary describes."""
        base = desc.get("base")
        rotor = desc.get("rotor")
        return cls(
            base=None if base is None else _scalar_params(Params(**base), "base"),
            name=desc["parameter"],
            law=desc["law"],
            rotor=None if rotor is None else PhysicalRotor(**rotor),
        )


class SweepPath(ParameterPath):
    """A :class:`ParameterPath` built the sweeps' way: how the parameters follow the swept
    value of :func:`rotorjax.bifurcation`.

    **Arguments:**

    - `parameter`: the swept field (``"r"`` for ``"fixed_rotor"``, ``"omega"`` for
      ``"physical"``).
    - `law`: ``"none"`` (only `parameter` changes; the others are those of `base`),
      ``"fixed_rotor"`` (`base` the reference point of eq. (17): :func:`fixed_rotor_path`;
      eq. (27) of the seed paper with ``base = Params(3.5, 0.05, 0, 0.045, 0.179)``) or
      ``"physical"`` (the parameters are ``rotor.params(omega)``).
    - `base`: scalar :class:`Params` (laws ``"none"`` and ``"fixed_rotor"``).
    - `rotor`: a :class:`PhysicalRotor` (law ``"physical"``).

    **Raises:**

    `ValueError` as :class:`ParameterPath`.
    """

    def __init__(
        self,
        parameter: str,
        law: str = "none",
        base: Params | None = None,
        rotor: PhysicalRotor | None = None,
    ):
        self.base = base
        self.name = parameter
        self.law = law
        self.rotor = rotor

"""How the parameters follow the swept value of a sweep: one parameter alone, the
fixed-rotor law of eq. (17) of the seed paper, or a physical rotor swept in speed."""

from __future__ import annotations

import equinox as eqx
import numpy as np

from ..._model import PARAM_NAMES, Params, PhysicalRotor, fixed_rotor_path

PATH_LAWS = ("none", "fixed_rotor", "physical")


class SweepPath(eqx.Module):
    """SweepPath(parameter, law="none", base=None, rotor=None)

    How the parameters follow the swept value:

    - ``law="none"``: only ``parameter`` (a field of :class:`rotorjax.Params`) changes; the
      others are those of ``base``;
    - ``law="fixed_rotor"``: ``parameter == "r"``; ``base`` is the reference point of the
      fixed-rotor law of eq. (17) (:func:`rotorjax.fixed_rotor_path`; eq. (27) of the seed
      paper with ``base = Params(3.5, 0.05, 0, 0.045, 0.179)``);
    - ``law="physical"``: ``parameter == "omega"`` [rad/s]; ``rotor`` is a
      :class:`rotorjax.PhysicalRotor` and the parameters are ``rotor.params(omega)``.
    """

    parameter: str = eqx.field(static=True)
    law: str = eqx.field(default="none", static=True)
    base: Params | None = None
    rotor: PhysicalRotor | None = None

    def __check_init__(self):
        if self.law not in PATH_LAWS:
            raise ValueError(f"path law {self.law!r} unknown: choose one of {PATH_LAWS}")
        if self.law == "physical":
            if self.parameter != "omega":
                raise ValueError("a physical path sweeps parameter 'omega'")
            if self.rotor is None:
                raise ValueError("a physical path needs a rotor")
            return
        if self.parameter not in PARAM_NAMES:
            raise ValueError(
                f"swept parameter {self.parameter!r} unknown: choose one of {PARAM_NAMES}"
            )
        if self.base is None:
            raise ValueError(f"path law {self.law!r} needs base parameters")
        if self.base.batch_shape != ():
            raise ValueError("the base parameters of a sweep must be scalars")
        if self.law == "fixed_rotor" and self.parameter != "r":
            raise ValueError("the fixed_rotor path sweeps parameter 'r'")

    def params(self, values) -> Params:
        """The parameters at each swept value (shape of ``values``)."""
        values = np.asarray(values, float)
        if self.law == "physical":
            return self.rotor.params(values)
        if self.law == "fixed_rotor":
            return fixed_rotor_path(values, self.base)
        fields = {n: np.asarray(getattr(self.base, n), float) for n in PARAM_NAMES}
        fields[self.parameter] = values
        return Params(**fields).broadcast(values.shape)

"""How the parameters follow the swept value of a sweep: :class:`rotorjax.SweepPath`, the
sweep's constructor of the one parameter-path concept (:class:`rotorjax.ParameterPath`,
``rotorjax/_model/path.py``), and the law names a sweep spec may use."""

from __future__ import annotations

from ..._model import SweepPath as SweepPath

#: The ``law`` values a sweep spec accepts (``"none"``: one parameter alone).
PATH_LAWS = ("none", "fixed_rotor", "physical")

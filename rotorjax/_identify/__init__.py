"""Identification: fitting a model's parameters to a measured record, by trajectory matching
(:func:`identify`) or steady-state features (:func:`identify_features`). Depends on
``_model``, ``_engine``, ``_io`` and ``paper`` (the rig's defaults).

One module per concept, each depending only on those above it in this list:

- ``transforms``: the reparametrisation the optimiser moves in (log, logistic, scaled);
- ``parameters``: what is fitted: the names of a scaled or physical fit, their defaults and
  ranges, the checked resolution of ``free`` / ``fixed`` / ``init`` / ``bounds``;
- ``scaling``: the map between a record and the model (the time variable, eq. (15), the
  free decay at ``omega = 0``), traceable;
- ``noise``: the autoregressive model of the residual that makes the errors hold under
  coloured noise (the sandwich covariance of ``fit``, the bootstrap's draws);
- ``fit``: :class:`FitSettings`, the one Levenberg-Marquardt solve and the one Gauss-Newton
  covariance (rank-honest, ``n - rank`` degrees of freedom, its sandwich form under
  correlated noise) that both fits share, and practical identifiability;
- ``problem``: the trajectory fit's least-squares problem (multiple shooting, the diffrax
  solve at the record's times) and its starting points;
- ``result``: :class:`FitResult` and its warnings;
- ``diagnostics``: is the fit to be trusted (the residual against the noise, the exact
  model beside an approximate one, the parametric bootstrap);
- ``synthesize``: the forward map, a synthetic record;
- ``features``: :class:`Features` and :func:`identify_features`;
- ``identify``: the entry point :func:`identify`.

The split follows what a reader asks in turn: what is fitted, in which units, how, and how
far to trust it. The two fits differ only in their problem (samples against features), so
the solve and the covariance are written once, in ``fit``.

Only the names below are used by other subpackages; everything else here is internal.
"""

from .features import Features as Features
from .features import identify_features as identify_features
from .fit import FitSettings as FitSettings
from .identify import identify as identify
from .result import FitResult as FitResult
from .synthesize import synthesize as synthesize

"""Bifurcation sweeps and frequency responses: one parameter (or a path) against the motion.

A sweep runs a model at each value of one parameter, for several named initial-condition
sets, and keeps the stroboscopic section points after the transient: projected on one state
component against the swept value they form a bifurcation diagram (Fig. 6 of the seed
paper). Along a *path* the other parameters follow the swept one: eq. (27) of the paper is
the path of a fixed physical rotor whose speed ratio ``r`` changes (``he, hi, B1 ~ 1/r``,
``B0 ~ 1/r^3``, :func:`rotorjax.fixed_rotor_path`); a :class:`rotorjax.PhysicalRotor` swept
in ``omega`` is another.

Two modes:

- ``"independent"``: every value starts from the given initial states; all values x IC sets
  run as one batched engine call;
- ``"continuation-up"`` / ``"continuation-down"`` / ``"continuation-both"``: each value
  starts from the previous value's final state (one batched call over the IC sets per
  value), swept up, down or both, so that hysteresis and coexisting attractors show.

The amplitude of the steady motion, ``max sqrt(u^2 + v^2)`` over the recorded orbit, against
``r`` is the frequency response; with ``B0 = 0`` the coupled model (18) has the exact
synchronous circular whirl of :func:`whirl_branches` (the backbone) to compare it with.

The modules, one concept each:

- :mod:`.backbone`: the exact circular whirls of eq. (18) and their folds;
- :mod:`.path`: how the parameters follow the swept value (:class:`SweepPath`);
- :mod:`.bifurcation`: the sweep in memory (its steps, one batched measurement per step);
- :mod:`.spec`: the TOML form of a sweep (:func:`parse_sweep_spec`);
- :mod:`.file`: the sweep file, run step by step and resumable (:func:`run_sweep`), and
  its reader (:func:`open_sweep`).
"""

from .backbone import WhirlBranches as WhirlBranches
from .backbone import backbone_folds as backbone_folds
from .backbone import whirl_branches as whirl_branches
from .bifurcation import FIELDS as FIELDS
from .bifurcation import MODES as MODES
from .bifurcation import Sweep as Sweep
from .bifurcation import SweepStep as SweepStep
from .bifurcation import bifurcation as bifurcation
from .bifurcation import directions_of as directions_of
from .bifurcation import frequency_response as frequency_response
from .bifurcation import sweep_steps as sweep_steps
from .file import SWEEP_FORMAT as SWEEP_FORMAT
from .file import SWEEP_FORMAT_VERSION as SWEEP_FORMAT_VERSION
from .file import assemble_sweep as assemble_sweep
from .file import open_sweep as open_sweep
from .file import run_sweep as run_sweep
from .path import PATH_LAWS as PATH_LAWS
from .path import SweepPath as SweepPath
from .spec import SWEEP_REFERENCE as SWEEP_REFERENCE
from .spec import SweepSpec as SweepSpec
from .spec import load_sweep_spec as load_sweep_spec
from .spec import parse_sweep_spec as parse_sweep_spec

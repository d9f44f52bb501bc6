"""Interactive exploration in Jupyter (the ``[jupyter]`` extra: ipywidgets and ipympl, with
matplotlib drawing): one rotor on sliders, an atlas's maps with click-to-load and a zoom that
recomputes, sections started by clicks, a bifurcation sweep's diagram with click-to-load.

Each explorer is one module: the logic (what a click or a slider means, the runs it makes,
the history of views) in plain classes that run headless and import without ipywidgets,
then the widgets around them, built on demand. ``logic`` holds what they share.

- :func:`explore` (``rotor``): :class:`RotorState`, :class:`RotorFigure`;
- :func:`explore_atlas` (``atlas``): :class:`AtlasNavigator`;
- :func:`explore_section` (``section``): :class:`SectionRuns`;
- :func:`explore_sweep` (``sweep``): :class:`SweepNavigator`.
"""

from .atlas import AtlasExplorer as AtlasExplorer
from .atlas import AtlasNavigator as AtlasNavigator
from .atlas import explore_atlas as explore_atlas
from .logic import History as History
from .logic import compilations as compilations
from .rotor import RotorExplorer as RotorExplorer
from .rotor import RotorFigure as RotorFigure
from .rotor import RotorState as RotorState
from .rotor import explore as explore
from .section import SectionExplorer as SectionExplorer
from .section import SectionRuns as SectionRuns
from .section import explore_section as explore_section
from .sweep import SweepExplorer as SweepExplorer
from .sweep import SweepNavigator as SweepNavigator
from .sweep import explore_sweep as explore_sweep

"""The state the explorers share, kept apart from the widgets so it runs (and is tested)
headless and imports without ipywidgets: counting compilations, one rotor's run and its
summary, a back/reset history, and the lazy import of the widget libraries.
"""

from __future__ import annotations

import numpy as np

from .._analysis import analyse

#: The JAX monitoring event recorded once per backend compilation (an XLA executable built).
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"
_COUNT = {"compilations": 0, "listening": False}

#: The message of the ImportError raised when the widget libraries are missing.
JUPYTER_EXTRA = (
    "the interactive explorers need ipywidgets and ipympl: "
    "pip install 'rotorjax[jupyter]' (the [jupyter] extra), then use them in Jupyter"
)


def _listen(name: str, _duration: float, **_kwargs) -> None:
    if name == COMPILE_EVENT:
        _COUNT["compilations"] += 1


def compilations() -> int:
    """How many XLA compilations this process has made since the first call (a listener on
    :data:`COMPILE_EVENT` of ``jax.monitoring``, registered then).

    **Returns:** the count; the difference of two calls is the compilations in between.
    """
    if not _COUNT["listening"]:
        import jax.monitoring

        jax.monitoring.register_event_duration_secs_listener(_listen)
        _COUNT["listening"] = True
    return _COUNT["compilations"]


def require_widgets():
    """The widget libraries, imported on demand.

    **Returns:** the modules ``(ipywidgets, ipympl.backend_nbagg)``.

    **Raises:** ``ImportError`` naming the ``[jupyter]`` extra when one is missing.
    """
    try:
        import ipympl.backend_nbagg as nbagg
        import ipywidgets
    except ImportError as err:
        raise ImportError(f"{JUPYTER_EXTRA} ({err})") from None
    return ipywidgets, nbagg


def widget_canvas(fig):
    """An interactive ipympl canvas (an ipywidget) for a matplotlib ``Figure``: mouse events
    reach ``fig.canvas.mpl_connect`` handlers.

    **Arguments:** ``fig``: a :class:`matplotlib.figure.Figure` built without pyplot.

    **Returns:** the canvas widget (``fig.canvas``).
    """
    _, nbagg = require_widgets()
    manager = nbagg.new_figure_manager_given_figure(id(fig), fig)
    canvas = manager.canvas
    canvas.header_visible = False
    canvas.toolbar_visible = False  # its pan/zoom modes would take the explorers' clicks
    canvas.footer_visible = False
    canvas.resizable = False
    canvas.layout.flex = "0 0 auto"  # its own size in a row of widgets, never squeezed
    return canvas


class History:
    """A back/reset history of views (the zoom levels of an atlas explorer).

    ``push`` adds a view, ``back`` returns to the previous one, ``reset`` to the first;
    ``current`` is the view shown.
    """

    def __init__(self, first):
        self._stack = [first]

    @property
    def current(self):
        return self._stack[-1]

    @property
    def depth(self) -> int:
        """How many views are stacked (1: only the first)."""
        return len(self._stack)

    def push(self, view) -> None:
        self._stack.append(view)

    def back(self):
        """Drop the current view (never the first) and return the one now shown."""
        if len(self._stack) > 1:
            self._stack.pop()
        return self.current

    def reset(self):
        """Return to the first view."""
        del self._stack[1:]
        return self.current


def run_rotor(model, params, y0, *, transient_cycles, record_cycles, samples_per_cycle=32,
              lyapunov="largest", max_period=32, integrator=None, settings=None):  # fmt: skip
    """One rotor (or a batch) analysed with its whole trajectory kept: what an explorer draws.

    :func:`rotorjax.analyse` with ``keep_trajectory`` and ``spectrum``: the label, period,
    margin and lambda_1 of the Fig. 4 classification and the samples of Figs. 5 and 7, from
    one integration. Parameters are traced values in the engine, so a new parameter value or
    initial state of the same shape runs without compiling again. An explorer answers at
    once: its verdicts are the one run's, without the tolerance check of
    :func:`rotorjax.analyse` (``tolerance_check=None``; an atlas's stored labels have it).

    **Arguments:** as :func:`rotorjax.analyse`.

    **Returns:** the :class:`rotorjax.Analysis` (``.trajectory`` holds the samples).

    **Raises:** ``ValueError`` as :func:`rotorjax.analyse`.
    """
    return analyse(
        model,
        params,
        y0,
        transient_cycles=transient_cycles,
        record_cycles=record_cycles,
        samples_per_cycle=samples_per_cycle,
        spectrum=True,
        keep_trajectory=True,
        lyapunov=lyapunov,
        max_period=max_period,
        integrator=integrator,
        settings=settings,
        tolerance_check=None,
    )


def summary(analysis, index=()) -> dict:
    """The verdict of one rotor of an analysis as plain values.

    **Arguments:** ``analysis``: a :class:`rotorjax.Analysis`; ``index``: the rotor's index
    in its batch (``()`` for one rotor).

    **Returns:** ``{"label", "period", "lambda1", "margin", "consistent"}``.
    """
    lyap = np.asarray(analysis.lyapunov)[index]
    return {
        "label": str(np.asarray(analysis.labels)[index]),
        "period": int(np.asarray(analysis.period)[index]),
        "lambda1": float(lyap[0]) if lyap.size else float("nan"),
        "margin": float(np.asarray(analysis.margin)[index]),
        "consistent": bool(np.asarray(analysis.consistent)[index]),
    }


def summary_text(values: dict, prefix: str = "") -> str:
    """One line for a verdict (:func:`summary`, or a row of an atlas or a sweep): label,
    period, lambda_1, margin; a part the verdict lacks is left out (no period for a motion
    without one: the stored period is 0; no lambda_1 or margin where they are NaN, as in an
    atlas run without exponents or a sweep, which stores no margin)."""
    parts = [f"{prefix}{values['label']}"]
    if values["period"] > 0:
        parts.append(f"period {values['period']}")
    if np.isfinite(values.get("lambda1", np.nan)):
        parts.append(f"λ1 = {values['lambda1']:+.4f} 1/τ")
    if np.isfinite(values.get("margin", np.nan)):
        parts.append(f"margin {values['margin']:+.3f}")
    text = ", ".join(parts)
    if values.get("consistent") is False:
        text += " (inconsistent)"
    return text

"""The seed paper's single-rotor figures: the eight-panel layout, uv orbits, Lyapunov curves.

Each function returns a :class:`matplotlib.figure.Figure` built without ``pyplot`` (no global
state, no backend switch, nothing shown): save it with ``fig.savefig("name.png")``. They take
one rotor: select a lane of a batched result first, e.g.
``jax.tree.map(lambda a: a[i], trajectory)``. The eight panels are drawn one column
(``u``, then ``v``) and one kind of panel (time series, phase plane, section, spectrum) at a
time; the state's labels and indices come from ``rotorjax._model``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .._analysis import spectrum_peaks, trajectory_spectra
from .._engine import STATUS_LABELS, TWO_PI, Status
from .._io import check_count
from .._model import DISPLACEMENTS, STATE_LABELS
from ._span import MIN_SPAN_FRACTION, keep_span, motion_scale

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Above this many section points they are not numbered.
NUMBER_LIMIT = 30
#: Section points closer than this fraction of the motion's scale are drawn on one spot (well
#: under a pixel): they get one label, their numbers joined ("1, 3, 5, …").
COINCIDENT = 1e-3


def _one_rotor(traj, what: str = "trajectory"):
    """The samples ``(K, S, n)`` and section ``(K, n)`` of a single-rotor trajectory."""
    samples = getattr(traj, "samples", None)
    if samples is None:
        raise ValueError(
            f"{what} has no samples: simulate with samples_per_cycle >= 2 (e.g. 32) to plot it"
        )
    samples = np.asarray(samples)
    if samples.ndim != 3:
        raise ValueError(
            f"{what} holds a batch of shape {samples.shape[:-3]}: plot one rotor, "
            "e.g. jax.tree.map(lambda a: a[i], trajectory)"
        )
    if samples.shape[1] < 2:
        raise ValueError(f"{what} needs samples_per_cycle >= 2, got {samples.shape[1]}")
    if samples.shape[-1] != len(STATE_LABELS):
        raise ValueError(
            f"{what} has a state of {samples.shape[-1]} components: these figures draw the "
            f"rotor's {len(STATE_LABELS)} ({', '.join(STATE_LABELS)}); plot another model's "
            "trajectory.samples with matplotlib"
        )
    return samples, np.asarray(traj.section)


def _status_note(traj) -> str:
    status = int(np.asarray(traj.status))
    return "" if status == Status.ok else f" [status: {STATUS_LABELS.get(status, status)}]"


def _curve(traj, samples, section, first: int, last: int):
    """``tau`` and states over cycles ``first..last-1``, closed by the next section point."""
    tau = np.asarray(traj.sample_tau)[first:last].ravel()
    y = samples[first:last].reshape(-1, samples.shape[-1])
    if last < section.shape[0]:
        tau = np.append(tau, TWO_PI * (traj.transient_cycles + last))
        y = np.vstack([y, section[last]])
    return tau, y


def _linear(factor: float):
    """The pair of conversions ``a -> a / factor`` and back, for secondary axes."""
    factor = float(factor)
    return (lambda a: np.asarray(a) / factor, lambda b: np.asarray(b) * factor)


def _dimensional(ax, scales, x: tuple[float, str] | None, y: tuple[float, str] | None):
    """Add secondary axes (top for x, right for y) of the physical quantities."""
    if scales is None:
        return
    if x is not None:
        sec = ax.secondary_xaxis("top", functions=_linear(x[0]))
        sec.set_xlabel(x[1], fontsize="small")
        sec.tick_params(labelsize="x-small")
    if y is not None:
        sec = ax.secondary_yaxis("right", functions=_linear(y[0]))
        sec.set_ylabel(y[1], fontsize="small")
        sec.tick_params(labelsize="x-small")


def _scale_factors(scales):
    """``(u_per_x, uprime_per_xdot, tau_per_t)`` as floats, or ``None``."""
    if scales is None:
        return None
    out = []
    for name in ("u_per_x", "uprime_per_xdot", "tau_per_t"):
        v = getattr(scales, name, None)
        try:
            f = float(np.asarray(v))
        except (TypeError, ValueError):
            f = float("nan")
        if not (math.isfinite(f) and f > 0):
            raise ValueError(f"scales.{name} must be a positive number, got {v!r}")
        out.append(f)
    return tuple(out)


def _section_marker(n_points: int) -> dict:
    size = 4.0 if n_points <= 100 else (2.0 if n_points <= 1000 else 1.0)
    return dict(linestyle="none", marker="o", markersize=size, markeredgewidth=0)


class _Column(NamedTuple):
    """One column of :func:`eight_panel`: a displacement and its velocity (the next state
    component), with the name of the physical coordinate they scale."""

    index: int  # the displacement's index in the state
    label: str  # "u"
    velocity: str  # "u′"
    physical: str  # "x"


def _pretty(label: str) -> str:
    """A state label as a figure prints it (``u'`` -> ``u′``)."""
    return label.replace("'", "′")


#: The columns of :func:`eight_panel`: ``u`` (horizontal, ``x``) and ``v`` (vertical, ``y``).
_COLUMNS = tuple(
    _Column(i, _pretty(STATE_LABELS[i]), _pretty(STATE_LABELS[i + 1]), physical)
    for i, physical in zip(DISPLACEMENTS, "xy", strict=True)
)


def _time_panel(ax, tau, y, col: _Column, factors, scales, scale: float):
    """(a), (b): the displacement against ``tau`` (its axis at least the least span of the
    motion's ``scale``: a rotor at rest is a flat line, not noise)."""
    ax.plot(tau, y[:, col.index], lw=0.8, color="C0")
    ax.set_xlabel("τ [rad]")
    ax.set_ylabel(col.label)
    ax.set_xlim(tau[0], tau[-1])
    keep_span(ax, scale, axes="y")
    if factors is not None:
        _dimensional(ax, scales, (factors[2], "t [s]"), (factors[0], f"{col.physical} [m]"))


def _phase_panel(ax, points, col: _Column, factors, scales, scale: float, **style):
    """(c)-(f): ``points`` (a curve or the section) in the plane of the displacement and its
    velocity, each axis at least the least span of the motion's ``scale`` (a synchronous
    section is one point, not a cloud on an offset axis)."""
    ax.plot(points[:, col.index], points[:, col.index + 1], **style)
    keep_span(ax, scale)
    ax.set_xlabel(col.label)
    ax.set_ylabel(col.velocity)
    if factors is not None:
        _dimensional(
            ax,
            scales,
            (factors[0], f"{col.physical} [m]"),
            (factors[1], rf"$\dot{{{col.physical}}}$ [m/s]"),
        )


def _label_peaks(ax, peaks, max_order: float):
    """Label the strongest lines ``peaks (P, 2)`` with their order, one per cluster of lines
    (a broad band holds many neighbouring maxima)."""
    labelled = []
    for order, value in peaks:
        near = any(abs(order - o) < 0.04 * max_order for o in labelled)
        if np.isfinite(order) and order <= max_order and not near:
            labelled.append(order)
            ax.annotate(
                f"{order:.3g}",
                (order, value),
                xytext=(3, 3),
                textcoords="offset points",
                fontsize="small",
            )


def _spectrum_panel(ax, orders, rms, peaks, col: _Column, max_order: float, factors, scales,
                    scale: float):  # fmt: skip
    """(g), (h): the RMS spectrum ``rms (M,)`` of the displacement up to ``max_order`` (its
    axis from 0 to at least the least span of the motion's ``scale``)."""
    shown = orders <= max_order
    ax.plot(orders[shown], rms[shown], lw=0.8, color="C2")
    ax.set_xlim(0, min(max_order, orders[-1]))
    ax.set_ylim(0, max(ax.get_ylim()[1], MIN_SPAN_FRACTION * scale))
    keep_span(ax, scale, axes="y")
    ax.set_xlabel("order (multiples of the rotation speed)")
    ax.set_ylabel(f"RMS {col.label}")
    _label_peaks(ax, peaks, max_order)
    if factors is not None:
        _dimensional(
            ax, scales, (TWO_PI / factors[2], "f [Hz]"), (factors[0], f"RMS {col.physical} [m]")
        )


def _captions(cycles: int, k_total: int, samples_per_cycle: int) -> tuple[str, ...]:
    """The titles of panels (a)-(h), row by row."""
    return (
        f"{cycles} cycles",
        f"{cycles} cycles",
        f"phase plane, {cycles} cycles",
        f"phase plane, {cycles} cycles",
        f"Poincaré section, {k_total} points",
        f"Poincaré section, {k_total} points",
        f"RMS spectrum, {k_total} cycles × {samples_per_cycle}",
        f"RMS spectrum, {k_total} cycles × {samples_per_cycle}",
    )


def eight_panel(
    traj,
    *,
    cycles: int = 20,
    scales=None,
    title: str | None = None,
    max_order: float = 3.0,
    window: str = "hann",
    num_peaks: int = 3,
) -> Figure:
    """The eight-panel figure of one rotor's motion: the layout of the seed paper's Figs. 5, 9.

    (a) ``u(tau)`` and (b) ``v(tau)`` over the first ``cycles`` recorded cycles; (c) ``u u'``
    and (d) ``v v'`` phase planes over those cycles; (e), (f) the Poincare section (every
    recorded cycle) projected onto ``u u'`` and ``v v'``; (g), (h) the RMS amplitude spectra
    of ``u`` and ``v`` over all recorded cycles (:func:`rotorjax.rms_spectrum`), the
    strongest lines labelled with their order. With ``scales`` each panel also carries
    dimensional axes, top and right: ``x, y`` [m], ``xdot, ydot`` [m/s], ``t`` [s],
    frequency [Hz] and RMS [m], as in Fig. 9 (section 7 of the paper). Each axis of a state
    keeps a span of at least a twentieth of the motion's largest ``|value|``, with no offset:
    a synchronous section is one point, not a cloud on a 1e-11 axis.

    **Arguments:**

    - ``traj``: one rotor's :class:`~rotorjax.Trajectory`, recorded with samples
      (``samples_per_cycle >= 2``);
    - ``cycles``: how many recorded cycles panels (a)-(d) show (at least 1);
    - ``scales``: a :class:`~rotorjax.Scales` (from ``PhysicalRotor.scales(omega)``) for the
      dimensional axes, or ``None``;
    - ``title``: the figure's title (default: the number of transient cycles); an engine
      failure is appended to it;
    - ``max_order``: the end of the spectra's axis of orders;
    - ``window``: the spectra's window (as in :func:`rotorjax.rms_spectrum`);
    - ``num_peaks``: how many of the strongest lines to label.

    **Returns:** the :class:`matplotlib.figure.Figure`.

    **Raises:** ``ValueError`` for a trajectory without samples or of a batch, a bad
    ``cycles`` or ``scales``, or a spectrum argument :func:`rotorjax.rms_spectrum` refuses.
    """
    samples, section = _one_rotor(traj)
    cycles = check_count("cycles", cycles, 1)
    factors = _scale_factors(scales)
    k_total, s = samples.shape[0], samples.shape[1]
    c = min(cycles, k_total)
    tau, y = _curve(traj, samples, section, 0, c)
    orders, rms = trajectory_spectra(traj, components=DISPLACEMENTS, window=window)
    orders, rms = np.asarray(orders), np.asarray(rms)
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=num_peaks))

    from matplotlib.figure import Figure  # lazily: importing matplotlib costs ~1 s

    fig = Figure(figsize=(11, 13.5), layout="constrained")
    axes = fig.subplots(4, 2)
    marker = _section_marker(k_total)
    scale = motion_scale(samples, section)
    for j, col in enumerate(_COLUMNS):
        _time_panel(axes[0, j], tau, y, col, factors, scales, scale)
        _phase_panel(axes[1, j], y, col, factors, scales, scale, lw=0.6, color="C0")
        _phase_panel(axes[2, j], section, col, factors, scales, scale, color="C3", **marker)
        _spectrum_panel(
            axes[3, j], orders, rms[j], peaks[j], col, max_order, factors, scales, scale
        )
    for ax, letter, caption in zip(axes.ravel(), "abcdefgh", _captions(c, k_total, s), strict=True):
        ax.set_title(f"({letter}) {caption}", fontsize="medium", loc="left")
    if title is None:
        title = f"after {traj.transient_cycles} transient cycles"
    fig.suptitle(title + _status_note(traj))
    return fig


def _number_points(ax, points, first: int, tol: float) -> None:
    """Number the section ``points (P, 2)`` of a panel ``first + 1, first + 2, ...``: points
    within ``tol`` of each other (a periodic orbit's, on one spot) share one label."""
    spots: list[tuple[np.ndarray, list[int]]] = []
    for i, p in enumerate(np.asarray(points, float)):
        for where, members in spots:
            if np.max(np.abs(p - where)) <= tol:
                members.append(first + i + 1)
                break
        else:
            spots.append((p, [first + i + 1]))
    for (u, v), members in spots:
        text = ", ".join(map(str, members[:3])) + (", …" if len(members) > 3 else "")
        ax.annotate(text, (u, v), xytext=(2, 2), textcoords="offset points",
                    fontsize="x-small", color="C3")  # fmt: skip


def orbit_plot(
    traj,
    *,
    cycles: int = 20,
    per_panel: int | None = None,
    scales=None,
    title: str | None = None,
    number_limit: int = NUMBER_LIMIT,
) -> Figure:
    """The orbits of the disk centre in the ``uv`` plane: the seed paper's Figs. 7 and 10.

    The orbit over the first ``cycles`` recorded cycles, with the section points on it (the
    state at ``tau = 2 pi (T + k)``), followed by a panel of the whole Poincare section
    projected onto ``uv``. Section points are numbered ``1, 2, ...`` (point ``i`` is
    ``section[i - 1]``) when a panel holds at most ``number_limit`` of them; points on one
    spot (a periodic orbit's) share one label, ``1, 3, 5, …``. Each axis keeps a span of at
    least a twentieth of the motion's largest ``|value|``, with no offset: a synchronous
    section is one point.

    **Arguments:**

    - ``traj``: one rotor's :class:`~rotorjax.Trajectory`, recorded with samples;
    - ``cycles``: how many recorded cycles of orbit to draw (at least 1);
    - ``per_panel``: split the orbit into sequential panels of this many cycles each, as in
      Fig. 7 (groups of three); ``None``: one panel;
    - ``scales``: a :class:`~rotorjax.Scales` for dimensional axes ``x, y`` [m] as in
      Fig. 9, or ``None``;
    - ``title``: the figure's title (an engine failure is appended to it);
    - ``number_limit``: the most section points a panel numbers (>= 0).

    **Returns:** the :class:`matplotlib.figure.Figure`.

    **Raises:** ``ValueError`` for a trajectory without samples or of a batch, or a bad
    count or ``scales``.
    """
    samples, section = _one_rotor(traj)
    cycles = check_count("cycles", cycles, 1)
    number_limit = check_count("number_limit", number_limit, 0)
    factors = _scale_factors(scales)
    k_total = samples.shape[0]
    c = min(cycles, k_total)
    if per_panel is None:
        per_panel = c
    per_panel = check_count("per_panel", per_panel, 1)
    starts = list(range(0, c, per_panel))
    n_axes = len(starts) + 1
    ncols = math.ceil(math.sqrt(n_axes)) if n_axes > 3 else n_axes
    nrows = math.ceil(n_axes / ncols)
    side = 4.6 if n_axes <= 3 else 3.6
    from matplotlib.figure import Figure  # lazily: importing matplotlib costs ~1 s

    fig = Figure(figsize=(side * ncols + 0.6, side * nrows + 0.6), layout="constrained")
    grid = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax in grid[n_axes:]:
        ax.remove()
    iu, iv = DISPLACEMENTS
    scale = motion_scale(samples, section)

    def numbers(ax, points, first):
        if len(points) <= number_limit:
            _number_points(ax, points, first, COINCIDENT * scale)

    for n, first in enumerate(starts):
        last = min(first + per_panel, c)
        ax = grid[n]
        _, y = _curve(traj, samples, section, first, last)
        ax.plot(y[:, iu], y[:, iv], lw=0.7 if last - first <= 20 else 0.3, color="C0")
        points = section[first : min(last + 1, k_total), :][:, [iu, iv]]
        ax.plot(points[:, 0], points[:, 1], color="C3", **_section_marker(len(points)))
        numbers(ax, points, first)
        ax.set_title(f"orbit, cycles {first + 1}-{last}", fontsize="medium", loc="left")
    ax = grid[n_axes - 1]
    ax.plot(section[:, iu], section[:, iv], color="C3", **_section_marker(k_total))
    numbers(ax, section[:, [iu, iv]], 0)
    ax.set_title(f"Poincaré section, {k_total} points", fontsize="medium", loc="left")
    for ax in grid[:n_axes]:
        ax.set_xlabel(STATE_LABELS[iu])
        ax.set_ylabel(STATE_LABELS[iv])
        keep_span(ax, scale)  # a synchronous section: one point, not a cloud
        ax.set_aspect("equal", adjustable="datalim")
        if factors is not None:
            _dimensional(ax, scales, (factors[0], "x [m]"), (factors[0], "y [m]"))
    if title is None:
        title = f"disk centre in the uv plane, after {traj.transient_cycles} transient cycles"
    fig.suptitle(title + _status_note(traj))
    return fig


def lyapunov_plot(result, *, title: str | None = None) -> Figure:
    """The convergence of the Lyapunov exponents of one rotor: the seed paper's Fig. 8.

    The running estimates against the number of recorded cycles. The legend gives the final
    values (``1/tau``) with their standard errors (``LyapunovResult.stderr``), drawn as error
    bars at the last cycle; the title the sum-rule residual ``sum(lambda) + 2 (he + hi)``. The
    vertical range is fitted to the estimates after the first 5% of the cycles (the earliest
    ones swing widely).

    **Arguments:**

    - ``result``: one rotor's :class:`~rotorjax.LyapunovResult`, computed with
      ``keep_running=True``;
    - ``title``: the start of the title (default ``"Lyapunov exponents"``).

    **Returns:** the :class:`matplotlib.figure.Figure`.

    **Raises:** ``ValueError`` for a result without running estimates or of a batch.
    """
    running = getattr(result, "running", None)
    if running is None:
        raise ValueError("result has no running estimates: call lyapunov(..., keep_running=True)")
    running = np.asarray(running)
    if running.ndim != 2:
        raise ValueError(
            f"result holds a batch of shape {running.shape[:-2]}: plot one rotor, "
            "e.g. jax.tree.map(lambda a: a[i], result)"
        )
    exps = np.asarray(result.exponents).reshape(-1)
    stderr = getattr(result, "stderr", None)
    stderr = np.full(exps.shape, np.nan) if stderr is None else np.asarray(stderr).reshape(-1)
    residual = float(np.asarray(result.sum_residual))
    k_total, k = running.shape
    cycles = np.arange(1, k_total + 1)
    from matplotlib.figure import Figure  # lazily: importing matplotlib costs ~1 s

    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    ax.axhline(0.0, color="0.6", lw=0.8)
    for i in range(k):
        err = f" ± {stderr[i]:.1e}" if np.isfinite(stderr[i]) else ""
        (line,) = ax.plot(cycles, running[:, i], lw=1.0, label=f"λ{i + 1} = {exps[i]:+.4f}{err}")
        if np.isfinite(stderr[i]):  # the final value with its standard error (a bar)
            c = line.get_color()
            ax.vlines([k_total], exps[i] - stderr[i], exps[i] + stderr[i], colors=c, lw=2.0)
            ax.scatter([k_total], [exps[i]], s=12, color=c, zorder=3)
    tail = running[k_total // 20 :]
    tail = tail[np.isfinite(tail)]
    if tail.size:
        lo, hi = float(min(tail.min(), 0.0)), float(max(tail.max(), 0.0))
        pad = 0.08 * (hi - lo) or 1e-3
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlim(1, max(k_total, 2))
    ax.set_xlabel(f"recorded cycles (after {result.trajectory.transient_cycles} transient)")
    ax.set_ylabel("running estimate of λ [1/τ]")
    ax.legend(loc="best", fontsize="small")
    res = "n/a" if not math.isfinite(residual) else f"{residual:.1e}"
    if title is None:
        title = "Lyapunov exponents"
    ax.set_title(f"{title} (sum-rule residual {res})" + _status_note(result.trajectory))
    return fig

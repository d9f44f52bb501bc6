"""Figures of sweeps: bifurcation diagrams (Fig. 6), frequency response with the backbone, the
basin map and the transient run-up. Each function takes a result (or the Dataset a file
opens to) and returns the matplotlib ``Figure``; nothing is shown or saved unless asked
(``path``). They draw through ``pyplot`` on the ``Agg`` backend unless an interactive one
already runs."""

from __future__ import annotations

import numpy as np

from .._model import STATE_COMPONENTS
from .._studies import whirl_branches
from ._legend import legend
from ._span import keep_span, motion_scale

#: One marker per initial-condition set, as the seed paper's Fig. 6 uses ', -, |'.
IC_MARKERS = ("4", "_", "|", "x", "+", "1", ".")


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - an interactive backend already running
            pass
    import matplotlib.pyplot as plt

    return plt


def _as_dataset(sweep):
    return sweep if hasattr(sweep, "data_vars") else sweep.to_dataset()


def plot_bifurcation(sweep, *, components=("u", "v"), direction=None, path: str | None = None):
    """The bifurcation diagrams of the seed paper's Fig. 6: section points against the sweep.

    The section points projected on each of ``components`` against the swept parameter, one
    marker per initial-condition set, one panel per component. Each panel's axis keeps a span
    of at least a twentieth of the sweep's largest ``|value|``, with no offset (synchronous
    steps are points, not a cloud).

    **Arguments:**

    - ``sweep``: a :class:`~rotorjax.Sweep` or the Dataset of :func:`rotorjax.open_sweep`;
    - ``components``: the state labels to draw (``"u"``, ``"u'"``, ``"v"``, ``"v'"``);
    - ``direction``: which sweep direction to draw (default: every one, the down sweep in a
      lighter shade);
    - ``path``: also save the figure there.

    **Returns:** the matplotlib ``Figure``.

    **Raises:** ``KeyError`` for a component or direction the sweep does not hold.
    """
    plt = _plt()
    ds = _as_dataset(sweep)
    p = ds.attrs.get("parameter", ds["section"].dims[1])
    dirs = list(ds["direction"].values) if direction is None else [direction]
    fig, axes = plt.subplots(len(components), 1, figsize=(8, 3.2 * len(components)), sharex=True)
    axes = np.atleast_1d(axes)
    x = ds[p].values
    scale = motion_scale(ds["section"].values)
    for ax, comp in zip(axes, components, strict=True):
        for di, d in enumerate(dirs):
            for i, ic in enumerate(ds["ic"].values):
                pts = ds["section"].sel(direction=d, ic=ic, component=comp).values  # (V, K)
                xx = np.broadcast_to(x[:, None], pts.shape)
                ax.plot(
                    xx.ravel(),
                    pts.ravel(),
                    IC_MARKERS[i % len(IC_MARKERS)],
                    ms=6,
                    color=f"C{i}",
                    alpha=1.0 if di == 0 else 0.45,
                    label=f"{ic}" + ("" if len(dirs) == 1 else f" ({d})"),
                    linestyle="none",
                )
        ax.set_ylabel(f"{comp} (section)")
        ax.grid(alpha=0.3)
        keep_span(ax, scale, axes="y")  # synchronous steps: points, not a cloud
    legend(axes[0], loc="best", fontsize=8, markerscale=1.5)
    axes[-1].set_xlabel(p)
    title = ds.attrs.get("title", "")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
    return fig


def plot_frequency_response(sweep, *, backbone: bool = True, path: str | None = None):
    """The frequency response of a sweep: the steady whirl amplitude against the parameter.

    The amplitude ``max sqrt(u^2 + v^2)`` for each direction (up / down) and IC set.

    **Arguments:**

    - ``sweep``: a :class:`~rotorjax.Sweep` or the Dataset of :func:`rotorjax.open_sweep`;
    - ``backbone``: also draw every branch of the circular whirl of
      :func:`rotorjax.whirl_branches` (solid: stable, dashed: unstable) when the sweep is in
      ``r`` with ``B0 = 0``;
    - ``path``: also save the figure there.

    **Returns:** the matplotlib ``Figure``.
    """
    plt = _plt()
    ds = _as_dataset(sweep)
    p = ds.attrs.get("parameter", ds["section"].dims[1])
    x = ds[p].values
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if backbone and p == "r" and np.allclose(ds["B0"].values, 0.0):
        fine = np.linspace(x.min(), x.max(), 600)
        he = np.interp(fine, x, np.broadcast_to(ds["he"].values, x.shape))
        hi = np.interp(fine, x, np.broadcast_to(ds["hi"].values, x.shape))
        B1 = np.interp(fine, x, np.broadcast_to(ds["B1"].values, x.shape))
        w = whirl_branches(fine, he, B1, hi)
        count = np.sum(np.isfinite(np.asarray(w.radius)), axis=-1)
        cut = np.r_[False, np.diff(count) != 0]  # branches are re-indexed at a fold
        for b in range(3):
            a = np.where(cut, np.nan, np.asarray(w.radius)[:, b])
            st = np.asarray(w.stable)[:, b]
            ax.plot(
                fine,
                np.where(st, a, np.nan),
                "k-",
                lw=1.2,
                label="whirl, stable",
            )
            ax.plot(
                fine,
                np.where(~st, a, np.nan),
                "k--",
                lw=0.8,
                label="whirl, unstable",  # listed only where a branch has such a part
            )
    markers = {"up": ">", "down": "<", "independent": "o"}
    for d in ds["direction"].values:
        for i, ic in enumerate(ds["ic"].values):
            amp = ds["amplitude"].sel(direction=d, ic=ic).values
            ax.plot(x, amp, markers.get(str(d), "o"), color=f"C{i}", ms=5, label=f"{ic} {d}")
    ax.set_xlabel(p)
    ax.set_ylabel("amplitude  max sqrt(u² + v²)")
    ax.grid(alpha=0.3)
    keep_span(ax, motion_scale(ds["amplitude"].values), axes="y")
    legend(ax, fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
    return fig


def plot_basins(basins, *, path: str | None = None):
    """The basin map: which attractor each initial state of a grid reaches.

    Each grid point coloured by the attractor it reaches (legend: kind and fraction), failed
    points grey, and each attractor's section points marked where they fall in the plane.

    **Arguments:**

    - ``basins``: a :class:`~rotorjax.Basins` (or what :func:`rotorjax.read_basins` gives);
    - ``path``: also save the figure there.

    **Returns:** the matplotlib ``Figure``.
    """
    from matplotlib.colors import ListedColormap

    plt = _plt()
    lab = np.asarray(basins.label)
    n = len(basins.attractors)
    colors = ["0.6"] + [f"C{i % 10}" for i in range(n)]
    fig, ax = plt.subplots(figsize=(6, 5.2))
    x, y = np.asarray(basins.x), np.asarray(basins.y)
    ax.pcolormesh(
        x, y, lab + 1, cmap=ListedColormap(colors), vmin=-0.5, vmax=n + 0.5, shading="nearest"
    )
    ix, iy = STATE_COMPONENTS[basins.components[0]], STATE_COMPONENTS[basins.components[1]]
    for j, a in enumerate(basins.attractors):
        pts = np.asarray(a.points)
        frac = float(basins.fractions[j])
        ax.plot(
            pts[:, ix],
            pts[:, iy],
            "o",
            mfc=f"C{j % 10}",
            mec="k",
            ms=7 if a.period > 0 else 3,  # a cycle's points, or a non-periodic set's cloud
            label=f"{j}: {a.kind} ({100 * frac:.1f}%)",
        )
    ax.set_xlabel(f"{basins.components[0]}(0)")
    ax.set_ylabel(f"{basins.components[1]}(0)")
    legend(ax, fontsize=8, loc="upper right")
    ax.set_title("basins of attraction")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
    return fig


def plot_runup(runup, *, window: int | None = None, path: str | None = None):
    """A test-bench run-up / coast-down: the whirl radius against the speed as it changes.

    The whirl radius [mm] against the instantaneous speed [rad/s] (the raw trace, light) and
    its envelope, run-up and coast-down in two colours. Batches draw one line per lane.

    **Arguments:**

    - ``runup``: a :class:`~rotorjax.RunUp`;
    - ``window``: the envelope's window in samples (default: one natural period);
    - ``path``: also save the figure there.

    **Returns:** the matplotlib ``Figure``.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    om = np.asarray(runup.omega).reshape(-1, np.shape(runup.omega)[-1])
    rad = runup.radius.reshape(om.shape)
    w = window or max(1, int(np.round(np.shape(runup.t)[-1] / max(1, _periods(runup)))))
    env_om, env_amp, env_od = (a.reshape(om.shape[0], -1) for a in runup.envelope(w))
    for k in range(om.shape[0]):
        ax.plot(om[k], 1e3 * rad[k], color="0.8", lw=0.5)
        up = _rising(env_od[k])
        ax.plot(
            np.where(up, env_om[k], np.nan),
            1e3 * env_amp[k],
            "C3-",
            lw=1.4,
            label="run-up",
        )
        ax.plot(
            np.where(~up, env_om[k], np.nan),
            1e3 * env_amp[k],
            "C0-",
            lw=1.4,
            label="coast-down",  # listed only when the speed falls somewhere
        )
    ax.set_xlabel("speed  omega [rad/s]")
    ax.set_ylabel("whirl radius [mm]")
    ax.grid(alpha=0.3)
    legend(ax, fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
    return fig


def _rising(omega_dot) -> np.ndarray:
    """Per envelope window, whether the speed is rising (run-up) or falling (coast-down); a
    window at constant speed (a hold, or the hold after the last knot) belongs to the ramp
    before it, a hold at the start to the first ramp (a run at one speed: a run-up)."""
    sign = np.sign(np.asarray(omega_dot, float))
    moving = np.nonzero(sign)[0]
    if moving.size == 0:
        return np.ones(sign.shape, bool)
    last = np.maximum.accumulate(np.where(sign != 0, np.arange(sign.size), -1))
    filled = np.where(last >= 0, sign[np.maximum(last, 0)], sign[moving[0]])
    return filled > 0


def _periods(runup) -> int:
    t = np.asarray(runup.t).reshape(-1, np.shape(runup.t)[-1])[0]
    omega0 = float(np.asarray(runup.omega0).reshape(-1)[0])
    return int(round(t[-1] * omega0 / (2 * np.pi))) + 1

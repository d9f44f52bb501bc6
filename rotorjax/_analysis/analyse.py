"""One call for the analyses of a rotor or a batch: section, period, exponents, label, spectra.

:func:`analyse` runs ONE integration (the tangent run of :func:`rotorjax.lyapunov`, or
:func:`rotorjax.simulate` when no exponents are wanted) and derives everything else from it:
the period and spread of the Poincare section, its dimension, the classification into the
kinds of motion of the seed paper's Fig. 4, and optionally the dominant lines of the RMS
spectra of ``u`` and ``v`` (its Figs. 5g-h, 9g-h).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float, Int

from .._engine import Integrator, Trajectory, simulate
from .._model import Params, VectorField
from .._orbits import confirm_periods
from .classify import (
    FLAG_REASONS,
    INCONSISTENT,
    ClassifierSettings,
    Flag,
    Motion,
    classify,
    motion_labels,
)
from .lyapunov import LyapunovResult
from .lyapunov import lyapunov as _lyapunov
from .sections import (
    candidate_period,
    find_period,
    integration_resolution,
    section_dimension,
    section_spread,
    settling_rate,
)

LYAPUNOV_MODES = ("largest", "spectrum", "none")


class Analysis(eqx.Module):
    """The result of :func:`analyse`, for a batch of shape ``batch``.

    - ``motion``: ``(*batch,)`` :class:`~rotorjax._classify.Motion` codes; ``labels`` gives
      the strings (``synchronous``, ``period-N``, ...);
    - ``period``: ``(*batch,)`` the minimal period of the section in forcing cycles (0: none
      up to ``max_period``); ``period_residual``: its relative recurrence error (see
      :func:`~rotorjax._sections.find_period`);
    - ``margin``: ``(*batch,)`` the label's distance to the nearest deciding threshold
      (:func:`~rotorjax._classify.classify`; negative: the tests disagree);
    - ``flags``: ``(*batch,)`` :class:`~rotorjax.Flag` bits qualifying the verdict
      (``consistent`` is False where a test disagrees or the sum rule fails; ``reasons`` gives
      the sentences);
    - ``settling_rate``: ``(*batch,)`` how fast the section still converges onto its
      candidate period, in ``1/tau`` (:func:`~rotorjax._sections.settling_rate`; ``~0`` for
      a settled motion, NaN for a periodic one);
    - ``period_tolerance``: ``(*batch,)`` the tolerance the period test used: ``period_rtol``
      or, where the integration cannot resolve it, the integration's resolution;
    - ``lyapunov``: ``(*batch, k)`` exponents in ``1/tau``, largest first (``k = 1`` for
      ``"largest"``, 4 for ``"spectrum"``, 0 for ``"none"``);
    - ``lyapunov_transient_max``: ``(*batch,)`` the largest finite-time exponent over the
      windows of the transient (NaN without exponents or without a full window);
    - ``sum_residual``: ``(*batch,)`` sum of the exponents minus the contraction rate (NaN
      unless ``"spectrum"``);
    - ``spread``, ``dimension``: ``(*batch,)`` of the section
      (:func:`~rotorjax._sections.section_spread`, :func:`~rotorjax._sections.section_dimension`);
    - ``section``: ``(*batch, P, n)`` the last ``P = min(section_points_kept, record_cycles)``
      section points;
    - ``final_state``, ``status``, ``num_steps``: as in :class:`~rotorjax.Trajectory`;
    - ``spectrum_peaks``: ``(*batch, 2 * num_peaks, 3)`` rows ``[order, axis, rms]`` (axis
      0 = ``u``, 1 = ``v``; the ``u`` lines first, each strongest first; NaN-padded), or
      ``None``;
    - ``multipliers``, ``period_confirmed``: with ``shoot=True``, the Floquet multipliers of
      the periodic orbit found by Newton shooting from the last section point of each lane
      labelled synchronous or period-n (NaN elsewhere), and whether shooting converged to an
      orbit of exactly the labelled period (:func:`rotorjax.confirm_periods`);
    - ``trajectory``, ``lyapunov_result``: the whole integration (with its samples and the
      running exponents), kept only with ``keep_trajectory=True``.
    """

    motion: Int[Array, "*batch"]
    period: Int[Array, "*batch"]
    period_residual: Float[Array, "*batch"]
    margin: Float[Array, "*batch"]
    flags: Int[Array, "*batch"]
    settling_rate: Float[Array, "*batch"]
    period_tolerance: Float[Array, "*batch"]
    lyapunov: Float[Array, "*batch k"]
    lyapunov_transient_max: Float[Array, "*batch"]
    sum_residual: Float[Array, "*batch"]
    spread: Float[Array, "*batch"]
    dimension: Float[Array, "*batch"]
    section: Float[Array, "*batch P n"]
    final_state: Float[Array, "*batch n"]
    status: Int[Array, "*batch"]
    num_steps: Int[Array, "*batch"]
    spectrum_peaks: Float[Array, "*batch Q 3"] | None
    multipliers: Complex[Array, "*batch n"] | None = None
    period_confirmed: Bool[Array, "*batch"] | None = None
    trajectory: Trajectory | None = None
    lyapunov_result: LyapunovResult | None = None

    @property
    def labels(self) -> np.ndarray:
        """The motion labels, an array of ``str`` of the batch shape (see ``motion_label``)."""
        return motion_labels(np.asarray(self.motion), np.asarray(self.period))

    @property
    def consistent(self) -> np.ndarray:
        """``(*batch,)`` bool: no :data:`~rotorjax.INCONSISTENT` flag (the label's tests
        agree and the exponents meet the sum rule); True for failed lanes."""
        return (np.asarray(self.flags) & int(INCONSISTENT)) == 0

    def reasons(self, index=()) -> list[str]:
        """reasons(index=()) -> list of str

        Why one lane's verdict (``index`` into the batch) is qualified: one sentence per
        :class:`~rotorjax.Flag` bit, with the numbers behind it, and for an ``unsettled`` label
        the evidence that the orbit is still converging. Empty for a clean verdict."""
        pick = lambda x: np.asarray(x)[index]
        flags, motion = int(pick(self.flags)), int(pick(self.motion))
        out = []
        if flags & Flag.disagree:
            out.append(f"{FLAG_REASONS[Flag.disagree]}: margin {float(pick(self.margin)):.3g}")
        if flags & Flag.sum_rule:
            out.append(
                f"{FLAG_REASONS[Flag.sum_rule]}: residual {float(pick(self.sum_residual)):.2g}"
            )
        if flags & Flag.resolution:
            out.append(
                f"{FLAG_REASONS[Flag.resolution]}: the period test ran at relative tolerance "
                f"{float(pick(self.period_tolerance)):.2g}"
            )
        if flags & Flag.shooting:
            out.append(FLAG_REASONS[Flag.shooting])
        if motion == Motion.unsettled:
            rate = float(pick(self.settling_rate))
            lam = np.asarray(self.lyapunov)[index]
            l1 = float(lam[0]) if lam.size else np.nan
            out.append(
                "still converging at the end of the record (no period within tolerance"
                + (f"; recurrence error shrinking at {rate:.2g}/tau" if np.isfinite(rate) else "")
                + (f"; largest exponent {l1:.2g}" if np.isfinite(l1) else "")
                + "): record longer, or settle it by shooting (shoot=True)"
            )
        return out

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The batch shape."""
        return tuple(self.motion.shape)


def _peak_rows(traj, num_peaks: int):
    from .spectra import spectrum_peaks, trajectory_spectra

    n_state = traj.samples.shape[-1]
    comps = (0, 2) if n_state >= 3 else (0,)
    orders, rms = trajectory_spectra(traj, components=comps)  # (*batch, C, M)
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=num_peaks))  # (*batch, C, P, 2)
    axis = np.broadcast_to(
        np.arange(len(comps), dtype=float)[:, None, None], (*peaks.shape[:-1], 1)
    )
    axis = np.where(np.isnan(peaks[..., :1]), np.nan, axis)
    rows = np.concatenate([peaks[..., :1], axis, peaks[..., 1:]], axis=-1)  # (*batch, C, P, 3)
    return rows.reshape(*rows.shape[:-3], len(comps) * num_peaks, 3)


def analyse(
    model: str | VectorField,
    params: Params,
    y0=None,
    *,
    transient_cycles: int = 2000,
    record_cycles: int = 2000,
    lyapunov: str = "largest",
    max_period: int = 32,
    section_points_kept: int = 64,
    spectrum: bool = False,
    samples_per_cycle: int = 32,
    num_peaks: int = 5,
    integrator: Integrator | None = None,
    settings: ClassifierSettings | None = None,
    progress=None,
    keep_trajectory: bool = False,
    shoot: bool = False,
) -> Analysis:
    """analyse(model, params, y0=None, *, transient_cycles=2000, record_cycles=2000,
    lyapunov="largest", max_period=32, section_points_kept=64, spectrum=False,
    samples_per_cycle=32, num_peaks=5, integrator=Integrator(),
    settings=ClassifierSettings(), progress=None, keep_trajectory=False,
    shoot=False) -> Analysis

    Analyse one rotor or a batch (the batch shape of ``params`` and ``y0`` broadcast, kept in
    every output) in one integration.

    - ``lyapunov``: ``"largest"`` (the cheaper single tangent vector), ``"spectrum"`` (all
      exponents, with the sum-rule residual) or ``"none"`` (no tangents: the classifier then
      falls back on periodicity and the section's dimension, and cannot see a chaotic
      transient);
    - ``max_period``: the largest period searched (in forcing cycles);
    - ``section_points_kept``: how many of the last section points to return;
    - ``spectrum``: also record ``samples_per_cycle`` samples per cycle and list the
      ``num_peaks`` dominant lines of the RMS spectra of ``u`` and ``v`` (state components 0
      and 2; only 0 for a user state of fewer than 3 components);
    - ``keep_trajectory``: also return the whole :class:`~rotorjax.Trajectory` (and the
      :class:`~rotorjax.LyapunovResult` with its running estimates), e.g. to plot one rotor;
    - ``shoot``: confirm the periodic labels by Newton shooting and report their Floquet
      multipliers (seed-paper labels checked against the exact periodic orbit); and settle
      the ``unsettled`` lanes: Newton from the last section point at the candidate period,
      and where it converges to a stable orbit the lane is labelled with its minimal period
      (``Flag.shooting``, margin ``1 - max |multiplier|``: the distance to the unit circle);
    - ``settings``: the classifier's thresholds (:class:`ClassifierSettings`); its
      ``period_rtol`` is also the tolerance of the period search.

    The other arguments are those of :func:`rotorjax.simulate`. The model may be a name or
    any vector field ``f(tau, state, params)``. Sections 4 and 5 of the seed paper (Figs. 4,
    5, 8 and 9): what its "numerical trials" read off each run.
    """
    s = ClassifierSettings() if settings is None else settings
    if not isinstance(s, ClassifierSettings):
        raise ValueError(f"settings must be a ClassifierSettings, got {type(s).__name__}")
    if lyapunov not in LYAPUNOV_MODES:
        raise ValueError(f"lyapunov must be one of {LYAPUNOV_MODES}, got {lyapunov!r}")
    for name, v, lo in (
        ("max_period", max_period, 1),
        ("section_points_kept", section_points_kept, 1),
        ("num_peaks", num_peaks, 1),
    ):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    if not isinstance(spectrum, bool):
        raise ValueError(f"spectrum must be True or False, got {spectrum!r}")
    if spectrum and (
        isinstance(samples_per_cycle, bool)
        or not isinstance(samples_per_cycle, int | np.integer)
        or samples_per_cycle < 2
    ):
        raise ValueError(
            f"samples_per_cycle must be an integer >= 2 for spectra, got {samples_per_cycle!r}"
        )
    S = int(samples_per_cycle) if (spectrum or keep_trajectory) else 0
    common = dict(
        transient_cycles=transient_cycles,
        record_cycles=record_cycles,
        samples_per_cycle=S,
        integrator=integrator,
        progress=progress,
    )
    res = None
    if lyapunov == "none":
        traj = simulate(model, params, y0, **common)
        batch = tuple(traj.status.shape)
        exps = np.zeros((*batch, 0))
        tmax = np.full(batch, np.nan)
        sum_res = np.full(batch, np.nan)
        l1 = tmax
    else:
        res = _lyapunov(
            model,
            params,
            y0,
            num_exponents=1 if lyapunov == "largest" else None,
            keep_running=bool(keep_trajectory),
            **common,
        )
        traj = res.trajectory
        exps = np.asarray(res.exponents)
        tmax = np.asarray(res.transient_max)
        sum_res = np.asarray(res.sum_residual)
        l1 = exps[..., 0]

    section = np.asarray(traj.section)
    status = np.asarray(traj.status)
    cfg = Integrator() if integrator is None else integrator
    resolution = s.resolution_factor * integration_resolution(section, cfg.rtol, cfg.atol)
    tolerance = np.where(np.isfinite(resolution), np.maximum(s.period_rtol, resolution), np.nan)
    period, residual = find_period(section, int(max_period), np.nan_to_num(tolerance, nan=1.0))
    candidate = np.where(period > 0, 0, candidate_period(section, int(max_period)))
    rate = settling_rate(section, candidate)
    spread = section_spread(section)
    dimension = section_dimension(section)
    motion, margin, flags = classify(
        period, residual, l1, tmax, status, dimension, s,
        settling_rate=rate, sum_residual=sum_res, period_tolerance=tolerance,
    )  # fmt: skip
    peaks = _peak_rows(traj, int(num_peaks)) if spectrum else None
    kept = section[..., -min(int(section_points_kept), section.shape[-2]) :, :]
    multipliers = confirmed = None
    if shoot:
        periodic = np.isin(motion, (Motion.synchronous, Motion.periodic))
        unsettled = motion == Motion.unsettled
        target = np.where(periodic, period, np.where(unsettled, candidate, 0)).astype(int)
        conf = confirm_periods(
            model, params, section[..., -1, :], target, max_period=int(max_period)
        )
        multipliers = np.asarray(conf.multipliers)
        minimal = np.asarray(conf.minimal_period)
        settled = unsettled & np.asarray(conf.stable) & (minimal >= 1)
        again = settled & (minimal != target)
        if np.any(again):  # converged at a multiple of its period: the orbit's own multipliers
            own = confirm_periods(
                model, params, conf.state, np.where(again, minimal, 0), max_period=int(max_period)
            )
            multipliers = np.where(again[..., None], np.asarray(own.multipliers), multipliers)
        motion = np.where(
            settled, np.where(minimal == 1, Motion.synchronous, Motion.periodic), motion
        )
        period = np.where(settled, minimal, period)
        lead = np.max(np.abs(np.nan_to_num(multipliers, nan=np.inf)), axis=-1)
        margin = np.where(settled, 1.0 - lead, margin)
        flags = np.where(settled, (flags & ~int(Flag.disagree)) | int(Flag.shooting), flags)
        confirmed = jnp.asarray(np.asarray(conf.confirmed) | settled)
    return Analysis(
        motion=jnp.asarray(motion),
        period=jnp.asarray(period),
        period_residual=jnp.asarray(residual),
        margin=jnp.asarray(margin),
        flags=jnp.asarray(flags),
        settling_rate=jnp.asarray(rate),
        period_tolerance=jnp.asarray(tolerance),
        lyapunov=jnp.asarray(exps),
        lyapunov_transient_max=jnp.asarray(tmax),
        sum_residual=jnp.asarray(sum_res),
        spread=jnp.asarray(spread),
        dimension=jnp.asarray(dimension),
        section=jnp.asarray(kept),
        final_state=traj.final_state,
        status=traj.status,
        num_steps=traj.num_steps,
        spectrum_peaks=None if peaks is None else jnp.asarray(peaks),
        multipliers=None if multipliers is None else jnp.asarray(multipliers),
        period_confirmed=confirmed,
        trajectory=traj if keep_trajectory else None,
        lyapunov_result=res if keep_trajectory else None,
    )

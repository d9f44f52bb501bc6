"""One call for the analyses of a rotor or a batch: section, period, exponents, label, spectra.

:func:`analyse` runs ONE integration (the tangent run of :func:`rotorjax.lyapunov`, or
:func:`rotorjax.simulate` when no exponents are wanted) and derives everything else from it,
one step per function, each handing the next a named result: the integration and its
exponents (``_integrate`` -> ``_Run``); the period, settling rate, spread and dimension of
the Poincare section (``_read_section`` -> ``_SectionReading``); the classification into the
kinds of motion of the seed paper's Fig. 4 (``_verdicts`` -> :class:`Verdict`); with
``shoot=True`` the confirmation of the periodic labels by Newton shooting, which also settles
``unsettled`` lanes (``_shoot`` -> ``_Shooting``; this is why ``_analysis`` imports
``_orbits``); and optionally the dominant lines of the RMS spectra of ``u`` and ``v`` (its
Figs. 5g-h, 9g-h).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import numpy as np
from jaxtyping import Array, Bool, Complex, Float, Int

from .._engine import Integrator, Trajectory, simulate, to_device
from .._model import DISPLACEMENTS, Params, VectorField
from .._orbits import confirm_periods
from .classify import (
    FLAG_REASONS,
    INCONSISTENT,
    ClassifierSettings,
    Flag,
    Motion,
    Verdict,
    classify,
    motion_labels,
)
from .convergence import ToleranceCheck, check_tolerance
from .lyapunov import LyapunovResult
from .lyapunov import lyapunov as _lyapunov
from .sections import (
    converging_divisors,
    integration_resolution,
    read_periods,
    section_dimension,
    section_spread,
    settling_rate,
)
from .spectra import spectrum_peaks, trajectory_spectra

#: The verdicts :func:`analyse` checks against the tolerance unless told otherwise.
DEFAULT_TOLERANCE_CHECK = ToleranceCheck()

#: The values of ``analyse(lyapunov=...)``: one tangent vector, all of them, or none.
LYAPUNOV_MODES = ("largest", "spectrum", "none")


class Analysis(eqx.Module):
    """What :func:`analyse` found for every rotor of a batch of shape ``batch``.

    - ``motion``: ``(*batch,)`` :class:`~rotorjax.Motion` codes; ``labels`` gives
      the strings (``synchronous``, ``period-N``, ...);
    - ``period``: ``(*batch,)`` the minimal period of the section in forcing cycles (0: none
      up to ``max_period``); ``period_residual``: its relative recurrence error (see
      :func:`rotorjax.find_period`);
    - ``margin``: ``(*batch,)`` the label's distance to the nearest deciding threshold
      (:func:`rotorjax.classify`; negative: the tests disagree);
    - ``flags``: ``(*batch,)`` :class:`~rotorjax.Flag` bits qualifying the verdict
      (``consistent`` is False where a test disagrees or the sum rule fails; ``reasons`` gives
      the sentences);
    - ``settling_rate``: ``(*batch,)`` how fast the section still converges onto its
      candidate period, in ``1/tau`` (:func:`rotorjax._analysis.sections.settling_rate`; ``~0`` for
      a settled motion, NaN for a periodic one);
    - ``period_tolerance``: ``(*batch,)`` the tolerance the period test used: ``period_rtol``
      or, where the integration cannot resolve it, the integration's resolution;
    - ``lyapunov``: ``(*batch, k)`` exponents in ``1/tau``, largest first (``k = 1`` for
      ``"largest"``, 4 for ``"spectrum"``, 0 for ``"none"``);
    - ``lyapunov_stderr``: ``(*batch, k)`` the standard error of each exponent, from the
      record itself (batch means, :attr:`rotorjax.LyapunovResult.stderr`); the classifier
      calls an exponent non-zero only ``significance`` standard errors from zero;
    - ``lyapunov_transient_max``: ``(*batch,)`` the largest finite-time growth of the whole
      tangent space over the windows of the transient (``log sigma_max`` of the window's
      propagator per unit time: independent of coordinates and tangent seed; NaN without
      exponents or without a full window);
    - ``sum_residual``: ``(*batch,)`` sum of the exponents minus the contraction rate (NaN
      unless ``"spectrum"``);
    - ``spread``, ``dimension``: ``(*batch,)`` of the section
      (:func:`rotorjax.section_spread`, :func:`rotorjax.section_dimension`);
    - ``section``: ``(*batch, P, n)`` the last ``P = min(section_points_kept, record_cycles)``
      section points;
    - ``final_state``, ``status``, ``num_steps``: as in :class:`~rotorjax.Trajectory`;
    - ``spectrum_peaks``: ``(*batch, 2 * num_peaks, 3)`` rows ``[order, axis, rms]`` (axis
      0 = ``u``, 1 = ``v``; the ``u`` lines first, each strongest first; NaN-padded), or
      ``None``;
    - ``multipliers``, ``period_confirmed``: with ``shoot=True``, the Floquet multipliers of
      the periodic orbit found by Newton shooting from the last section point of each lane
      labelled synchronous or period-n (NaN elsewhere; of the orbit's minimal period), and
      whether shooting converged to an orbit of exactly the reported period
      (:func:`rotorjax.confirm_periods`): the label follows a stable orbit shooting found
      (a recurrence period that was a multiple of the orbit's becomes the orbit's), and an
      unstable one makes the label inconsistent;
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
    lyapunov_stderr: Float[Array, "*batch k"]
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
        """Why one lane's verdict is qualified, in sentences to print.

        **Arguments:** ``index``: the lane, an index into the batch (``()`` for one rotor).

        **Returns:** a list of ``str``: one sentence per :class:`~rotorjax.Flag` bit, with the
        numbers behind it, and for an ``unsettled`` label the evidence that the orbit is
        still converging. Empty for a clean verdict."""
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
    """The spectrum rows ``[order, axis, rms]`` of :attr:`Analysis.spectrum_peaks`."""
    n_state = traj.samples.shape[-1]
    comps = DISPLACEMENTS if n_state > max(DISPLACEMENTS) else DISPLACEMENTS[:1]
    orders, rms = trajectory_spectra(traj, components=comps)  # (*batch, C, M)
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=num_peaks))  # (*batch, C, P, 2)
    axis = np.broadcast_to(
        np.arange(len(comps), dtype=float)[:, None, None], (*peaks.shape[:-1], 1)
    )
    axis = np.where(np.isnan(peaks[..., :1]), np.nan, axis)
    rows = np.concatenate([peaks[..., :1], axis, peaks[..., 1:]], axis=-1)  # (*batch, C, P, 3)
    return rows.reshape(*rows.shape[:-3], len(comps) * num_peaks, 3)


def _is_count(v, lo: int) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | np.integer) and v >= lo


def _check_arguments(
    settings, lyapunov, max_period, section_points_kept, num_peaks, spectrum, samples_per_cycle
) -> ClassifierSettings:
    """The classifier settings to use, once every argument of :func:`analyse` is valid."""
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
        if not _is_count(v, lo):
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    if not isinstance(spectrum, bool):
        raise ValueError(f"spectrum must be True or False, got {spectrum!r}")
    if spectrum and not _is_count(samples_per_cycle, 2):
        raise ValueError(
            f"samples_per_cycle must be an integer >= 2 for spectra, got {samples_per_cycle!r}"
        )
    return s


class _Run(NamedTuple):
    """The one integration of :func:`analyse` and the exponents read off it."""

    trajectory: Trajectory
    result: LyapunovResult | None  # None without exponents
    exponents: np.ndarray  # (*batch, k), k = 0 without exponents
    stderr: np.ndarray  # (*batch, k) their standard errors
    transient_max: np.ndarray  # (*batch,)
    sum_residual: np.ndarray  # (*batch,)
    largest: np.ndarray  # (*batch,) the largest exponent (NaN without exponents)
    largest_stderr: np.ndarray  # (*batch,) its standard error (NaN without exponents)


def _integrate(model, params, y0, lyapunov: str, keep_trajectory: bool, **common) -> _Run:
    """Step 1: the tangent run of :func:`rotorjax.lyapunov`, or :func:`rotorjax.simulate`
    when no exponents are wanted (``lyapunov="none"``)."""
    if lyapunov == "none":
        traj = simulate(model, params, y0, **common)
        batch = tuple(traj.status.shape)
        none, nan = np.zeros((*batch, 0)), np.full(batch, np.nan)
        return _Run(traj, None, none, none, nan, nan, nan, nan)
    res = _lyapunov(
        model,
        params,
        y0,
        num_exponents=1 if lyapunov == "largest" else None,
        keep_running=bool(keep_trajectory),
        **common,
    )
    exps, stderr = np.asarray(res.exponents), np.asarray(res.stderr)
    return _Run(
        res.trajectory,
        res,
        exps,
        stderr,
        np.asarray(res.transient_max),
        np.asarray(res.sum_residual),
        exps[..., 0],
        stderr[..., 0],
    )


class _SectionReading(NamedTuple):
    """What the Poincare section says, lane by lane (all ``(*batch,)`` but ``section``)."""

    section: np.ndarray  # (*batch, K, n) every recorded section point
    tolerance: np.ndarray  # the period test's tolerance (NaN: an unusable section)
    period: np.ndarray  # the minimal period found (0: none)
    residual: np.ndarray  # its recurrence error (see find_period)
    candidate: np.ndarray  # the period an unperiodic section comes closest to (0 if periodic)
    rate: np.ndarray  # how fast it still settles onto that candidate, 1/tau
    spread: np.ndarray
    dimension: np.ndarray


def _read_section(section, integrator, s: ClassifierSettings, max_period: int):
    """Step 2: the period of the section at the tolerance the integration resolves, the
    candidate period and settling rate of a section without one, its spread and dimension.
    A recurrence period ``n`` whose section still converges onto a divisor ``d`` (the
    error at ``d`` shrinking, :func:`rotorjax._analysis.sections.converging_divisors`) is no
    period yet: candidate ``d``, the residual and settling rate at ``d``."""
    cfg = Integrator() if integrator is None else integrator
    resolution = s.resolution_factor * integration_resolution(section, cfg.rtol, cfg.atol)
    tolerance = np.where(np.isfinite(resolution), np.maximum(s.period_rtol, resolution), np.nan)
    period, residual, candidate = read_periods(
        section, max_period, np.nan_to_num(tolerance, nan=1.0)
    )
    rate = settling_rate(section, candidate)
    # a recurrence period whose divisor the section still converges to is not settled yet:
    # no period, the divisor the candidate (shooting then decides, with shoot=True)
    divisor, div_residual, div_rate = converging_divisors(section, period, s.settling_threshold)
    slow = divisor > 0
    return _SectionReading(
        section=section,
        tolerance=tolerance,
        period=np.where(slow, 0, period),
        residual=np.where(slow, div_residual, residual),
        candidate=np.where(slow, divisor, candidate),
        rate=np.where(slow, div_rate, rate),
        spread=section_spread(section),
        dimension=section_dimension(section),
    )


def _verdicts(reading: _SectionReading, run: _Run, status, s: ClassifierSettings) -> Verdict:
    """Step 3: the label of every lane from the section and the exponents (:func:`classify`)."""
    return classify(
        reading.period, reading.residual, run.largest, run.transient_max, status,
        reading.dimension, s,
        settling_rate=reading.rate, sum_residual=run.sum_residual,
        period_tolerance=reading.tolerance, lyapunov_stderr=run.largest_stderr,
    )  # fmt: skip


class _Shooting(NamedTuple):
    """What Newton shooting made of the lanes labelled periodic or unsettled."""

    verdict: Verdict  # the verdict, unsettled lanes that shooting settled relabelled
    period: np.ndarray  # (*batch,) the period, as relabelled
    multipliers: np.ndarray  # (*batch, n) the Floquet multipliers of the orbit found (NaN: none)
    confirmed: Array  # (*batch,) bool: the labelled period is an orbit's (or shooting set it)


def _own_multipliers(model, params, conf, again, multipliers, max_period: int):
    """The multipliers of the orbits that converged at a multiple of their minimal period
    (``again``), re-shot at that minimal period; the others as they are."""
    if not np.any(again):
        return multipliers
    own = confirm_periods(
        model,
        params,
        conf.state,
        np.where(again, np.asarray(conf.minimal_period), 0),
        max_period=max_period,
    )
    return np.where(again[..., None], np.asarray(own.multipliers), multipliers)


def _shoot(model, params, reading: _SectionReading, verdict: Verdict, max_period: int):
    """Step 4 (``shoot=True``): Newton shooting from the last section point of each lane
    labelled synchronous or period-n (at that period) or unsettled (at its candidate period).
    The label follows the orbit shooting converged to: a lane whose orbit is stable takes
    its minimal period (an unsettled lane, or a recurrence period that was a multiple of the
    orbit's: ``Flag.shooting``, margin ``1 - max |multiplier|``); a periodic label whose orbit
    is unstable keeps its label with that (negative) margin, ``Flag.disagree``."""
    motion, margin, flags = verdict
    periodic = np.isin(motion, (Motion.synchronous, Motion.periodic))
    unsettled = motion == Motion.unsettled
    target = np.where(periodic, reading.period, np.where(unsettled, reading.candidate, 0)).astype(
        int
    )
    last = reading.section[..., -1, :]
    conf = confirm_periods(model, params, last, target, max_period=max_period)
    minimal, stable = np.asarray(conf.minimal_period), np.asarray(conf.stable)
    converged = np.asarray(conf.converged) & (minimal >= 1)
    settled = (unsettled | periodic) & stable & converged & (unsettled | (minimal != target))
    again = converged & (minimal != target)  # converged at a multiple of its period
    multipliers = _own_multipliers(
        model, params, conf, again, np.asarray(conf.multipliers), max_period
    )
    motion = np.where(settled, np.where(minimal == 1, Motion.synchronous, Motion.periodic), motion)
    lead = np.max(np.abs(np.nan_to_num(multipliers, nan=np.inf)), axis=-1)
    unstable = periodic & converged & ~stable
    margin = np.where(
        settled, 1.0 - lead, np.where(unstable, np.minimum(margin, 1.0 - lead), margin)
    )
    flags = np.where(settled, (flags & ~int(Flag.disagree)) | int(Flag.shooting), flags)
    flags = np.where(unstable, flags | int(Flag.disagree), flags)
    return _Shooting(
        verdict=Verdict(motion, margin, flags),
        period=np.where(settled, minimal, reading.period),
        multipliers=multipliers,
        confirmed=to_device(np.asarray(conf.confirmed) & ~unstable | settled),
    )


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
    cycle_progress=None,
    keep_trajectory: bool = False,
    shoot: bool = False,
    tolerance_check: ToleranceCheck | None = DEFAULT_TOLERANCE_CHECK,
) -> Analysis:
    """Tell what kind of motion a rotor (or a batch) settles to, from one integration.

    What the "numerical trials" of sections 4 and 5 of the seed paper (Figs. 4, 5, 8 and 9)
    read off each run, in steps: the one integration (the tangent run of
    :func:`rotorjax.lyapunov`, or :func:`rotorjax.simulate` without exponents); the period,
    settling rate, spread and dimension of its Poincare section; the verdict of
    :func:`rotorjax.classify`; with ``shoot``, the confirmation of the periods by Newton
    shooting; with ``spectrum``, the dominant lines of the RMS spectra.

    **Arguments:**

    - ``model``: a name in :data:`rotorjax.MODELS` or any vector field
      ``f(tau, state, params)``;
    - ``params``: the :class:`~rotorjax.Params`; its batch shape and that of ``y0`` broadcast,
      and every output keeps it;
    - ``y0``: the initial states ``(*batch, n)`` (``None``: at rest);
    - ``transient_cycles``, ``record_cycles``, ``integrator``, ``progress``,
      ``cycle_progress``: as in :func:`rotorjax.simulate`;
    - ``lyapunov``: ``"largest"`` (the cheaper single tangent vector), ``"spectrum"`` (all
      exponents, with the sum-rule residual) or ``"none"`` (no tangents: the classifier then
      falls back on periodicity and the section's dimension, and cannot see a chaotic
      transient);
    - ``max_period``: the largest period searched (in forcing cycles);
    - ``section_points_kept``: how many of the last section points to return;
    - ``spectrum``: also record ``samples_per_cycle`` samples per cycle and list the
      ``num_peaks`` dominant lines of the RMS spectra of ``u`` and ``v`` (state components 0
      and 2; only 0 for a user state of fewer than 3 components);
    - ``settings``: the classifier's thresholds (:class:`~rotorjax.ClassifierSettings`); its
      ``period_rtol`` is also the tolerance of the period search;
    - ``keep_trajectory``: also return the whole :class:`~rotorjax.Trajectory` (and the
      :class:`~rotorjax.LyapunovResult` with its running estimates), e.g. to plot one rotor;
    - ``shoot``: confirm the periodic labels by Newton shooting and report their Floquet
      multipliers (seed-paper labels checked against the exact periodic orbit); and settle
      the ``unsettled`` lanes: Newton from the last section point at the candidate period,
      and where it converges to a stable orbit the lane is labelled with its minimal period
      (``Flag.shooting``, margin ``1 - max |multiplier|``: the distance to the unit circle);
    - ``tolerance_check``: which verdicts to check against a tighter integration tolerance
      (:class:`~rotorjax.ToleranceCheck`; by default those within a quarter of a deciding
      threshold, through a chaotic transient, unsettled or inconsistent, rerun at 1/10 of
      the tolerance, and at 1/100 where the label moved). A label that moves takes the one
      the two tighter runs agree on (``Flag.tolerance_tightened``) or is flagged
      ``Flag.tolerance`` (inconsistent); ``None``: no check, the verdicts of the one run.
      A periodic label follows the orbit shooting converged to: a stable orbit of a smaller
      minimal period relabels the lane (``Flag.shooting``), an unstable one keeps the label
      with the negative margin ``1 - max |multiplier|`` (``Flag.disagree``: not consistent).

    **Returns:** an :class:`Analysis`.

    **Raises:** ``ValueError`` naming the argument when one is invalid (here, or in
    :func:`rotorjax.simulate` / :func:`rotorjax.lyapunov`).
    """
    _check_tolerance_check(tolerance_check)
    s = _check_arguments(
        settings, lyapunov, max_period, section_points_kept, num_peaks, spectrum,
        samples_per_cycle,
    )  # fmt: skip
    run = _integrate(
        model,
        params,
        y0,
        lyapunov,
        keep_trajectory,
        transient_cycles=transient_cycles,
        record_cycles=record_cycles,
        samples_per_cycle=int(samples_per_cycle) if (spectrum or keep_trajectory) else 0,
        integrator=integrator,
        progress=progress,
        cycle_progress=cycle_progress,
    )
    traj = run.trajectory
    reading = _read_section(np.asarray(traj.section), integrator, s, int(max_period))
    verdict = _verdicts(reading, run, np.asarray(traj.status), s)
    peaks = _peak_rows(traj, int(num_peaks)) if spectrum else None
    kept = reading.section[..., -min(int(section_points_kept), reading.section.shape[-2]) :, :]
    shot = _shoot(model, params, reading, verdict, int(max_period)) if shoot else None
    final = verdict if shot is None else shot.verdict
    result = Analysis(
        motion=to_device(final.motion),
        period=to_device(reading.period if shot is None else shot.period),
        period_residual=to_device(reading.residual),
        margin=to_device(final.margin),
        flags=to_device(final.flags),
        settling_rate=to_device(reading.rate),
        period_tolerance=to_device(reading.tolerance),
        lyapunov=to_device(run.exponents),
        lyapunov_stderr=to_device(run.stderr),
        lyapunov_transient_max=to_device(run.transient_max),
        sum_residual=to_device(run.sum_residual),
        spread=to_device(reading.spread),
        dimension=to_device(reading.dimension),
        section=to_device(kept),
        final_state=traj.final_state,
        status=traj.status,
        num_steps=traj.num_steps,
        spectrum_peaks=None if peaks is None else to_device(peaks),
        multipliers=None if shot is None else to_device(shot.multipliers),
        period_confirmed=None if shot is None else shot.confirmed,
        trajectory=traj if keep_trajectory else None,
        lyapunov_result=run.result if keep_trajectory else None,
    )
    if tolerance_check is None:
        return result
    same = dict(
        transient_cycles=transient_cycles, record_cycles=record_cycles, lyapunov=lyapunov,
        max_period=max_period, section_points_kept=section_points_kept, spectrum=spectrum,
        samples_per_cycle=samples_per_cycle, num_peaks=num_peaks, settings=settings,
        keep_trajectory=keep_trajectory, shoot=shoot,
    )  # fmt: skip
    rerun = _rerun_of(model, params, y0, result.batch_shape, same)
    return check_tolerance(result, rerun, integrator, tolerance_check)


def _rerun_of(model, params, y0, batch, same: dict):
    """``rerun(lanes, integrator)``: :func:`analyse` of the flat ``lanes`` of the batch at
    ``integrator``, with the arguments ``same`` and no tolerance check of its own."""

    def rerun(lanes, cfg):
        p, y = _lanes_of(params, y0, batch, lanes)
        return analyse(model, p, y, integrator=cfg, tolerance_check=None, **same)

    return rerun


def _check_tolerance_check(check) -> None:
    if check is not None and not isinstance(check, ToleranceCheck):
        raise ValueError(
            f"tolerance_check must be a ToleranceCheck or None, got {type(check).__name__}"
        )


def _lanes_of(params: Params, y0, batch: tuple[int, ...], lanes: np.ndarray):
    """The parameters and initial states of the flat ``lanes`` of a batch of shape
    ``batch`` (``y0`` ``None`` stays ``None``: at rest)."""
    flat = params.broadcast(batch)
    p = jax.tree_util.tree_map(lambda x: np.asarray(x).reshape(-1)[lanes], flat)
    if y0 is None:
        return p, None
    y = np.asarray(y0, float)
    y = np.broadcast_to(y, (*batch, y.shape[-1])).reshape(-1, y.shape[-1])[lanes]
    return p, y

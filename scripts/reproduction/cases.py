"""The single rotors of section 5: case (26) (Figs. 5, 7, 8), case (26) with internal
damping only, and case (28) (Figs. 9, 10), integrated together with the full Lyapunov
spectrum and the spectra, and the checks of what the paper says of them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

import rotorjax as rj
from rotorjax import paper
from rotorjax.paper import CASE_26, CASE_26_INTERNAL, CASE_28, FIG5_WINDOW, PAPER_CYCLES, RIG_OMEGA

from .common import SETTINGS, lane, save
from .verdicts import PARTLY, is_periodic, verdict_of

#: The three rotors of the stage, in the order of their batch.
CASES = {"case26": CASE_26, "case26_internal": CASE_26_INTERNAL, "case28": CASE_28}


def _broadband(orders, rms, peaks, halfwidth: float = 0.03) -> float:
    """The fraction of the spectral power (sum rms^2) away from the listed lines."""
    orders = np.asarray(orders)
    power = np.asarray(rms) ** 2
    near = np.zeros_like(orders, bool)
    for o, _ in peaks:
        if np.isfinite(o):
            near |= np.abs(orders - o) <= halfwidth
    total = power.sum()
    return float(power[~near].sum() / total) if total > 0 else float("nan")


class _Spectra(NamedTuple):
    """The u and v spectra of the batch: ``orders``, ``rms`` (3, 2, M), the five main
    lines ``peaks`` (3, 2, P, 2: order, rms) and the index of order 1 in ``orders``."""

    orders: object
    rms: object
    peaks: np.ndarray
    i_one: int


def _spectra(traj) -> _Spectra:
    """The spectra of the batch, with its main lines and the index of order 1."""
    orders, rms = rj.trajectory_spectra(traj)  # (3, 2, M)
    peaks = np.asarray(rj.spectrum_peaks(orders, rms, num_peaks=5))  # (3, 2, P, 2)
    i_one = int(np.argmin(np.abs(np.asarray(orders) - 1.0)))
    return _Spectra(orders, rms, peaks, i_one)


def _measure(an, i: int, case: dict, sp: _Spectra) -> dict:
    """What the checks read of rotor ``i``: label, exponents, section dimensions, spectra."""
    sec = np.asarray(lane(an.trajectory, i).section)
    orders, rms, peaks, i_one = sp
    return dict(
        label=str(an.labels[i]),
        period=int(an.period[i]),
        exponents=[float(x) for x in np.asarray(an.lyapunov[i])],
        sum_residual=float(an.sum_residual[i]),
        contraction=float(-2 * (case["he"] + case["hi"])),
        transient_max=float(an.lyapunov_transient_max[i]),
        dim_uu=float(rj.section_dimension(sec[:, :2])),
        dim_vv=float(rj.section_dimension(sec[:, 2:])),
        dim_uv=float(rj.section_dimension(sec[:, [0, 2]])),
        dim=float(an.dimension[i]),
        peaks_u=[[float(o), float(a)] for o, a in peaks[i, 0] if np.isfinite(o)],
        peaks_v=[[float(o), float(a)] for o, a in peaks[i, 1] if np.isfinite(o)],
        fundamental=[float(np.asarray(rms)[i, j, i_one]) for j in range(2)],
        broadband=[_broadband(orders, np.asarray(rms)[i, j], peaks[i, j]) for j in range(2)],
        status=int(an.status[i]),
    )


def _figures(out: Path, traj, lyap) -> tuple[list[str], object]:
    """Figs. 5, 7, 8 of case (26) and Figs. 9, 10 of case (28) (with the rig's dimensional
    axes): the file names, and the rig's scales."""
    t26, l26, t28 = lane(traj, 0), lane(lyap, 0), lane(traj, 2)
    files = []
    t = "case (26): r = 3.5, he = 0.05, hi = 0, B0 = 0.045, B1 = 0.179 (cf. Fig. 5)"
    files.append(save(rj.eight_panel(t26, cycles=20, title=t), out, "fig5_case26_eight_panel.png"))
    t = "case (26): orbits in sequential groups of three cycles (cf. Fig. 7)"
    fig = rj.orbit_plot(t26, cycles=12, per_panel=3, title=t)
    files.append(save(fig, out, "fig7_case26_orbits.png"))
    t = "case (26): Lyapunov exponents (cf. Fig. 8)"
    files.append(save(rj.lyapunov_plot(l26, title=t), out, "fig8_case26_lyapunov.png"))
    scales = paper.rig().scales(RIG_OMEGA)
    t = (
        "case (28): r = 2.16, he = 0.0015, hi = 0.002, B0 = 0.029, B1 = 0.02 (cf. Fig. 9);"
        f" dimensional axes: the rig at omega = {RIG_OMEGA} rad/s"
    )
    fig = rj.eight_panel(t28, cycles=20, scales=scales, title=t)
    files.append(save(fig, out, "fig9_case28_eight_panel.png"))
    t = "case (28): orbits and Poincare section in the uv plane (cf. Fig. 10)"
    fig = rj.orbit_plot(t28, cycles=40, scales=scales, title=t)
    files.append(save(fig, out, "fig10_case28_orbits.png"))
    return files, scales


def stage_cases(out: Path, size: dict) -> dict:
    """Cases (26) (Figs. 5, 7, 8), (26) with internal damping only, and (28) (Figs. 9, 10),
    in one batched integration with the full Lyapunov spectrum and the spectra."""
    transient, record = size["case_cycles"]
    names, cases = tuple(CASES), tuple(CASES.values())
    params = rj.Params(**{k: np.array([c[k] for c in cases]) for k in CASE_26})
    an = rj.analyse(
        "coupled",
        params,
        np.zeros((3, 4)),
        transient_cycles=transient,
        record_cycles=record,
        lyapunov="spectrum",
        spectrum=True,
        samples_per_cycle=32,
        num_peaks=5,
        keep_trajectory=True,
    )
    traj, lyap = an.trajectory, an.lyapunov_result
    rj.write_run(str(out / "cases.h5"), traj, params, model="coupled", extra={"cases": names})
    sp = _spectra(traj)
    res: dict = {"cycles": (transient, record)}
    for i, name in enumerate(names):
        res[name] = _measure(an, i, cases[i], sp)
    files, scales = _figures(out, traj, lyap)
    res["scales"] = dict(
        u_per_x=float(scales.u_per_x), uprime_per_xdot=float(scales.uprime_per_xdot)
    )
    res["files"] = ["cases.h5", *files]
    return res


def c_26_chaotic(R, ctx):
    """Case (26) is labelled chaotic (its largest exponent above the threshold)."""
    d = R["cases"]["case26"]
    lam = d["exponents"][0]
    text = f"{d['label']}, lambda1 = {lam:+.4f} 1/tau"
    ok = d["label"] == "chaotic"
    return (text, *verdict_of(ok, ctx, close=abs(lam - SETTINGS.chaos_threshold) < 0.005))


def c_26_nonperiodic(R, ctx):
    """Case (26)'s section repeats with no period (Fig. 5a, b)."""
    d = R["cases"]["case26"]
    text = f"period of the section: {d['period'] or 'none'} (searched up to 32 cycles)"
    return (text, *verdict_of(d["period"] == 0, ctx))


def c_26_window(R, ctx):
    """Fig. 5's window of tau is about 20 cycles, after the 2000 transient ones."""
    start, stop = FIG5_WINDOW
    n = (stop - start) / (2 * math.pi)
    first = start / (2 * math.pi)
    ok = abs(n - 20) / 20 <= 0.25 and first >= PAPER_CYCLES[0]
    text = f"the window spans {n:.1f} cycles, from cycle {first:.1f}; Fig. 5 here: 20 cycles"
    return text, *(verdict_of(ok, ctx) if ok else (PARTLY, "the paper's window is approximate"))


def c_26_projections(R, ctx):
    """Case (26)'s vv' section is fractal (dimension 1.1-1.95), its uu' one differs."""
    d = R["cases"]["case26"]
    du, dv = d["dim_uu"], d["dim_vv"]
    ok = 1.1 < dv < 1.95 and abs(du - dv) > 0.05
    text = f"correlation dimension of the section: uu' {du:.2f}, vv' {dv:.2f}"
    return (text, *verdict_of(ok, ctx, partial=1.1 < dv < 1.95))


def c_26_broadband(R, ctx):
    """Case (26)'s spectra are broadband: far more power off the main lines than (28)'s."""
    b26, b28 = R["cases"]["case26"]["broadband"], R["cases"]["case28"]["broadband"]
    # against the line spectrum of the quasi-periodic case (28), computed the same way
    ok = min(b26) > 0.02 and min(b26) > 10 * max(b28)
    text = (
        f"power away from the 5 main lines: u {b26[0]:.0%}, v {b26[1]:.0%} "
        f"(quasi-periodic case (28): {b28[0]:.1%}, {b28[1]:.1%})"
    )
    return (text, *verdict_of(ok, ctx))


def c_fig7(R, ctx):
    """Fig. 7: case (26)'s orbits, after the transient, are those of a chaotic motion."""
    d = R["cases"]["case26"]
    text = (
        f"orbits after {R['cases']['cycles'][0]} cycles in groups of three, section points "
        f"numbered; {d['label']}"
    )
    return (text, *verdict_of(d["label"] == "chaotic", ctx))


def c_fig8(R, ctx):
    """Fig. 8: one positive exponent, a neutral one, two negative; the sum rule holds."""
    d = R["cases"]["case26"]
    lam = d["exponents"]
    # one positive exponent; the neutral one (along the flow) converges like 1/time, so it is
    # asked to be small against lambda1, not below the chaos threshold
    ok = (
        lam[0] > SETTINGS.chaos_threshold
        and abs(lam[1]) < lam[0] / 3
        and lam[2] < 0
        and lam[3] < 0
        and abs(d["sum_residual"]) < 1e-6
    )
    text = (
        "lambda = (" + ", ".join(f"{x:+.4f}" for x in lam) + f") 1/tau; sum - (-2(he+hi)) = "
        f"{d['sum_residual']:.1e}"
    )
    return (text, *verdict_of(ok, ctx, close=abs(lam[1]) > SETTINGS.chaos_threshold))


def c_26_internal(R, ctx):
    """Case (26) with the damping internal is periodic (negative largest exponent)."""
    d = R["cases"]["case26_internal"]
    ok = is_periodic(d["label"]) and d["exponents"][0] < 0
    text = f"{d['label']}, lambda1 = {d['exponents'][0]:+.4f} 1/tau"
    return (text, *verdict_of(ok, ctx))


def c_28_qp(R, ctx):
    """Case (28) is labelled quasi-periodic."""
    d = R["cases"]["case28"]
    lam = d["exponents"][0]
    ok = d["label"] == "quasi-periodic"
    text = f"{d['label']}, lambda1 = {lam:+.5f} 1/tau, section dimension {d['dim']:.2f}"
    return (text, *verdict_of(ok, ctx, close=abs(lam) > SETTINGS.quasi_periodic_band * 0.5))


def c_28_half(R, ctx):
    """Case (28)'s u and v spectra carry an order-1/2 line stronger than order 1."""
    d = R["cases"]["case28"]
    ok, parts = True, []
    for j, axis in enumerate("uv"):
        peaks = d[f"peaks_{axis}"]
        half = [p for p in peaks if abs(p[0] - 0.5) < 0.05]
        fund = d["fundamental"][j]
        if half:
            o, a = max(half, key=lambda p: p[1])
            parts.append(f"{axis}: line at order {o:.3f}, {a / fund:.1f}x the fundamental")
            ok &= a > fund
        else:
            parts.append(f"{axis}: no line near order 1/2")
            ok = False
    return ("; ".join(parts), *verdict_of(ok, ctx))


def c_fig10(R, ctx):
    """Fig. 10: case (28)'s uv section is a closed curve (correlation dimension near 1)."""
    d = R["cases"]["case28"]
    ok = 0.7 < d["dim_uv"] < 1.4
    text = (
        f"uv projection of the section: correlation dimension {d['dim_uv']:.2f} (a closed curve: 1)"
    )
    return (text, *verdict_of(ok, ctx))

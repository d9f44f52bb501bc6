"""Reproduce the theoretical results of the seed paper, end to end, into one folder.

    python scripts/reproduce_paper.py --out DIR [--quick | --tiny]

Regenerates from nothing: the conversion of eqs. (29)-(32) (``conversion.json``,
``conversion.md``); the Fig. 4a-c atlases (``fig4{a,b,c}.h5``) and their maps
(``fig4?_motion.png``, ``fig4?_lyapunov.png``); Figs. 5, 7 and 8 for case (26); the Fig. 6
bifurcation sweep (``fig6.h5``, ``fig6_bifurcation.png``); Figs. 9 and 10 for case (28) with
the dimensional axes of the rig of section 7; the single-rotor runs (``cases.h5``); the checks
of sections 4 and 8 (Ueda's Duffing equations (21)-(22), the exact equations (11), a rig atlas
over T0 and e: ``sec8_rig.h5``, ``sec8_rig_motion.png``); and ``REPRODUCTION.md`` (with
``claims.json``): one row per claim of sections 4, 5 and 8 and of the figure captions, what
rotorjax produced, and whether it agrees, decided from the computed numbers.

Sizes: the default is the paper's (2000 + 2000 cycles, the 7 x 12 grids, 39 values of r; hours
on a laptop CPU); ``--quick`` coarser grids, fewer r values and cycles (minutes); ``--tiny``
a smoke test. Every stage prints its elapsed time; a stage that fails is reported in the
table and the script exits with status 1 at the end.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
from pathlib import Path

import jax

from rotorjax._setup import setup_jax

setup_jax()  # float64, every core a device, the CLI's compilation cache (ROTORJAX_CACHE)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import rotorjax as rj  # noqa: E402
from rotorjax._analysis.sections import section_dimension  # noqa: E402
from rotorjax._analysis.spectra import spectrum_peaks, trajectory_spectra  # noqa: E402

SPECS = Path(__file__).resolve().parent / "specs"
CASE_26 = dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
CASE_26_INTERNAL = dict(r=3.5, he=0.0, hi=0.05, B0=0.045, B1=0.179)
CASE_28 = dict(r=2.16, he=0.0015, hi=0.002, B0=0.029, B1=0.02)
#: The rig of sections 6-7, eqs. (29) and (31); E of piano wire (not given in the text).
RIG = dict(L=0.3, d=1.2e-3, m=0.4, E=206e9, T0=170.0, e=0.5e-3)
RIG_OMEGA = 115.2
#: The paper's printed numbers of eq. (32) and section 7, with their printed digits.
PAPER_CONVERSION = {
    "r": (2.16, 0.01),
    "B0": (0.029, 0.001),
    "B1": (0.02, 0.01),
    "omega0": (53.3, 0.1),
    "sqrt_mu": (26.177, 0.001),
    "u_per_x": (40.4, 0.1),
    "uprime_per_xdot": (0.351, 0.001),
}
SETTINGS = rj.ClassifierSettings()
DPI = 100

#: Sizes: cycles, grids and r values of each mode.
SIZES = {
    "full": dict(
        atlas_grid=None,
        atlas_cycles=None,
        sweep_values=None,
        sweep_cycles=None,
        case_cycles=(2000, 2000),
        check_cycles=(2000, 2000),
        rig_grid=dict(
            T0=[100.0, 140.0, 170.0, 210.0, 250.0],
            e=[0.2e-3, 0.5e-3, 0.8e-3, 1.1e-3],
            omega=[90.0, 115.2, 140.0],
        ),
        rig_cycles=(2000, 2000),
    ),
    "quick": dict(
        atlas_grid=dict(B0=[0.02, 0.045, 0.07], B1=[0.04, 0.10, 0.16, 0.18, 0.24]),
        atlas_cycles=(500, 500),
        sweep_values=[1.0, 2.5, 3.0, 3.25, 3.5, 3.75, 4.0, 4.25, 4.5, 4.75, 5.25, 6.5, 8.5, 9.25],
        sweep_cycles=(800, 100),
        case_cycles=(800, 1000),
        check_cycles=(500, 500),
        rig_grid=dict(T0=[120.0, 170.0, 250.0], e=[0.1e-3, 0.3e-3, 0.5e-3, 0.8e-3, 1.1e-3]),
        rig_cycles=(500, 500),
    ),
    "tiny": dict(
        atlas_grid=dict(B0=[0.03, 0.045], B1=[0.10, 0.18]),
        atlas_cycles=(100, 100),
        sweep_values=[2.5, 3.0, 3.5, 8.5],
        sweep_cycles=(150, 40),
        case_cycles=(150, 200),
        check_cycles=(100, 100),
        rig_grid=dict(T0=[120.0, 170.0], e=[0.3e-3, 0.8e-3]),
        rig_cycles=(100, 100),
    ),
}

#: Every file the script writes into ``--out`` (the test checks them all).
FIGURES = (
    "fig4a_motion.png",
    "fig4a_lyapunov.png",
    "fig4b_motion.png",
    "fig4b_lyapunov.png",
    "fig4c_motion.png",
    "fig4c_lyapunov.png",
    "fig5_case26_eight_panel.png",
    "fig6_bifurcation.png",
    "fig7_case26_orbits.png",
    "fig8_case26_lyapunov.png",
    "fig9_case28_eight_panel.png",
    "fig10_case28_orbits.png",
    "sec8_rig_motion.png",
)
DATA_FILES = (
    "conversion.json",
    "conversion.md",
    "fig4a.h5",
    "fig4b.h5",
    "fig4c.h5",
    "fig6.h5",
    "cases.h5",
    "sec8_rig.h5",
    "claims.json",
    "REPRODUCTION.md",
)


# ---------------------------------------------------------------------------------------------
# Stages: each returns a dict of measured values (numbers, labels, file names).
# ---------------------------------------------------------------------------------------------


def _save(fig, out: Path, name: str) -> str:
    fig.savefig(out / name, dpi=DPI)
    plt.close(fig)
    return name


def stage_conversion(out: Path, size: dict) -> dict:
    """Eqs. (14), (17) and section 7: the rig of (29), (31) in dimensionless form."""
    rotor = rj.PhysicalRotor(**RIG)
    p = rotor.params(RIG_OMEGA)
    s = rotor.scales(RIG_OMEGA)
    values = {
        "r": float(p.r),
        "B0": float(p.B0),
        "B1": float(p.B1),
        "omega0": float(rotor.omega0),
        "sqrt_mu": math.sqrt(float(rotor.mu)),
        "u_per_x": float(s.u_per_x),
        "uprime_per_xdot": float(s.uprime_per_xdot),
    }
    rows = []
    for k, v in values.items():
        paper, unit = PAPER_CONVERSION[k]
        rows.append(
            dict(
                quantity=k,
                rotorjax=v,
                paper=paper,
                last_digit=unit,
                agrees=abs(v - paper) <= 1.5 * unit,
            )
        )
    data = dict(rig=RIG, omega=RIG_OMEGA, rows=rows)
    (out / "conversion.json").write_text(json.dumps(data, indent=2) + "\n")
    lines = [
        "| quantity | rotorjax | paper (32) / section 7 | within 1.5 units of its last digit |",
        "|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['quantity']} | {row['rotorjax']:.5g} | {row['paper']:g} | "
            f"{'yes' if row['agrees'] else 'no'} |"
        )
    (out / "conversion.md").write_text("\n".join(lines) + "\n")
    return dict(values=values, rows=rows, files=["conversion.json", "conversion.md"])


def _count_labels(ds) -> dict[str, int]:
    labels, counts = np.unique(np.asarray(ds["motion_label"].values).ravel(), return_counts=True)
    return {str(k): int(c) for k, c in zip(labels, counts, strict=True)}


def _atlas_spec(name: str, size: dict) -> dict:
    spec = rj.load_spec(str(SPECS / f"{name}.toml")).to_dict()
    if size["atlas_grid"] is not None:
        spec["grid"].update({k: list(v) for k, v in size["atlas_grid"].items()})
    if size["atlas_cycles"] is not None:
        spec["integration"]["transient_cycles"], spec["integration"]["record_cycles"] = size[
            "atlas_cycles"
        ]
    return spec


def stage_atlas(name: str, out: Path, size: dict) -> dict:
    """One of Figs. 4a-c: the spec of ``scripts/specs``, shrunk in the reduced modes."""
    spec = _atlas_spec(name, size)
    path = out / f"{name}.h5"
    rj.run_atlas(spec, str(path), force=True, quiet=True)
    ds = rj.open_atlas(str(path))
    files = [path.name]
    files.append(_save(rj.plot_motion_map(ds, title=spec.get("title")), out, f"{name}_motion.png"))
    files.append(
        _save(rj.plot_lyapunov_map(ds, title=spec.get("title")), out, f"{name}_lyapunov.png")
    )
    codes = np.asarray(ds["motion"].values).reshape(-1)
    b0 = np.asarray(ds["B0"].broadcast_like(ds["motion"]).transpose(*ds["motion"].dims)).ravel()
    b1 = np.asarray(ds["B1"].broadcast_like(ds["motion"]).transpose(*ds["motion"].dims)).ravel()
    chaotic = [(float(x), float(y)) for x, y, c in zip(b1, b0, codes, strict=True) if c == 5]
    lam = np.asarray(ds["lyapunov"].values)[..., 0]
    return dict(
        counts=_count_labels(ds),
        num_rotors=int(codes.size),
        chaotic_points=chaotic,
        max_lyapunov=float(np.nanmax(lam)),
        cycles=(spec["integration"]["transient_cycles"], spec["integration"]["record_cycles"]),
        files=files,
    )


def _one(tree, i):
    return jax.tree.map(lambda a: a[i] if hasattr(a, "ndim") and a.ndim > 0 else a, tree)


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


def stage_cases(out: Path, size: dict) -> dict:
    """Cases (26) (Figs. 5, 7, 8), (26) with internal damping only, and (28) (Figs. 9, 10),
    in one batched integration with the full Lyapunov spectrum and the spectra."""
    transient, record = size["case_cycles"]
    names = ("case26", "case26_internal", "case28")
    cases = (CASE_26, CASE_26_INTERNAL, CASE_28)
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
    files = ["cases.h5"]
    orders, rms = trajectory_spectra(traj)  # (3, 2, M)
    peaks = np.asarray(spectrum_peaks(orders, rms, num_peaks=5))  # (3, 2, P, 2)
    i_one = int(np.argmin(np.abs(np.asarray(orders) - 1.0)))
    res: dict = {"cycles": (transient, record)}
    for i, name in enumerate(names):
        t = _one(traj, i)
        sec = np.asarray(t.section)
        res[name] = dict(
            label=str(an.labels[i]),
            period=int(an.period[i]),
            exponents=[float(x) for x in np.asarray(an.lyapunov[i])],
            sum_residual=float(an.sum_residual[i]),
            contraction=float(-2 * (cases[i]["he"] + cases[i]["hi"])),
            transient_max=float(an.lyapunov_transient_max[i]),
            dim_uu=float(section_dimension(sec[:, :2])),
            dim_vv=float(section_dimension(sec[:, 2:])),
            dim_uv=float(section_dimension(sec[:, [0, 2]])),
            dim=float(an.dimension[i]),
            peaks_u=[[float(o), float(a)] for o, a in peaks[i, 0] if np.isfinite(o)],
            peaks_v=[[float(o), float(a)] for o, a in peaks[i, 1] if np.isfinite(o)],
            fundamental=[float(np.asarray(rms)[i, j, i_one]) for j in range(2)],
            broadband=[_broadband(orders, np.asarray(rms)[i, j], peaks[i, j]) for j in range(2)],
            status=int(an.status[i]),
        )
    t26, l26, t28 = _one(traj, 0), _one(lyap, 0), _one(traj, 2)
    t = "case (26): r = 3.5, he = 0.05, hi = 0, B0 = 0.045, B1 = 0.179 (cf. Fig. 5)"
    files.append(_save(rj.eight_panel(t26, cycles=20, title=t), out, "fig5_case26_eight_panel.png"))
    t = "case (26): orbits in sequential groups of three cycles (cf. Fig. 7)"
    fig = rj.orbit_plot(t26, cycles=12, per_panel=3, title=t)
    files.append(_save(fig, out, "fig7_case26_orbits.png"))
    t = "case (26): Lyapunov exponents (cf. Fig. 8)"
    files.append(_save(rj.lyapunov_plot(l26, title=t), out, "fig8_case26_lyapunov.png"))
    scales = rj.PhysicalRotor(**RIG).scales(RIG_OMEGA)
    t = (
        "case (28): r = 2.16, he = 0.0015, hi = 0.002, B0 = 0.029, B1 = 0.02 (cf. Fig. 9);"
        f" dimensional axes: the rig at omega = {RIG_OMEGA} rad/s"
    )
    fig = rj.eight_panel(t28, cycles=20, scales=scales, title=t)
    files.append(_save(fig, out, "fig9_case28_eight_panel.png"))
    t = "case (28): orbits and Poincare section in the uv plane (cf. Fig. 10)"
    fig = rj.orbit_plot(t28, cycles=40, scales=scales, title=t)
    files.append(_save(fig, out, "fig10_case28_orbits.png"))
    res["scales"] = dict(
        u_per_x=float(scales.u_per_x), uprime_per_xdot=float(scales.uprime_per_xdot)
    )
    res["files"] = files
    return res


#: Initial states for the Duffing checks (the paper gives none): rest and eight on a grid.
DUFFING_STATES = np.array(
    [[0.0, 0.0, 0.0, 0.0]] + [[0.0, 0.0, v, w] for v in (-1.0, -0.5, 0.5, 1.0) for w in (-0.5, 0.5)]
)


def stage_duffing(out: Path, size: dict) -> dict:
    """Section 4: Ueda's Duffing equations (21)-(22) (model ``high_speed``) at (23), (24), at
    the same B1 with no B0 (eq. (21) alone, by symmetry) and at a high B1 (Ueda's chaos,
    B1 = 7.5, h = 0.05), each from the nine ``DUFFING_STATES``; and the exact equations (11)
    at case (26), from rest, for three values of mu."""
    transient, record = size["check_cycles"]
    rows = {
        "eq23": dict(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.16),
        "eq24": dict(r=3.5, he=0.05, hi=0.0, B0=0.03, B1=0.16),
        "eq21_B1_0.16": dict(r=3.5, he=0.05, hi=0.0, B0=0.0, B1=0.16),
        "eq21_B1_7.5": dict(r=3.5, he=0.05, hi=0.0, B0=0.0, B1=7.5),
    }
    params = rj.Params(**{k: np.array([[c[k]] for c in rows.values()]) for k in CASE_26})
    kw = dict(transient_cycles=transient, record_cycles=record, lyapunov="largest")
    an = rj.analyse("high_speed", params, DUFFING_STATES[None], **kw)  # (4, 9)
    labels = np.asarray(an.labels)
    lam = np.asarray(an.lyapunov)[..., 0]
    res = {}
    for i, k in enumerate(rows):
        names, counts = np.unique(labels[i], return_counts=True)
        res[k] = dict(
            counts={str(a): int(b) for a, b in zip(names, counts, strict=True)},
            num_chaotic=int(np.sum(lam[i] > SETTINGS.chaos_threshold)),
            num_states=int(lam.shape[1]),
            lyapunov=float(np.nanmax(lam[i])),
        )
    mus = [100.0, float(rj.DEFAULT_MU), 5000.0]
    p = rj.Params(**CASE_26, mu=np.array(mus))
    ex = rj.analyse("exact", p, np.zeros((len(mus), 4)), **kw)
    co = rj.analyse("coupled", rj.Params(**CASE_26), np.zeros(4), **kw)
    res["exact"] = [
        dict(mu=m, label=str(ex.labels[i]), lyapunov=float(ex.lyapunov[i, 0]))
        for i, m in enumerate(mus)
    ]
    res["coupled"] = dict(label=str(co.labels), lyapunov=float(co.lyapunov[0]))
    res["cycles"] = (transient, record)
    res["files"] = []
    return res


def stage_fig6(out: Path, size: dict) -> dict:
    """Fig. 6: the sweep of ``scripts/specs/fig6.toml`` along eq. (27)."""
    spec = dict(rj.load_sweep_spec(str(SPECS / "fig6.toml")).data)
    spec = json.loads(json.dumps(spec))
    if size["sweep_values"] is not None:
        spec["sweep"]["values"] = list(size["sweep_values"])
    if size["sweep_cycles"] is not None:
        t, r = size["sweep_cycles"]
        spec["integration"]["transient_cycles"], spec["integration"]["record_cycles"] = t, r
    path = out / "fig6.h5"
    sweep = rj.run_sweep(spec, str(path), force=True)
    fig = rj.plot_bifurcation(sweep)
    name = _save(fig, out, "fig6_bifurcation.png")
    values = np.asarray(sweep.values)
    ds = rj.open_atlas(str(path))  # the HDF5 file reads back
    law = rj.fixed_rotor_path(values, rj.Params(**CASE_26))
    expected = dict(he=0.05 * 3.5 / values, B0=0.045 * (3.5 / values) ** 3, B1=0.179 * 3.5 / values)
    law_err = max(
        float(np.max(np.abs(np.asarray(getattr(law, k)) - v) / np.abs(v)))
        for k, v in expected.items()
    )
    return dict(
        values=[float(v) for v in values],
        ic=list(sweep.ic_names),
        motion=np.asarray(sweep.motion[0]).tolist(),
        period=np.asarray(sweep.period[0]).tolist(),
        lyapunov=np.asarray(sweep.lyapunov[0]).tolist(),
        section=np.asarray(sweep.section[0]),
        record=int(np.asarray(sweep.section).shape[-2]),
        transient=int(sweep.transient_cycles),
        law_rel_error=law_err,
        read_back=list(ds.sizes.items()),
        files=[path.name, name],
    )


def stage_rig(out: Path, size: dict) -> dict:
    """Section 8: the rig of section 7 with the small damping measured there (zeta of order
    1e-3), over the reference tension T0 and the unbalance e (a physical-units atlas)."""
    grid = dict(L=RIG["L"], d=RIG["d"], m=RIG["m"], E=RIG["E"], omega=RIG_OMEGA)
    grid.update(zeta_e=0.0015, zeta_i=0.002)
    grid.update({k: list(v) for k, v in size["rig_grid"].items()})
    transient, record = size["rig_cycles"]
    spec = dict(
        model="coupled",
        title="Section 8: the rig, zeta_e = 0.0015, zeta_i = 0.002, over T0 and e",
        grid=grid,
        initial_conditions=dict(S1=[0.0, 0.0, 0.0, 0.0]),
        integration=dict(transient_cycles=transient, record_cycles=record),
        analysis=dict(lyapunov="largest", max_period=32),
    )
    path = out / "sec8_rig.h5"
    rj.run_atlas(spec, str(path), force=True, quiet=True)
    ds = rj.open_atlas(str(path))
    sel = {"omega": RIG_OMEGA} if "omega" in ds.dims else None
    fig = rj.plot_motion_map(ds, x="e", y="T0", select=sel, title=spec["title"])
    name = _save(fig, out, "sec8_rig_motion.png")
    labels = np.asarray(ds["motion_label"].values)
    t0_axis = list(ds["motion_label"].dims).index("T0")
    qp_t0 = sorted(
        {
            float(ds["T0"].values[idx[t0_axis]])
            for idx in zip(*np.nonzero(labels == "quasi-periodic"), strict=True)
        }
    )
    return dict(
        counts=_count_labels(ds),
        num_rotors=int(labels.size),
        qp_T0=qp_t0,
        cycles=(transient, record),
        files=[path.name, name],
    )


# ---------------------------------------------------------------------------------------------
# The claims: the paper's text, and a check computing a verdict from the stage results.
# ---------------------------------------------------------------------------------------------

AGREES, PARTLY, DISAGREES, ERROR = "agrees", "partly", "disagrees", "stage failed"


def _why(ctx, *, lost_ics: bool = False, close: bool = False, no_ics: bool = False) -> str:
    """The likely reasons for a disagreement, from what the check involved."""
    reasons = []
    if no_ics:
        reasons.append(
            f"initial state not given in the text ({len(DUFFING_STATES)} tried; the chaotic "
            "attractor may need others)"
        )
    if lost_ics:
        reasons.append("initial conditions lost from the text (S2, S3 here were found by a search)")
    if close:
        reasons.append("tolerance: the measured value is near the deciding threshold")
    if ctx["mode"] != "full":
        reasons.append(f"reduced size (--{ctx['mode']}): shorter horizons, coarser grid")
    if not reasons:
        reasons.append(
            "a real disagreement (the paper classified motions by eye from the orbits, sect. 4)"
        )
    return "; ".join(reasons)


def _verdict(ok: bool, ctx, partial: bool = False, **why) -> tuple[str, str]:
    if ok:
        return AGREES, ""
    return (PARTLY if partial else DISAGREES), _why(ctx, **why)


def _fmt_counts(counts: dict) -> str:
    return ", ".join(f"{k}: {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def _periodic(label: str) -> bool:
    return label == "synchronous" or label.startswith("period-") or "transient" in label


def c_conversion(R, ctx):
    rows = R["conversion"]["rows"]
    bad = [r["quantity"] for r in rows if not r["agrees"]]
    text = ", ".join(f"{r['quantity']} = {r['rotorjax']:.5g} (paper {r['paper']:g})" for r in rows)
    v = _verdict(not bad, ctx)
    return text, v[0], v[1] or ("" if not bad else f"outside the last digit: {bad}")


def c_scales(R, ctx):
    s = R["cases"]["scales"]
    ok = abs(s["u_per_x"] - 40.4) <= 0.15 and abs(s["uprime_per_xdot"] - 0.351) <= 0.0015
    text = f"Fig. 9 axes: u/x = {s['u_per_x']:.4g} 1/m, u'/xdot = {s['uprime_per_xdot']:.4g} s/m"
    return (text, *_verdict(ok, ctx))


def _duffing(key):
    def check(R, ctx):
        d = R["duffing"][key]
        lam, n, k = d["lyapunov"], d["num_states"], d["num_chaotic"]
        text = (
            f"chaotic from {k} of {n} initial states ({_fmt_counts(d['counts'])}); "
            f"largest lambda1 = {lam:+.4f} 1/tau"
        )
        close = abs(lam - SETTINGS.chaos_threshold) < 0.005
        return (text, *_verdict(k > 0, ctx, close=close, no_ics=True))

    return check


def c_eq21(R, ctx):
    lo, hi = R["duffing"]["eq21_B1_0.16"], R["duffing"]["eq21_B1_7.5"]
    ok = lo["num_chaotic"] == 0 and hi["num_chaotic"] > 0
    text = (
        f"B1 = 0.16: chaotic from {lo['num_chaotic']} of {lo['num_states']} states "
        f"(largest lambda1 {lo['lyapunov']:+.4f}); B1 = 7.5: from {hi['num_chaotic']} "
        f"(largest lambda1 {hi['lyapunov']:+.4f})"
    )
    return (text, *_verdict(ok, ctx))


def c_grid(R, ctx):
    shape = rj.load_spec(str(SPECS / "fig4a.toml")).shape
    n = int(np.prod(shape))
    run = R["fig4a"]["num_rotors"]
    text = f"spec grid {shape} = {n} rotors per set, 9 sets = {9 * n}; this run: {run} per set"
    return (text, *_verdict(n == 84, ctx))


def c_exact(R, ctx):
    ex, co = R["duffing"]["exact"], R["duffing"]["coupled"]
    text = "; ".join(f"mu = {e['mu']:g}: {e['label']} ({e['lyapunov']:+.4f})" for e in ex)
    text += f"; eq. (18): {co['label']} ({co['lyapunov']:+.4f})"
    chaotic = [e["lyapunov"] > SETTINGS.chaos_threshold for e in ex]
    return (text, *_verdict(all(chaotic), ctx, partial=any(chaotic)))


def _fraction(counts, *labels):
    n = sum(counts.values())
    return sum(v for k, v in counts.items() if k in labels) / n if n else float("nan")


def c_4a_qp(strong: bool):
    def check(R, ctx):
        c = R["fig4a"]["counts"]
        qp = _fraction(c, "quasi-periodic")
        ok = qp > 0.5 if strong else qp >= 0.1
        text = f"quasi-periodic {qp:.0%} of the map ({_fmt_counts(c)})"
        return (text, *_verdict(ok, ctx, partial=qp > 0))

    return check


def c_4a_chaos(R, ctx):
    pts = R["fig4a"]["chaotic_points"]
    if not pts:
        return "no chaotic rotor in the map", *_verdict(False, ctx)
    # distance in grid steps (B1 step 0.02, B0 step 0.01) to (23) or (24)
    targets = [(0.16, 0.045), (0.16, 0.03)]
    d = min(math.hypot((x - a) / 0.02, (y - b) / 0.01) for x, y in pts for a, b in targets)
    text = f"{len(pts)} chaotic rotors; the nearest {d:.1f} grid steps from (23)/(24)"
    return (text, *_verdict(d <= 2.5, ctx))


def c_4b(R, ctx):
    c = R["fig4b"]["counts"]
    periodic = all(_periodic(k) for k in c)
    sync = _fraction(c, "synchronous", "synchronous-after-chaotic-transient")
    text = f"{_fmt_counts(c)}; synchronous {sync:.0%}"
    return (text, *_verdict(periodic and sync > 0.5, ctx, partial=periodic or sync > 0.5))


def c_4c(R, ctx):
    c = R["fig4c"]["counts"]
    chaos = c.get("chaotic", 0)
    qp = _fraction(c, "quasi-periodic")
    per = sum(v for k, v in c.items() if _periodic(k)) / max(1, sum(c.values()))
    text = f"{_fmt_counts(c)}; periodic {per:.0%}, quasi-periodic {qp:.0%}, chaotic {chaos}"
    ok = chaos == 0 and qp <= 0.25 and per >= 0.5
    return (text, *_verdict(ok, ctx, partial=chaos == 0))


def c_4_symbols(R, ctx):
    kinds = {
        "synchronous": "synchronous",
        "period-2": "period-2",
        "period-4": "period-4",
        "period-8": "period-8",
        "synchronous-after-chaotic-transient": "sync after chaotic transient",
        "quasi-periodic": "quasi-periodic",
        "chaotic": "chaotic",
    }
    seen = set()
    for k in ("fig4a", "fig4b", "fig4c"):
        seen |= set(R[k]["counts"])
    missing = [v for k, v in kinds.items() if k not in seen]
    extra = sorted(seen - set(kinds))
    text = f"found: {', '.join(sorted(seen))}" + (
        f"; not found: {', '.join(missing)}" if missing else ""
    )
    if extra:
        text += f" (others: {', '.join(extra)})"
    return (text, *_verdict(not missing, ctx, partial=len(missing) <= 2))


def c_26_chaotic(R, ctx):
    d = R["cases"]["case26"]
    lam = d["exponents"][0]
    text = f"{d['label']}, lambda1 = {lam:+.4f} 1/tau"
    ok = d["label"] == "chaotic"
    return (text, *_verdict(ok, ctx, close=abs(lam - SETTINGS.chaos_threshold) < 0.005))


def c_26_nonperiodic(R, ctx):
    d = R["cases"]["case26"]
    text = f"period of the section: {d['period'] or 'none'} (searched up to 32 cycles)"
    return (text, *_verdict(d["period"] == 0, ctx))


def c_26_window(R, ctx):
    start, stop = 12765.0, 12915.0
    n = (stop - start) / (2 * math.pi)
    first = start / (2 * math.pi)
    ok = abs(n - 20) / 20 <= 0.25 and first >= 2000
    text = f"the window spans {n:.1f} cycles, from cycle {first:.1f}; Fig. 5 here: 20 cycles"
    return text, *(_verdict(ok, ctx) if ok else (PARTLY, "the paper's window is approximate"))


def c_26_projections(R, ctx):
    d = R["cases"]["case26"]
    du, dv = d["dim_uu"], d["dim_vv"]
    ok = 1.1 < dv < 1.95 and abs(du - dv) > 0.05
    text = f"correlation dimension of the section: uu' {du:.2f}, vv' {dv:.2f}"
    return (text, *_verdict(ok, ctx, partial=1.1 < dv < 1.95))


def c_26_broadband(R, ctx):
    b26, b28 = R["cases"]["case26"]["broadband"], R["cases"]["case28"]["broadband"]
    # against the line spectrum of the quasi-periodic case (28), computed the same way
    ok = min(b26) > 0.02 and min(b26) > 10 * max(b28)
    text = (
        f"power away from the 5 main lines: u {b26[0]:.0%}, v {b26[1]:.0%} "
        f"(quasi-periodic case (28): {b28[0]:.1%}, {b28[1]:.1%})"
    )
    return (text, *_verdict(ok, ctx))


def c_fig7(R, ctx):
    d = R["cases"]["case26"]
    text = (
        f"orbits after {R['cases']['cycles'][0]} cycles in groups of three, section points "
        f"numbered; {d['label']}"
    )
    return (text, *_verdict(d["label"] == "chaotic", ctx))


def c_fig8(R, ctx):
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
    return (text, *_verdict(ok, ctx, close=abs(lam[1]) > SETTINGS.chaos_threshold))


def c_26_internal(R, ctx):
    d = R["cases"]["case26_internal"]
    ok = _periodic(d["label"]) and d["exponents"][0] < 0
    text = f"{d['label']}, lambda1 = {d['exponents'][0]:+.4f} 1/tau"
    return (text, *_verdict(ok, ctx))


def c_28_qp(R, ctx):
    d = R["cases"]["case28"]
    lam = d["exponents"][0]
    ok = d["label"] == "quasi-periodic"
    text = f"{d['label']}, lambda1 = {lam:+.5f} 1/tau, section dimension {d['dim']:.2f}"
    return (text, *_verdict(ok, ctx, close=abs(lam) > SETTINGS.quasi_periodic_band * 0.5))


def c_28_half(R, ctx):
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
    return ("; ".join(parts), *_verdict(ok, ctx))


def c_fig10(R, ctx):
    d = R["cases"]["case28"]
    ok = 0.7 < d["dim_uv"] < 1.4
    text = (
        f"uv projection of the section: correlation dimension {d['dim_uv']:.2f} (a closed curve: 1)"
    )
    return (text, *_verdict(ok, ctx))


# --- Fig. 6 -----------------------------------------------------------------------------------


def _f6(R):
    f = R["fig6"]
    return f, np.asarray(f["values"]), {n: i for i, n in enumerate(f["ic"])}


def _label6(f, v, i):
    return rj.motion_label(f["motion"][v][i], f["period"][v][i])


def _same(f, v, a, b, tol=0.05) -> bool:
    """Whether two IC sets reached the same attractor: every recent section point of ``a``
    lies within ``tol`` (relative to the size of ``b``'s section) of ``b``'s points."""
    sa, sb = f["section"][v, a], f["section"][v, b]
    scale = max(float(np.ptp(sb, axis=0).max()), 1e-3 * max(1.0, float(np.abs(sb).max())))
    d = np.min(np.max(np.abs(sa[-16:, None, :] - sb[None, :, :]), axis=-1), axis=1)
    return bool(np.max(d) <= tol * scale + 1e-6)


def _range_check(
    lo, hi, ics, expect, *, lo_open=False, same_as=None, differ_from=None, except_r=()
):
    """A Fig. 6 claim over ``lo <= r <= hi``: each IC set's label satisfies ``expect``."""

    def check(R, ctx):
        f, values, idx = _f6(R)
        sel = [
            k
            for k, r in enumerate(values)
            if (lo < r if lo_open else lo <= r) and r <= hi + 1e-9 and round(r, 4) not in except_r
        ]
        if not sel:
            return (f"no r in [{lo}, {hi}] in this run", "not checked", "reduced r values")
        good, parts = 0, []
        total = 0
        for k in sel:
            for ic in ics:
                total += 1
                lab = _label6(f, k, idx[ic])
                ok = expect(lab)
                if same_as is not None:
                    ok &= _same(f, k, idx[ic], idx[same_as])
                if differ_from is not None:
                    ok &= not _same(f, k, idx[ic], idx[differ_from])
                good += ok
                parts.append(f"r={values[k]:g} {ic}: {lab}{'' if ok else ' (x)'}")
        lost = any(ic in ("S2", "S3") for ic in ics) or same_as in ("S2", "S3")
        text = f"{good}/{total} as stated: " + "; ".join(parts)
        return (text, *_verdict(good == total, ctx, partial=good >= 0.5 * total, lost_ics=lost))

    return check


def _is(label):
    return lambda lab: lab == label


def c_6_r4_segments(R, ctx):
    f, values, idx = _f6(R)
    ks = [k for k, r in enumerate(values) if abs(r - 4.0) < 1e-9]
    if not ks:
        return ("r = 4 not in this run", "not checked", "reduced r values")
    k = ks[0]
    # "Gathering densely on two segments": the widest stretch of the v range that holds at
    # most 5% of the points (a sparse bridge between two dense bands does not fill the gap;
    # the one-band chaos of r = 3.5 reads 11-12% by this measure)
    parts, ok = [], True
    for ic in ("S1", "S2"):
        lab = _label6(f, k, idx[ic])
        v = np.sort(f["section"][k, idx[ic], :, 2])
        m = int(0.05 * len(v))
        gap = float(np.max(v[m + 1 :] - v[: len(v) - m - 1]) / max(np.ptp(v), 1e-12))
        parts.append(f"{ic}: {lab}, widest stretch of v holding <= 5% of the points = {gap:.0%}")
        ok &= lab == "chaotic" and gap > 0.2
    return ("; ".join(parts), *_verdict(ok, ctx, lost_ics=True))


def c_6_r425(R, ctx):
    f, values, idx = _f6(R)
    ks = [k for k, r in enumerate(values) if abs(r - 4.25) < 1e-9]
    if not ks:
        return ("r = 4.25 not in this run", "not checked", "reduced r values")
    k = ks[0]
    p1, p2 = f["period"][k][idx["S1"]], f["period"][k][idx["S2"]]
    text = f"S1: {_label6(f, k, idx['S1'])}, S2: {_label6(f, k, idx['S2'])}"
    return (text, *_verdict(p1 == 2 and p2 == 4, ctx, partial=p1 == 2 or p2 == 4, lost_ics=True))


def c_6_setup(R, ctx):
    f = R["fig6"]
    v = np.asarray(f["values"])
    full = len(v) == 39 and abs(v[0] - 0.5) < 1e-9 and abs(v[-1] - 10) < 1e-9
    ok = full and f["record"] == 200 and f["transient"] == 2000
    text = (
        f"{len(v)} values of r in [{v.min():g}, {v.max():g}], {f['transient']} transient + "
        f"{f['record']} section points, 3 IC sets; eq. (27) law to {f['law_rel_error']:.1e}"
    )
    ok &= f["law_rel_error"] < 1e-12
    return (text, *_verdict(ok, ctx, partial=f["law_rel_error"] < 1e-12))


def c_27(R, ctx):
    e = R["fig6"]["law_rel_error"]
    return (f"fixed_rotor_path vs eq. (27): max relative error {e:.1e}", *_verdict(e < 1e-12, ctx))


# --- Section 8 ---------------------------------------------------------------------------------


def c_rig_no_chaos(R, ctx):
    c = R["rig"]["counts"]
    return (f"{_fmt_counts(c)}", *_verdict(c.get("chaotic", 0) == 0, ctx))


def c_rig_qp(R, ctx):
    t0 = R["rig"]["qp_T0"]
    text = f"quasi-periodic at T0 = {', '.join(f'{x:g}' for x in t0) or 'none'} N"
    return (text, *_verdict(len(t0) >= 2, ctx, partial=len(t0) == 1))


#: (id, where, the paper's claim, the stages it needs, the check, the files it points to)
CLAIMS = [
    (
        "conv-32",
        "§7, eqs. (29)-(32)",
        "The rig (29), (31) gives r = 2.16, B0 = 0.029, B1 = 0.02, "
        "omega0 = 53.3 rad/s; sqrt(mu) = 26.177; u/x = 40.4 1/m, u'/xdot = 0.351 s/m",
        ("conversion",),
        c_conversion,
        ("conversion.md",),
    ),
    (
        "s4-eq23",
        "§4, eq. (23)",
        "Eq. (22) is chaotic for h = 0.05, B0 = 0.045, B1 = 0.16 (no initial state given)",
        ("duffing",),
        _duffing("eq23"),
        (),
    ),
    (
        "s4-eq24",
        "§4, eq. (24)",
        "Eq. (22) is chaotic for h = 0.05, B0 = 0.03, B1 = 0.16 (no initial state given)",
        ("duffing",),
        _duffing("eq24"),
        (),
    ),
    (
        "s4-eq21",
        "§4",
        "Eq. (21) is chaotic only for rather high B1 (Ueda); the B1 of (23)-(24) is small",
        ("duffing",),
        c_eq21,
        (),
    ),
    (
        "s4-grid",
        "§4, eq. (25)",
        "0.02 <= B0 <= 0.08 (step 0.01), 0.02 <= B1 <= 0.24 (step "
        "0.02): 84 integrations per set, 756 in all",
        ("fig4a",),
        c_grid,
        ("fig4a.h5",),
    ),
    (
        "s4-exact",
        "§4",
        "Where (18) is chaotic, the exact equations (11) with different mu give "
        "results not essentially different",
        ("duffing",),
        c_exact,
        (),
    ),
    (
        "s5-4a-qp",
        "§5 (1), Fig. 4a",
        "With hi = 0, he = 0.05 the motion is quasi-periodic",
        ("fig4a",),
        c_4a_qp(True),
        ("fig4a_motion.png",),
    ),
    (
        "s5-4a-chaos",
        "§5 (1), Fig. 4a",
        "Eq. (18) is chaotic for B0, B1 not very different from those making eq. (22) chaotic",
        ("fig4a",),
        c_4a_chaos,
        ("fig4a_motion.png", "fig4a_lyapunov.png"),
    ),
    (
        "s5-26-chaos",
        "§5, eq. (26), Fig. 5",
        "Case (26) is chaotic",
        ("cases",),
        c_26_chaotic,
        ("fig5_case26_eight_panel.png",),
    ),
    (
        "fig5-window",
        "§5, Fig. 5(a, b)",
        "12765 < tau < 12915 is about 20 cycles after the initial 2000",
        (),
        c_26_window,
        ("fig5_case26_eight_panel.png",),
    ),
    (
        "fig5-1",
        "§5, Fig. 5 (1)",
        "5a, 5b: u(tau), v(tau) non-periodic",
        ("cases",),
        c_26_nonperiodic,
        ("fig5_case26_eight_panel.png",),
    ),
    (
        "fig5-2",
        "§5, Fig. 5 (2)",
        "5c, 5d: the apparent chaotic nature of the motions",
        ("cases",),
        c_26_chaotic,
        ("fig5_case26_eight_panel.png",),
    ),
    (
        "fig5-3",
        "§5, Fig. 5 (3)",
        "5e, 5f: the section's vv' projection is fractal, the uu' one of a different shape",
        ("cases",),
        c_26_projections,
        ("fig5_case26_eight_panel.png",),
    ),
    (
        "fig5-4",
        "§5, Fig. 5 (4)",
        "5g, 5h: a broad band with irregular fluctuations of frequency components",
        ("cases",),
        c_26_broadband,
        ("fig5_case26_eight_panel.png",),
    ),
    (
        "fig6-setup",
        "§5, Fig. 6",
        "Bifurcation diagrams for 0.5 <= r <= 10 step 0.25, three IC "
        "sets, 200 points after 2000 cycles, along eq. (27)",
        ("fig6",),
        c_6_setup,
        ("fig6_bifurcation.png", "fig6.h5"),
    ),
    (
        "eq27",
        "§5, eq. (27)",
        "h(r) = 0.05 * 3.5/r, B0(r) = 0.045 (3.5/r)^3, B1(r) = 0.179 * 3.5/r",
        ("fig6",),
        c_27,
        (),
    ),
    (
        "fig6-S3",
        "§5, Fig. 6",
        "With S3 the motion is synchronous for all r but 8.5",
        ("fig6",),
        _range_check(0.5, 10, ("S3",), _is("synchronous"), except_r=(8.5,)),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-S3-8.5",
        "§5, Fig. 6",
        "With S3, r = 8.5 is quasi-periodic",
        ("fig6",),
        _range_check(8.5, 8.5, ("S3",), _is("quasi-periodic")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-low",
        "§5, Fig. 6",
        "For 0.5 <= r <= 2.75, S1 and S2 give the synchronous solutions of S3",
        ("fig6",),
        _range_check(0.5, 2.75, ("S1", "S2"), _is("synchronous"), same_as="S3"),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-r3-S1",
        "§5, Fig. 6",
        "r = 3: S1 is subharmonic with period 2",
        ("fig6",),
        _range_check(3, 3, ("S1",), _is("period-2")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-r3-S2",
        "§5, Fig. 6",
        "r = 3: S2 is synchronous, coinciding with S3",
        ("fig6",),
        _range_check(3, 3, ("S2",), _is("synchronous"), same_as="S3"),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-3.25",
        "§5, Fig. 6",
        "r = 3.25: S1, S2 period 4",
        ("fig6",),
        _range_check(3.25, 3.25, ("S1", "S2"), _is("period-4")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-3.5",
        "§5, Fig. 6",
        "r = 3.5: S1, S2 chaotic",
        ("fig6",),
        _range_check(3.5, 3.5, ("S1", "S2"), _is("chaotic")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-3.75",
        "§5, Fig. 6",
        "r = 3.75: S1, S2 period 8",
        ("fig6",),
        _range_check(3.75, 3.75, ("S1", "S2"), _is("period-8")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-4",
        "§5, Fig. 6",
        "r = 4: S1, S2 chaotic, the v points gathering on two segments",
        ("fig6",),
        c_6_r4_segments,
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-4.25",
        "§5, Fig. 6",
        "r = 4.25: S1 gives a 2-point section, S2 a 4-point one",
        ("fig6",),
        c_6_r425,
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-4.5",
        "§5, Fig. 6",
        "r = 4.5: S1, S2 period 2",
        ("fig6",),
        _range_check(4.5, 4.5, ("S1", "S2"), _is("period-2")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-4.75",
        "§5, Fig. 6",
        "r = 4.75: S1, S2 synchronous",
        ("fig6",),
        _range_check(4.75, 4.75, ("S1", "S2"), _is("synchronous")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-5",
        "§5, Fig. 6",
        "5 <= r <= 5.5: S1, S2 period 3",
        ("fig6",),
        _range_check(5, 5.5, ("S1", "S2"), _is("period-3")),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-qp",
        "§5, Fig. 6",
        "5.75 < r <= 7.75: S1, S2 quasi-periodic",
        ("fig6",),
        _range_check(5.75, 7.75, ("S1", "S2"), _is("quasi-periodic"), lo_open=True),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-S1-high",
        "§5, Fig. 6",
        "8 <= r <= 10: S1 synchronous, distinct from S3's synchronous solutions",
        ("fig6",),
        _range_check(8, 10, ("S1",), _is("synchronous"), differ_from="S3"),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-S2-high",
        "§5, Fig. 6",
        "8 <= r <= 10: S2 quasi-periodic except at 9.25 and 9.5",
        ("fig6",),
        _range_check(8, 10, ("S2",), _is("quasi-periodic"), except_r=(9.25, 9.5)),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-S2-9.25",
        "§5, Fig. 6",
        "r = 9.25, 9.5: S2 synchronous, coinciding with S1",
        ("fig6",),
        _range_check(9.25, 9.5, ("S2",), _is("synchronous"), same_as="S1"),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig6-S2-8.5",
        "§5, Fig. 6",
        "r = 8.5: S2's quasi-periodic response is the same as S3's",
        ("fig6",),
        _range_check(8.5, 8.5, ("S2",), _is("quasi-periodic"), same_as="S3"),
        ("fig6_bifurcation.png",),
    ),
    (
        "fig7",
        "§5, Fig. 7",
        "Chaotic orbits of case (26) in the uv plane after 2000 "
        "revolutions, in sequential groups of three, section points numbered",
        ("cases",),
        c_fig7,
        ("fig7_case26_orbits.png",),
    ),
    (
        "fig8",
        "§5, Fig. 8",
        "The Lyapunov exponents of case (26) (one positive: chaos)",
        ("cases",),
        c_fig8,
        ("fig8_case26_lyapunov.png",),
    ),
    (
        "s5-2-case",
        "§5 (2)",
        "With he = 0, hi = 0.05 and the other values of (26) the motion is periodic",
        ("cases",),
        c_26_internal,
        (),
    ),
    (
        "s5-2-4b",
        "§5 (2), Fig. 4b",
        "With he = 0, hi = 0.05 the motion is always periodic and generally synchronous",
        ("fig4b",),
        c_4b,
        ("fig4b_motion.png",),
    ),
    (
        "s5-3-4c",
        "§5 (3), Fig. 4c",
        "Small damping of either type: generally periodic, at most "
        "quasi-periodic for limited ranges, never chaotic",
        ("fig4c",),
        c_4c,
        ("fig4c_motion.png",),
    ),
    (
        "fig4-symbols",
        "Fig. 4 caption",
        "The kinds of motion: synchronous, period 2, 4, 8, "
        "synchronous after a chaotic transient, quasi-periodic, chaotic",
        ("fig4a", "fig4b", "fig4c"),
        c_4_symbols,
        ("fig4a_motion.png", "fig4b_motion.png", "fig4c_motion.png"),
    ),
    (
        "s5-28-qp",
        "§5 (3), eq. (28), Fig. 9",
        "Case (28) is quasi-periodic",
        ("cases",),
        c_28_qp,
        ("fig9_case28_eight_panel.png",),
    ),
    (
        "fig9-axes",
        "Fig. 9, §7",
        "Fig. 9 carries dimensional axes x, y, t, xdot, ydot of the rig "
        "(u/x = 40.4 1/m, u'/xdot = 0.351 s/m)",
        ("cases",),
        c_scales,
        ("fig9_case28_eight_panel.png",),
    ),
    (
        "fig9-half",
        "Fig. 9 (g, h), §7",
        "A 1/2-order harmonic, stronger than the fundamental, in the theoretical spectra",
        ("cases",),
        c_28_half,
        ("fig9_case28_eight_panel.png",),
    ),
    (
        "fig10",
        "Fig. 10",
        "Orbits of case (28) in the uv plane; the section a closed curve (quasi-periodic)",
        ("cases",),
        c_fig10,
        ("fig10_case28_orbits.png",),
    ),
    (
        "s8-1-often",
        "§8 (1), Fig. 4a",
        "With hi = 0, he = 0.05 the motion is often quasi-periodic",
        ("fig4a",),
        c_4a_qp(False),
        ("fig4a_motion.png",),
    ),
    (
        "s8-1-chaos",
        "§8 (1), Fig. 4a",
        "For B0, B1 near those making (22) chaotic, (18) is chaotic",
        ("fig4a",),
        c_4a_chaos,
        ("fig4a_motion.png",),
    ),
    (
        "s8-2",
        "§8 (2), Fig. 4b",
        "he = 0, hi = 0.05: only periodic, generally synchronous",
        ("fig4b",),
        c_4b,
        ("fig4b_motion.png",),
    ),
    (
        "s8-3",
        "§8 (3), Fig. 4c",
        "Small damping of both origins: generally periodic, at most quasi-periodic, never chaotic",
        ("fig4c",),
        c_4c,
        ("fig4c_motion.png",),
    ),
    (
        "s8-rig-chaos",
        "§8",
        "The small damping of the real system makes chaotic motion "
        "impossible by varying T0 and the unbalance",
        ("rig",),
        c_rig_no_chaos,
        ("sec8_rig_motion.png",),
    ),
    (
        "s8-rig-qp",
        "§8",
        "Quasi-periodic motion for several T0 with relatively small unbalance",
        ("rig",),
        c_rig_qp,
        ("sec8_rig_motion.png",),
    ),
]


def evaluate(results: dict, errors: dict, mode: str) -> list[dict]:
    """Run every claim's check on the stage results; a claim whose stage failed (or whose
    check raised) gets the verdict ``"stage failed"``."""
    ctx = {"mode": mode}
    rows = []
    for cid, where, text, stages, check, files in CLAIMS:
        failed = [s for s in stages if s in errors or s not in results]
        row = dict(id=cid, where=where, claim=text, files=list(files))
        if failed:
            row.update(
                produced=f"stage {', '.join(failed)} failed: {errors.get(failed[0], 'not run')}",
                verdict=ERROR,
                why="",
            )
        else:
            try:
                produced, verdict, why = check(results, ctx)
                row.update(produced=produced, verdict=verdict, why=why)
            except Exception as err:  # a broken check is reported, not fatal
                row.update(produced=f"check failed: {err!r}", verdict=ERROR, why="")
        rows.append(row)
    return rows


def write_report(out: Path, rows: list[dict], timings: dict, errors: dict, mode: str) -> None:
    """``REPRODUCTION.md`` (the table and its summary) and ``claims.json``."""
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    lines = [
        "# Reproduction of the seed paper's theoretical results",
        "",
        f"Made by `python scripts/reproduce_paper.py --out {out.name}"
        + ("" if mode == "full" else f" --{mode}")
        + f"` with rotorjax {rj.__version__}, jax {jax.__version__}, on "
        f"{jax.devices()[0].platform} ({len(jax.devices())} devices). Mode: **{mode}**"
        + ("" if mode == "full" else " (reduced sizes: disagreements are expected)")
        + ".",
        "",
        "Summary: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + f" of {len(rows)}"
        " claims.",
        "",
        "| # | where | the paper says | rotorjax produced | figure / file | verdict | why |",
        "|---|---|---|---|---|---|---|",
    ]

    def esc(s: str) -> str:
        return str(s).replace("|", "\\|").replace("\n", " ")

    for r in rows:
        files = ", ".join(f"`{f}`" for f in r["files"])
        lines.append(
            f"| {r['id']} | {esc(r['where'])} | {esc(r['claim'])} | {esc(r['produced'])} | "
            f"{files} | {r['verdict']} | {esc(r['why'])} |"
        )
    lines += ["", "## Stages", "", "| stage | seconds | result |", "|---|---|---|"]
    for name, sec in timings.items():
        lines.append(f"| {name} | {sec:.1f} | {esc(errors.get(name, 'ok'))} |")
    (out / "REPRODUCTION.md").write_text("\n".join(lines) + "\n")
    (out / "claims.json").write_text(
        json.dumps(dict(mode=mode, rows=rows, timings=timings, errors=errors), indent=2) + "\n"
    )


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items() if not isinstance(v, np.ndarray)}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    return obj


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quick", action="store_true", help="reduced sizes (a few minutes)")
    group.add_argument("--tiny", action="store_true", help="a smoke test (tiny sizes)")
    args = parser.parse_args(argv)
    mode = "quick" if args.quick else "tiny" if args.tiny else "full"
    size = SIZES[mode]
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    stages = [
        ("conversion", lambda: stage_conversion(out, size)),
        ("cases", lambda: stage_cases(out, size)),
        ("duffing", lambda: stage_duffing(out, size)),
        ("fig4a", lambda: stage_atlas("fig4a", out, size)),
        ("fig4b", lambda: stage_atlas("fig4b", out, size)),
        ("fig4c", lambda: stage_atlas("fig4c", out, size)),
        ("rig", lambda: stage_rig(out, size)),
        ("fig6", lambda: stage_fig6(out, size)),
    ]
    results, errors, timings = {}, {}, {}
    t_all = time.perf_counter()
    print(f"reproducing the seed paper into {out} ({mode} sizes)", flush=True)
    for name, run in stages:
        t0 = time.perf_counter()
        print(f"[{time.perf_counter() - t_all:7.1f} s] {name} ...", flush=True)
        try:
            results[name] = run()
        except Exception as err:
            errors[name] = f"{type(err).__name__}: {err}"
            traceback.print_exc()
        timings[name] = time.perf_counter() - t0
        status = "FAILED: " + errors[name] if name in errors else "ok"
        print(f"[{time.perf_counter() - t_all:7.1f} s] {name} {status} ({timings[name]:.1f} s)")
    rows = evaluate(results, errors, mode)
    write_report(out, rows, timings, errors, mode)
    (out / "results.json").write_text(json.dumps(_jsonable(results), indent=1, default=str))
    verdicts = {}
    for r in rows:
        verdicts[r["verdict"]] = verdicts.get(r["verdict"], 0) + 1
    print(f"[{time.perf_counter() - t_all:7.1f} s] wrote {out / 'REPRODUCTION.md'}: {verdicts}")
    if errors:
        print(f"failed stages: {', '.join(errors)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

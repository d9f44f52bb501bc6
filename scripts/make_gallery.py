"""Produce the seed paper's single-rotor figures for its cases (26) and (28).

    python scripts/make_gallery.py --out docs/figures [--quick]

Writes ``case26_eight_panel.png`` (Fig. 5), ``case26_orbit.png`` (Fig. 7),
``case26_lyapunov.png`` (Fig. 8), ``case28_eight_panel.png`` (Fig. 9, with the dimensional
axes of the paper's rig at omega = 115.2 rad/s) and ``case28_orbit.png`` (Fig. 10), from
rest, over the paper's horizon: 2000 transient + 2000 recorded cycles (``--quick``: 200 +
300, for a smoke test). Prints the dominant spectral lines and the Lyapunov exponents.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rotorjax._setup import setup_jax

setup_jax()  # float64, every core a device, the compilation cache

import numpy as np  # noqa: E402

import rotorjax as rj  # noqa: E402
from rotorjax import paper  # noqa: E402
from rotorjax.paper import PAPER_CYCLES, RIG_OMEGA  # noqa: E402

CASE_26 = paper.case("26")
CASE_28 = paper.case("28")
#: The experimental rotor of section 6 of the seed paper; Fig. 9 uses its scales.
RIG = paper.rig()
DPI = 110


def _peaks(name: str, traj) -> None:
    orders, rms = rj.trajectory_spectra(traj)
    peaks = np.asarray(rj.spectrum_peaks(orders, rms, num_peaks=3))
    fundamental = np.asarray(rms)[:, int(np.argmin(np.abs(np.asarray(orders) - 1.0)))]
    for j, axis in enumerate("uv"):
        lines = ", ".join(f"{o:.4g}: {a:.4g}" for o, a in peaks[j] if np.isfinite(o))
        print(f"  {name} spectrum of {axis}: order: rms = {lines} (order 1: {fundamental[j]:.4g})")


def _save(fig, out: Path, name: str) -> None:
    path = out / name
    fig.savefig(path, dpi=DPI)
    print(f"  wrote {path} ({path.stat().st_size / 1024:.0f} kB)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    parser.add_argument("--quick", action="store_true", help="short horizons (smoke test)")
    parser.add_argument("--samples-per-cycle", type=int, default=32)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    transient, record = (200, 300) if args.quick else PAPER_CYCLES
    s = args.samples_per_cycle
    horizon = dict(transient_cycles=transient, record_cycles=record, samples_per_cycle=s)

    t0 = time.perf_counter()
    print(f"case (26), {transient} + {record} cycles, {s} samples per cycle")
    lyap = rj.lyapunov("coupled", CASE_26, **horizon)
    traj = lyap.trajectory
    exps = ", ".join(f"{x:+.4f}" for x in np.asarray(lyap.exponents))
    print(f"  lyapunov exponents [1/tau]: {exps}; sum residual {float(lyap.sum_residual):.2e}")
    _peaks("case26", traj)
    title = "case (26): r = 3.5, he = 0.05, hi = 0, B0 = 0.045, B1 = 0.179 (cf. Fig. 5)"
    _save(rj.eight_panel(traj, cycles=20, title=title), args.out, "case26_eight_panel.png")
    title = "case (26): orbits in sequential groups of three cycles (cf. Fig. 7)"
    _save(rj.orbit_plot(traj, cycles=12, per_panel=3, title=title), args.out, "case26_orbit.png")
    title = "case (26), Lyapunov exponents (cf. Fig. 8)"
    _save(rj.lyapunov_plot(lyap, title=title), args.out, "case26_lyapunov.png")

    print(f"case (28), {transient} + {record} cycles, {s} samples per cycle")
    traj = rj.simulate("coupled", CASE_28, **horizon)
    _peaks("case28", traj)
    scales = RIG.scales(RIG_OMEGA)
    title = (
        "case (28): r = 2.16, he = 0.0015, hi = 0.002, B0 = 0.029, B1 = 0.02 (cf. Fig. 9);"
        f" dimensional axes: the rig at ω = {RIG_OMEGA} rad/s"
    )
    fig = rj.eight_panel(traj, cycles=20, scales=scales, title=title)
    _save(fig, args.out, "case28_eight_panel.png")
    title = "case (28): orbits and Poincaré section in the uv plane (cf. Fig. 10)"
    fig = rj.orbit_plot(traj, cycles=40, scales=scales, title=title)
    _save(fig, args.out, "case28_orbit.png")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Whole ``rotorjax atlas run`` processes against the numba reference (issue 16).

    python scripts/benchmark.py --process-only [--quick] [--out process.json]

Three workloads, each a TOML spec run as ``python -m rotorjax atlas run ... --profile
--json`` in a fresh process: with a cold cache (an empty ``ROTORJAX_CACHE`` folder, as on a
user's first run) and then warm (the same folder), beside the numba reference
(``numba_reference.py``, all cores, its warm time: the second call) on the same rotors and
cycles, and a rerun of the first workload with one parameter value changed (``r``), whose
compile time is the cache hit's. For each rotorjax run: the wall time of the process, its
profile by stage (start-up, trace, compile, loop, analysis, write), its useful (accepted)
steps per second per core in the loop, and the fraction of this CPU's float64 peak that the
flop count of one Tsit5 step of the coupled model implies (:func:`step_flops`,
:func:`cpu_peak`). Benchmarks are not tests.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
RTOL, ATOL = 1e-8, 1e-10

_SPEC = """model = "coupled"
title = "{title}"
[grid]
r = {r}
damping = {{ he = [0.05, 0.0, 0.005], hi = [0.0, 0.05, 0.005] }}
B0 = {{ start = 0.02, stop = 0.08, step = {b0} }}
B1 = {{ start = 0.02, stop = 0.24, step = {b1} }}
[initial_conditions]
S1 = [0.0, 0.0, 0.0, 0.0]
[integration]
transient_cycles = {cycles}
record_cycles = {cycles}
rtol = {rtol}
atol = {atol}
[analysis]
lyapunov = "{lyapunov}"
section_points_kept = 64
max_period = 32
"""

#: name -> (title, B0 step, B1 step, cycles (transient = recorded), lyapunov)
WORKLOADS = {
    "fig4x3": ("Fig. 4 x3 as one spec, 252 rotors, 2000 + 2000 cycles", 0.01, 0.02, 2000, "none"),
    "fig4x3-lyapunov": ("the same, with the largest exponent", 0.01, 0.02, 2000, "largest"),
    "fine": ("3,375 rotors, 300 + 300 cycles", 0.0025, 0.005, 300, "none"),
}


def spec_text(name: str, quick: bool, r: float = 3.5) -> str:
    title, b0, b1, cycles, lyapunov = WORKLOADS[name]
    cycles = max(cycles // 20, 10) if quick else cycles
    return _SPEC.format(
        title=title, r=r, b0=b0, b1=b1, cycles=cycles, rtol=RTOL, atol=ATOL, lyapunov=lyapunov
    )


def _children_cpu() -> float:
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def atlas_process(spec: str, out: str, cache: str) -> dict:
    """One ``rotorjax atlas run`` process: its wall and CPU seconds, profile and report."""
    cmd = [sys.executable, "-m", "rotorjax", "atlas", "run", spec, "--out", out]
    cmd += ["--force", "--quiet", "--json", "--profile"]
    env = {**os.environ, "ROTORJAX_CACHE": cache}
    cpu0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    if proc.returncode != 0:
        return dict(skipped=f"rc {proc.returncode}: {proc.stderr.strip()[-300:]}")
    report = json.loads(proc.stdout)
    import h5py
    import numpy as np

    with h5py.File(out) as f:
        steps = int(np.sum(f["results/num_steps"][()]))
    return dict(wall_s=wall, cpu_s=cpu, profile=report["profile"], steps=steps)


def numba_warm(spec: str) -> dict:
    """The numba reference (all cores) on the rotors of ``spec``, from rest, for its
    transient + recorded cycles: its warm time (the second call) and accepted steps."""
    import numpy as np

    sys.path.insert(0, HERE)
    import numba_reference as nr

    from rotorjax._specs import load_spec
    from rotorjax._studies.atlas import lane_inputs

    if not nr.HAVE_NUMBA:
        return dict(skipped="numba is not installed (pip install numba)")
    s = load_spec(spec)
    p, y0 = lane_inputs(s)
    P = np.stack([np.asarray(getattr(p, k), float) for k in ("r", "he", "hi", "B0", "B1")], 1)
    cycles = s.integration.transient_cycles + s.integration.record_cycles
    nr.simulate_reference(P[:2], y0[:2], 1, rtol=RTOL, atol=ATOL, parallel=True)  # compile
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        out = nr.simulate_reference(P, y0, cycles, rtol=RTOL, atol=ATOL, parallel=True)
        times.append(time.perf_counter() - t0)
    return dict(wall_s=times[-1], steps=int(np.sum(out[1])), rotors=int(P.shape[0]))


def step_flops() -> dict:
    """The floating-point operations of one attempted Tsit5 step of the coupled model, one
    rotor: counted on the jaxpr of the engine's step (``step_lanes``: the 6 new stages of the
    FSAL tableau, the error estimate and norm, the controller). Each add, subtract,
    multiply, divide, negate, max, min, abs, sqrt counts 1 per element (an FMA is 2: XLA
    forms them from a multiply and an add, both counted); ``integer_pow`` x^n counts n - 1;
    exp, log, sin and cos are listed apart (``transcendental``, counted 1 each in ``total``:
    their libm cost, tens of flops each, is not counted, so ``total`` is a lower bound)."""
    import jax
    import jax.numpy as jnp

    import rotorjax as rj
    from rotorjax._engine import init_lanes
    from rotorjax._engine.step import step_lanes, tableau
    from rotorjax._model import get_model

    field = get_model("coupled")
    p = rj.Params(3.5, 0.05, 0.0, 0.05, 0.1).broadcast((1,))
    cfg = rj.Integrator(rtol=RTOL, atol=ATOL)
    lane = init_lanes(field, p, jnp.zeros((1, 4)), cfg)
    fb = jax.vmap(field, in_axes=(0, 1, 0), out_axes=1)
    tab = tableau(cfg.solver)
    jaxpr = jax.make_jaxpr(
        lambda lane: step_lanes(fb, p, tab, cfg, lane, jnp.full(1, 6.28), jnp.full(1, 10))
    )(lane)
    counts = {"arithmetic": 0, "transcendental": 0}
    _count_jaxpr(jaxpr.jaxpr, counts)
    counts["total"] = counts["arithmetic"] + counts["transcendental"]
    return counts


_ARITH = {"add", "sub", "mul", "div", "neg", "max", "min", "abs", "sqrt", "rsqrt", "square"}
_TRANS = {"exp", "log", "sin", "cos", "tan", "pow", "log1p", "expm1"}


def _count_jaxpr(jaxpr, counts) -> None:
    import numpy as np

    for eqn in jaxpr.eqns:
        for sub in eqn.params.values():
            inner = getattr(sub, "jaxpr", None)
            if inner is not None:
                _count_jaxpr(getattr(inner, "jaxpr", inner), counts)
        out = eqn.outvars[0].aval
        if not np.issubdtype(getattr(out, "dtype", np.int32), np.floating):
            continue
        size = int(np.prod(out.shape)) if out.shape else 1
        name = eqn.primitive.name
        if name in _ARITH:
            counts["arithmetic"] += size
        elif name == "integer_pow":
            counts["arithmetic"] += size * max(abs(eqn.params["y"]) - 1, 1)
        elif name in _TRANS:
            counts["transcendental"] += size


def cpu_peak() -> dict:
    """This CPU's float64 peak: cores x GHz x FMA units x doubles per SIMD register x 2
    (an FMA is 2 flops), from ``/proc/cpuinfo`` (its ``cpu MHz``, the base clock: no turbo;
    AVX-512: 8 doubles and 2 FMA units as on the Xeon Scalable parts; AVX2: 4 and 2; else
    2 and 1)."""
    mhz, flags, model = 0.0, set(), ""
    with open("/proc/cpuinfo") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            key = key.strip()
            if key == "cpu MHz" and not mhz:
                mhz = float(value)
            elif key == "flags" and not flags:
                flags = set(value.split())
            elif key == "model name" and not model:
                model = value.strip()
    width, units = (8, 2) if "avx512f" in flags else (4, 2) if "avx2" in flags else (2, 1)
    cores = os.cpu_count() or 1
    gflops = cores * mhz / 1000 * units * width * 2
    return dict(model=model, cores=cores, ghz=mhz / 1000, simd_doubles=width, fma_units=units,
                gflops=gflops)  # fmt: skip


def run_process_rows(quick: bool = False) -> dict:  # one piece: the benchmark's sequence
    """Every row of the table: cold, warm, numba, then the rerun with ``r`` changed."""
    res = dict(flops=step_flops(), peak=cpu_peak(), load_before=os.getloadavg(), rows={})
    with tempfile.TemporaryDirectory() as tmp:
        for name in WORKLOADS:
            spec = os.path.join(tmp, f"{name}.toml")
            with open(spec, "w") as fh:
                fh.write(spec_text(name, quick))
            cache = os.path.join(tmp, f"cache-{name}")  # empty: a user's first run
            out = os.path.join(tmp, f"{name}.h5")
            print(f"  process {name}: cold ...", file=sys.stderr, flush=True)
            row = dict(cold=atlas_process(spec, out, cache))
            print(f"  process {name}: warm ...", file=sys.stderr, flush=True)
            row["warm"] = atlas_process(spec, out, cache)
            if "lyapunov" not in name:
                print(f"  process {name}: numba ...", file=sys.stderr, flush=True)
                row["numba"] = numba_warm(spec)
            if name == "fig4x3":
                changed = os.path.join(tmp, "changed.toml")
                with open(changed, "w") as fh:
                    fh.write(spec_text(name, quick, r=3.6))
                print("  process fig4x3: rerun with r = 3.6 ...", file=sys.stderr, flush=True)
                row["rerun"] = atlas_process(changed, out, cache)
            res["rows"][name] = row
    res["load_after"] = os.getloadavg()
    return res


def _rates(run: dict, flops: int, peak: dict) -> tuple:
    """Useful steps/s per core in the loop, and the fraction of the peak they imply."""
    loop = run["profile"]["stages"]["loop"] if "profile" in run else run["wall_s"]
    per_core = run["steps"] / loop / peak["cores"]
    return per_core, per_core * peak["cores"] * flops / (peak["gflops"] * 1e9)


def print_process(res: dict) -> None:
    """The table of :func:`run_process_rows`."""
    fl, pk = res["flops"], res["peak"]
    print(f"\nwhole `rotorjax atlas run` processes vs numba ({pk['model']}, {pk['cores']} cores; "
          f"load average {res['load_before']} before, {res['load_after']} after)")  # fmt: skip
    head = (f"{'workload':16s} {'numba warm':>10s} {'cold':>7s} {'warm':>7s} {'x numba':>12s} "
            f"{'compile':>13s} {'steps/s/core':>12s} {'% peak':>6s}")  # fmt: skip
    print(head + "\n" + "-" * len(head))
    for name, row in res["rows"].items():
        cold, warm, nb = row["cold"], row["warm"], row.get("numba", {})
        if "skipped" in cold or "skipped" in warm:
            print(f"{name:16s} skipped: {cold.get('skipped') or warm.get('skipped')}")
            continue
        nbs = nb.get("wall_s")
        ratio = f"{nbs / cold['wall_s']:.2f}/{nbs / warm['wall_s']:.2f}" if nbs else "-"
        comp = (f"{cold['profile']['stages']['compile']:.1f}/"
                f"{warm['profile']['stages']['compile']:.2f}")  # fmt: skip
        rate, frac = _rates(warm, fl["total"], pk)
        print(f"{name:16s} {_s(nbs):>10s} {cold['wall_s']:7.1f} {warm['wall_s']:7.1f} "
              f"{ratio:>12s} {comp:>13s} {rate:12.3e} {100 * frac:6.2f}")  # fmt: skip
        if nbs:
            nrate, nfrac = _rates(nb, fl["total"], pk)
            print(f"{'  numba':16s} {'':>10s} {'':>7s} {'':>7s} {'':>12s} {'':>13s} "
                  f"{nrate:12.3e} {100 * nfrac:6.2f}")  # fmt: skip
        if "rerun" in row and "profile" in row["rerun"]:
            pr = row["rerun"]["profile"]
            print(f"{'  rerun, r=3.6':16s} {'':>10s} {'':>7s} {row['rerun']['wall_s']:7.1f} "
                  f"{'':>12s} {pr['stages']['compile']:>13.2f}  (persistent cache: "
                  f"{pr['cache_hits']} hits, {pr['cache_misses']} misses)")  # fmt: skip
    print("(seconds; x numba: numba's warm time / rotorjax's whole process, cold/warm; compile: "
          "the profile's compile stage, cold/warm; steps/s/core: accepted steps per second of "
          "the warm run's loop stage per core; % peak: those steps times "
          f"{fl['total']} flops a step ({fl['arithmetic']} arithmetic + {fl['transcendental']} "
          f"exp/log/sin/cos counted 1 each) over {pk['gflops']:.1f} GFLOP/s = {pk['cores']} "
          f"cores x {pk['ghz']:.2f} GHz x {pk['fma_units']} FMA units x {pk['simd_doubles']} "
          "doubles x 2)")  # fmt: skip
    for name, row in res["rows"].items():
        w = row["warm"]
        if "profile" in w:
            st = ", ".join(f"{k} {v:.2f}" for k, v in w["profile"]["stages"].items())
            print(f"  {name} warm profile (s): {st}")


def _s(x):
    return "-" if x is None else f"{x:.1f}"

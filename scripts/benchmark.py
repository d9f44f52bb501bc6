"""The rotorjax performance benchmark (issue 4): every comparison in one run.

    python scripts/benchmark.py [--quick] [--out results.json] [--no-fig4] [--process]
    python scripts/benchmark.py --process-only [--quick]   # whole processes vs numba

Workload: the 84 rotors of the seed paper's Fig. 4a grid (r = 3.5, he = 0.05, hi = 0,
B0 = 0.02..0.08 step 0.01, B1 = 0.02..0.24 step 0.02), from rest, Tsit5, rtol 1e-8,
atol 1e-10. Rows, each in its own process (so its peak memory is its own):

- rotorjax fused engine on all local devices (compacted, ``Integrator(compaction=3)``), on
  one device, with its default settings (which do not compact a run this short), and its
  diffeqsolve backend;
- a plain ``jax.vmap`` of ``diffrax.diffeqsolve`` with ``SaveAt(ts=2 pi k)``;
- the numba reference (``scripts/numba_reference.py``: same tableau, error norm and
  controller) on one core and on all cores (``prange``); skipped if numba is missing;
- ``scipy.integrate.solve_ivp`` RK45 and DOP853 (a subset of the rotors).

For each: useful (accepted) steps/s, rotor-cycles/s, peak RSS, compile time, and the ratio
of rotorjax's rotor-cycles/s to the row's. Then: agreement of every row on the section points
of the non-chaotic lanes; rotorjax's scaling with the batch (1 -> 10^4 rotors, fewer cycles
at large batch) and with the number of cycles (XLA temporary memory included); the tangent
(Lyapunov, one exponent) workload relative to the plain one; and the wall time of the paper's
three Fig. 4 panels (3 x 84 rotors, 2000 transient + 2000 recorded cycles, classified by the
largest Lyapunov exponent), compile included. Benchmarks are not tests.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time

from rotorjax.paper import CASE_26, FIG4_B0, FIG4_B1, FIG4_DAMPING, grid_axis

HERE = os.path.dirname(os.path.abspath(__file__))

B0_GRID = grid_axis(FIG4_B0)  # Fig. 4, eq. (25)
B1_GRID = grid_axis(FIG4_B1)
PANELS = FIG4_DAMPING  # (he, hi) of Fig. 4a, b, c
R = CASE_26["r"]  # Fig. 4's speed ratio, that of case (26)
RTOL, ATOL = 1e-8, 1e-10
CHAOS_THRESHOLD = 1e-3  # largest exponent (1/tau) above which a rotor counts as chaotic
# Throughput rows run the engine compacted, as its default does for long runs (at least
# rotorjax._engine.chunks.CPU_COMPACT_FROM lanes x cycles per device on a CPU);
# "rotorjax-auto" is the default settings on this short workload (no compaction: it would
# not repay its compile time in one 200-cycle call); the Fig. 4 row uses the defaults.
COMPACTION = 3


def _setup_jax(devices: int | None = None) -> None:
    from rotorjax._setup import add_xla_flags

    add_xla_flags()  # the entry points' XLA flags, as the CLI rows get them
    import jax

    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_num_cpu_devices", devices or os.cpu_count() or 1)


def _grid():
    import numpy as np

    B0, B1 = np.meshgrid(B0_GRID, B1_GRID, indexing="ij")
    return B0.ravel(), B1.ravel()


def _params_rows(he=0.05, hi=0.0):
    import numpy as np

    B0, B1 = _grid()
    n = B0.size
    return np.stack([np.full(n, R), np.full(n, he), np.full(n, hi), B0, B1], axis=1)


def _twice(call, ready):
    """Time ``call()`` twice, ``ready(result)`` waiting for its arrays: ``(the second result,
    the second run's seconds, the compile time: the first run's excess over the second)``."""
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        out = call()
        ready(out)
        times.append(time.perf_counter() - t0)
    return out, times[1], max(times[0] - times[1], 0.0)


def _peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ---------------------------------------------------------------------------------------------
# Rows (each runs in a child process: `benchmark.py --row NAME --cycles C --tmp DIR`)
# ---------------------------------------------------------------------------------------------


def _row_rotorjax(cycles, devices=None, backend="fused", compaction=COMPACTION):
    import numpy as np

    import rotorjax as rj
    from rotorjax._engine.chunks import chunk_lanes
    from rotorjax._engine.trajectory import lockstep_efficiency

    P = _params_rows()
    p = rj.Params(*P.T)
    cfg = rj.Integrator(
        rtol=RTOL, atol=ATOL, devices=devices, backend=backend, compaction=compaction
    )
    tr, run_s, compile_s = _twice(
        lambda: rj.simulate("coupled", p, record_cycles=cycles, integrator=cfg),
        lambda tr: tr.section.block_until_ready(),
    )
    import jax

    ndev = len(jax.devices()) if devices is None else devices
    share = max(chunk_lanes(P.shape[0], None, ndev) // ndev, 1)
    eff = tr.efficiency  # useful / executed lane-steps of the fused loop (NaN: diffeqsolve)
    if not math.isfinite(eff):
        eff = lockstep_efficiency(np.asarray(tr.cycle_steps), share)
    return dict(
        sections=np.asarray(tr.section),
        steps=int(np.sum(tr.num_steps)),
        rejected=int(np.sum(tr.num_rejected)),
        run_s=run_s,
        compile_s=compile_s,
        rotors=P.shape[0],
        lockstep=eff,
        devices=ndev,
    )


def _row_diffrax_vmap(cycles):
    import diffrax
    import jax
    import jax.numpy as jnp
    import numpy as np

    import rotorjax as rj

    P = _params_rows()
    p = rj.Params(*P.T)
    ts = 2 * math.pi * jnp.arange(cycles)

    @jax.jit
    def run(p):
        def one(pp):
            sol = diffrax.diffeqsolve(
                diffrax.ODETerm(lambda t, y, a: rj.coupled(t, y, a)),
                diffrax.Tsit5(),
                t0=0.0,
                t1=2 * math.pi * cycles,
                dt0=None,
                y0=jnp.zeros(4),
                args=pp,
                stepsize_controller=diffrax.PIDController(rtol=RTOL, atol=ATOL),
                saveat=diffrax.SaveAt(ts=ts),
                max_steps=400 * cycles + 1000,
                throw=False,
            )
            return sol.ys, sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"]

        return jax.vmap(one)(p)

    (ys, acc, rej), run_s, compile_s = _twice(
        lambda: run(p.broadcast((P.shape[0],))), lambda out: out[0].block_until_ready()
    )
    acc, rej = np.asarray(acc), np.asarray(rej)
    lanes = acc + rej
    return dict(
        sections=np.asarray(ys),
        steps=int(acc.sum()),
        rejected=int(rej.sum()),
        run_s=run_s,
        compile_s=compile_s,
        rotors=P.shape[0],
        lockstep=float(lanes.sum() / (lanes.max() * lanes.size)),
        devices=1,
    )


def _run_numba(P, cycles, parallel):
    """The numba reference on rotors ``P`` from rest: ``(compile_s, run_s, (sections, accepted,
    rejected))``; the first, one-cycle call compiles. ImportError without numba."""
    import numpy as np

    sys.path.insert(0, HERE)
    import numba_reference as nr

    if not nr.HAVE_NUMBA:
        raise ImportError("numba is not installed")
    y0 = np.zeros((P.shape[0], 4))
    times = []
    for c in (1, cycles):
        t0 = time.perf_counter()
        out = nr.simulate_reference(P, y0, c, rtol=RTOL, atol=ATOL, parallel=parallel)
        times.append(time.perf_counter() - t0)
    return times[0], times[1], out


def _row_numba(cycles, parallel):
    P = _params_rows()
    compile_s, run_s, (sec, acc, rej) = _run_numba(P, cycles, parallel)
    import numba

    return dict(
        sections=sec,
        steps=int(acc.sum()),
        rejected=int(rej.sum()),
        run_s=run_s,
        compile_s=compile_s,
        rotors=P.shape[0],
        lockstep=None,
        devices=numba.get_num_threads() if parallel else 1,
    )


def _row_scipy(cycles, method, n_rotors):
    import numpy as np
    from scipy.integrate import solve_ivp

    sys.path.insert(0, HERE)
    import numba_reference as nr

    rhs_py = nr._coupled_rhs  # the plain-Python form of the reference right-hand side
    P = _params_rows()
    idx = _scipy_lanes(P.shape[0], n_rotors)
    ts = 2 * math.pi * np.arange(cycles)
    per_step = {"RK45": 6, "DOP853": 12}[method]
    secs, steps = [], 0
    t0 = time.perf_counter()
    for i in idx:
        r, he, hi, B0, B1 = P[i]

        def f(t, y, r=r, he=he, hi=hi, B0=B0, B1=B1):
            out = np.empty(4)
            rhs_py(t, y, r, he, hi, B0, B1, out)
            return out

        sol = solve_ivp(
            f, (0.0, 2 * math.pi * cycles), np.zeros(4), method=method, t_eval=ts,
            rtol=RTOL, atol=ATOL,
        )  # fmt: skip
        secs.append(sol.y.T)
        steps += (sol.nfev - 2) // per_step  # attempted steps (accepted + rejected)
    run = time.perf_counter() - t0
    return dict(
        sections=np.array(secs),
        steps=int(steps),
        rejected=None,
        run_s=run,
        compile_s=0.0,
        rotors=len(idx),
        lanes=idx.tolist(),
        lockstep=None,
        devices=1,
    )


def _scipy_lanes(n, k):
    import numpy as np

    return np.linspace(0, n - 1, k).round().astype(int)


def _row_fig4(transient, record):
    import numpy as np

    import rotorjax as rj

    he = np.array([v[0] for v in PANELS.values()])[:, None]
    hi = np.array([v[1] for v in PANELS.values()])[:, None]
    B0, B1 = _grid()
    p = rj.Params(R, he, hi, B0[None, :], B1[None, :])
    t0 = time.perf_counter()
    res = rj.lyapunov(
        "coupled",
        p,
        transient_cycles=transient,
        record_cycles=record,
        num_exponents=1,
        keep_running=False,
        integrator=rj.Integrator(rtol=RTOL, atol=ATOL),
    )
    lam = np.asarray(res.largest)
    wall = time.perf_counter() - t0
    chaotic = {k: int(np.sum(lam[i] > CHAOS_THRESHOLD)) for i, k in enumerate(PANELS)}
    return dict(
        wall_s=wall,
        steps=int(np.sum(res.trajectory.num_steps)),
        chaotic=chaotic,
        max_lambda={k: float(np.nanmax(lam[i])) for i, k in enumerate(PANELS)},
        failed=int(np.sum(np.asarray(res.trajectory.status) != 0)),
    )


ROWS = {
    "rotorjax": lambda a: _row_rotorjax(a.cycles),
    "rotorjax-1dev": lambda a: _row_rotorjax(a.cycles, devices=1),
    "rotorjax-auto": lambda a: _row_rotorjax(a.cycles, compaction=None),
    "rotorjax-diffeqsolve": lambda a: _row_rotorjax(a.cycles, backend="diffeqsolve"),
    "diffrax-vmap": lambda a: _row_diffrax_vmap(a.cycles),
    "numba-1core": lambda a: _row_numba(a.cycles, parallel=False),
    "numba-prange": lambda a: _row_numba(a.cycles, parallel=True),
    "scipy-RK45": lambda a: _row_scipy(a.cycles, "RK45", a.scipy_rotors),
    "scipy-DOP853": lambda a: _row_scipy(a.cycles, "DOP853", a.scipy_rotors),
    "fig4": lambda a: _row_fig4(a.fig4_cycles, a.fig4_cycles),
}


def _child(args) -> int:
    import numpy as np

    _setup_jax()
    try:
        out = ROWS[args.row](args)
    except ImportError as err:
        out = dict(skipped=str(err))
    sections = out.pop("sections", None)
    if sections is not None:
        np.save(os.path.join(args.tmp, f"{args.row}.npy"), sections)
    out["peak_rss_mb"] = _peak_rss_mb()
    with open(os.path.join(args.tmp, f"{args.row}.json"), "w") as fh:
        json.dump(out, fh)
    return 0


def _spawn(row, args, tmp, timeout=1800):
    cmd = [sys.executable, os.path.abspath(__file__), "--row", row, "--tmp", tmp]
    cmd += ["--cycles", str(args.cycles), "--scipy-rotors", str(args.scipy_rotors)]
    cmd += ["--fig4-cycles", str(args.fig4_cycles)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    path = os.path.join(tmp, f"{row}.json")
    if proc.returncode != 0 or not os.path.exists(path):
        return dict(skipped=f"failed (rc {proc.returncode}): {proc.stderr.strip()[-300:]}")
    with open(path) as fh:
        out = json.load(fh)
    out["process_wall_s"] = wall
    return out


# ---------------------------------------------------------------------------------------------
# In-process parts: reference sections, scaling, tangent ratio.
# ---------------------------------------------------------------------------------------------


def _reference_sections(cycles):
    import numpy as np

    import rotorjax as rj

    p = rj.Params(*_params_rows().T)
    tight = rj.simulate(
        "coupled", p, record_cycles=cycles, integrator=rj.Integrator(rtol=1e-12, atol=1e-14)
    )
    return np.asarray(tight.section)


def _random_rotors(n, seed=4):
    import numpy as np

    rng = np.random.default_rng(seed)
    return rng.uniform(0.02, 0.08, n), rng.uniform(0.02, 0.24, n)


def _memory_of_chunk(n, cycles):
    """XLA's temporary and output bytes of one compiled engine chunk of n lanes."""
    import jax
    import jax.numpy as jnp

    import rotorjax as rj
    from rotorjax._engine.chunks import chunk_lanes
    from rotorjax._engine.devices import lane_mesh, mesh_size
    from rotorjax._engine.simulate import _simulate_chunk

    mesh = lane_mesh(None, n)
    size = chunk_lanes(n, None, mesh_size(mesh))
    p = rj.Params(**CASE_26).broadcast((size,))
    cfg = rj.Integrator(rtol=RTOL, atol=ATOL, compaction=COMPACTION)
    fn = jax.jit(lambda p, y: _simulate_chunk(rj.coupled, p, y, 0, cycles, 0, cfg, mesh))
    mem = fn.lower(p, jnp.zeros((size, 4))).compile().memory_analysis()
    if mem is None:
        return None, None
    return int(mem.temp_size_in_bytes), int(mem.output_size_in_bytes)


def _scaling(sizes_cycles):
    import numpy as np

    import rotorjax as rj

    rows = []
    for n, cycles in sizes_cycles:
        B0, B1 = _random_rotors(n)
        p = rj.Params(R, CASE_26["he"], CASE_26["hi"], B0, B1)
        cfg = rj.Integrator(rtol=RTOL, atol=ATOL, compaction=COMPACTION)
        tr, run_s, compile_s = _twice(
            lambda p=p, cfg=cfg, cycles=cycles: rj.simulate(
                "coupled", p, record_cycles=cycles, integrator=cfg
            ),
            lambda tr: tr.section.block_until_ready(),
        )
        temp, out = _memory_of_chunk(n, cycles)
        steps = int(np.sum(tr.num_steps))
        numba_s = _numba_time(
            np.stack([np.full(n, R), np.full(n, CASE_26["he"]), np.zeros(n), B0, B1], 1), cycles
        )
        rows.append(
            dict(
                rotors=n,
                cycles=cycles,
                run_s=run_s,
                compile_s=compile_s,
                steps_per_s=steps / run_s,
                rotor_cycles_per_s=n * cycles / run_s,
                lockstep=tr.efficiency,
                xla_temp_mb=None if temp is None else temp / 2**20,
                xla_out_mb=None if out is None else out / 2**20,
                vs_numba_prange=None if numba_s is None else numba_s / run_s,
            )
        )
    return rows


def _numba_time(P, cycles):
    """Run time of the numba prange reference on rotors ``P`` (None without numba)."""
    try:
        return _run_numba(P, cycles, parallel=True)[1]
    except ImportError:
        return None


def _tangent_ratio(cycles):
    import numpy as np

    import rotorjax as rj

    p = rj.Params(*_params_rows().T)
    cfg = rj.Integrator(rtol=RTOL, atol=ATOL, compaction=COMPACTION)
    out = {}
    for name, call in (
        ("plain", lambda: rj.simulate("coupled", p, record_cycles=cycles, integrator=cfg)),
        (
            "tangent",
            lambda: rj.lyapunov(
                "coupled",
                p,
                record_cycles=cycles,
                num_exponents=1,
                keep_running=False,
                integrator=cfg,
            ),
        ),
    ):
        res, run_s, compile_s = _twice(
            call,
            lambda res, name=name: np.asarray(res.exponents if name == "tangent" else res.section),
        )
        traj = res.trajectory if name == "tangent" else res
        out[name] = dict(
            run_s=run_s,
            compile_s=compile_s,
            steps=int(np.sum(traj.num_steps)),
        )
    out["time_ratio"] = out["tangent"]["run_s"] / out["plain"]["run_s"]
    out["steps_ratio"] = out["tangent"]["steps"] / out["plain"]["steps"]
    return out


def _machine():
    import jax

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return dict(
        cpu=cpu,
        cores=os.cpu_count(),
        jax=jax.__version__,
        devices=[str(d) for d in jax.devices()],
        python=platform.python_version(),
        load_average=load,
    )


# ---------------------------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------------------------


def _fmt(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def _parse(argv):
    """The command line, with the sizes ``--quick`` implies filled in."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a tiny run (under a minute)")
    ap.add_argument("--out", help="write the results as JSON to this file")
    ap.add_argument("--no-fig4", action="store_true", help="skip the Fig. 4 three-panel run")
    ap.add_argument("--no-scaling", action="store_true", help="skip the scaling and tangent parts")
    ap.add_argument(
        "--rows",
        help=f"comma-separated subset of the comparison rows (default: all): {', '.join(ROWS)}",
    )
    ap.add_argument(
        "--process",
        action="store_true",
        help="also time whole `rotorjax atlas run` processes, cold and warm cache, against "
        "numba (scripts/bench_process.py)",
    )
    ap.add_argument("--process-only", action="store_true", help="only that part")
    ap.add_argument("--row", help=argparse.SUPPRESS)
    ap.add_argument("--tmp", help=argparse.SUPPRESS)
    ap.add_argument("--cycles", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--scipy-rotors", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--fig4-cycles", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.cycles is None:
        args.cycles = 10 if args.quick else 200
    if args.scipy_rotors is None:
        args.scipy_rotors = 2 if args.quick else 6
    if args.fig4_cycles is None:
        args.fig4_cycles = 10 if args.quick else 2000
    return args


def _row_names(args) -> list[str]:
    """The comparison rows to run: all (but diffeqsolve in ``--quick``) or ``--rows``, with
    ``rotorjax`` always first among them (the others are compared with it)."""
    names = [n for n in ROWS if n != "fig4"]
    if args.quick:
        names = [n for n in names if n != "rotorjax-diffeqsolve"]
    if args.rows:
        wanted = args.rows.split(",")
        unknown = sorted(set(wanted) - set(ROWS) - {"fig4"})
        if unknown:
            raise SystemExit(f"benchmark: unknown rows {unknown}: choose from {', '.join(ROWS)}")
        names = [n for n in ROWS if n in wanted and n != "fig4"]
        if "rotorjax" not in names:
            names.insert(0, "rotorjax")
    return names


def _compare(names, args, results) -> None:
    """Run each row in its own process, then the agreement of every row with a tight
    reference on the non-chaotic lanes (``max_dev_regular``), then the Fig. 4 row."""
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            print(f"  running {name} ...", file=sys.stderr, flush=True)
            results["rows"][name] = _spawn(name, args, tmp)
        ref = _reference_sections(args.cycles)
        base = np.load(os.path.join(tmp, "rotorjax.npy"))
        dev = np.nanmax(np.abs(base - ref), axis=(1, 2))
        regular = dev < 1e-5  # lanes whose sections are reproducible: not chaotic
        results["regular_lanes"] = int(regular.sum())
        for name in names:
            row = results["rows"][name]
            path = os.path.join(tmp, f"{name}.npy")
            if "skipped" in row or not os.path.exists(path):
                continue
            sec = np.load(path)
            lanes = np.asarray(row.get("lanes", np.arange(ref.shape[0])))
            mask = regular[lanes]
            if mask.any():
                d = np.abs(sec[mask] - ref[lanes][mask])
                row["max_dev_regular"] = float(np.nanmax(d)) if np.isfinite(d).any() else None
            else:
                row["max_dev_regular"] = None
        if not args.no_fig4:
            print("  running fig4 ...", file=sys.stderr, flush=True)
            results["fig4"] = _spawn("fig4", args, tmp)


def _write(path, results) -> None:
    if path:
        with open(path, "w") as fh:
            json.dump(results, fh, indent=2, default=float)


def main(argv=None) -> int:
    """Run the benchmark (or, with the hidden ``--row``, one row in a child process)."""
    args = _parse(argv)
    if args.row:
        return _child(args)

    _setup_jax()
    t_start = time.perf_counter()
    if args.process_only:
        return _process_part(args, dict(machine=_machine(), quick=args.quick))
    results = dict(machine=_machine(), quick=args.quick, cycles=args.cycles, rows={})
    _compare(_row_names(args), args, results)
    sizes = (
        [(1, 10), (10, 10), (100, 5)]
        if args.quick
        else [(1, 100), (10, 100), (100, 100), (1000, 20), (10000, 4)]
    )
    cycles_list = [(84, 5), (84, 20)] if args.quick else [(84, 50), (84, 200), (84, 800)]
    _write(args.out, results)  # keep what is done so far
    if not args.no_scaling:
        print("  scaling ...", file=sys.stderr, flush=True)
        results["scaling_batch"] = _scaling(sizes)
        results["scaling_cycles"] = _scaling(cycles_list)
        print("  tangent ...", file=sys.stderr, flush=True)
        results["tangent"] = _tangent_ratio(5 if args.quick else 100)
    results["total_s"] = time.perf_counter() - t_start

    _print(results)
    _write(args.out, results)
    if args.process:
        _process_part(args, results)
    return 0


def _process_part(args, results) -> int:
    """The whole-process rows (:mod:`bench_process`), printed and written with the rest."""
    sys.path.insert(0, HERE)
    import bench_process

    results["process"] = bench_process.run_process_rows(args.quick)
    bench_process.print_process(results["process"])
    _write(args.out, results)
    return 0


def _print(res):
    m = res["machine"]
    print(f"\nrotorjax benchmark: {m['cpu']}, {m['cores']} cores, jax {m['jax']}, devices "
          f"{len(m['devices'])}, load average {m['load_average']}")  # fmt: skip
    print(f"workload: Fig. 4a grid, {res['cycles']} cycles from rest, Tsit5 rtol {RTOL} "
          f"atol {ATOL}; {res['regular_lanes']} of 84 lanes non-chaotic")  # fmt: skip
    rows = res["rows"]
    base = rows.get("rotorjax", {})
    base_rc = base.get("rotors", 0) * res["cycles"] / base["run_s"] if "run_s" in base else None
    head = (
        f"{'method':22s} {'rotors':>6s} {'useful steps/s':>15s} {'rotor-cyc/s':>12s} "
        f"{'peak MB':>8s} {'compile s':>9s} {'lockstep':>8s} {'rj ratio':>8s} {'max dev':>9s}"
    )
    print(head)
    print("-" * len(head))
    for name, r in rows.items():
        if "skipped" in r:
            print(f"{name:22s} skipped: {r['skipped']}")
            continue
        rc = r["rotors"] * res["cycles"] / r["run_s"]
        ratio = base_rc / rc if base_rc else None
        print(
            f"{name:22s} {r['rotors']:6d} {r['steps'] / r['run_s']:15.3e} {rc:12.4g} "
            f"{r['peak_rss_mb']:8.0f} {r['compile_s']:9.2f} {_fmt(r.get('lockstep'), '.2f'):>8s} "
            f"{_fmt(ratio, '.2f'):>8s} {_fmt(r.get('max_dev_regular'), '.1e'):>9s}"
        )
    print("(useful steps = accepted steps; scipy: attempted steps from nfev; rj ratio = rotorjax "
          "rotor-cycles/s / the row's; max dev = largest section difference on the non-chaotic "
          "lanes from a rtol 1e-12 run)")  # fmt: skip
    for key, title in (("scaling_batch", "batch"), ("scaling_cycles", "cycles")):
        if key not in res:
            continue
        print(f"\nscaling with the {title}:")
        cols = ("rotors", "cycles", "run s", "compile s", "steps/s", "rotor-cyc/s", "lockstep")
        print(
            " ".join(f"{c:>9s}" for c in cols),
            f"{'XLA temp MB':>11s} {'out MB':>7s} {'x numba-prange':>14s}",
        )
        for r in res[key]:
            print(
                f"{r['rotors']:9d} {r['cycles']:9d} {r['run_s']:9.3f} {r['compile_s']:9.2f} "
                f"{r['steps_per_s']:9.3e} {r['rotor_cycles_per_s']:9.4g} {r['lockstep']:9.2f} "
                f"{_fmt(r['xla_temp_mb'], '.3f'):>11s} {_fmt(r['xla_out_mb'], '.3f'):>7s} "
                f"{_fmt(r.get('vs_numba_prange'), '.2f'):>14s}"
            )
    t = res.get("tangent")
    if t:
        print(
            f"\ntangent (lyapunov, 1 exponent) vs plain: time x{t['time_ratio']:.2f}, steps "
            f"x{t['steps_ratio']:.2f} (compile {t['tangent']['compile_s']:.1f} s vs "
            f"{t['plain']['compile_s']:.1f} s)"
        )
    if "fig4" in res:
        f = res["fig4"]
        if "skipped" in f:
            print(f"\nFig. 4 panels: {f['skipped']}")
        else:
            print(f"\nFig. 4 three panels (252 rotors, lyapunov 1 exponent): wall "
                  f"{f['process_wall_s']:.1f} s with process start ({f['wall_s']:.1f} s in the "
                  f"call, compile included), {f['steps']:.3e} steps, chaotic per panel "
                  f"{f['chaotic']}, failed {f['failed']}, peak {f['peak_rss_mb']:.0f} MB"
            )  # fmt: skip
    print(f"\ntotal benchmark time {res['total_s']:.0f} s")


if __name__ == "__main__":
    sys.exit(main())

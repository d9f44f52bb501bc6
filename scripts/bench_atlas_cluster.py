"""Benchmark (not a test): an atlas of N rotors (short horizon) through the local runner and
through a local multi-process Dask cluster (the ``[cluster]`` code path, ``kind = "local"``),
throughput side by side; then the file's bytes per rotor and the reader's peak memory
(``open_atlas(lazy=True)`` + one B0 row, ``atlas info``, ``open_atlas(lazy=False)``; peak
RSS growth over the imports, measured in subprocesses).

    python scripts/bench_atlas_cluster.py --rotors 100000 --workers 2 --out /tmp/bench

Prints one JSON object. The grid is (B0, B1, ic=1) of about ``--rotors`` points, integrated
``--transient`` + ``--record`` forcing cycles with the largest Lyapunov exponent.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

MEASURE = """
import json, sys
import jax; jax.config.update("jax_enable_x64", True)
import dask.array, xarray, rotorjax
from rotorjax._cli import main
def rss():  # peak RSS of this process (VmHWM: reset at exec, unlike ru_maxrss), MiB
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
base = rss()
if sys.argv[2] == "row":  # lazy, whatever the size (files under 256 MiB open eagerly)
    ds = rotorjax.open_atlas(sys.argv[1], lazy=True)
    ds.isel(B0=ds.sizes["B0"] // 2).load()
elif sys.argv[2] == "eager":
    ds = rotorjax.open_atlas(sys.argv[1], lazy=False)
else:
    import contextlib, io
    with contextlib.redirect_stdout(io.StringIO()):
        main(["atlas", "info", sys.argv[1]])
print(json.dumps({"base_mib": round(base, 1), "growth_mib": round(rss() - base, 1)}))
"""


def spec(rotors: int, transient: int, record: int) -> dict:
    side = max(1, int(math.isqrt(rotors)))
    return {
        "model": "coupled",
        "title": f"benchmark, {side * side} rotors",
        "grid": {
            "r": 3.5, "he": 0.05, "hi": 0.0,
            "B0": {"start": 0.02, "stop": 0.08, "num": side},
            "B1": {"start": 0.02, "stop": 0.24, "num": side},
        },
        "initial_conditions": {"S1": [0.0, 0.0, 0.0, 0.0]},
        "integration": {"transient_cycles": transient, "record_cycles": record},
        "analysis": {"lyapunov": "largest", "section_points_kept": 8, "max_period": 4},
    }  # fmt: skip


def reader(path: str, mode: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", MEASURE, path, mode], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rotors", type=int, default=100_000)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--transient", type=int, default=3)
    ap.add_argument("--record", type=int, default=8)
    ap.add_argument("--chunk-size", type=int, default=2048)
    ap.add_argument("--out", default="bench-atlas")
    ap.add_argument("--skip-local", action="store_true")
    args = ap.parse_args()

    import rotorjax

    rotorjax.setup_jax()
    import jax

    os.makedirs(args.out, exist_ok=True)
    s = spec(args.rotors, args.transient, args.record)
    out: dict = {"device": str(jax.devices()[0]), "local_devices": len(jax.local_devices())}
    runs = [("local", None)] if not args.skip_local else []
    runs.append(("cluster", {"kind": "local", "cores": 1, "jobs": args.workers}))
    for name, cluster in runs:
        path = os.path.join(args.out, f"{name}.h5")
        t0 = time.perf_counter()
        report = rotorjax.run_atlas(
            s, path, force=True, quiet=True, chunk_size=args.chunk_size, cluster=cluster
        )
        wall = time.perf_counter() - t0
        out[name] = {
            "rotors": report.num_lanes,
            "chunks": report.num_chunks,
            "wall_s": round(wall, 1),
            "rotors_per_s": round(report.num_lanes / wall, 1),
            "workers": 1 if cluster is None else args.workers,
        }
    path = os.path.join(args.out, "cluster.h5")
    out["bytes_per_rotor"] = round(os.path.getsize(path) / out["cluster"]["rotors"], 1)
    out["reader"] = {mode: reader(path, mode) for mode in ("row", "info", "eager")}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""Where the start-up of a ``rotorjax`` command goes: the imports, module by module.

Runs ``python -X importtime -c "import rotorjax._cli"`` (what every command imports before
it does anything) ``--runs`` times in fresh processes and prints, for the slowest modules,
the median time spent in the module itself (not in what it imports), then the median
whole import. The installed versions of the heaviest dependencies are printed with it.

    python scripts/startup.py            # 5 runs, the 12 slowest modules
    python scripts/startup.py --runs 9 --top 20

This is how the ml_dtypes pin in pyproject.toml was found: ml_dtypes 0.7.0's extension
module took 0.7-0.9 s to load (numpy's ufunc-loop registration), 0.6.0's 4 ms.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import statistics
import subprocess
import sys

TARGET = "import rotorjax._cli"
PACKAGES = ("jax", "jaxlib", "ml_dtypes", "numpy", "equinox", "h5py")


def import_times(target: str = TARGET) -> dict[str, tuple[int, int]]:
    """``{module: (self µs, cumulative µs)}`` of one fresh interpreter importing ``target``."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", target],
        capture_output=True,
        text=True,
        check=True,
    )
    times = {}
    for line in proc.stderr.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, cum_us, name = line[len("import time:") :].split("|")
        times[name.strip()] = (int(self_us), int(cum_us))
    return times


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="fresh processes (default 5)")
    ap.add_argument("--top", type=int, default=12, help="modules shown (default 12)")
    args = ap.parse_args(argv)
    runs = [import_times() for _ in range(args.runs)]
    names = set().union(*runs)
    median_self = {n: statistics.median(r.get(n, (0, 0))[0] for r in runs) for n in names}
    total = statistics.median(r["rotorjax._cli"][1] for r in runs)
    for name, pkg in ((p, p) for p in PACKAGES):
        try:
            print(f"{name:>10} {md.version(pkg)}")
        except md.PackageNotFoundError:
            print(f"{name:>10} (not installed)")
    print(f"\nslowest modules (self time, median of {args.runs} fresh processes):")
    for name in sorted(names, key=median_self.get, reverse=True)[: args.top]:
        print(f"  {median_self[name] / 1e3:8.1f} ms  {name}")
    print(f"\n`{TARGET}` in all: {total / 1e6:.2f} s (median)")


if __name__ == "__main__":
    main()

"""scripts/startup.py: the import cost of a command, module by module."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "startup.py")


def test_startup_lists_the_slowest_imports_and_the_versions():
    proc = subprocess.run(
        [sys.executable, SCRIPT, "--runs", "1", "--top", "3"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert any(line.split()[:1] == ["ml_dtypes"] for line in lines)
    rows = [line for line in lines if " ms  " in line]  # "  75.8 ms  h5py.utils"
    assert len(rows) == 3 and all(float(r.split()[0]) >= 0 for r in rows)
    total = [line for line in lines if line.startswith("`import rotorjax._cli` in all:")]
    assert len(total) == 1 and float(total[0].split()[-3]) > 0

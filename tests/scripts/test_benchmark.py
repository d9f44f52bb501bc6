"""A tiny smoke run of scripts/benchmark.py, and its numba reference against the engine."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPTS = os.path.join(ROOT, "scripts")


@pytest.mark.slow
def test_benchmark_quick_smoke(tmp_path):
    out = tmp_path / "bench.json"
    cmd = [sys.executable, os.path.join(SCRIPTS, "benchmark.py"), "--quick", "--no-fig4"]
    cmd += ["--no-scaling", "--rows", "rotorjax,scipy-RK45", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "useful steps/s" in proc.stdout
    res = json.loads(out.read_text())
    rj_row = res["rows"]["rotorjax"]
    assert rj_row["steps"] > 84 * 10  # at least one step per rotor-cycle
    assert 0 < rj_row["lockstep"] <= 1
    assert res["regular_lanes"] > 0
    sp = res["rows"]["scipy-RK45"]
    # scipy's RK45 agrees with the engine on the non-chaotic lanes, to the tolerance
    assert sp["max_dev_regular"] is not None and sp["max_dev_regular"] < 1e-5


@pytest.mark.slow
def test_numba_reference_takes_the_engines_steps():
    sys.path.insert(0, SCRIPTS)
    try:
        import numba_reference as nr
    finally:
        sys.path.remove(SCRIPTS)
    import rotorjax as rj

    P = np.array([[3.5, 0.05, 0.0, 0.045, 0.179], [3.5, 0.0, 0.05, 0.03, 0.1]])
    y0 = np.array([[0.0, 0.0, 0.0, 0.0], [0.1, 0.0, -0.1, 0.0]])
    # the re-typed right-hand side is eq. (18) as rotorjax writes it
    rng = np.random.default_rng(3)
    for _ in range(5):
        t, y = rng.uniform(0, 7), rng.normal(size=4)
        out = np.empty(4)
        nr._coupled_rhs(t, y, *P[0], out)
        np.testing.assert_allclose(out, rj.coupled(t, y, rj.Params(*P[0])), rtol=1e-14)
    sec, acc, rej = nr.simulate_reference(P, y0, 5)
    tr = rj.simulate("coupled", rj.Params(*P.T), y0, record_cycles=5)
    # same tableau, error norm and controller: the same accepted and rejected steps
    np.testing.assert_array_equal(acc, np.asarray(tr.num_steps))
    np.testing.assert_array_equal(rej, np.asarray(tr.num_rejected))
    np.testing.assert_allclose(sec, np.asarray(tr.section), atol=1e-10)

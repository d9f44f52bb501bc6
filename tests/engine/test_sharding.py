"""Lanes split over several XLA host devices give exactly the one-device results."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rotorjax._engine import Integrator
from rotorjax._engine.chunks import chunk_lanes
from rotorjax._engine.devices import lane_mesh, local_devices, mesh_size, share_targets
from rotorjax._engine.trajectory import lockstep_efficiency

_SCRIPT = textwrap.dedent(
    """
    import jax
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_num_cpu_devices", 2)
    import numpy as np
    import rotorjax as rj
    assert len(jax.devices()) == 2
    # 7 lanes: one device runs 8 (one padded), two devices 8 + 8; chunk_size=3 too.
    p = rj.Params(3.5, 0.05, 0.0, np.linspace(0.02, 0.08, 7), 0.179)
    out = {}
    for d in (1, 2):
        cfg = rj.Integrator(devices=d)
        tr = rj.simulate("coupled", p, transient_cycles=2, record_cycles=4, integrator=cfg)
        ly = rj.lyapunov("coupled", p, transient_cycles=2, record_cycles=4, integrator=cfg,
                         num_exponents=1)
        small = rj.simulate("coupled", p, record_cycles=2,
                            integrator=rj.Integrator(devices=d, chunk_size=3))
        out[d] = [np.asarray(tr.section), np.asarray(tr.num_steps), np.asarray(tr.cycle_steps),
                  np.asarray(ly.exponents), np.asarray(small.section)]
    for a, b in zip(out[1], out[2]):
        assert a.shape == b.shape, (a.shape, b.shape)
        assert np.array_equal(a, b, equal_nan=True), np.max(np.abs(a - b))
    # two shares of a chunk run side by side through one compiled program, not one each
    import logging
    compiled = []
    class Count(logging.Handler):
        def emit(self, record):
            if "XLA compilation of jit(_simulate_chunk)" in record.getMessage():
                compiled.append(record.getMessage())
    log = logging.getLogger("jax._src.dispatch")
    log.addHandler(Count()); log.setLevel(logging.DEBUG)
    p9 = rj.Params(3.5, 0.05, 0.0, np.linspace(0.02, 0.08, 9), 0.179)
    rj.simulate("coupled", p9, record_cycles=3, integrator=rj.Integrator(devices=2))
    assert len(compiled) == 1, compiled
    print("IDENTICAL")
    """
)


@pytest.mark.slow
def test_two_devices_give_identical_results():
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    proc = subprocess.run(
        [sys.executable, "-c", _SCRIPT], capture_output=True, text=True, env=env, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "IDENTICAL" in proc.stdout


def test_cpu_shares_run_on_one_device_and_gpu_shares_on_their_own():
    class Dev:
        def __init__(self, platform, id):
            self.platform, self.id = platform, id

    cpus = [Dev("cpu", 0), Dev("cpu", 1), Dev("cpu", 2)]
    assert share_targets(cpus) == [cpus[0]] * 3  # one compiled program for every thread
    gpus = [Dev("gpu", 0), Dev("gpu", 1)]
    assert share_targets(gpus) == gpus
    assert share_targets([None]) == [None]  # a runner's "no device" stays as it is


def test_one_device_mesh_is_none_and_bad_counts_raise():
    n = len(local_devices())
    assert mesh_size(lane_mesh(1)) == 1
    assert lane_mesh(1) is None
    with pytest.raises(ValueError, match="devices"):
        local_devices(n + 1)
    with pytest.raises(ValueError, match="devices"):
        Integrator(devices=0)
    with pytest.raises(ValueError, match="devices"):
        Integrator(devices=True)


@pytest.mark.parametrize(
    "n,chunk,multiple,expected",
    [
        (7, None, 2, 16),
        (10000, None, 1, 5000),
        (10000, None, 2, 5008),
        (9, None, 1, 16),
        (84, 30, 2, 32),
        (1, 3, 4, 32),  # one rotor too: 8 lanes a device
        (1, None, 1, 8),
    ],
)
def test_chunk_lanes(n, chunk, multiple, expected):
    size = chunk_lanes(n, chunk, multiple)
    assert size == expected
    assert size % (8 * multiple) == 0
    # enough chunks cover the lanes, with less than one chunk of padding
    chunks = -(-n // size)
    assert 0 <= chunks * size - n < size


def test_lockstep_efficiency_counts_waiting_lanes():
    steps = np.array([[10, 10], [10, 30], [20, 20], [20, 20]])
    # all four together: per cycle the slowest lane sets the pace (20 then 30)
    assert lockstep_efficiency(steps) == pytest.approx(140 / (4 * 50))
    # in pairs: (10, 30) then (20, 20)
    assert lockstep_efficiency(steps, 2) == pytest.approx(140 / (2 * 40 + 2 * 40))
    assert lockstep_efficiency(np.full((3, 5), 7)) == 1.0


def test_cycle_steps_sum_to_the_step_counts():
    import rotorjax as rj

    p = rj.Params(3.5, 0.05, 0.0, np.array([0.03, 0.045]), 0.179)
    tr = rj.simulate("coupled", p, record_cycles=3, integrator=Integrator(devices=1))
    total = np.asarray(tr.num_steps) + np.asarray(tr.num_rejected)
    assert tr.cycle_steps.shape == (2, 3)
    np.testing.assert_array_equal(np.asarray(tr.cycle_steps).sum(axis=1), total)

"""The entry points' JAX set-up (:func:`rotorjax.setup_jax`): its XLA flags change how fast
programs compile, never a result."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rotorjax import _setup

_RUN = textwrap.dedent(
    """
    import sys
    import numpy as np
    from rotorjax._setup import setup_jax
    setup_jax(devices=1, cache="0")
    import rotorjax as rj
    p = rj.Params(3.5, 0.05, 0.0, np.linspace(0.02, 0.08, 16), 0.179)
    tr = rj.simulate("coupled", p, transient_cycles=3, record_cycles=6)
    ex = rj.simulate("exact", rj.Params(3.5, 0.05, 0.01, 0.05, np.linspace(0.03, 0.2, 16)),
                     record_cycles=4)
    ly = rj.lyapunov("coupled", p, transient_cycles=2, record_cycles=5)
    np.savez(sys.argv[1], section=tr.section, steps=tr.cycle_steps, exact=ex.section,
             exact_steps=ex.cycle_steps, exponents=ly.exponents)
    """
)


def test_entry_flags_are_added_and_a_users_own_are_kept(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_force_host_platform_device_count=3")
    _setup._xla_cpu_flags()
    flags = os.environ["XLA_FLAGS"].split()
    assert flags[0] == "--xla_force_host_platform_device_count=3"
    assert "--xla_cpu_use_fusion_emitters=false" in flags
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true")
    _setup._xla_cpu_flags()
    assert os.environ["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true"  # the user's


@pytest.mark.slow
def test_entry_flags_change_no_bit(tmp_path):
    """The same runs (two models, a tangent run) with XLA's fusion emitters, as a library
    user gets them, and without, as the entry points set it: bitwise equal."""
    script = tmp_path / "run.py"
    script.write_text(_RUN)
    outs = {}
    for name, flags in (("default", "--xla_cpu_use_fusion_emitters=true"), ("entry", "")):
        env = {**os.environ, "XLA_FLAGS": flags, "JAX_PLATFORMS": "cpu"}
        out = tmp_path / f"{name}.npz"
        done = subprocess.run(
            [sys.executable, str(script), str(out)],
            env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr[-2000:]
        outs[name] = np.load(out)
    for key in outs["default"].files:
        a, b = outs["default"][key], outs["entry"][key]
        assert np.isfinite(a).any(), key
        np.testing.assert_array_equal(a, b, err_msg=key)

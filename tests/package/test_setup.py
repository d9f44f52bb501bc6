"""The entry points' JAX set-up (:func:`rotorjax.setup_jax`): its XLA flags change how fast
programs compile and run, never a result."""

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
    one = rj.lyapunov("coupled", rj.Params(3.5, 0.05, 0.0, 0.045, 0.179), transient_cycles=30,
                      record_cycles=60, num_exponents=1)  # a single rotor: 8 padded lanes
    np.savez(sys.argv[1], section=tr.section, steps=tr.cycle_steps, exact=ex.section,
             exact_steps=ex.cycle_steps, exponents=ly.exponents, one=one.exponents,
             one_final=one.trajectory.final_state)
    """
)


def test_entry_flags_are_added_and_a_users_own_are_kept(monkeypatch):
    monkeypatch.setattr(_setup, "cpu_has_avx512", lambda: False)
    monkeypatch.setenv("XLA_FLAGS", "--xla_force_host_platform_device_count=3")
    _setup.add_xla_flags()
    flags = os.environ["XLA_FLAGS"].split()
    assert flags == [
        "--xla_force_host_platform_device_count=3",
        "--xla_cpu_use_fusion_emitters=false",
    ]
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true")
    _setup.add_xla_flags()
    assert os.environ["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true"  # the user's


def test_wide_vectors_only_where_the_cpu_has_avx512(monkeypatch):
    monkeypatch.setattr(_setup, "cpu_has_avx512", lambda: True)
    monkeypatch.setenv("XLA_FLAGS", "")
    _setup.add_xla_flags()
    flags = os.environ["XLA_FLAGS"].split()
    assert "--xla_cpu_prefer_vector_width=512" in flags
    assert "--xla_cpu_use_fusion_emitters=false" in flags
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_prefer_vector_width=256")
    _setup.add_xla_flags()
    assert "--xla_cpu_prefer_vector_width=512" not in os.environ["XLA_FLAGS"]  # the user's


@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        ("fpu sse2 avx2 fma avx512f avx512dq avx512bw", True),
        ("fpu sse2 avx2 fma avx512_bf16", False),  # an AVX-512 extension named, no AVX-512F
        ("fpu sse2 avx2 fma", False),
    ],
)
def test_avx512_is_read_off_the_cpu_flags(tmp_path, flags, expected):
    info = tmp_path / "cpuinfo"
    info.write_text(f"processor\t: 0\nmodel name\t: Some CPU\nflags\t\t: {flags}\n\n")
    assert _setup.cpu_has_avx512(str(info)) is expected
    assert _setup.cpu_has_avx512(str(tmp_path / "missing")) is False


@pytest.mark.slow
def test_the_command_line_freezes_what_its_imports_made():
    """The command line moves the objects of its imports out of the garbage collector's
    walks (``gc.freeze``) before it runs a command; a library import does not."""
    code = textwrap.dedent(
        """
        import gc, sys
        import rotorjax, rotorjax._cli
        assert gc.get_freeze_count() == 0, "the import froze the heap"
        rotorjax._cli.main(["example"])
        assert gc.get_freeze_count() > 100_000, gc.get_freeze_count()
        print("FROZEN")
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "FROZEN" in proc.stdout


def test_entry_flags_change_no_bit(tmp_path):
    """The same runs (two models, a tangent run, a single rotor's) with XLA's defaults, as a
    library user gets them, and with the flags the entry points may add: no fusion emitters,
    512-bit vectors (forced here, so that a host without AVX-512 checks them too). Bitwise
    equal."""
    script = tmp_path / "run.py"
    script.write_text(_RUN)
    outs = {}
    for name, flags in (
        ("default", "--xla_cpu_use_fusion_emitters=true --xla_cpu_prefer_vector_width=256"),
        ("entry", "--xla_cpu_use_fusion_emitters=false --xla_cpu_prefer_vector_width=512"),
    ):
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


def test_an_empty_compile_cache_entry_left_by_a_kill_is_removed(tmp_path, monkeypatch):
    """JAX writes a cache entry in place and never rewrites one that exists: an empty entry
    (a kill during its write) would be a warning and a recompilation at every run."""
    import jax

    (tmp_path / "jit_f-abc-cache").write_bytes(b"")
    (tmp_path / "jit_g-def-cache").write_bytes(b"compiled")
    (tmp_path / "jit_g-def-atime").write_bytes(b"")
    (tmp_path / "notes.txt").write_bytes(b"")
    set_options = {}
    monkeypatch.setattr(jax.config, "update", lambda k, v: set_options.__setitem__(k, v))
    _setup.setup_jax(cache=str(tmp_path))
    assert set_options["jax_compilation_cache_dir"] == str(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "jit_g-def-atime",
        "jit_g-def-cache",
        "notes.txt",
    ]
    assert _setup.drop_empty_cache_entries(str(tmp_path / "missing")) == 0

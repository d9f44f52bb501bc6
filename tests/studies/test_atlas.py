"""Atlases: lanes and chunks, crash-safe commits, resume (also after kill -9), the reader, CLI."""

import argparse
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import h5py
import jax
import numpy as np
import pytest
from helpers import SPEC, assert_same_results, fake_analyse

from rotorjax._cli import atlas as atlas_cli
from rotorjax._specs.spec import parse_spec
from rotorjax._studies.atlas import (
    atlas_info,
    auto_chunk_size,
    chunk_bounds,
    lane_inputs,
    open_atlas,
    run_atlas,
)
from rotorjax._studies.atlas.file import open_file


class Boom(Exception):
    pass


def failing_chunk(spec, chunk: int, size: int):
    """An analysis that dies (like a crashed job) on chunk number ``chunk`` of ``size``
    lanes, and only once the next chunk is in flight (which then takes a moment longer):
    the chunks in flight when one fails are still committed."""
    params, _ = lane_inputs(parse_spec(spec))
    lanes = np.stack([np.asarray(getattr(params, n)) for n in ("B0", "B1", "he")])
    next_started, failing = threading.Event(), threading.Event()

    def is_chunk(p, k):
        these = np.stack([np.asarray(getattr(p, n)) for n in ("B0", "B1", "he")])
        return np.array_equal(these, lanes[:, k * size : (k + 1) * size])

    def analyse(model, p, y0, **kw):
        if is_chunk(p, chunk):
            assert next_started.wait(timeout=30), "the next chunk never started"
            failing.set()
            raise Boom("killed")
        if is_chunk(p, chunk + 1):  # still computing when the failure is seen
            next_started.set()
            assert failing.wait(timeout=30), "the failing chunk never failed"
            time.sleep(0.2)
        return fake_analyse(model, p, y0, **kw)

    return analyse


def quiet_run(spec, out, **kw):
    kw.setdefault("analyse_fn", fake_analyse)
    return run_atlas(spec, str(out), quiet=True, **kw)


def test_lanes_are_c_order_over_dims():
    spec = parse_spec(SPEC)
    assert spec.dims == ("damping", "B0", "B1", "ic") and spec.shape == (2, 4, 12, 2)
    p, y0 = lane_inputs(spec)
    assert y0.shape == (spec.num_lanes, 4)
    grid = spec.params()
    for lane in (0, 1, 37, 101, spec.num_lanes - 1):
        i, j, k, c = np.unravel_index(lane, spec.shape)
        assert np.asarray(p.B0)[lane] == np.asarray(grid.B0)[i, j, k]
        assert np.asarray(p.he)[lane] == [0.05, 0.0][i]
        assert np.asarray(p.B1)[lane] == spec.axes[2].values[0][k]
        np.testing.assert_array_equal(y0[lane], spec.initial_states()[c])


def test_chunking():
    assert chunk_bounds(10, 4) == [(0, 4), (4, 8), (8, 10)]
    spec = parse_spec(SPEC)
    cs = auto_chunk_size(spec, 2)
    # 192 lanes on 2 devices: one chunk each (halving them again would make them narrow)
    assert 1 <= cs <= spec.num_lanes and len(chunk_bounds(spec.num_lanes, cs)) == 2
    big = parse_spec(
        {
            **SPEC,
            "integration": {"record_cycles": 2000},
            "analysis": {"spectrum": True, "samples_per_cycle": 64},
        }
    )
    per_chunk = auto_chunk_size(big, 1) * 2000 * 65 * 4 * 8
    assert per_chunk <= 512 * 2**20


def test_run_and_read(tmp_path):
    out = tmp_path / "a.h5"
    report = quiet_run(SPEC, out, chunk_size=10)
    assert report.complete and report.computed == 192 and report.num_chunks == 20
    ds = open_atlas(str(out))
    assert ds["motion"].dims == ("damping", "B0", "B1", "ic")
    assert ds.attrs["complete"] and ds.attrs["chunks_done"] == 20
    assert list(ds["he"].values) == [0.05, 0.0] and ds["hi"].dims == ("damping",)
    assert list(ds["ic"].values) == ["S1", "S2"]
    # the stored values are those of the analysis on the grid
    spec = parse_spec(SPEC)
    p, y0 = lane_inputs(spec)
    ref = fake_analyse(
        "coupled", p, y0, transient_cycles=3, record_cycles=12, section_points_kept=8
    )
    np.testing.assert_array_equal(ds["motion"].values.reshape(-1), ref.motion)
    np.testing.assert_array_equal(ds["section"].values.reshape(-1, 8, 4), ref.section)
    np.testing.assert_array_equal(ds["lyapunov"].values.reshape(-1, 1), ref.lyapunov)
    np.testing.assert_array_equal(
        ds["lyapunov_stderr"].values.reshape(-1, 1), ref.lyapunov_stderr
    )  # every exponent is stored with its standard error
    assert ds["section"].dims[-2:] == ("point", "state")
    # selection by parameter value
    point = ds.sel(B0=0.045, B1=0.18, method="nearest").isel(damping=0, ic=0)
    assert float(point["B0"]) == 0.04 and float(point["B1"]) == 0.18
    code = 1 + (4 + 9) % 5
    assert int(point["motion"]) == code and str(point["motion_label"].values) == "quasi-periodic"
    labels = set(ds["motion_label"].values.ravel())
    assert {"synchronous", "chaotic", "period-2"} <= labels
    assert json.loads(ds["motion"].attrs["labels"])["5"] == "chaotic"
    assert "r" in ds and float(ds["r"].max()) == 3.5 and "mu" in ds
    assert ds.attrs["format"] == "rotorjax-atlas" and ds.attrs["jax_version"]
    assert json.loads(ds.attrs["spec"])["grid"]["B0"] == [0.02, 0.04, 0.06, 0.08]


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path):
    full, part = tmp_path / "full.h5", tmp_path / "part.h5"
    quiet_run(SPEC, full, chunk_size=16)
    one_worker = jax.local_devices()[:1]  # two chunks in flight (IN_FLIGHT), no more
    with pytest.raises(Boom):
        run = failing_chunk(SPEC, 4, 16)
        quiet_run(SPEC, part, chunk_size=16, analyse_fn=run, devices=one_worker)
    assert not part.exists()  # the file appears only complete; the run is in its pieces
    done = [1] * 4 + [0, 1] + [0] * 6  # chunk 5, in flight when 4 failed, is committed too
    with open_file(str(part)) as f:
        assert not f.attrs["complete"]
        assert f["done"][:].tolist() == done
    ds = open_atlas(str(part))
    assert not ds.attrs["complete"] and ds.attrs["chunks_done"] == 5
    computed = np.repeat(np.array(done, bool), 16)
    flat = ds["motion_label"].values.reshape(-1)
    assert (flat[computed] != "not computed").all() and (flat[~computed] == "not computed").all()
    assert np.isnan(ds["lyapunov"].values.reshape(-1)[~computed]).all()
    assert not np.isnan(ds["lyapunov"].values.reshape(-1)[computed]).any()
    info = atlas_info(str(part))
    assert (info["chunks_done"], info["rotors_done"], info["complete"]) == (5, 80, False)
    assert sum(info["motion_counts"].values()) == 80
    with pytest.raises(FileExistsError, match="unfinished run of this atlas exists"):
        quiet_run(SPEC, part)
    report = quiet_run(SPEC, part, resume=True)
    assert report.computed == 192 - 80 and report.complete and report.chunk_size == 16
    assert_same_results(full, part)


def test_refusals_force_and_spec_check(tmp_path):
    out = tmp_path / "a.h5"
    quiet_run(SPEC, out, chunk_size=50)
    with pytest.raises(FileExistsError, match="finished atlas exists.*resume=True.*force=True"):
        quiet_run(SPEC, out)
    assert quiet_run(SPEC, out, resume=True).computed == 0
    other = json.loads(json.dumps(SPEC))
    other["grid"]["r"] = 3.0
    with pytest.raises(ValueError, match="stored spec differs"):
        quiet_run(other, out, resume=True)
    with pytest.raises(ValueError, match="chunk size 50"):
        quiet_run(SPEC, out, resume=True, chunk_size=7)
    report = quiet_run(other, out, force=True, chunk_size=7)
    assert report.complete and report.chunk_size == 7
    assert float(open_atlas(str(out))["r"].max()) == 3.0


def test_reader_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.h5"):
        open_atlas(str(tmp_path / "missing.h5"))
    text = tmp_path / "text.h5"
    text.write_text("hello")
    with pytest.raises(ValueError, match="text.h5: not a readable HDF5 file"):
        open_atlas(str(text))
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(ValueError, match="other.h5: not a rotorjax atlas"):
        open_atlas(str(other))
    out = tmp_path / "a.h5"
    quiet_run(SPEC, out, chunk_size=64)
    with h5py.File(out, "r+") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(ValueError, match="a.h5: atlas format version 99"):
        open_atlas(str(out))
    quiet_run(SPEC, out, force=True, chunk_size=64)
    with h5py.File(out, "r+") as f:
        del f["done"]
    with pytest.raises(ValueError, match="a.h5: damaged atlas .*'done'"):
        open_atlas(str(out))
    quiet_run(SPEC, out, force=True, chunk_size=64)
    with h5py.File(out, "r+") as f:
        f.attrs["spec"] = "{not json"
    with pytest.raises(ValueError, match="a.h5: the stored spec cannot be read"):
        open_atlas(str(out))


def test_progress_lines_and_quiet(tmp_path):
    stream = io.StringIO()
    run_atlas(SPEC, str(tmp_path / "a.h5"), chunk_size=64, stream=stream, analyse_fn=fake_analyse)
    lines = stream.getvalue().strip().splitlines()
    assert len(lines) == 3
    # chunks run two at a time and finish in any order: each line counts them and says so
    assert "(3 of 3 done; chunks run 2 at a time, in any order), 192/192 rotors" in lines[-1]
    assert "rotors/s" in lines[0] and "ETA" in lines[0]
    stream = io.StringIO()
    run_atlas(
        SPEC,
        str(tmp_path / "b.h5"),
        chunk_size=64,
        stream=stream,
        quiet=True,
        analyse_fn=fake_analyse,
    )
    assert stream.getvalue() == ""


def _parser():
    parser = argparse.ArgumentParser(prog="rotorjax")
    sub = parser.add_subparsers(dest="command")
    atlas_cli.register(sub)
    return parser


def test_cli_run_info_plot(tmp_path, monkeypatch, capsys):
    import rotorjax._studies.atlas.lanes as lanes_mod

    monkeypatch.setattr(lanes_mod, "_default_analyse", lambda: fake_analyse)
    spec = tmp_path / "s.toml"
    spec.write_text(
        textwrap.dedent("""
        model = "coupled"
        title = "cli test"
        [grid]
        r = 3.5
        damping = { he = [0.05, 0.0], hi = [0.0, 0.05] }
        B0 = [0.02, 0.04]
        B1 = { start = 0.02, stop = 0.08, step = 0.02 }
        [integration]
        transient_cycles = 2
        record_cycles = 4
    """)
    )
    out = tmp_path / "a.h5"
    p = _parser()
    args = p.parse_args(
        ["atlas", "run", str(spec), "--out", str(out), "--quiet", "--chunk-size", "5", "--json"]
    )
    assert args.func(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rotors"] == 16 and summary["complete"] and summary["chunks"] == 4
    with h5py.File(out, "r") as f:
        assert "B1 = { start = 0.02" in f.attrs["spec_source"]
    args = p.parse_args(["atlas", "run", str(spec), "--out", str(out), "--quiet"])
    with pytest.raises(FileExistsError):
        args.func(args)
    args = p.parse_args(["atlas", "info", str(out)])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "cli test" in text and "4/4 chunks, 16/16 rotors, complete" in text
    assert "damping=2 x B0=2 x B1=4 x ic=1" in text
    png = tmp_path / "m.png"
    lpng = tmp_path / "l.png"
    args = p.parse_args(
        [
            "atlas",
            "plot",
            str(out),
            "--x",
            "B1",
            "--y",
            "B0",
            "--select",
            "he=0.05",
            "--out",
            str(png),
            "--lyapunov-out",
            str(lpng),
        ]
    )
    assert args.func(args) == 0
    assert png.stat().st_size > 1000 and lpng.stat().st_size > 1000
    args = p.parse_args(["atlas", "plot", str(out), "--x", "Bz", "--out", str(png), "--force"])
    with pytest.raises(ValueError, match="Bz: not an axis"):
        args.func(args)
    with pytest.raises(SystemExit):
        p.parse_args(["atlas", "run", str(spec), "--out", "x", "--resume", "--force"])
    args = p.parse_args(["atlas", "run", str(spec), "--out", str(out), "--chunk-size", "0"])
    with pytest.raises(ValueError, match="chunk_size must be a positive integer, got 0"):
        args.func(args)


def test_cli_rejects_a_bad_spec_before_work(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text("[grid]\nr = 3.5\nB0 = { start = 0.08, stop = 0.02, step = 0.01 }\n")
    out = tmp_path / "a.h5"
    args = _parser().parse_args(["atlas", "run", str(spec), "--out", str(out), "--quiet"])
    with pytest.raises(ValueError, match="s.toml: grid.B0: descending"):
        args.func(args)
    assert not out.exists()


# ---------------------------------------------------------------------------------------------
# The real thing: a child process killed with SIGKILL mid-run, then resumed.
# ---------------------------------------------------------------------------------------------

REAL_SPEC = """
model = "coupled"
[grid]
r = 3.5
he = 0.05
hi = 0.0
B0 = [0.03, 0.045]
B1 = [0.06, 0.12, 0.179]
[integration]
transient_cycles = 30
record_cycles = 60
[analysis]
lyapunov = "largest"
section_points_kept = 16
max_period = 8
"""

CHILD = """
import sys
import jax
jax.config.update("jax_enable_x64", True)
from rotorjax._studies.atlas import run_atlas
run_atlas(sys.argv[1], sys.argv[2], chunk_size=1)
"""


@pytest.mark.slow
def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    spec = tmp_path / "real.toml"
    spec.write_text(REAL_SPEC)
    part = tmp_path / "killed.h5"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(spec), str(part)],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "JAX_PLATFORMS": "cpu"},
    )
    try:
        for line in child.stderr:
            if "committed" in line:
                os.kill(child.pid, signal.SIGKILL)  # mid-run: the next chunk is in flight
                break
    finally:
        child.wait(timeout=600)
    assert child.returncode == -signal.SIGKILL
    info = atlas_info(str(part))
    assert not info["complete"] and 1 <= info["chunks_done"] < 6
    report = run_atlas(str(spec), str(part), resume=True, quiet=True)
    assert report.complete and report.computed == 6 - info["chunks_done"]
    full = tmp_path / "full.h5"
    run_atlas(str(spec), str(full), chunk_size=1, quiet=True)
    assert_same_results(full, part)
    ds = open_atlas(str(part))
    assert ds.sel(B0=0.045, B1=0.179)["lyapunov"].values.shape == (1, 1)
    assert np.isfinite(ds.sel(B0=0.045, B1=0.179)["lyapunov_stderr"].values).all()


INTERRUPTED = """
import json, os, signal, sys, threading, time
import jax
jax.config.update("jax_enable_x64", True)
from helpers import SPEC, fake_analyse
from rotorjax._studies.atlas import run_atlas
calls, asleep = [], threading.Event()
def analyse(*a, **k):  # the second chunk takes a minute: Ctrl-C comes while it computes
    calls.append(1)
    if len(calls) == 2:
        asleep.set()
        time.sleep(60)
    return fake_analyse(*a, **k)
def interrupt():
    asleep.wait(60)
    time.sleep(0.2)
    interrupt.at = time.monotonic()
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=interrupt, daemon=True).start()
try:
    run_atlas(SPEC, sys.argv[1], chunk_size=16, quiet=True, analyse_fn=analyse)
except KeyboardInterrupt:
    print(json.dumps({"stopped_after": time.monotonic() - interrupt.at}), flush=True)
    os._exit(130)  # as the command does: no wait for the sleeping thread at exit
"""


def test_ctrl_c_stops_at_once_and_the_run_resumes(tmp_path):
    """Ctrl-C (SIGINT) while a chunk computes: the run stops without waiting for the chunks
    in flight (it waited for them, and then dropped them), and resume finishes it."""
    from helpers import ROOT

    part, full = tmp_path / "part.h5", tmp_path / "full.h5"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    child = subprocess.run(
        [sys.executable, "-c", INTERRUPTED, str(part)],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert child.returncode == 130, child.stderr[-2000:]
    assert json.loads(child.stdout)["stopped_after"] < 10  # the chunk in flight sleeps 60 s
    assert not part.exists()
    report = quiet_run(SPEC, part, resume=True)
    assert report.complete
    quiet_run(SPEC, full, chunk_size=16)
    assert_same_results(full, part)


def test_one_thread_per_device_gives_the_same_file(tmp_path):
    import jax

    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    quiet_run(SPEC, one, chunk_size=16)
    device = jax.local_devices()[0]
    report = quiet_run(SPEC, two, chunk_size=16, devices=[device, device])
    assert report.complete
    assert_same_results(one, two)


HIGH_SPEED_SPEC = """
model = "high_speed"
[grid]
r = 3.5
he = 0.05
hi = 0.0
B0 = [0.03, 0.045]
B1 = [0.05, 0.16]
[integration]
transient_cycles = 300
record_cycles = 500
[analysis]
lyapunov = "{mode}"
section_points_kept = 16
"""


@pytest.mark.slow
def test_largest_mode_agrees_with_the_spectrum_on_a_split_model(tmp_path):
    """Eq. (22) is chaotic at (23)-(24) (B1 = 0.16): the one-exponent atlas mode must see the
    v block's positive exponent, like the spectrum's first (the u block is periodic)."""
    ds = {}
    for mode in ("largest", "spectrum"):
        spec = tmp_path / f"{mode}.toml"
        spec.write_text(HIGH_SPEED_SPEC.format(mode=mode))
        run_atlas(str(spec), str(tmp_path / f"{mode}.h5"), quiet=True)
        ds[mode] = open_atlas(str(tmp_path / f"{mode}.h5"))
    one = ds["largest"]["lyapunov"].values[..., 0]
    full = ds["spectrum"]["lyapunov"].values
    assert np.all(np.diff(full, axis=-1) <= 0)  # largest first
    chaotic = full[..., 0] > 0.03
    assert chaotic[:, 1].all()  # B1 = 0.16, both B0: chaotic
    np.testing.assert_allclose(one, full[..., 0], atol=1e-2)
    labels = ds["largest"]["motion_label"].values[..., 0]
    assert (labels[chaotic[..., 0]] == "chaotic").all()
    info = atlas_info(str(tmp_path / "largest.h5"))
    assert info["inconsistent"] is not None and "flag_counts" in info

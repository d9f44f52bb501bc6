"""The atlas's fixed costs: chunks sized from the run's cost, chunks in flight, the profile
of a run (stored, shown, adding up), and the persistent compilation cache across runs."""

import json
import os
import subprocess
import sys
import textwrap
import threading
import time

import h5py
import numpy as np
import pytest
from helpers import ROOT, SPEC, fake_analyse

from rotorjax._cli.atlas import format_info
from rotorjax._io import STAGES
from rotorjax._specs.spec import parse_spec
from rotorjax._studies.atlas import atlas_info, auto_chunk_size, chunk_bounds, run_atlas
from rotorjax._studies.atlas.lanes import CHUNK_WORK, MIN_CHUNK_WIDTH, MIN_CHUNKS
from rotorjax._studies.atlas.runners import IN_FLIGHT, local_runner


def _spec(cycles, lyapunov="largest", B1_step=0.02):
    grid = {**SPEC["grid"], "B1": {"start": 0.02, "stop": 0.24, "step": B1_step}}
    return parse_spec(
        {
            **SPEC,
            "grid": grid,
            "integration": {"transient_cycles": cycles, "record_cycles": cycles},
            "analysis": {"lyapunov": lyapunov, "section_points_kept": 8},
        }
    )


def test_chunks_follow_the_cost_of_a_rotor():
    cheap, long, tangent = _spec(10), _spec(2000, "none"), _spec(2000)
    n = cheap.num_lanes
    assert n < 2 * MIN_CHUNKS * MIN_CHUNK_WIDTH
    # a small grid: one chunk per device (narrower ones would pay the loop's fixed cost)
    assert len(chunk_bounds(n, auto_chunk_size(cheap, 2))) == 2
    wide = _spec(10, B1_step=0.0005)  # a large cheap grid: two chunks per device, still wide
    cs = auto_chunk_size(wide, 2)
    assert len(chunk_bounds(wide.num_lanes, cs)) == 2 * MIN_CHUNKS and cs >= MIN_CHUNK_WIDTH
    # 4000 cycles a rotor: about CHUNK_WORK rotor-cycles a chunk, not a fixed lane count
    fine = _spec(2000, "none", B1_step=0.0005)
    cs = auto_chunk_size(fine, 2)
    assert cs * 4000 <= CHUNK_WORK and 2 * cs * 4000 > CHUNK_WORK
    assert auto_chunk_size(_spec(2000, "largest", 0.0005), 2) < cs  # a tangent costs more
    assert len(chunk_bounds(n, auto_chunk_size(long, 2))) >= MIN_CHUNKS
    assert auto_chunk_size(tangent, 2) <= auto_chunk_size(long, 2)


def test_local_runner_overlaps_chunks_on_one_device():
    spec = parse_spec(SPEC)
    active, peak, lock = [0], [0], threading.Lock()

    def slow(*args, **kw):
        with lock:
            active[0] += 1
            peak[0] = max(peak[0], active[0])
        time.sleep(0.15)
        with lock:
            active[0] -= 1
        return fake_analyse(*args, **kw)

    run = local_runner(spec, 48, slow, devices=[None])
    got = list(run([(i, b) for i, b in enumerate(chunk_bounds(spec.num_lanes, 48))]))
    assert sorted(i for i, _ in got) == [0, 1, 2, 3]
    assert peak[0] == IN_FLIGHT  # the next chunk integrates while one is committed


def test_local_runner_runs_whole_chunks_side_by_side():
    """With at least as many chunks in the atlas as devices, each chunk runs on one worker,
    unsplit (a wider batch a call), also when it is the only one left (a resume); with
    fewer, a chunk is split over all of them."""
    spec = parse_spec(SPEC)
    seen, lock = [], threading.Lock()

    def record(*args, integrator, **kw):
        with lock:
            seen.append(integrator.devices)
        return fake_analyse(*args, integrator=integrator, **kw)

    devices = [None, None]  # two workers (what they are does not matter here)
    bounds = chunk_bounds(spec.num_lanes, 48)
    list(local_runner(spec, 48, record, devices)([(i, b) for i, b in enumerate(bounds)]))
    assert seen == [1] * len(bounds)
    seen.clear()
    list(local_runner(spec, 48, record, devices)([(3, bounds[3])]))
    assert seen == [1]  # the last chunk of four, resumed: as the others ran
    seen.clear()
    lone = chunk_bounds(spec.num_lanes, spec.num_lanes)
    list(local_runner(spec, spec.num_lanes, record, devices)([(0, lone[0])]))
    assert seen == [None]  # an atlas of one chunk: split over every device


_RESUME_ON_TWO_DEVICES = textwrap.dedent(
    """
    import json, sys
    import jax
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_num_cpu_devices", 2)
    import rotorjax as rj
    from rotorjax.interactive import compilations
    assert len(jax.devices()) == 2
    spec = json.loads(sys.argv[1])
    out = sys.argv[2]
    calls = []
    def failing_third(*args, **kw):  # the third chunk fails: the first two are committed
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("chunk lost")
        return rj.analyse(*args, **kw)
    try:  # three chunks, two at a time
        rj.run_atlas(spec, out, chunk_size=int(sys.argv[3]), quiet=True, analyse_fn=failing_third)
    except RuntimeError:
        pass
    info = rj.atlas_info(out)
    assert (info["chunks_done"], info["num_chunks"]) == (2, 3), info
    n = compilations()
    rj.run_atlas(spec, out, resume=True, quiet=True)
    print("NEW_PROGRAMS", compilations() - n)
    # a smaller grid in one chunk of the same width on the first device alone (as the atlas
    # explorer runs a zoom): the same program, the call unplaced like the atlas's workers
    spec["grid"]["B1"] = {"start": 0.02, "stop": 0.08, "step": 0.02}
    n = compilations()
    rj.run_atlas(spec, out + ".zoom.h5", chunk_size=int(sys.argv[3]), quiet=True,
                 devices=jax.devices()[:1])
    print("ZOOM_PROGRAMS", compilations() - n)
    """
)


@pytest.mark.slow
def test_a_resume_with_one_chunk_left_compiles_nothing_on_two_devices(tmp_path):
    """The chunk left to a resume runs whole on one worker, as the others did: through the
    program they compiled (it was split over both devices, a program of its own). A run on
    the first device alone reuses it too (it was placed otherwise, another cache entry)."""
    spec = {**SPEC, "grid": {**SPEC["grid"], "damping": {"he": [0.05], "hi": [0.0]}}}
    # no tolerance check: which lanes it reruns, and so whether its tighter programs are
    # compiled yet, depends on the data; the reuse of the run's own programs is checked here
    spec = {
        **spec,
        "analysis": {"section_points_kept": 8, "lyapunov": "none", "tolerance_check": 0},
    }
    n = parse_spec(spec).num_lanes
    size = -(-n // 3)
    assert len(chunk_bounds(n, size)) == 3
    env = dict(os.environ, JAX_PLATFORMS="cpu", ROTORJAX_CACHE="0")
    args = [json.dumps(spec), str(tmp_path / "a.h5"), str(size)]
    proc = subprocess.run(
        [sys.executable, "-c", _RESUME_ON_TWO_DEVICES, *args],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "NEW_PROGRAMS 0" in proc.stdout, proc.stdout
    assert "ZOOM_PROGRAMS 0" in proc.stdout, proc.stdout


def test_profile_is_stored_shown_and_adds_up(tmp_path):
    out = str(tmp_path / "a.h5")
    t0 = time.time()
    report = run_atlas(SPEC, out, quiet=True, chunk_size=48, analyse_fn=fake_analyse, started=t0)
    wall = time.time() - t0
    prof = report.profile
    assert list(prof["stages"]) == list(STAGES)
    assert abs(sum(prof["stages"].values()) - prof["total"]) < 1e-3
    assert 0.8 * wall <= prof["total"] <= wall + 1e-3
    assert prof["stages"]["analysis"] > 0 and prof["stages"]["write"] > 0
    with h5py.File(out) as f:
        stored = json.loads(f.attrs["profile"])
    assert list(stored["stages"]) == list(STAGES)
    info = atlas_info(out)
    assert info["profile"] == stored
    assert "profile of the run that finished it" in format_info(info)


def test_profile_does_not_change_results(tmp_path):
    """A profile is only a clock: the same run with and without an outer profile running
    (the spans of the engine are no-ops without one) gives the same bits."""
    import rotorjax as rj
    from rotorjax._io import Profile

    p = rj.Params(3.5, 0.05, 0.0, np.linspace(0.02, 0.08, 5), 0.1)
    plain = rj.simulate("coupled", p, record_cycles=3)
    with Profile() as prof:
        timed = rj.simulate("coupled", p, record_cycles=3)
    np.testing.assert_array_equal(np.asarray(plain.section), np.asarray(timed.section))
    np.testing.assert_array_equal(np.asarray(plain.cycle_steps), np.asarray(timed.cycle_steps))
    assert prof.summary()["stages"]["loop"] > 0


_RUN = textwrap.dedent(
    """
    import json, sys
    from rotorjax._setup import setup_jax
    setup_jax(devices=1)
    import rotorjax as rj
    from helpers import SPEC
    step, he, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
    spec = {**SPEC, "grid": {**SPEC["grid"], "damping": {"he": [he, 0.0], "hi": [0.0, 0.05]},
            "B1": {"start": 0.02, "stop": 0.24, "step": step}},
            "integration": {"transient_cycles": 2, "record_cycles": 12},
            "analysis": {"lyapunov": "none", "section_points_kept": 8,
                         "tolerance_check": 0}}  # its reruns compile by the data
    # two chunks of half the grid each (96 or 88 rotors: one bucket); a resume takes the file's
    from rotorjax._specs.spec import parse_spec
    halves = -(-parse_spec(spec).num_lanes // 2)
    kw = {"resume": True} if len(sys.argv) > 4 else {"force": True, "chunk_size": halves}
    if len(sys.argv) > 4 and sys.argv[4] == "half":
        class Stop(Exception): pass
        calls = []
        def dies(*a, **k):  # the second chunk to start dies at once; the first, in flight,
            calls.append(1)  # is still committed
            if len(calls) > 1:
                raise Stop
            return rj.analyse(*a, **k)
        try:
            rj.run_atlas(spec, out, quiet=True, analyse_fn=dies, force=True, chunk_size=halves)
        except Stop:
            pass
        print(json.dumps({"cache_misses": -1}))
    else:
        report = rj.run_atlas(spec, out, quiet=True, **kw)
        print(json.dumps(report.profile))
    """
)


@pytest.mark.slow
def test_persistent_cache_hits_across_runs(tmp_path):
    """After one run, the persistent cache serves a rerun with other parameter values, a
    grid of another size in the same bucket, and a resume: no compilation misses the cache."""
    script = tmp_path / "run.py"
    script.write_text(_RUN)
    env = {**os.environ, "ROTORJAX_CACHE": str(tmp_path / "cache")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(ROOT / "tests"), env.get("PYTHONPATH", "")])

    def run(*args):
        done = subprocess.run(
            [sys.executable, str(script), *map(str, args)],
            env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr[-2000:]
        return json.loads(done.stdout.strip().splitlines()[-1])

    first = run(0.02, 0.05, tmp_path / "a.h5")
    assert first["cache_misses"] > 0
    other = run(0.02, 0.04, tmp_path / "b.h5")  # another damping value
    assert other["cache_misses"] == 0 and other["cache_hits"] > 0
    # 11 B1 values, not 12: chunks of 88 rotors, not 96, in the same bucket (96)
    other_size = run(0.022, 0.05, tmp_path / "c.h5")
    assert other_size["cache_misses"] == 0 and other_size["cache_hits"] > 0
    run(0.02, 0.03, tmp_path / "d.h5", "half")  # one chunk committed, then killed
    assert not (tmp_path / "d.h5").exists() and (tmp_path / "d.h5.parts").is_dir()
    resumed = run(0.02, 0.03, tmp_path / "d.h5", "resume")
    assert resumed["cache_misses"] == 0 and resumed["cache_hits"] > 0

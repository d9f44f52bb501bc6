"""Widths: device shares rounded to buckets (one program for nearby batch sizes, padding
that changes no bit) and the lane plan of a device kind (a GPU's path, checked on the CPU)."""

import os
import pathlib
import subprocess
import sys
from types import SimpleNamespace

import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax._engine.chunks import (
    CPU_MIN_STAGE,
    LANE_ALIGN,
    bucket_width,
    chunk_lanes,
    device_lane_plan,
    lane_plan,
)
from rotorjax._engine.loop import MIN_STAGE, stage_sizes


def test_buckets_are_few_aligned_and_tight():
    widths = [bucket_width(s) for s in range(1, 5000)]
    assert all(w >= s and w % LANE_ALIGN == 0 for s, w in zip(range(1, 5000), widths, strict=True))
    assert all(w <= 1.25 * s + LANE_ALIGN for s, w in zip(range(1, 5000), widths, strict=True))
    assert widths == sorted(widths)  # monotone
    assert bucket_width(844) == bucket_width(880) == 896  # nearby shares, one bucket
    assert len(set(widths[64:])) < len(range(64, 5000)) // 40  # few programs in all
    assert [bucket_width(s) for s in (8, 16, 64, 1024)] == [8, 16, 64, 1024]
    # the plain rounding is kept where no bucket is asked for
    assert chunk_lanes(66, None, 1) == 72 and chunk_lanes(66, None, 1, bucket=True) == 80


def test_bucket_padding_changes_no_bit():
    """66 rotors run on 80 lanes (bucket) give the bits of the same rotors run on 72."""
    B0 = np.linspace(0.02, 0.08, 66)
    p = rj.Params(3.5, 0.05, 0.0, B0, 0.1)
    cfg = rj.Integrator(devices=1, compaction=2)
    tr = rj.simulate("coupled", p, transient_cycles=20, record_cycles=20, integrator=cfg)
    ref = rj.simulate(
        "coupled", rj.Params(3.5, 0.05, 0.0, B0[:40], 0.1), transient_cycles=20,
        record_cycles=20, integrator=cfg,
    )  # fmt: skip
    np.testing.assert_array_equal(np.asarray(tr.section)[:40], np.asarray(ref.section))
    np.testing.assert_array_equal(np.asarray(tr.cycle_steps)[:40], np.asarray(ref.cycle_steps))
    assert np.all(np.asarray(tr.status) == 0)


def test_lane_plan_of_a_cpu_is_the_engine_as_it_was():
    plan = lane_plan("cpu")
    assert plan.chunk is None and plan.min_stage == CPU_MIN_STAGE == MIN_STAGE
    assert plan.compaction == 1  # a long run halves once: each halving is a compile
    assert device_lane_plan() == plan  # the tests run on the CPU


def test_a_cpu_compacts_only_runs_long_enough_to_repay_the_compile():
    """On a CPU a halving's extra compile (1-3 s, cold) is repaid from about 2M lane-cycles
    per device: Fig. 4 x3's chunks (126 lanes x 4000 cycles) and the 3,375 rotors' (1688 x
    600) run in one stage; ten times the cycles of the latter halve. A GPU halves from far
    shorter runs."""
    from rotorjax._engine.loop import _compaction_levels

    cfg, cpu, gpu = rj.Integrator(), lane_plan("cpu"), lane_plan("cuda", 132)
    assert _compaction_levels(cfg, 126, 4000, cpu) == 0
    assert _compaction_levels(cfg, 1688, 600, cpu) == 0
    assert _compaction_levels(cfg, 1688, 6000, cpu) == 1
    assert _compaction_levels(cfg, 126, 4000, gpu) == 3
    assert _compaction_levels(rj.Integrator(compaction=2), 126, 4000, cpu) == 2  # asked for


def test_lane_plan_of_a_gpu_fills_its_multiprocessors():
    h100 = SimpleNamespace(platform="gpu", core_count=132)  # a fake device of that kind
    plan = device_lane_plan(h100)
    assert plan.chunk == bucket_width(132 * 256) and plan.chunk >= 132 * 256
    assert plan.min_stage == 132 * 32 and plan.min_stage % LANE_ALIGN == 0
    assert plan.compaction == 3
    assert lane_plan("cuda").min_stage > CPU_MIN_STAGE  # no core count: a default
    # compaction on such a device stops at its narrowest stage, far above the CPU's
    assert stage_sizes(plan.chunk, 3, plan.min_stage) == [40960, 20480, 10240, 5120]
    assert stage_sizes(plan.chunk, 8, plan.min_stage)[-1] == plan.min_stage
    assert stage_sizes(plan.chunk, 20)[-1] == CPU_MIN_STAGE  # the CPU goes on to 16
    # chunks are sized per device: two such devices share chunks twice as wide
    assert chunk_lanes(10**6, plan.chunk * 2, 2, bucket=True) == 2 * plan.chunk


# --- which programs give the same bits at every width -------------------------------------
#
# XLA's CPU compiler contracts a * b + c into fused multiply-adds, and which ones it contracts
# follows how it fuses the loop, which can depend on the batch width. Whether a model's
# results are the same bits at every chunk width and compaction stage is therefore a property
# of its compiled programs, checked here for the built-in models that promise it, under the
# XLA configuration of this test process (the command line's: tests/conftest.py) and, in a
# subprocess, under JAX's default one (a library user's).

#: The built-in models promised the same bits at every width (README, "Performance").
BITWISE_WIDTH_MODELS = ("coupled", "exact", "uncoupled")
_WIDTH_CASE = dict(n=48, seed=1)


def _width_case():
    n, rng = _WIDTH_CASE["n"], np.random.default_rng(_WIDTH_CASE["seed"])
    y0 = rng.normal(size=(n, 4)) * 0.1
    p = rj.Params(
        r=rng.uniform(1.2, 4.0, n),
        he=rng.uniform(0.01, 0.1, n),
        hi=rng.uniform(0.0, 0.02, n),
        B0=rng.uniform(0.0, 0.08, n),
        B1=rng.uniform(0.02, 0.24, n),
    )
    return p, y0


def _width_runs(model):
    """One model's results at lane widths 48 (one chunk) and 16 (chunks of that width) and
    with compaction (48 lanes, then 24): ``{layout: {what: array}}``, what being the samples
    and step counts of a sampled run, and the four exponents, section and step counts of a
    tangent run."""
    p, y0 = _width_case()
    layouts = {
        "48": dict(chunk_size=48, compaction=0),
        "16": dict(chunk_size=16, compaction=0),
        "compacted": dict(chunk_size=48, compaction=1),
    }
    out = {}
    for label, layout in layouts.items():
        cfg = rj.Integrator(devices=1, **layout)
        t = rj.simulate(model, p, y0, record_cycles=12, samples_per_cycle=4, integrator=cfg)
        ly = rj.lyapunov(model, p, y0, record_cycles=8, num_exponents=4, integrator=cfg)
        out[label] = {
            "samples": np.asarray(t.samples).reshape(48, -1),
            "steps": np.asarray(t.num_steps)[:, None],
            "exponents": np.asarray(ly.exponents),
            "tangent section": np.asarray(ly.trajectory.section).reshape(48, -1),
            "tangent steps": np.asarray(ly.trajectory.num_steps)[:, None],
        }
    return out


def _differing_rotors(runs):
    """``{layout: {what: rotors whose results differ from the 48-lane chunk's}}``."""
    ref = runs["48"]
    same = lambda a, b: np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=-1)  # noqa: E731
    return {
        k: {w: int(np.sum(~same(a, ref[w]))) for w, a in r.items()}
        for k, r in runs.items()
        if k != "48"
    }


@pytest.mark.slow
@pytest.mark.parametrize("model", BITWISE_WIDTH_MODELS)
def test_builtin_models_give_the_same_bits_at_every_width(model):
    """coupled, exact and uncoupled: samples, step counts, all four exponents and the tangent
    run's section are the same bits in chunks of 16 and 48 lanes and across compaction."""
    differ = _differing_rotors(_width_runs(model))
    assert all(n == 0 for r in differ.values() for n in r.values()), differ


@pytest.mark.slow
def test_the_same_bits_hold_under_jaxs_default_xla_configuration():
    """The check above in a fresh process under JAX's own XLA flags (a library user who does
    not call ``rj.setup_jax``), for the default model."""
    env = {**os.environ, "ROTORJAX_TEST_XLA": "default", "XLA_FLAGS": ""}
    here = pathlib.Path(__file__)
    cmd = [
        sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider",
        f"{here}::test_builtin_models_give_the_same_bits_at_every_width[coupled]",
        f"{here}::test_the_test_process_runs_the_xla_configuration_it_was_asked_for",
    ]  # fmt: skip
    run = subprocess.run(cmd, env=env, cwd=here.parents[2], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "2 passed" in run.stdout


def test_the_test_process_runs_the_xla_configuration_it_was_asked_for():
    """tests/conftest.py gives the suite the command line's XLA flags, so that every test
    checks the programs a ``rotorjax`` command runs, whatever ran first in its worker;
    ``ROTORJAX_TEST_XLA=default`` leaves JAX's own."""
    from rotorjax._setup import entry_xla_flags

    flags = os.environ.get("XLA_FLAGS", "")
    names = [f"--{k}=" for k in entry_xla_flags()]  # (a value set by the user is kept)
    if os.environ.get("ROTORJAX_TEST_XLA") == "default":
        assert not any(f in flags for f in names)
    else:
        assert all(f in flags for f in names)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["high_speed", "user field"])
def test_other_fields_agree_to_rounding_at_other_widths(model):
    """high_speed and user fields are not promised the same bits at every width (seen here:
    they differ in the last bits on an AVX-512 CPU); they agree to rounding, so a
    non-chaotic run over a few cycles agrees to 1e-9."""
    field = model if model == "high_speed" else _user_field
    p, y0 = _width_case()
    runs = {
        w: rj.simulate(
            field,
            p,
            y0,
            record_cycles=6,
            integrator=rj.Integrator(devices=1, chunk_size=w, compaction=0),
        )  # fmt: skip
        for w in (48, 16)
    }
    np.testing.assert_array_equal(runs[16].status, runs[48].status)
    np.testing.assert_allclose(runs[16].section, runs[48].section, rtol=1e-9, atol=1e-12)


def _user_field(t, y, p):
    """The coupled model plus a quadratic term: a field a user might write."""
    return rj.coupled(t, y, p) + jnp.array([0.0, 0.01 * y[0] ** 2, 0.0, 0.0])

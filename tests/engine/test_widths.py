"""Widths: device shares rounded to buckets (one program for nearby batch sizes, padding
that changes no bit) and the lane plan of a device kind (a GPU's path, checked on the CPU)."""

from types import SimpleNamespace

import numpy as np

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

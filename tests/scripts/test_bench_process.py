"""The whole-process benchmark's pieces: its workloads, the flop count of a step, the peak."""

import os
import sys

import jax
import jax.numpy as jnp
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import bench_process as bp  # noqa: E402

sys.path.pop(0)


def test_workloads_are_the_issues(tmp_path):
    from rotorjax._specs import load_spec

    lanes = {}
    for name in bp.WORKLOADS:
        path = tmp_path / f"{name}.toml"
        path.write_text(bp.spec_text(name, quick=False))
        spec = load_spec(str(path))
        lanes[name] = spec.num_lanes
        assert spec.integration.rtol == bp.RTOL and spec.integration.atol == bp.ATOL
    assert lanes == {"fig4x3": 252, "fig4x3-lyapunov": 252, "fine": 3375}


def test_step_flops_count_six_field_evaluations_and_the_combinations():
    import rotorjax as rj

    p = rj.Params(3.5, 0.05, 0.0, 0.05, 0.1)
    field = {"arithmetic": 0, "transcendental": 0}
    bp._count_jaxpr(jax.make_jaxpr(lambda y: rj.coupled(1.0, y, p))(jnp.ones(4)).jaxpr, field)
    step = bp.step_flops()
    assert field["arithmetic"] > 10
    # 6 new stages (FSAL) of the field, and at least the 4-component stage combinations
    # (21 + 7 + 7 coefficients of Tsit5, a multiply and an add each)
    assert step["arithmetic"] >= 6 * field["arithmetic"] + 4 * 2 * (21 + 14)
    assert step["arithmetic"] < 3000
    assert step["transcendental"] >= 2  # the controller's exp and log
    assert step["total"] == step["arithmetic"] + step["transcendental"]


@pytest.mark.skipif(not os.path.exists("/proc/cpuinfo"), reason="needs /proc/cpuinfo")
def test_cpu_peak_is_the_product_it_documents():
    pk = bp.cpu_peak()
    want = pk["cores"] * pk["ghz"] * pk["fma_units"] * pk["simd_doubles"] * 2
    assert pk["gflops"] == pytest.approx(want) and pk["gflops"] > 0

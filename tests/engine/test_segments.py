"""A run of one rotor cut into segments of cycles to report its progress
(:mod:`rotorjax._engine.segments`) gives the same bits as the run in one call (the tangent
run of the exponents: ``tests/analysis/test_lyapunov_segments.py``)."""

import numpy as np
import pytest
from helpers import same_bits

import rotorjax as rj
from rotorjax._engine.segments import plan_segments, segmentable

P = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
Y0 = np.array([0.1, 0.0, 0.0, 0.0])


def test_the_segments_cover_the_run_in_order_of_few_lengths():
    for transient, record, together in ((2000, 2000, True), (23, 17, False), (0, 5, True)):
        segs = plan_segments(transient, record, together)
        starts = [k0 for k0, _, _ in segs]
        assert starts == sorted(starts) and starts[0] == 0
        assert sum(n for _, n, _ in segs) == transient + record
        assert all(k0 + n == nxt for (k0, n, _), nxt in zip(segs, starts[1:], strict=False))
        assert len({n for _, n, _ in segs}) <= (2 if together else 4)
    assert len(plan_segments(2000, 2000, True)) == 10  # one length: one program
    assert segmentable(rj.Integrator(), 1, 4000)
    assert not segmentable(rj.Integrator(), 2, 4000)  # a batch reports by chunk
    assert not segmentable(rj.Integrator(backend="diffeqsolve"), 1, 4000)


@pytest.mark.parametrize("samples", [0, 2])
def test_simulate_in_segments_gives_the_same_bits(samples):
    kw = dict(transient_cycles=8, record_cycles=8, samples_per_cycle=samples)
    whole = rj.simulate("coupled", P, Y0, **kw)
    calls = []
    cut = rj.simulate("coupled", P, Y0, cycle_progress=calls.append, **kw)
    assert len(calls) > 2 and sum(calls) == 16
    same_bits(whole, cut)

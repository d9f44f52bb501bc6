"""The tangent run of one rotor cut into segments of cycles to report its progress
(:func:`rotorjax.lyapunov` with ``cycle_progress``) gives the same bits as the run in one
call, in both of its forms: the full basis from the start, and the transient with the full
basis then the record with fewer vectors."""

import numpy as np
import pytest
from helpers import same_bits

import rotorjax as rj

P = rj.Params(r=3.5, he=0.05, hi=0.0, B0=0.045, B1=0.179)
Y0 = np.array([0.1, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("num_exponents", [None, 1])
def test_the_tangent_run_in_segments_gives_the_same_bits(num_exponents):
    kw = dict(transient_cycles=6, record_cycles=6, num_exponents=num_exponents)
    whole = rj.lyapunov("coupled", P, Y0, **kw)
    calls = []
    cut = rj.lyapunov("coupled", P, Y0, cycle_progress=calls.append, **kw)
    assert len(calls) > 2 and sum(calls) == 12
    same_bits(whole, cut)

import numpy as np
import pytest

import rotorjax as rj
from rotorjax._studies.basins import basins, identify_attractors
from rotorjax._studies.sweeps import whirl_branches


def test_two_coexisting_whirls_are_found_with_their_basins():
    """r between the folds of the backbone (B0 = 0): two stable circular whirls coexist. Both
    are found, each at the place the analytic whirl predicts, and the fractions sum to 1."""
    r, he, B1 = 1.3, 0.1, 0.07
    p = rj.Params(r, he, 0.0, 0.0, B1)
    grid = np.linspace(-0.9, 0.9, 9)
    b = basins("coupled", p, grid, grid, transient_cycles=250, record_cycles=8)
    assert b.label.shape == (9, 9)
    assert len(b.attractors) == 2
    assert b.failed_fraction == 0.0
    assert sum(b.fractions) == pytest.approx(1.0)
    assert all(a.kind == "synchronous" for a in b.attractors)
    w = whirl_branches(r, he, B1)
    expected = w.state()[np.asarray(w.stable)]  # the two stable whirls at tau = 0
    found = np.array([a.points[0] for a in b.attractors])
    for e in expected:
        assert np.min(np.max(np.abs(found - e), axis=-1)) < 1e-4
    # the origin is in the basin of the small whirl
    small = int(np.argmin([np.hypot(a.points[0, 0], a.points[0, 2]) for a in b.attractors]))
    assert b.label[4, 4] == small
    ds = b.to_dataset()
    assert float(ds["fraction"].sum()) == pytest.approx(1.0)


def test_identify_attractors_by_place_and_cycle():
    a = np.array([[1.0, 0, 0, 0], [2.0, 0, 0, 0]])  # a period-2 cycle
    sec = np.stack(
        [
            np.tile(a, (4, 1)),
            np.tile(a[::-1], (4, 1)),  # the same cycle, other phase
            np.tile(a + 5.0, (4, 1)),  # same kind, another place
            np.full((8, 4), 0.5),  # synchronous
            np.full((8, 4), np.nan),  # failed
        ]
    )
    label, att = identify_attractors(sec)
    assert label[0] == label[1] != label[2]
    assert label[4] == -1
    assert sorted(x.period for x in att) == [1, 2, 2]
    assert att[0].count == 2


def test_basins_validation():
    p = rj.Params(1.3, 0.1, 0.0, 0.0, 0.07)
    with pytest.raises(ValueError, match="component"):
        basins("coupled", p, [0.0], [0.0], components=("u", "w"))
    with pytest.raises(ValueError, match="one rotor"):
        basins("coupled", rj.Params(np.array([1.0, 2.0])), [0.0], [0.0])


def _ellipse(tilt, K=200):
    th = 2 * np.pi * ((np.sqrt(5) - 1) / 2 * np.arange(K) % 1.0)  # an irrational rotation
    x, y = np.cos(th), 0.1 * np.sin(th)
    c, s = np.cos(tilt), np.sin(tilt)
    u, v = c * x - s * y, s * x + c * y
    return np.stack([u, 0 * u, v, 0 * v], -1)


def test_non_periodic_attractors_are_told_apart_by_their_points_not_their_box(rng):
    """Two tilted invariant curves share one bounding box; so do a curve and a cloud filling
    its box. Compared point by point they are distinct, in any orientation of the axes; two
    samples of one curve are one attractor."""
    A, B = _ellipse(np.pi / 4), _ellipse(-np.pi / 4)
    C = A.copy()
    C[:, [0, 2]] = rng.uniform(A[:, [0, 2]].min(0), A[:, [0, 2]].max(0), (len(A), 2))
    A2 = _ellipse(np.pi / 4, K=260)[60:]  # another sample of the curve of A
    R, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    for M in (np.eye(4), R):
        label, att = identify_attractors(np.stack([A, B, C, A2]) @ M.T)
        assert label[0] == label[3] and len({label[0], label[1], label[2]}) == 3
        assert all(a.period == 0 and a.kind == "non-periodic" for a in att)
        assert att[0].count == 2 and att[0].points.shape == (200, 4)

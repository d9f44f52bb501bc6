import numpy as np
import pytest

import rotorjax as rj

#: The experimental rotor of the seed paper, eqs. (29) and (31).
RIG = dict(L=0.3, d=1.2e-3, m=0.4, E=206e9, T0=170.0, e=0.5e-3)


def test_paper_experimental_rotor():
    rotor = rj.PhysicalRotor(**RIG)
    p = rotor.params(115.2)
    s = rotor.scales(115.2)
    # eq. (32) and section 7: r = 2.16, B0 = 0.029, B1 = 0.02, omega0 = 53.3 rad/s,
    # sqrt(mu) = 26.177, u/x = 40.4 1/m, u'/xdot = 0.351 s/m
    assert rotor.omega0 == pytest.approx(53.3, abs=0.1)
    assert float(p.r) == pytest.approx(2.16, abs=0.01)
    assert float(p.B0) == pytest.approx(0.029, abs=0.001)
    assert float(p.B1) == pytest.approx(0.02, abs=0.0005)
    assert np.sqrt(float(p.mu)) == pytest.approx(26.177, abs=0.002)
    assert float(s.u_per_x) == pytest.approx(40.4, rel=0.005)
    assert float(s.uprime_per_xdot) == pytest.approx(0.351, rel=0.005)


def test_damping_fractions_and_roundtrip_scales():
    rotor = rj.PhysicalRotor(**RIG, zeta_e=2.5e-3, zeta_i=1.5e-3)
    p = rotor.params(115.2)
    assert float(p.he) == pytest.approx(2 * 2.5e-3 / float(p.r))
    assert float(p.zeta_i) == pytest.approx(1.5e-3)
    s = rotor.scales(115.2)
    x = np.array([1e-3, 0.02, -2e-3, 0.01])
    np.testing.assert_allclose(s.to_physical(s.to_scaled(x)), x)


def test_fixed_rotor_path_is_eq27():
    ref = rj.Params(3.5, 0.05, 0.0, 0.045, 0.179)
    r = np.array([0.5, 3.5, 7.0])
    p = rj.fixed_rotor_path(r, ref)
    np.testing.assert_allclose(p.he, 0.05 * 3.5 / r)
    np.testing.assert_allclose(p.B0, 0.045 * (3.5 / r) ** 3)
    np.testing.assert_allclose(p.B1, 0.179 * 3.5 / r)
    # the same law follows from the physical rotor at two speeds
    rotor = rj.PhysicalRotor(**RIG, zeta_e=0.01)
    a, b = rotor.params(100.0), rotor.params(150.0)
    q = rj.fixed_rotor_path(b.r, a)
    for name in ("he", "B0", "B1"):
        assert float(getattr(q, name)) == pytest.approx(float(getattr(b, name)), rel=1e-12)


def test_physical_validation():
    with pytest.raises(ValueError, match="'T0'"):
        rj.PhysicalRotor(**{**RIG, "T0": -1.0})
    with pytest.raises(ValueError, match="'omega'"):
        rj.PhysicalRotor(**RIG).params(0.0)

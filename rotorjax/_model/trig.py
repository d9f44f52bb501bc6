"""``sin`` and ``cos`` of the forcing phase as plain arithmetic, so XLA vectorises them.

On the CPU, XLA evaluates float64 ``jnp.sin`` / ``jnp.cos`` one element at a time (about
20 ns each here), and the rotor's forcing ``B1 (cos tau, sin tau)`` is evaluated at every
Runge-Kutta stage of every lane: that alone was half of a step's cost. :func:`sincos`
computes both from one Cody-Waite reduction by ``pi / 2`` and the minimax kernels of
fdlibm (FreeBSD ``msun/src/k_sin.c``, ``k_cos.c``, error below ``2**-58`` on
``|r| <= pi / 4``), written as multiplies, adds and selects that XLA fuses into the stage's
loop and vectorises (about 3 ns per pair on a large batch). It is differentiable (``round``
has a zero derivative, the kernels differentiate to ``cos`` and ``-sin`` within an ulp)
and runs unchanged on a GPU.

Accuracy (``tests/model/test_trig.py``): an absolute error of at most ``1.2e-16`` (2 ulp of libm's
result) for ``|x| < 1e8``, about 1.6e7 forcing cycles. The reduction uses ``pi / 2`` in four
27-bit pieces, exact products for quadrant numbers below ``2**26``; past that the error
grows slowly (``2.3e-16`` up to ``1e10``), far below the rounding of ``x`` itself.
"""

from __future__ import annotations

from fractions import Fraction

import jax.numpy as jnp

# pi / 2 to 110 digits: the reduction needs its bits well past float64's 53.
_PI_2 = Fraction(
    "1.5707963267948966192313216916397514420985846996875529104874722961539082031431044993140"
    "174126710585339910740432566"
)


def _split(value: Fraction, bits: int, parts: int) -> tuple[float, ...]:
    """``value`` as ``parts`` floats, each with at most ``bits`` significant bits except the
    last (their exact sum is ``value`` to about ``bits * (parts - 1) + 53`` bits)."""
    out = []
    for i in range(parts):
        if i == parts - 1:
            hi = float(value)
        else:
            exponent = Fraction(2) ** (bits - 1 - _floor_log2(value))
            hi = float(Fraction(int(value * exponent)) / exponent)
        out.append(hi)
        value -= Fraction(hi)
    return tuple(out)


def _floor_log2(value: Fraction) -> int:
    n = value.numerator.bit_length() - value.denominator.bit_length()
    return n if Fraction(2) ** n <= value else n - 1


# 27-bit pieces: ``n * piece`` is exact for every quadrant number ``n < 2**26``.
_P1, _P2, _P3, _P4 = _split(_PI_2, 27, 4)
_TWO_OVER_PI = float(1 / _PI_2)

# fdlibm __kernel_sin / __kernel_cos coefficients (minimax on |r| <= pi/4).
_S = (
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
)
_C = (
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
)


def _horner(z, coeffs):
    acc = coeffs[-1]
    for c in coeffs[-2::-1]:
        acc = c + z * acc
    return acc


def sincos(x):
    """``(sin(x), cos(x))`` as vectorisable arithmetic, for the forcing of every model.

    See the module notes for why and how accurate.

    **Arguments:** ``x``: any float array.

    **Returns:** ``(sin, cos)``, each of the shape and dtype of ``x``.
    """
    x = jnp.asarray(x)
    n = jnp.round(x * _TWO_OVER_PI)
    r = (((x - n * _P1) - n * _P2) - n * _P3) - n * _P4
    z = r * r
    s = r + r * z * _horner(z, _S)
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * _horner(z, _C))
    q = n - 4.0 * jnp.floor(0.25 * n)  # the quadrant, 0..3
    swap = (q == 1.0) | (q == 3.0)
    sin = jnp.where(swap, c, s)
    cos = jnp.where(swap, s, c)
    sin = jnp.where(q >= 2.0, -sin, sin)
    cos = jnp.where((q == 1.0) | (q == 2.0), -cos, cos)
    return sin, cos

"""A compiled per-rotor reference integrator for the benchmark (numba; benchmark-only).

The same method as the rotorjax fused engine, written as a plain scalar loop per rotor: the
Tsit5 tableau taken from diffrax (through ``rotorjax._engine.step.tableau``), the same starting
step, RMS error norm ``err / (atol + rtol max(|y0|, |y1|))``, PID-controller constants and the
same clipping onto every landing point ``tau = 2 pi k``. ``integrate_batch`` runs rotors in
a ``numba.prange`` loop (all cores); ``integrate_batch_serial`` is the one-core build of the
same code.

This is the one place outside ``rotorjax._model.equations`` where the coupled model (eq. (18) of the
seed paper) is written out: a compiled reference cannot call a JAX function. The benchmark
checks ``coupled_rhs`` against ``rotorjax.coupled`` before timing anything.

Without numba installed the module still imports (``HAVE_NUMBA`` is False) and the functions
run as plain Python, which is only useful for tiny checks.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a benchmark-only dependency
    numba = None
    HAVE_NUMBA = False

TWO_PI = 2.0 * math.pi


def _jit(parallel: bool):
    if not HAVE_NUMBA:
        return lambda f: f
    return numba.njit(cache=False, fastmath=False, parallel=parallel)


def tableau_arrays(solver: str = "tsit5"):
    """(c, a, b, e, fsal, order) of a diffrax tableau as numpy arrays (a: lower triangle)."""
    from rotorjax._engine.step import tableau

    tab = tableau(solver)
    s = len(tab.c) + 1
    a = np.zeros((s, s))
    for i, row in enumerate(tab.a):
        a[i + 1, : len(row)] = row
    c = np.concatenate([[0.0], tab.c])
    return c, a, np.array(tab.b), np.array(tab.e), bool(tab.fsal), int(tab.order)


def _coupled_rhs(t, y, r, he, hi, B0, B1, out):
    """Eq. (18) of the seed paper, scalar form (checked against ``rotorjax.coupled``)."""
    u = y[0]
    v = y[2]
    k = 1.0 / (r * r) + u * u + v * v
    h = he + hi
    out[0] = y[1]
    out[1] = B1 * math.cos(t) - h * y[1] - k * u - hi * v
    out[2] = y[3]
    out[3] = B1 * math.sin(t) - B0 - h * y[3] - k * v + hi * u


coupled_rhs = _jit(False)(_coupled_rhs)


# The numba build of the reference integrator, serial or over a prange of rotors.
# one piece: a line-by-line mirror of the engine's step, read against it, compiled as one kernel
def _make_integrator(parallel: bool):
    rhs = coupled_rhs
    prange = numba.prange if (HAVE_NUMBA and parallel) else range

    # One rotor's whole integration: step, error norm, controller, landing on tau = 2 pi k.
    # one piece: the fused engine's step as one compiled scalar loop, to compare line by line
    def one_rotor(p, y0, n_cycles, c, a, b, e, fsal, order, rtol, atol, max_steps, sec):
        n = 4
        s = c.shape[0]
        r, he, hi, B0, B1 = p[0], p[1], p[2], p[3], p[4]
        ks = np.empty((s, n))
        y = y0.copy()
        y1 = np.empty(n)
        yt = np.empty(n)
        err = np.empty(n)
        t = 0.0
        rhs(t, y, r, he, hi, B0, B1, ks[0])
        # Hairer's starting step, as diffrax's PIDController (and rotorjax) choose it.
        d0 = 0.0
        d1 = 0.0
        for i in range(n):
            sc = atol + abs(y[i]) * rtol
            d0 += (y[i] / sc) ** 2
            d1 += (ks[0, i] / sc) ** 2
        d0 = math.sqrt(d0 / n)
        d1 = math.sqrt(d1 / n)
        if d0 < 1e-5 or d1 < 1e-5:
            h0 = 1e-6
        else:
            h0 = 0.01 * d0 / d1
        for i in range(n):
            yt[i] = y[i] + h0 * ks[0, i]
        rhs(t + h0, yt, r, he, hi, B0, B1, err)
        d2 = 0.0
        for i in range(n):
            sc = atol + abs(y[i]) * rtol
            d2 += ((err[i] - ks[0, i]) / sc) ** 2
        d2 = math.sqrt(d2 / n) / h0
        max_d = max(d1, d2)
        if max_d <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max_d) ** (1.0 / order)
        hprop = min(100.0 * h0, h1)
        expo = -1.0 / order
        n_acc = 0
        n_rej = 0
        ok = True
        for k in range(n_cycles):
            for i in range(n):
                sec[k, i] = y[i]
            t_end = TWO_PI * (k + 1)
            budget = max_steps
            while t < t_end:
                clipped = t + hprop >= t_end
                h = t_end - t if clipped else hprop
                for st in range(1, s):
                    for i in range(n):
                        acc = 0.0
                        for j in range(st):
                            acc += a[st, j] * ks[j, i]
                        yt[i] = y[i] + h * acc
                    rhs(t + c[st] * h, yt, r, he, hi, B0, B1, ks[st])
                en = 0.0
                for i in range(n):
                    sb = 0.0
                    se = 0.0
                    for j in range(s):
                        sb += b[j] * ks[j, i]
                        se += e[j] * ks[j, i]
                    y1[i] = y[i] + h * sb
                    err[i] = h * se
                    sc = atol + rtol * max(abs(y[i]), abs(y1[i]))
                    en += (err[i] / sc) ** 2
                en = math.sqrt(en / n)
                accept = en < 1.0
                factor = 0.9 * en**expo if en > 0.0 else 10.0
                if accept:
                    factor = min(max(factor, 1.0), 10.0)
                else:
                    factor = min(max(factor, 0.2), 0.9)
                h_next = h * factor
                if accept and clipped:
                    h_next = max(h_next, hprop)
                budget -= 1
                if accept:
                    t = t_end if clipped else t + h
                    for i in range(n):
                        y[i] = y1[i]
                    if fsal:
                        for i in range(n):
                            ks[0, i] = ks[s - 1, i]
                    else:
                        rhs(t, y, r, he, hi, B0, B1, ks[0])
                    n_acc += 1
                else:
                    n_rej += 1
                hprop = h_next
                if budget <= 0 and t < t_end:
                    ok = False
                    break
            if not ok:
                for kk in range(k + 1, n_cycles):
                    for i in range(n):
                        sec[kk, i] = np.nan
                break
        return n_acc, n_rej

    one = _jit(False)(one_rotor)

    def batch(params, y0, n_cycles, c, a, b, e, fsal, order, rtol, atol, max_steps):
        m = params.shape[0]
        sec = np.empty((m, n_cycles, 4))
        n_acc = np.zeros(m, np.int64)
        n_rej = np.zeros(m, np.int64)
        for i in prange(m):
            na, nr = one(
                params[i], y0[i], n_cycles, c, a, b, e, fsal, order, rtol, atol, max_steps, sec[i]
            )
            n_acc[i] = na
            n_rej[i] = nr
        return sec, n_acc, n_rej

    return _jit(parallel)(batch)


integrate_batch = _make_integrator(parallel=True)
integrate_batch_serial = _make_integrator(parallel=False)


def simulate_reference(
    params, y0, n_cycles, *, rtol=1e-8, atol=1e-10, max_steps=20000, parallel=True
):
    """simulate_reference(params, y0, n_cycles, *, rtol=1e-8, atol=1e-10, max_steps=20000,
    parallel=True)

    ``params`` ``(m, 5)`` rows ``(r, he, hi, B0, B1)``, ``y0`` ``(m, 4)``: the sections
    ``(m, n_cycles, 4)`` at ``tau = 2 pi k`` and the accepted / rejected step counts.
    """
    c, a, b, e, fsal, order = tableau_arrays("tsit5")
    fn = integrate_batch if parallel else integrate_batch_serial
    return fn(
        np.ascontiguousarray(params, float),
        np.ascontiguousarray(y0, float),
        int(n_cycles),
        c,
        a,
        b,
        e,
        fsal,
        order,
        float(rtol),
        float(atol),
        int(max_steps),
    )

"""Measure the amplitude bias of the log-decrement estimate (eq. 30) on the wire's hardening
free decay, and of ``decay_rate / omega0``.

    python scripts/logdec_bias.py

A free decay of the u equation of eqs. (19)-(20) at r = 1 (tau = omega0 t): u'' + 2 zeta u'
+ u + u^3 = 0 from u(0) = a, zeta = 0.002, k = 5 cycles per estimate, over the first 10
cycles (the decay changes a by 25%: the bias is that of the record's mean amplitude). Prints
the relative biases and their least-squares fit by c a^2 over a <= 0.32.
"""

from rotorjax._setup import setup_jax

setup_jax()

import numpy as np  # noqa: E402

import rotorjax as rj  # noqa: E402

ZETA, S, CYCLES = 0.002, 256, 14
amps = np.array([0.02, 0.05, 0.1, 0.16, 0.24, 0.32])
p = rj.Params(r=1.0, he=2 * ZETA, hi=0.0, B0=0.0, B1=0.0)
y0 = np.stack([amps, 0 * amps, 0 * amps, 0 * amps], -1)
traj = rj.simulate("uncoupled", p, y0, record_cycles=CYCLES, samples_per_cycle=S)
tau = np.asarray(traj.sample_tau).reshape(-1)
u = np.asarray(traj.samples)[..., 0].reshape(len(amps), -1)
rows = []
for a, s in zip(amps, u, strict=True):
    ld = rj.log_decrement(tau, s, k=5, n=2)
    rows.append((a, ld.zeta_med / ZETA - 1, ld.decay_rate / ZETA - 1))
rows = np.array(rows)
fit = rows[:, 0] <= 0.32
for a, b1, b2 in rows:
    print(f"a = {a:5.2f}: zeta_med {b1:+.4%}, decay_rate/omega0 {b2:+.4%}")
x = rows[fit, 0] ** 2
for j, name in ((1, "zeta_med"), (2, "decay_rate / omega0")):
    c = float(x @ rows[fit, j] / (x @ x))
    print(f"{name}: relative bias ~ {c:+.3f} a^2 (= {c * 8:+.2f} a^2 / 8)")

"""The engine's settings: the :class:`Integrator`, the per-lane :class:`Status` codes, the
solvers and backends on offer, and the checks every entry point runs before any work.

Everything here is plain configuration (no tracing): the integrator is an immutable
``eqx.Module`` whose fields are all static, so it is hashable and a compiled chunk is keyed
on it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping

import equinox as eqx
import jax

from .._io import MAX_CYCLES, check_count

#: One forcing cycle in ``tau``.
TWO_PI = 2.0 * math.pi


class Status(enum.IntEnum):
    """Per-lane outcome of an integration."""

    ok = 0
    max_steps = 1
    nonfinite = 2
    unbounded = 3


STATUS_LABELS = {s.value: s.name for s in Status}


class _Solvers(Mapping):
    """Solver name -> diffrax solver class, diffrax imported at the first lookup (the fused
    loop needs only the names and :mod:`rotorjax._engine.tableaux`)."""

    _NAMES = {"tsit5": "Tsit5", "dopri5": "Dopri5", "dopri8": "Dopri8"}

    def __getitem__(self, name: str):
        import diffrax

        return getattr(diffrax, self._NAMES[name])

    def __contains__(self, name) -> bool:  # a name check imports nothing
        return name in self._NAMES

    def __iter__(self):
        return iter(self._NAMES)

    def __len__(self) -> int:
        return len(self._NAMES)


#: The solvers on offer: name -> diffrax solver class (``SOLVERS["tsit5"]`` is
#: ``diffrax.Tsit5``).
SOLVERS = _Solvers()

BACKENDS = ("fused", "diffeqsolve")


def require_x64() -> None:
    """Refuse to run the numerics in float32.

    **Raises:** ``RuntimeError`` unless ``jax_enable_x64`` is on.
    """
    if not jax.config.jax_enable_x64:
        raise RuntimeError(
            "rotorjax needs float64: call jax.config.update('jax_enable_x64', True) "
            "(or set JAX_ENABLE_X64=1) before using it"
        )


class Integrator(eqx.Module):
    """Settings of the engine: the method, its tolerances and budgets, and how a batch is
    split into chunks, devices and compaction stages.

    **Arguments:**

    - ``solver``: ``"tsit5"`` (default), ``"dopri5"`` or ``"dopri8"``: diffrax's tableaux.
    - ``rtol``, ``atol``: tolerances of diffrax's ``PIDController`` semantics (RMS norm of
      ``err / (atol + rtol max(|y0|, |y1|))``); the defaults resolve chaotic orbits.
    - ``max_steps_per_cycle``: step budget (accepted + rejected) of one forcing cycle; a lane
      that needs more is flagged ``max_steps``.
    - ``bound``: a lane whose state leaves ``max |y| <= bound`` is flagged ``unbounded``.
    - ``backend``: ``"fused"`` drives the tableau in a lean per-cycle loop (fast);
      ``"diffeqsolve"`` calls ``diffrax.diffeqsolve`` once per cycle (the reference path).
    - ``chunk_size``: lanes per compiled call (``None``: all, up to 8192), rounded up so that
      each device gets a multiple of 8 lanes (see :func:`rotorjax._engine.chunks.chunk_lanes`).
    - ``safety``, ``factormin``, ``factormax``: the controller's constants (diffrax defaults).
    - ``devices``: how many local devices share each chunk (``None``: all of them; ``1``: no
      sharding). The lanes are split evenly, one host thread per device (see
      :func:`rotorjax._engine.map_chunks`); results are identical where **Bitwise** below
      says so.
    - ``compaction``: how many times the fused loop may halve its batch as rotors finish
      (the running lanes are gathered into a batch half the size, so finished rotors stop
      costing lane-steps; ``0``: every lane runs to the end of the costliest). Each halving
      is one more copy of the loop for XLA to compile (about a second on a CPU core), so
      ``None`` (default) halves once on the CPU and 3 times on a GPU for long runs (at
      least 2**21 lanes x cycles per device on a CPU, 2**17 on a GPU:
      :func:`rotorjax._engine.chunks.lane_plan`) and not at all for shorter ones.
      Results do not depend on it where **Bitwise** below says so.
    - ``bounded``: how many leading components are the rotor's own state (``None``: all):
      the bound and the step-size control apply to them only. :func:`rotorjax.lyapunov`
      sets it to the model's state size, so the tangent vectors integrated beside the state
      (renormalised every cycle, and growing within a cycle by ``exp(2 pi lambda_1)``) never
      flag a bounded orbit, and follow the state's steps: a run with exponents takes the
      steps of the run without, and the largest exponent alone those of the whole spectrum
      (the tangents' accuracy is the state's: the variational equation has the same time
      scales; ``tests/analysis/test_lyapunov.py`` checks the exponents against closed forms
      and against a tighter tolerance).

    **Bitwise:** the same inputs and settings give the same bits, run after run. Across
    chunk sizes, device counts and compaction stages the bits are the same for the built-in
    ``coupled``, ``exact`` and ``uncoupled`` models; for ``high_speed`` and user fields XLA
    may contract multiply-adds into FMAs differently at another batch width, so they agree
    to rounding there (which a chaotic orbit amplifies, as it does any rounding). For
    bitwise-reproducible runs of those, fix ``chunk_size``, ``devices=1`` and
    ``compaction=0``.

    **Raises:** ``ValueError`` for an unknown solver or backend, or a setting out of its
    range.
    """

    solver: str = eqx.field(default="tsit5", static=True)
    rtol: float = eqx.field(default=1e-8, static=True)
    atol: float = eqx.field(default=1e-10, static=True)
    max_steps_per_cycle: int = eqx.field(default=20000, static=True)
    bound: float = eqx.field(default=1e3, static=True)
    backend: str = eqx.field(default="fused", static=True)
    chunk_size: int | None = eqx.field(default=None, static=True)
    safety: float = eqx.field(default=0.9, static=True)
    factormin: float = eqx.field(default=0.2, static=True)
    factormax: float = eqx.field(default=10.0, static=True)
    devices: int | None = eqx.field(default=None, static=True)
    compaction: int | None = eqx.field(default=None, static=True)
    bounded: int | None = eqx.field(default=None, static=True)

    def __check_init__(self):
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}: choose one of {', '.join(SOLVERS)}")
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend!r}: choose one of {BACKENDS}")
        for name in ("rtol", "atol", "bound"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if not (isinstance(self.max_steps_per_cycle, int) and self.max_steps_per_cycle > 0):
            raise ValueError(
                f"max_steps_per_cycle must be a positive integer, got {self.max_steps_per_cycle!r}"
            )
        if self.chunk_size is not None and not (
            isinstance(self.chunk_size, int) and self.chunk_size > 0
        ):
            raise ValueError(f"chunk_size must be a positive integer, got {self.chunk_size!r}")
        if self.compaction is not None and (
            isinstance(self.compaction, bool)
            or not (isinstance(self.compaction, int) and self.compaction >= 0)
        ):
            raise ValueError(
                f"compaction must be None or a non-negative integer, got {self.compaction!r}"
            )
        if self.devices is not None and (
            isinstance(self.devices, bool) or not isinstance(self.devices, int) or self.devices < 1
        ):
            raise ValueError(f"devices must be a positive integer or None, got {self.devices!r}")
        if self.bounded is not None and (
            isinstance(self.bounded, bool) or not isinstance(self.bounded, int) or self.bounded < 1
        ):
            raise ValueError(f"bounded must be a positive integer or None, got {self.bounded!r}")


def check_cycles(transient_cycles, record_cycles, samples_per_cycle) -> None:
    """Refuse cycle counts out of range before any work.

    **Arguments:** ``transient_cycles`` (``0 ..``), ``record_cycles`` (``1 ..``), their sum at
    most :data:`rotorjax._io.MAX_CYCLES`; ``samples_per_cycle`` (``0 ..``).

    **Raises:** ``ValueError`` naming the count that is out of range.
    """
    check_count("transient_cycles", transient_cycles, 0, MAX_CYCLES)
    check_count("record_cycles", record_cycles, 1, MAX_CYCLES)
    check_count("samples_per_cycle", samples_per_cycle, 0)
    if int(transient_cycles) + int(record_cycles) > MAX_CYCLES:
        raise ValueError(
            f"transient_cycles + record_cycles must be at most {MAX_CYCLES:.3g}, got "
            f"{int(transient_cycles) + int(record_cycles)}"
        )

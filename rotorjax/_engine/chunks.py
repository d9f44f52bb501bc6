"""Chunks: a batch of any size run through one compiled lane-batched program, a chunk at a
time, each chunk split evenly over the local devices.

A chunk has a fixed size (:func:`chunk_lanes`), so the program compiles once; the last
chunk and every device's share are padded, with each share a multiple of :data:`LANE_ALIGN`
lanes, so that every lane runs through vectorised machine code of the same kind whatever
the batch, chunk or device count. For the built-in ``coupled``, ``exact`` and ``uncoupled``
models the results are then bitwise equal; ``high_speed`` and user fields agree to rounding
(XLA contracts multiply-adds into FMAs as it fuses the loop, and its fusion can follow the
width: :mod:`rotorjax._engine.step`). :func:`map_chunks` drives the chunks
(one host thread per device), and :func:`check_output_memory` refuses up front a run whose
output would not fit.
"""

from __future__ import annotations

import concurrent.futures
from typing import NamedTuple

import jax
import numpy as np

from .._io import check_memory, span
from .devices import share_targets

#: Lanes per device are padded to a multiple of this, so that every lane runs through whole
#: vectors whatever the batch or device count (bitwise-equal results for the models
#: :mod:`rotorjax._engine.step` names).
LANE_ALIGN = 8


#: The lanes of a compiled call on the CPU when no chunk size is given (all devices).
CPU_CHUNK = 8192
#: The narrowest compaction stage on the CPU (see ``rotorjax._engine.loop.MIN_STAGE``).
CPU_MIN_STAGE = 16
#: On a GPU, lanes per streaming multiprocessor of a chunk (a few resident warps each, so
#: the device is full while the slowest lanes finish) ...
GPU_LANES_PER_CORE = 256
#: ... and of the narrowest compaction stage (one warp each: below that a stage leaves SMs
#: idle and every iteration costs the same kernel launches as a full one).
GPU_MIN_STAGE_PER_CORE = 32
#: The multiprocessor count assumed for a GPU that does not report one.
GPU_CORES_DEFAULT = 108
#: The halvings ``Integrator(compaction=None)`` asks for in a long run on the CPU: one.
#: Each is one more copy of the loop to compile (about a second), and measured on the
#: README's 2-core machine (``scripts/bench_process.py``, compaction 0..3, cold and warm)
#: the second and third did not repay it even warm: below a few hundred lanes an
#: iteration's fixed cost (its kernel launches) dominates, so a narrower stage saves little.
CPU_COMPACTION = 1
#: ... and on a GPU: three (its stages stay thousands of lanes wide).
GPU_COMPACTION = 3
#: The lanes x cycles per device from which ``Integrator(compaction=None)`` compacts on the
#: CPU. The halving's loop copy costs 1.0-1.2 s of compilation (1.4-2.9 s with the tangents
#: of one exponent) on a cold cache, and saves 5-10 % of the loop, which takes about 8 us a
#: lane-cycle (15 us with the tangents; Tsit5, rtol 1e-8): it repays its compilation from
#: about two million lane-cycles. Measured on a 2-core Zen 5 EPYC (the README's fourth
#: round), first runs:
#: Fig. 4 x3 (0.5 M lane-cycles a device) 8.3-8.6 s without it against 9.2-9.7 s with it,
#: the same with the exponent 12.0-12.9 s against 14.5-15.8 s, the 3,375 rotors (1.0 M)
#: 13.5-14.1 s against 14.0-14.4 s.
CPU_COMPACT_FROM = 2**21
#: ... and on a GPU: the threshold all devices had before (not measured on one: no GPU was
#: lent to that work).
GPU_COMPACT_FROM = 2**17


class LanePlan(NamedTuple):
    """How wide the engine runs on a kind of device: the default lanes of a compiled call
    per device (``chunk``; ``None``: :data:`CPU_CHUNK` for the whole chunk, as on the CPU),
    the narrowest compaction stage (``min_stage``), the halvings of a long run when the
    integrator leaves them to the engine (``compaction``) and the lanes x cycles per device
    from which a run counts as long (``compact_from``)."""

    chunk: int | None
    min_stage: int
    compaction: int
    compact_from: int


def lane_plan(platform: str, cores: int | None = None) -> LanePlan:
    """The :class:`LanePlan` of a device of ``platform`` (``"cpu"``, ``"gpu"``, ``"cuda"``,
    ``"rocm"``, ...) with ``cores`` streaming multiprocessors (a GPU's ``core_count``).

    On the CPU: chunks of :data:`CPU_CHUNK` lanes, stages down to :data:`CPU_MIN_STAGE`,
    :data:`CPU_COMPACTION` halving from :data:`CPU_COMPACT_FROM` lane-cycles. On a GPU, sized
    for its width: :data:`GPU_LANES_PER_CORE` lanes per multiprocessor a chunk (bucketed,
    :func:`bucket_width`), stages no narrower than :data:`GPU_MIN_STAGE_PER_CORE` lanes per
    multiprocessor (a multiple of 8), :data:`GPU_COMPACTION` halvings from
    :data:`GPU_COMPACT_FROM` lane-cycles.
    """
    if platform.lower() not in ("gpu", "cuda", "rocm"):
        return LanePlan(None, CPU_MIN_STAGE, CPU_COMPACTION, CPU_COMPACT_FROM)
    sm = int(cores) if cores else GPU_CORES_DEFAULT
    return LanePlan(
        bucket_width(sm * GPU_LANES_PER_CORE), sm * GPU_MIN_STAGE_PER_CORE, GPU_COMPACTION,
        GPU_COMPACT_FROM,
    )  # fmt: skip


def device_lane_plan(device=None) -> LanePlan:
    """The :class:`LanePlan` of ``device`` (default: the first device of JAX's default
    backend)."""
    device = jax.devices()[0] if device is None else device
    return lane_plan(device.platform, getattr(device, "core_count", None))


def bucket_width(share: int) -> int:
    """The device share ``share`` rounded up to its bucket: a multiple of a quarter of the
    power of two below it, and of :data:`LANE_ALIGN` (so: the multiples of 8 up to 64, then
    80, 96, 112, 128, 160, ..., 768, 896, 1024, 1280, ...). Grids of different sizes within a
    bucket then run the same compiled program (one persistent-cache entry), for at most a
    quarter more lanes, all padding (padding lanes start flagged and stop costing steps at
    the first compaction stage)."""
    step = max(LANE_ALIGN, 1 << max((int(share) - 1).bit_length() - 3, 0))
    return -(-int(share) // step) * step


def chunk_lanes(n: int, chunk_size: int | None, multiple: int = 1, bucket: bool = False) -> int:
    """The lanes per compiled call for ``n`` lanes.

    About ``chunk_size or 8192``, the chunks balanced (10000 lanes run as two chunks of
    5000, not 8192 + 1808 padded to 8192), split over ``multiple`` devices with each
    device's share padded to a multiple of :data:`LANE_ALIGN`, or with ``bucket`` to its
    :func:`bucket_width`. A single rotor too runs on :data:`LANE_ALIGN` lanes: XLA compiles
    a one-lane program to code whose results can differ in the last bits from the same
    rotor's in a batch (seen in the tangent run, with XLA's default CPU emitters), so a
    rotor gives the same bits alone as in an atlas.

    **Arguments:** ``n`` the lanes to run, ``chunk_size`` the wished size (``None``: 8192),
    ``multiple`` the devices a chunk is split over, ``bucket`` whether to round the shares
    to buckets (for inputs whose padding costs nothing, see :func:`map_chunks`'s ``fill``).

    **Returns:** the chunk size, a multiple of ``multiple``.
    """
    size = max(min(n, chunk_size or CPU_CHUNK), 1)
    n_chunks = -(-n // size)
    size = -(-n // n_chunks)
    share = -(-size // multiple)
    if bucket:
        return bucket_width(share) * multiple
    return -(-share // LANE_ALIGN) * LANE_ALIGN * multiple


def _chunk_layout(start: int, stop: int, size: int, ndev: int):
    """Lane indices of one chunk (lanes ``start .. stop - 1`` in ``size`` slots, ``ndev``
    equal device shares) and the mask of its padding slots: the real lanes are spread evenly
    over the shares, each share padded at its end (with copies of lane ``start``)."""
    share = size // ndev
    per = -(-(stop - start) // ndev)
    idx = np.full(size, start)
    pad = np.ones(size, bool)
    for d in range(ndev):
        lo, hi = start + d * per, min(start + (d + 1) * per, stop)
        if hi > lo:
            idx[d * share : d * share + hi - lo] = np.arange(lo, hi)
            pad[d * share : d * share + hi - lo] = False
    return idx, pad


def map_chunks(
    fn,
    flat_inputs,
    n: int,
    chunk_size: int | None,
    progress=None,
    multiple: int = 1,
    devices=None,
    fill=None,
    bucket: bool = False,
):
    """Apply a compiled lane-batched ``fn`` to ``n`` lanes in equal chunks.

    The chunk size is :func:`chunk_lanes`; the last chunk and every device's share are
    padded to it, so ``fn`` compiles once. With several ``devices``, each chunk is split
    evenly over them and every device's share runs in its own host thread, placed on that
    device (on the CPU on the first one, :func:`rotorjax._engine.devices.share_targets`):
    the shares (on CPU cores, or GPUs) then run concurrently, each through the same
    per-share program, so the results are identical to one device.

    **Arguments:**

    - ``fn``: ``fn(*inputs)`` of lanes-first inputs, giving a pytree of lanes-first outputs;
    - ``flat_inputs``: the inputs (pytrees), ``n`` lanes each;
    - ``chunk_size``: the wished chunk size (``None``: 8192 on the CPU, a GPU's width
      there, :func:`device_lane_plan`), see :func:`chunk_lanes`;
    - ``progress``: ``progress(k)``, called with the number of lanes finished after each
      chunk;
    - ``multiple``: a chunk size multiple (so that a chunk splits evenly over that many
      devices); with ``devices`` it becomes their number;
    - ``devices``: a list of local devices to split each chunk over (``None`` or one: no
      split);
    - ``fill``: one entry per input, or ``None``: padding lanes are copies of lane 0, except
      for an input whose entry is a value: there they are that value (the engine pads
      initial states with NaN, so padding lanes are flagged at the start and cost no
      steps);
    - ``bucket``: round every device's share up to its :func:`bucket_width` (for inputs
      padded with a ``fill`` that costs nothing), so nearby batch sizes share one program.

    **Returns:** the outputs concatenated over the ``n`` lanes, as numpy arrays.
    """
    devices = list(devices) if devices is not None and len(devices) > 1 else None
    if devices is not None:
        multiple = len(devices)
        pool = concurrent.futures.ThreadPoolExecutor(len(devices))
        targets = share_targets(devices)
    if chunk_size is None:  # a GPU's width (the CPU keeps CPU_CHUNK for the whole chunk)
        plan = device_lane_plan(devices[0] if devices is not None else None)
        chunk_size = None if plan.chunk is None else plan.chunk * multiple
    size = chunk_lanes(n, chunk_size, multiple, bucket)
    step = chunk_lanes(n, chunk_size, multiple)  # the lanes of a chunk (balanced), <= size
    ndev = len(devices) if devices is not None else 1
    share = size // ndev
    outs = []
    for start in range(0, n, step):
        stop = min(start + step, n)
        idx, pad = _chunk_layout(start, stop, size, ndev)
        chunk = []
        for i, inputs in enumerate(flat_inputs):
            part = jax.tree_util.tree_map(lambda x, idx=idx: np.asarray(x)[idx], inputs)
            value = fill[i] if fill is not None else None
            if value is not None:
                part = np.where(pad.reshape(-1, *[1] * (part.ndim - 1)), value, part)
            chunk.append(part)
        if devices is None:
            with span("loop"):
                out = jax.tree_util.tree_map(np.asarray, fn(*chunk))
        else:

            def run(d, chunk=chunk):
                with span("loop"):
                    part = jax.tree_util.tree_map(
                        lambda x: jax.device_put(x[d * share : (d + 1) * share], targets[d]),
                        chunk,
                    )
                    return jax.tree_util.tree_map(np.asarray, fn(*part))

            parts = list(pool.map(run, range(ndev)))
            out = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0), *parts)
        outs.append(jax.tree_util.tree_map(lambda x, pad=pad: x[~pad], out))
        if progress is not None:
            progress(stop - start)
    if devices is not None:
        pool.shutdown()
    return jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0), *outs)


def check_output_memory(num_lanes: int, record_cycles: int, samples_per_cycle: int, n: int):
    """Refuse (before any work) a run whose recorded output would not fit in memory: the
    section ``(lanes, K, n)`` and the samples ``(lanes, K, S, n)`` (float64).

    **Raises:** ``BudgetError`` (from :func:`rotorjax._io.check_memory`) naming
    ``samples_per_cycle`` or ``record_cycles``.
    """
    per_lane = 8 * int(record_cycles) * n * (1 + int(samples_per_cycle))
    key = "samples_per_cycle" if samples_per_cycle > 1 else "record_cycles"
    check_memory(
        key,
        f"the recorded output of {num_lanes} rotors x {record_cycles} cycles"
        + (f" x {samples_per_cycle} samples" if samples_per_cycle else ""),
        float(num_lanes) * per_lane,
    )

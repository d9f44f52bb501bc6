"""Chunks: a batch of any size run through one compiled lane-batched program, a chunk at a
time, each chunk split evenly over the local devices.

A chunk has a fixed size (:func:`chunk_lanes`), so the program compiles once; the last
chunk and every device's share are padded, with each share a multiple of :data:`LANE_ALIGN`
lanes, so every lane runs through the same vectorised machine code whatever the batch,
chunk or device count: the results are bitwise equal. :func:`map_chunks` drives the chunks
(one host thread per device), and :func:`check_output_memory` refuses up front a run whose
output would not fit.
"""

from __future__ import annotations

import concurrent.futures

import jax
import numpy as np

from .._io import check_memory, span

#: Lanes per device are padded to a multiple of this, so that every lane runs through the
#: same vectorised machine code whatever the batch or device count (bitwise-equal results).
LANE_ALIGN = 8


#: The smallest device share that :func:`bucket_width` rounds to a bucket: below it a
#: share stays a multiple of :data:`LANE_ALIGN` (an 8-lane batch compiles to code of its own).
BUCKET_FROM = 16


def bucket_width(share: int) -> int:
    """The device share ``share`` rounded up to its bucket: a multiple of :data:`LANE_ALIGN`
    up to :data:`BUCKET_FROM`, then the next of ``2^k`` and ``3 * 2^(k-1)`` (16, 24, 32, 48,
    64, 96, ...). Grids of different sizes within a bucket then run the same compiled
    program (one persistent-cache entry), for at most a third more lanes, all padding (the
    padding lanes start flagged and cost no steps after the first compaction stage)."""
    aligned = -(-share // LANE_ALIGN) * LANE_ALIGN
    if aligned <= BUCKET_FROM:
        return aligned
    k = (aligned - 1).bit_length() - 1  # 2^k < aligned <= 2^(k+1)
    return 3 << (k - 1) if aligned <= 3 << (k - 1) else 2 << k


def chunk_lanes(n: int, chunk_size: int | None, multiple: int = 1, bucket: bool = False) -> int:
    """The lanes per compiled call for ``n`` lanes.

    About ``chunk_size or 8192``, the chunks balanced (10000 lanes run as two chunks of
    5000, not 8192 + 1808 padded to 8192), split over ``multiple`` devices with each
    device's share padded to a multiple of :data:`LANE_ALIGN` (a single lane stays a single
    lane, on one device), or with ``bucket`` to its :func:`bucket_width`.

    **Arguments:** ``n`` the lanes to run, ``chunk_size`` the wished size (``None``: 8192),
    ``multiple`` the devices a chunk is split over, ``bucket`` whether to round the shares
    to buckets (for inputs whose padding costs nothing, see :func:`map_chunks`'s ``fill``).

    **Returns:** the chunk size, a multiple of ``multiple``.
    """
    if n <= 1:
        return 1
    size = min(n, chunk_size or 8192)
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
    device: the devices (CPU cores as XLA host devices, or GPUs) then work concurrently,
    each on the same per-share program, so the results are identical to one device.

    **Arguments:**

    - ``fn``: ``fn(*inputs)`` of lanes-first inputs, giving a pytree of lanes-first outputs;
    - ``flat_inputs``: the inputs (pytrees), ``n`` lanes each;
    - ``chunk_size``: the wished chunk size (``None``: 8192), see :func:`chunk_lanes`;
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
                        lambda x: jax.device_put(x[d * share : (d + 1) * share], devices[d]),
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

"""An atlas's grid as lanes: the grid flattened, cut into chunks, and one chunk analysed.

The grid of an :class:`~rotorjax._specs.AtlasSpec` is flattened to lanes in C order over its
dimensions (``ic`` last) and cut into equal chunks; each chunk is one vmapped call of the
analysis (``rotorjax.analyse``), padded to the chunk size so that every chunk reuses one
compilation. :data:`RESULT_FIELDS` is the schema of what one lane yields.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from ..._analysis import analyse
from ..._engine import bucket_width
from ..._io import check_disk, check_memory, span
from ..._model import PARAM_NAMES, Params
from ..._specs import AtlasSpec

#: Per-lane result fields: (name, dtype, fill value, trailing dimension names).
RESULT_FIELDS = (
    ("motion", "i8", 0, ()),
    ("period", "i8", 0, ()),
    ("period_residual", "f8", np.nan, ()),
    ("margin", "f8", np.nan, ()),
    ("flags", "i8", 0, ()),
    ("settling_rate", "f8", np.nan, ()),
    ("period_tolerance", "f8", np.nan, ()),
    ("lyapunov", "f8", np.nan, ("exponent",)),
    ("lyapunov_stderr", "f8", np.nan, ("exponent",)),
    ("lyapunov_transient_max", "f8", np.nan, ()),
    ("sum_residual", "f8", np.nan, ()),
    ("spread", "f8", np.nan, ()),
    ("dimension", "f8", np.nan, ()),
    ("section", "f8", np.nan, ("point", "state")),
    ("final_state", "f8", np.nan, ("state",)),
    ("status", "i8", -1, ()),
    ("num_steps", "i8", 0, ()),
    ("spectrum_peaks", "f8", np.nan, ("peak", "peak_field")),
)
#: The same, by name: ``{name: (dtype, fill value, trailing dimension names)}``.
FIELD_SCHEMA = {name: (dtype, fill, dims) for name, dtype, fill, dims in RESULT_FIELDS}

#: Working memory per chunk the automatic chunk size aims at, bytes.
CHUNK_MEMORY = 512 * 2**20
MAX_CHUNK = 4096


def lane_inputs(spec: AtlasSpec) -> tuple[Params, np.ndarray]:
    """lane_inputs(spec) -> (params, y0)

    The grid flattened to lanes: ``Params`` with fields of shape ``(num_lanes,)`` and initial
    states ``(num_lanes, 4)``, in C order over ``spec.dims`` (``ic`` last).
    """
    shape = spec.shape
    p = spec.params().broadcast(shape[:-1])
    flat = {
        n: np.broadcast_to(np.asarray(getattr(p, n))[..., None], shape).reshape(-1)
        for n in PARAM_NAMES
    }
    y0 = np.broadcast_to(spec.initial_states(), (*shape, 4)).reshape(-1, 4)
    return Params(**flat), np.ascontiguousarray(y0)


#: The work one chunk aims at, in rotor-cycles (a tangent vector counted as another state):
#: on the 2-core machine of the README about 10 s of integration, so that what every chunk
#: pays once (its dispatch, the tail of its slowest rotor, its analysis) stays small.
CHUNK_WORK = 2**22
#: Chunks per device at least, when the grid allows: one is analysed and committed while
#: the next one integrates (``runners.IN_FLIGHT``), a killed run loses little, and the
#: devices stay balanced ...
MIN_CHUNKS = 2
#: ... but not by cutting chunks narrower than this (or than a device's whole share): below
#: a few hundred lanes a loop iteration's fixed cost (its kernel launches, about 3 us on the
#: CPU) dominates. Measured on the README's 2-core machine, the Fig. 4 x3 spec (252 rotors),
#: warm: 6.1, 5.9, 7.7 s as two chunks of 126, 7.1, 8.0, 8.9 s as four of 63 (interleaved).
MIN_CHUNK_WIDTH = 256


def auto_chunk_size(spec: AtlasSpec, num_devices: int = 1, max_chunk: int = MAX_CHUNK) -> int:
    """auto_chunk_size(spec, num_devices=1, max_chunk=MAX_CHUNK) -> lanes per chunk

    Chosen from the run's cost: at most about :data:`CHUNK_WORK` rotor-cycles a chunk (its
    cycles times one plus its tangent vectors per rotor), at least :data:`MIN_CHUNKS` chunks
    per device when that leaves them at least :data:`MIN_CHUNK_WIDTH` lanes wide (or a
    device's whole share), one chunk's working set (recorded samples, running exponents,
    sections) under ``CHUNK_MEMORY`` and at most ``max_chunk`` lanes; chunks are then
    equalised.
    """
    a, it = spec.analysis, spec.integration
    samples = a.samples_per_cycle if a.spectrum else 1
    per_lane = 8 * it.record_cycles * (4 * (samples + 1) + a.num_exponents * 2) + 8 * 4096
    cap = max(1, min(max_chunk, CHUNK_MEMORY // per_lane))
    n = spec.num_lanes
    tangents = {"none": 0, "largest": 1, "spectrum": 4}.get(a.lyapunov, a.num_exponents)
    work = (it.transient_cycles + it.record_cycles) * (1 + tangents)
    ndev = max(num_devices, 1)
    cap = min(cap, max(1, CHUNK_WORK // max(work, 1), 8 * ndev))
    share = min(math.ceil(n / ndev), MIN_CHUNK_WIDTH)  # the narrowest chunk worth cutting
    cap = min(cap, max(1, math.ceil(n / (MIN_CHUNKS * ndev)), share))
    chunks = math.ceil(n / cap)
    return math.ceil(n / chunks)


def check_budget(spec: AtlasSpec, out: str) -> None:
    """Refuse, before any work, an atlas that cannot fit: its grid's inputs in memory, one
    lane's working set in memory, the file on the disk that will hold ``out``
    (:mod:`rotorjax._budget`; ``ROTORJAX_ALLOW_LARGE=1`` lifts the limits)."""
    a, it = spec.analysis, spec.integration
    lanes = float(np.prod(spec.shape, dtype=float))
    check_memory("grid", f"the inputs of {lanes:.3g} rotors", lanes * 8 * (len(PARAM_NAMES) + 6))
    samples = a.samples_per_cycle if a.spectrum else 1
    per_lane = 8.0 * it.record_cycles * (4 * (samples + 1) + a.num_exponents * 2)
    check_memory("integration.record_cycles", "the working set of one rotor", per_lane)
    kept = min(a.section_points_kept, it.record_cycles)
    peaks = 2 * a.num_peaks * 3 if a.spectrum else 0
    per_row = 8.0 * (kept * 4 + 4 + a.num_exponents + peaks + 16)
    check_disk("grid", f"the atlas of {lanes:.3g} rotors", lanes * per_row, out)


def chunk_bounds(num_lanes: int, chunk_size: int) -> list[tuple[int, int]]:
    """The ``(start, stop)`` lanes of every chunk."""
    return [(s, min(s + chunk_size, num_lanes)) for s in range(0, num_lanes, chunk_size)]


def _default_analyse():
    """The analysis a chunk runs when none is given (a function, so tests can replace it)."""
    return analyse


def compute_chunk(
    spec: AtlasSpec,
    start: int,
    stop: int,
    chunk_size: int,
    analyse_fn: Callable | None = None,
    devices: int | None = None,
) -> dict[str, np.ndarray]:
    """compute_chunk(spec, start, stop, chunk_size, analyse_fn=None, devices=None) -> {field: array}

    Analyse lanes ``start:stop`` in one vmapped call, padded to the bucket of
    ``chunk_size`` (:func:`rotorjax._engine.bucket_width`) with lanes that start from NaN
    (flagged at once, they cost no steps): every chunk, and the chunks of another grid
    whose chunk size falls in the same bucket, reuse one compilation. Returns the result fields
    as numpy arrays with ``stop - start`` leading rows. Timed as the ``analysis`` stage
    (its engine calls as ``loop``, :func:`rotorjax._io.span`). ``devices``: the local devices
    the chunk's lanes are split over (``None``: all; the local runner gives 1 when it runs
    chunks side by side, one a worker).
    """
    with span("analysis"):
        return _compute_chunk(spec, start, stop, chunk_size, analyse_fn, devices)


def _compute_chunk(spec, start, stop, chunk_size, analyse_fn, devices=None):
    analyse = _default_analyse() if analyse_fn is None else analyse_fn
    params, y0 = lane_inputs(spec)
    width = bucket_width(chunk_size)  # one rotor too: the engine runs it on 8 lanes anyway
    idx = np.arange(start, start + width)
    pad = idx >= stop
    idx = np.where(pad, start, idx)
    p = Params(**{n: np.asarray(getattr(params, n))[idx] for n in PARAM_NAMES})
    # padding lanes start from NaN: flagged at once, they cost no steps (and are dropped)
    y = np.where(pad[:, None], np.nan, y0[idx])
    result = analyse(
        spec.model,
        p,
        y,
        transient_cycles=spec.integration.transient_cycles,
        record_cycles=spec.integration.record_cycles,
        integrator=dataclasses.replace(
            spec.integration.integrator(chunk_size=width), devices=devices
        ),
        **spec.analysis.kwargs(),
    )
    count = stop - start
    out = {}
    for name, (dtype, _, dims) in FIELD_SCHEMA.items():
        value = getattr(result, name, None)
        if value is None:
            continue
        arr = np.asarray(value)[:count]
        arr = arr.reshape(count, *arr.shape[1:])
        if arr.ndim != 1 + len(dims):
            raise ValueError(
                f"analyse returned {name} of shape {arr.shape}, expected {1 + len(dims)} axes"
            )
        out[name] = arr.astype(dtype)
    for name in ("motion", "period", "status"):
        if name not in out:
            raise ValueError(f"analyse returned no {name!r}")
    return out

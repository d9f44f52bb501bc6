"""Where the wall time of a job goes: a small profiler of stages.

Code marks what it does with :func:`span` (``with span("loop"): ...``), from any thread; JAX's
own trace, lowering and compile events (:mod:`jax.monitoring`) are recorded as the stages
``trace`` and ``compile``. A :class:`Profile` collects every span between its start and its
end and splits that wall time into :data:`STAGES` so that they add up to it: where spans of
several stages overlap (a compile inside a loop call, two worker threads), the instant goes
to the first of them in :data:`PRECEDENCE`, and an instant no span covers is ``other``. A
span costs nothing when no profile is running.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time

#: The stages of a profile, in the order they are shown.
STAGES = ("startup", "trace", "compile", "loop", "analysis", "write", "other")
#: Which stage an instant goes to when spans of several stages cover it.
PRECEDENCE = ("compile", "trace", "loop", "write", "analysis")
#: JAX's monitoring events (time spans) and the stage each one is.
JAX_SPANS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "trace",
    "/jax/core/compile/backend_compile_duration": "compile",
}
#: JAX's monitoring events counted by a profile.
JAX_COUNTS = {
    "/jax/compilation_cache/cache_hits": "cache_hits",
    "/jax/compilation_cache/cache_misses": "cache_misses",
}

_IMPORTED = time.time()  # the fallback start of the process
_LOCK = threading.Lock()
_ACTIVE: list[Profile] = []
_LISTENING: list[bool] = []


def process_start_time() -> float:
    """The ``time.time()`` this process started at (Linux: from ``/proc``, to 10 ms;
    elsewhere: when rotorjax's ground layer was imported)."""
    try:
        with open("/proc/self/stat", encoding="ascii") as fh:
            ticks = int(fh.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime", encoding="ascii") as fh:
            uptime = float(fh.read().split()[0])
    except (OSError, ValueError, IndexError):
        return _IMPORTED
    return time.time() - (uptime - ticks / os.sysconf("SC_CLK_TCK"))


def _record(stage: str, t0: float, t1: float) -> None:
    with _LOCK:
        for profile in _ACTIVE:
            profile.spans.append((stage, t0, t1))


def _count(name: str) -> None:
    with _LOCK:
        for profile in _ACTIVE:
            profile.counts[name] = profile.counts.get(name, 0) + 1


@contextlib.contextmanager
def span(stage: str):
    """Time the block as ``stage`` (one of :data:`PRECEDENCE`) in every running
    :class:`Profile`."""
    if not _ACTIVE:
        yield
        return
    t0 = time.time()
    try:
        yield
    finally:
        _record(stage, t0, time.time())


def _listen() -> None:
    """Register the JAX monitoring listeners, once per process."""
    if _LISTENING:
        return
    from jax import monitoring

    def on_span(event, start_time, end_time, **_):
        if _ACTIVE and event in JAX_SPANS:
            _record(JAX_SPANS[event], start_time, end_time)
        if _ACTIVE and event == "/jax/core/compile/backend_compile_duration":
            _count("programs")

    def on_event(event, **_):
        if _ACTIVE and event in JAX_COUNTS:
            _count(JAX_COUNTS[event])

    monitoring.register_event_time_span_listener(on_span)
    monitoring.register_event_listener(on_event)
    _LISTENING.append(True)


def split_stages(spans, t0: float, t1: float) -> dict[str, float]:
    """The wall time ``t0 .. t1`` split into the stages of ``spans`` (``(stage, start,
    end)``): each instant goes to the first stage of :data:`PRECEDENCE` whose span covers
    it, else to ``other``. The values add up to ``t1 - t0``."""
    rank = {s: i for i, s in enumerate(PRECEDENCE)}
    edges = []
    for stage, a, b in spans:
        a, b = max(a, t0), min(b, t1)
        if b > a and stage in rank:
            edges += [(a, 1, rank[stage]), (b, -1, rank[stage])]
    edges.sort()
    out = dict.fromkeys(PRECEDENCE, 0.0) | {"other": 0.0}
    active = [0] * len(PRECEDENCE)
    last = t0
    for when, step, r in edges + [(t1, 0, 0)]:
        top = next((i for i, k in enumerate(active) if k > 0), None)
        out["other" if top is None else PRECEDENCE[top]] += when - last
        active[r] += step
        last = when
    return out


class Profile:
    """The wall time of one job, by stage: use as ``with Profile(started) as p: ...``, then
    :meth:`summary`.

    **Arguments:** ``started``: the ``time.time()`` the job began (default: when the profile
    starts); the time from it to the start of the profile is the ``startup`` stage (give
    :func:`process_start_time` to count the interpreter's start and the imports).
    """

    def __init__(self, started: float | None = None):
        self.started = started
        self.spans: list[tuple[str, float, float]] = []
        self.counts: dict[str, int] = {}
        self.t0 = self.t1 = None

    def __enter__(self) -> Profile:
        _listen()
        self.t0 = time.time()
        if self.started is None or self.started > self.t0:
            self.started = self.t0
        with _LOCK:
            _ACTIVE.append(self)
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> None:
        """Stop collecting (the summary then covers the time up to now)."""
        with _LOCK:
            if self in _ACTIVE:
                _ACTIVE.remove(self)
        if self.t1 is None:
            self.t1 = time.time()

    def summary(self) -> dict:
        """``{"stages": {stage: seconds}, "total": seconds, "programs": n, "cache_hits": n,
        "cache_misses": n}``: the stages (:data:`STAGES`, adding up to ``total``) up to now
        (or to :meth:`stop`), and in that time the XLA programs JAX compiled or loaded from
        its persistent cache, and that cache's hits and misses."""
        t1 = time.time() if self.t1 is None else self.t1
        with _LOCK:
            spans = list(self.spans)
            counts = dict(self.counts)
        split = split_stages(spans, self.t0, t1)
        stages = {s: 0.0 for s in STAGES} | split | {"startup": self.t0 - self.started}
        out = {"stages": {s: round(stages[s], 4) for s in STAGES}}
        out["total"] = round(t1 - self.started, 4)
        for key in ("programs", "cache_hits", "cache_misses"):
            out[key] = counts.get(key, 0)
        return out


def format_profile(profile: dict) -> str:
    """One line per stage (seconds and share of the total), then the compilations."""
    total = profile["total"] or float("nan")
    lines = [
        f"  {stage:<9s} {sec:8.2f} s  {100 * sec / total:5.1f} %"
        for stage, sec in profile["stages"].items()
    ]
    lines.append(f"  {'total':<9s} {profile['total']:8.2f} s")
    lines.append(
        f"  programs compiled or loaded: {profile['programs']} (persistent cache: "
        f"{profile['cache_hits']} hits, {profile['cache_misses']} misses)"
    )
    return "\n".join(lines)

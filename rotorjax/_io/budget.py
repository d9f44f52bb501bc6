"""Sizes refused before any work: what a run would allocate, against what the machine has.

A grid of 10^9 rotors, a billion recorded cycles or ``max_period = 1e9`` would allocate until
the kernel kills the process; each is refused at once instead, with a ``ValueError``
(:class:`BudgetError`) naming the key, the estimate and the limit. Users who mean it set
``ROTORJAX_ALLOW_LARGE=1`` (the command line's ``--allow-large``). The memory limit is half
the machine's physical memory, or ``ROTORJAX_MEMORY_LIMIT`` (bytes, or with a ``K``/``M``/
``G``/``T`` suffix); the disk limit is the free space of the output's file system.
"""

from __future__ import annotations

import os
import shutil

#: The largest number of forcing cycles of one run (transient + recorded): the engine's
#: per-lane cycle counters and step budgets stay far inside int64.
MAX_CYCLES = 2**40
#: The largest count any integer setting takes (samples per cycle, max_period, points of a
#: grid axis ...): beyond it no run fits in memory anyway.
MAX_COUNT = 10**9


class BudgetError(ValueError):
    """A run would need more memory or disk than allowed."""


def allow_large() -> bool:
    """Whether ``ROTORJAX_ALLOW_LARGE`` lifts the size limits."""
    return os.environ.get("ROTORJAX_ALLOW_LARGE", "").strip().lower() in ("1", "true", "yes")


def _parse_size(text: str) -> int:
    text = text.strip().upper()
    factor = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text[-1:], 1)
    return int(float(text[:-1] if factor > 1 else text) * factor)


def memory_limit() -> int:
    """The memory a run may plan to allocate, in bytes."""
    env = os.environ.get("ROTORJAX_MEMORY_LIMIT")
    if env:
        try:
            return _parse_size(env)
        except ValueError:
            raise ValueError(f"ROTORJAX_MEMORY_LIMIT: not a size, got {env!r}") from None
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 * 2**30


def disk_limit(path: str) -> int:
    """The free space of the file system that will hold ``path``, in bytes."""
    d = os.path.dirname(os.path.abspath(os.fspath(path))) or "."
    try:
        return shutil.disk_usage(d).free
    except OSError:
        return 2**62


def human(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(nbytes) < 1024 or unit == "PiB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024
    return f"{nbytes:.3g} PiB"  # pragma: no cover


def check_memory(key: str, what: str, nbytes: float) -> None:
    """Refuse when ``nbytes`` of memory for ``what`` exceed :func:`memory_limit`."""
    limit = memory_limit()
    if nbytes > limit and not allow_large():
        raise BudgetError(
            f"{key}: {what} would take {human(nbytes)} of memory, more than the limit of "
            f"{human(limit)} (set ROTORJAX_ALLOW_LARGE=1 if you mean it)"
        )


def check_disk(key: str, what: str, nbytes: float, path: str) -> None:
    """Refuse when ``nbytes`` for ``what`` exceed the free space where ``path`` goes."""
    limit = disk_limit(path)
    if nbytes > limit and not allow_large():
        raise BudgetError(
            f"{key}: {what} would take {human(nbytes)} of disk, more than the "
            f"{human(limit)} free for {path} (set ROTORJAX_ALLOW_LARGE=1 if you mean it)"
        )


def check_count(key: str, value, lo: int, hi: int = MAX_COUNT) -> int:
    """An integer setting in ``lo..hi``; a ``ValueError`` naming ``key`` otherwise."""
    import numpy as np

    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{key} must be an integer >= {lo}, got {value!r}")
    if value < lo:
        raise ValueError(f"{key} must be an integer >= {lo}, got {value!r}")
    if value > hi:
        raise ValueError(f"{key} must be at most {hi:.3g}, got {value!r}")
    return int(value)

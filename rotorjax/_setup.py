"""Process-wide JAX settings for entry points (the CLI, scripts, notebooks).

Library code never calls this behind the user's back; an entry point calls it once, first.
"""

from __future__ import annotations

import gc
import os

#: XLA flags the entry points add (unless ``XLA_FLAGS`` already sets them): XLA's legacy
#: elemental emitters for CPU fusions, not its newer fusion emitters. The engine's loop
#: program then compiles in about 60 % of the time (1.1 s against 1.9 s for a 128-lane,
#: one-halving chunk, three interleaved pairs) and runs as fast, with bitwise the same
#: results (every result field of the README's three benchmark atlases compared).
XLA_CPU_FLAGS = {"xla_cpu_use_fusion_emitters": "false"}

#: What the entry points add on a CPU with AVX-512 (:func:`cpu_has_avx512`): XLA then
#: vectorises for 512-bit registers (8 doubles a lane group, not its default 256-bit 4). The
#: engine's loop runs across the lanes, elementwise, so every lane's arithmetic is the same,
#: only 8 lanes at a time: on a Zen 5 EPYC the loop stage of the README's three benchmark
#: atlases took 16-27 % less time, with every result field bitwise equal.
XLA_AVX512_FLAGS = {"xla_cpu_prefer_vector_width": "512"}


def cpu_has_avx512(cpuinfo: str = "/proc/cpuinfo") -> bool:
    """Whether this host's CPU has AVX-512F, from the ``flags`` line of ``cpuinfo`` (Linux);
    ``False`` where that file cannot be read (macOS, Windows: XLA's default stays)."""
    try:
        with open(cpuinfo) as f:
            for line in f:
                if line.startswith("flags"):
                    return "avx512f" in line.split()
    except OSError:
        pass
    return False


def entry_xla_flags() -> dict[str, str]:
    """The XLA flags :func:`setup_jax` adds on this host: :data:`XLA_CPU_FLAGS`, and
    :data:`XLA_AVX512_FLAGS` where the CPU has AVX-512."""
    return {**XLA_CPU_FLAGS, **(XLA_AVX512_FLAGS if cpu_has_avx512() else {})}


def add_xla_flags() -> None:
    """Add :func:`entry_xla_flags` to ``$XLA_FLAGS`` (read when XLA starts; a flag the user
    set there is kept)."""
    flags = os.environ.get("XLA_FLAGS", "")
    for name, value in entry_xla_flags().items():
        if f"--{name}=" not in flags:
            flags = f"{flags} --{name}={value}".strip()
    os.environ["XLA_FLAGS"] = flags


def freeze_imports() -> None:
    """Put every object alive now out of the cyclic garbage collector's reach
    (``gc.freeze``): after the imports, the interpreter's, NumPy's and JAX's objects,
    hundreds of thousands, which every full collection walks otherwise, and JAX's tracing
    sets off many. For the command line once its imports are done (a library user's
    process is left alone); refcounting still frees what becomes unreferenced."""
    gc.freeze()


#: The suffix of a JAX compilation-cache entry (``jax._src.lru_cache``).
CACHE_ENTRY_SUFFIX = "-cache"


def drop_empty_cache_entries(cache: str) -> int:
    """Remove the empty entries of a JAX compilation cache.

    JAX writes an entry in place, not under a temporary name, and never rewrites one that
    exists: a process killed while writing one leaves an empty file that every later run
    warns about and compiles again, for ever. An empty entry holds nothing, so removing it
    lets the next compilation write it whole.

    **Arguments:**

    - `cache`: the cache folder (missing or unreadable: nothing is done).

    **Returns:**

    How many entries were removed.
    """
    removed = 0
    try:
        entries = list(os.scandir(cache))
    except OSError:
        return 0
    for entry in entries:
        try:
            if (
                entry.name.endswith(CACHE_ENTRY_SUFFIX)
                and entry.is_file(follow_symlinks=False)
                and entry.stat(follow_symlinks=False).st_size == 0
            ):
                os.remove(entry.path)
                removed += 1
        except OSError:  # removed meanwhile, or not ours to remove
            continue
    return removed


def setup_jax(devices: int | None = None, cache: str | None = None) -> None:
    """Set JAX up as rotorjax's entry points do: float64, every core a device, a compile cache.

    Switch JAX to float64, expose ``devices`` CPU cores as XLA host devices (default: all
    cores; the engine splits its lanes over them) and turn on the persistent compilation
    cache in ``cache`` (default ``$ROTORJAX_CACHE`` or ``~/.cache/rotorjax/jax``; ``"0"``
    turns it off), so a second run starts without recompiling; and add
    :func:`entry_xla_flags` to ``$XLA_FLAGS`` (faster compilation and, on a CPU with AVX-512,
    wider vectors; bitwise the same results for the models :class:`rotorjax.Integrator`'s
    **Bitwise** note names, the same to rounding for others).

    The device count can only be set before JAX's backend starts: if it already has, the
    current devices are kept (float64 and the cache are still set).

    **Arguments:**

    - ``devices``: the number of CPU devices (default: ``os.cpu_count()``);
    - ``cache``: the compilation-cache folder (default ``$ROTORJAX_CACHE`` or
      ``~/.cache/rotorjax/jax``; ``"0"``: no persistent cache).

    **Returns:** nothing; it changes JAX's process-wide configuration, so call it once, first.
    """
    add_xla_flags()
    import jax

    jax.config.update("jax_enable_x64", True)
    try:
        jax.config.update("jax_num_cpu_devices", devices or os.cpu_count() or 1)
    except RuntimeError:  # the backend is already running: keep its devices
        pass
    cache = os.environ.get("ROTORJAX_CACHE", "") if cache is None else cache
    cache = cache or os.path.expanduser("~/.cache/rotorjax/jax")
    if cache != "0":
        drop_empty_cache_entries(cache)
        jax.config.update("jax_compilation_cache_dir", cache)
        # every program, however small: a rerun then compiles nothing (loading a small
        # program from the cache takes milliseconds, compiling it tens of them)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)

"""Process-wide JAX settings for entry points (the CLI, scripts, notebooks).

Library code never calls this behind the user's back; an entry point calls it once, first.
"""

from __future__ import annotations

import os

#: XLA flags the entry points add (unless ``XLA_FLAGS`` already sets them): XLA's legacy
#: elemental emitters for CPU fusions, not its newer fusion emitters. The engine's loop
#: program then compiles in about 60 % of the time (1.1 s against 1.9 s for a 128-lane,
#: one-halving chunk, three interleaved pairs) and runs as fast, with bitwise the same
#: results (every result field of the README's three benchmark atlases compared).
XLA_CPU_FLAGS = {"xla_cpu_use_fusion_emitters": "false"}


def _xla_cpu_flags() -> None:
    """Add :data:`XLA_CPU_FLAGS` to ``$XLA_FLAGS`` (read when XLA starts; a flag the user
    set there is kept)."""
    flags = os.environ.get("XLA_FLAGS", "")
    for name, value in XLA_CPU_FLAGS.items():
        if f"--{name}=" not in flags:
            flags = f"{flags} --{name}={value}".strip()
    os.environ["XLA_FLAGS"] = flags


def setup_jax(devices: int | None = None, cache: str | None = None) -> None:
    """Set JAX up as rotorjax's entry points do: float64, every core a device, a compile cache.

    Switch JAX to float64, expose ``devices`` CPU cores as XLA host devices (default: all
    cores; the engine splits its lanes over them) and turn on the persistent compilation
    cache in ``cache`` (default ``$ROTORJAX_CACHE`` or ``~/.cache/rotorjax/jax``; ``"0"``
    turns it off), so a second run starts without recompiling; and add
    :data:`XLA_CPU_FLAGS` to ``$XLA_FLAGS`` (faster compilation, the same results).

    The device count can only be set before JAX's backend starts: if it already has, the
    current devices are kept (float64 and the cache are still set).

    **Arguments:**

    - ``devices``: the number of CPU devices (default: ``os.cpu_count()``);
    - ``cache``: the compilation-cache folder (default ``$ROTORJAX_CACHE`` or
      ``~/.cache/rotorjax/jax``; ``"0"``: no persistent cache).

    **Returns:** nothing; it changes JAX's process-wide configuration, so call it once, first.
    """
    _xla_cpu_flags()
    import jax

    jax.config.update("jax_enable_x64", True)
    try:
        jax.config.update("jax_num_cpu_devices", devices or os.cpu_count() or 1)
    except RuntimeError:  # the backend is already running: keep its devices
        pass
    cache = os.environ.get("ROTORJAX_CACHE", "") if cache is None else cache
    cache = cache or os.path.expanduser("~/.cache/rotorjax/jax")
    if cache != "0":
        jax.config.update("jax_compilation_cache_dir", cache)
        # every program, however small: a rerun then compiles nothing (loading a small
        # program from the cache takes milliseconds, compiling it tens of them)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)

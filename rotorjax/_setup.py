"""Process-wide JAX settings for entry points (the CLI, scripts, notebooks).

Library code never calls this behind the user's back; an entry point calls it once, first.
"""

from __future__ import annotations

import os


def setup_jax(devices: int | None = None, cache: str | None = None) -> None:
    """Set JAX up as rotorjax's entry points do: float64, every core a device, a compile cache.

    Switch JAX to float64, expose ``devices`` CPU cores as XLA host devices (default: all
    cores; the engine splits its lanes over them) and turn on the persistent compilation
    cache in ``cache`` (default ``$ROTORJAX_CACHE`` or ``~/.cache/rotorjax/jax``; ``"0"``
    turns it off), so a second run starts without recompiling.

    The device count can only be set before JAX's backend starts: if it already has, the
    current devices are kept (float64 and the cache are still set).

    **Arguments:**

    - ``devices``: the number of CPU devices (default: ``os.cpu_count()``);
    - ``cache``: the compilation-cache folder (default ``$ROTORJAX_CACHE`` or
      ``~/.cache/rotorjax/jax``; ``"0"``: no persistent cache).

    **Returns:** nothing; it changes JAX's process-wide configuration, so call it once, first.
    """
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

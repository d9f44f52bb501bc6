"""The profiler of stages: spans from threads and JAX events split into stages that add up."""

import threading
import time

import jax
import jax.numpy as jnp
import numpy as np

from rotorjax._io import STAGES, Profile, format_profile, process_start_time, span
from rotorjax._io.timing import split_stages


def test_overlapping_spans_go_to_the_first_stage_of_the_precedence():
    spans = [("analysis", 0.0, 10.0), ("loop", 1.0, 6.0), ("compile", 2.0, 3.0)]
    spans += [("loop", 5.0, 7.0), ("write", 8.0, 9.0), ("write", 12.0, 13.0)]
    out = split_stages(spans, 0.0, 14.0)
    assert out["compile"] == 1.0 and out["loop"] == 5.0 and out["write"] == 2.0
    assert out["analysis"] == 3.0 and out["other"] == 3.0  # 10-12 and 13-14
    assert abs(sum(out.values()) - 14.0) < 1e-12


def test_profile_collects_threads_and_jax_compiles():
    started = time.time()
    with Profile(started) as prof:

        def work():
            with span("analysis"):
                time.sleep(0.05)

        t = threading.Thread(target=work)
        t.start()
        t.join()
        f = jax.jit(lambda x: jnp.sin(x) * 3.0 + float(np.pi))  # a program not seen before
        with span("loop"):
            f(jnp.arange(7.0)).block_until_ready()
    s = prof.summary()
    assert list(s["stages"]) == list(STAGES)
    assert s["stages"]["analysis"] >= 0.04 and s["stages"]["compile"] > 0
    assert s["programs"] >= 1
    assert abs(sum(s["stages"].values()) - s["total"]) < 1e-3
    assert "total" in format_profile(s)
    with span("loop"):  # no profile running: nothing recorded
        pass
    assert prof.summary() == s


def test_process_start_time_is_before_now():
    t = process_start_time()
    assert t <= time.time() and time.time() - t < 24 * 3600

"""What several test folders share: the repository root, and the atlas fixtures (a small
grid spec, a deterministic stand-in for ``analyse``, and file comparison)."""

import pathlib
from types import SimpleNamespace

import h5py
import numpy as np

from rotorjax._studies.atlas.file import open_file

#: The repository's root folder (tests live in ``ROOT/tests/<subpackage>/``).
ROOT = pathlib.Path(__file__).resolve().parent.parent
SCRIPTS = ROOT / "scripts"
#: The example specs shipped inside the package (``rotorjax example`` lists them).
SPECS = ROOT / "rotorjax" / "examples"
NOTEBOOKS = ROOT / "notebooks"

SPEC = {
    "model": "coupled",
    "title": "test grid",
    "grid": {
        "r": 3.5,
        "damping": {"he": [0.05, 0.0], "hi": [0.0, 0.05]},
        "B0": {"start": 0.02, "stop": 0.08, "step": 0.02},
        "B1": {"start": 0.02, "stop": 0.24, "step": 0.02},
    },
    "initial_conditions": {"S1": [0.0, 0.0, 0.0, 0.0], "S2": [0.1, 0.0, 0.0, 0.0]},
    "integration": {"transient_cycles": 3, "record_cycles": 12},
    "analysis": {"section_points_kept": 8},
}


def fake_analyse(model, params, y0, *, transient_cycles, record_cycles, **kw):
    """A deterministic stand-in for rotorjax.analyse with the same result fields."""
    B0, B1, he = (np.asarray(getattr(params, n)) for n in ("B0", "B1", "he"))
    y0 = np.asarray(y0)
    n = B0.shape[0]
    code = 1 + (np.round(B0 * 100).astype(int) + np.round(B1 * 50).astype(int)) % 5
    period = np.where(code == 2, 2 + 2 * (np.round(B1 * 50).astype(int) % 3), 1)
    k = 4 if kw.get("lyapunov") == "spectrum" else 1
    K = min(kw.get("section_points_kept", 64), record_cycles)
    sec = y0[:, None, :] + (B0 + B1 + he)[:, None, None] * np.arange(K)[None, :, None]
    return SimpleNamespace(
        motion=code,
        period=period,
        period_residual=B0 * 1e-9,
        margin=B1 - B0,
        flags=np.where(B1 < B0, 1, 0),  # Flag.disagree where the margin is negative
        lyapunov=np.tile((B1 - B0 - he)[:, None], (1, k)),
        lyapunov_stderr=np.tile((1e-4 * (1 + B0))[:, None], (1, k)),
        lyapunov_transient_max=B1 + he,
        sum_residual=np.zeros(n),
        spread=B0 * y0[:, 0],
        dimension=B1,
        section=sec,
        final_state=sec[:, -1],
        status=np.zeros(n, int),
        num_steps=np.full(n, 100),
        spectrum_peaks=None,
    )


def read_all(path):
    """Every dataset of an atlas: the finished file, or an unfinished run's pieces."""
    out = {}
    with open_file(str(path)) as f:
        f.visititems(
            lambda name, obj: (
                out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None
            )
        )
    return out


def assert_same_results(a, b):
    da, db = read_all(a), read_all(b)
    assert set(da) == set(db)
    for k in da:
        np.testing.assert_array_equal(da[k], db[k], err_msg=k)


def slow_fake_analyse(model, params, y0, **kw):
    """:func:`fake_analyse` taking 0.3 s, and refusing to run without float64 (so a Dask
    worker started without ``JAX_ENABLE_X64`` shows whether the task set it): a chunk slow
    enough for a test to kill a process mid-run."""
    import time

    import jax.numpy as jnp

    if jnp.zeros(()).dtype != np.float64:
        raise RuntimeError("float64 is off in this process")
    time.sleep(0.3)
    return fake_analyse(model, params, y0, **kw)


def first_chunk_fails_analyse(model, params, y0, **kw):
    """:func:`slow_fake_analyse`, except on the chunk holding the grid's first rotor
    (``SPEC``'s B0 = B1 = 0.02, he = 0.05, at rest), which fails at once: a chunk that
    fails while others are being computed."""
    first = [float(np.asarray(getattr(params, n))[0]) for n in ("B0", "B1", "he")]
    if np.allclose(first, [0.02, 0.02, 0.05]) and not np.asarray(y0)[0].any():
        raise RuntimeError("this chunk fails")
    return slow_fake_analyse(model, params, y0, **kw)


def same_bits(a, b):
    """Two pytrees of arrays are the same bits, leaf by leaf (shapes and dtypes too)."""
    import jax

    la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb, strict=True):
        x, y = np.atleast_1d(np.asarray(x)), np.atleast_1d(np.asarray(y))
        assert x.shape == y.shape and x.dtype == y.dtype
        assert np.array_equal(x.view(np.uint8), y.view(np.uint8))

"""Atlases larger than memory: chunked, compressed datasets; ``open_atlas`` lazy (dask-backed)
reading only what a selection asks for; ``atlas info`` and ``atlas plot`` on a 10^6-rotor
file in bounded memory (peak RSS measured in a subprocess)."""

import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

pytest.importorskip("dask")
if not os.path.exists("/proc/self/status"):
    pytest.skip("peak RSS is read from /proc (Linux)", allow_module_level=True)

from helpers import ROOT, SPEC, fake_analyse  # noqa: E402

from rotorjax._studies.atlas import atlas_info, open_atlas, run_atlas  # noqa: E402
from rotorjax._studies.atlas.read import LazyField  # noqa: E402

#: 10 damping pairs x 200 B0 x 250 B1 x 2 initial states = 10^6 rotors.
MILLION = {
    "model": "coupled",
    "title": "a million rotors",
    "grid": {
        "r": 3.5,
        "damping": {
            "he": {"start": 0.0, "stop": 0.09, "num": 10},
            "hi": {"start": 0.0, "stop": 0.0, "num": 10},
        },
        "B0": {"start": 0.01, "stop": 0.2, "num": 200},
        "B1": {"start": 0.01, "stop": 0.25, "num": 250},
    },
    "initial_conditions": {"S1": [0.0, 0.0, 0.0, 0.0], "S2": [0.1, 0.0, 0.0, 0.0]},
    "integration": {"transient_cycles": 3, "record_cycles": 12},
    "analysis": {"section_points_kept": 8},
}
#: The stated bound: peak RSS growth (MiB) over the imports, for opening the 10^6-rotor file
#: and loading one B0 row (5000 rotors) / for ``atlas info`` / for ``atlas plot`` of one
#: (damping, ic) panel. Reading the results whole costs about 480 MiB.
ROW_MIB, INFO_MIB, PLOT_MIB = 64, 64, 128

MEASURE = """
import json, sys
def rss():  # peak RSS of this process (VmHWM: reset at exec, unlike ru_maxrss), MiB
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
import jax
jax.config.update("jax_enable_x64", True)
import dask.array, matplotlib, xarray
matplotlib.use("Agg")
import rotorjax, rotorjax.plot
from rotorjax._cli import main
base = rss()
out = {{}}
{body}
out["growth_mib"] = rss() - base
out["base_mib"] = base
print(json.dumps(out))
"""


def measure(body: str, tmp_path) -> dict:
    code = MEASURE.format(body=body)
    env = {"PYTHONPATH": str(ROOT), "JAX_PLATFORMS": "cpu", "PATH": "/usr/bin:/bin"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def million(tmp_path_factory):
    """A synthetic 10^6-rotor atlas written by run_atlas (fake analysis, 8 chunks)."""
    path = tmp_path_factory.mktemp("million") / "million.h5"
    run_atlas(MILLION, str(path), chunk_size=2**17, quiet=True, analyse_fn=fake_analyse)
    return path


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("small") / "small.h5"
    run_atlas(SPEC, str(path), chunk_size=8, quiet=True, analyse_fn=fake_analyse)
    return path


def test_lazy_reading_equals_eager(small):
    eager, lazy = open_atlas(str(small), lazy=False), open_atlas(str(small), lazy=True)
    assert lazy.attrs["lazy"] and not eager.attrs["lazy"]
    assert lazy["motion"].chunks is not None and eager["motion"].chunks is None
    for name in eager.data_vars:
        np.testing.assert_array_equal(lazy[name].values, eager[name].values, err_msg=name)
    row = {"B0": 0.04, "method": "nearest"}
    for name in ("motion_label", "section", "lyapunov", "r"):
        np.testing.assert_array_equal(
            lazy[name].sel(**row).values, eager[name].sel(**row).values, err_msg=name
        )
    sub = dict(damping=1, B1=slice(3, 9, 2), ic=[0, 1])
    np.testing.assert_array_equal(lazy["section"].isel(sub).values, eager["section"].isel(sub))
    assert open_atlas(str(small)).attrs["lazy"] is False  # a small file is read whole


def test_lazy_field_reads_any_key_like_numpy(tmp_path):
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3, 4, 5, 2, 3))
    with h5py.File(tmp_path / "u.h5", "w") as f:
        f["x"], f["p"] = a.reshape(-1, 3), a[..., 0]
    flat = LazyField(str(tmp_path / "u.h5"), "x", a.shape, "f8", True, 1)
    grid = LazyField(str(tmp_path / "u.h5"), "p", a.shape[:-1], "f8", False)
    keys = [
        (1,), (slice(None), 2), (slice(0, 2), slice(1, 3), slice(None), 1), (Ellipsis, 0),
        (slice(None, None, -1),), ([0, 2],), (slice(None), slice(None), [4, 1]),
        (0, 0, 0, 0), (slice(1, 1),), (slice(None), slice(None, None, 2), 3),
    ]  # fmt: skip
    for key in keys:
        np.testing.assert_array_equal(flat[key], a[key], err_msg=str(key))
        np.testing.assert_array_equal(grid[key], a[..., 0][key], err_msg=str(key))


@pytest.mark.slow
def test_large_datasets_are_chunked_and_compressed(million, small):
    with h5py.File(million) as f:
        for name in ("motion", "section", "lyapunov"):
            ds = f["results"][name]
            assert ds.compression == "gzip" and ds.shuffle, name
            row = int(np.prod(ds.shape[1:])) * ds.dtype.itemsize
            assert ds.chunks[1:] == ds.shape[1:] and ds.chunks[0] * row <= 128 * 2**10
        assert f["params"]["r"].compression == "gzip"
        print(f"{million.stat().st_size / 10**6:.1f} bytes per rotor (fake analysis)")
    with h5py.File(small) as f:  # small datasets stay contiguous
        assert f["results"]["motion"].chunks is None


@pytest.mark.slow
def test_one_B0_row_of_a_million_rotors_reads_only_that_row(million, tmp_path):
    body = f"""
ds = rotorjax.open_atlas({str(million)!r})
out["lazy"] = ds.attrs["lazy"]
row = ds.isel(B0=17).load()
out["rotors"] = int(row["motion"].size)
out["labels"] = sorted(set(row["motion_label"].values.ravel().tolist()))
"""
    got = measure(body, tmp_path)
    assert got["lazy"] and got["rotors"] == 5000
    here = open_atlas(str(million)).isel(B0=17)  # the same row read in this process
    assert got["labels"] == sorted(set(here["motion_label"].values.ravel().tolist()))
    assert got["growth_mib"] < ROW_MIB, got


@pytest.mark.slow
def test_atlas_info_and_plot_of_a_million_rotors_in_bounded_memory(million, tmp_path):
    info = measure(f"main(['atlas', 'info', {str(million)!r}, '--json'])", tmp_path)
    assert info["growth_mib"] < INFO_MIB, info
    summary = atlas_info(str(million))
    assert summary["rotors_done"] == summary["num_rotors"] == 10**6
    assert sum(summary["motion_counts"].values()) == 10**6
    codes = np.asarray(h5py.File(million)["results/motion"][:])  # the oracle, read whole
    assert summary["motion_counts"]["chaotic"] == int(np.count_nonzero(codes == 5))
    png = tmp_path / "map.png"
    body = f"""
main(['atlas', 'plot', {str(million)!r}, '--select', 'he=0.05', '--select', 'ic=S1',
      '--out', {str(png)!r}])
"""
    plot = measure(body, tmp_path)
    assert plot["growth_mib"] < PLOT_MIB, plot
    assert png.stat().st_size > 10_000

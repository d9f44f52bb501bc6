"""An atlas (and a bifurcation sweep) opens with ``xarray.open_dataset(path,
engine="h5netcdf")`` (the file's netCDF-4 view, rotorjax._io.netcdf) with the variables,
coordinates, values and attributes that ``open_atlas`` gives; its own layout (``/results``
per lane, ``/coords``, ``/params``) is untouched."""

import subprocess
import sys

import h5netcdf
import h5py
import numpy as np
import pytest
import xarray as xr
from helpers import SPEC, fake_analyse

from rotorjax._studies.atlas import open_atlas, run_atlas
from rotorjax._studies.atlas.file import open_file
from rotorjax._studies.sweeps import run_sweep

#: What only one of the two readers gives: open_atlas derives the labels, the file also
#: holds the per-chunk progress flags.
ONLY_OPEN_ATLAS, ONLY_XARRAY = {"motion_label"}, {"done"}

PHYSICAL = {
    "grid": {
        "L": 0.3, "d": 1.2e-3, "m": 1.0, "E": 206e9, "T0": [150.0, 170.0],
        "omega": {"start": 50.0, "stop": 150.0, "num": 3}, "e": 1e-4, "zeta_e": 0.01,
    },
    "integration": {"transient_cycles": 3, "record_cycles": 12},
    "analysis": {"section_points_kept": 8},
}  # fmt: skip


def _values(var) -> np.ndarray:
    """A variable's values, text as ``str`` (xarray reads stored bytes as objects)."""
    v = np.asarray(var.values)
    return v.astype(str) if v.dtype.kind in "OUS" else v


def assert_same_dataset(ours, theirs, only_ours=ONLY_OPEN_ATLAS, only_theirs=ONLY_XARRAY):
    """``theirs`` (xarray's reading of the file) has the variables and coordinates of
    ``ours`` (open_atlas), by name, dimensions, values and attributes."""
    assert set(ours.variables) - only_ours == set(theirs.variables) - only_theirs
    assert set(ours.coords) == set(theirs.coords)
    extra = {d for name in only_theirs for d in theirs[name].dims} - set(ours.dims)
    assert dict(ours.sizes) == {k: n for k, n in theirs.sizes.items() if k not in extra}
    for name in set(ours.variables) - only_ours:
        a, b = ours[name], theirs[name]
        assert a.dims == b.dims, name
        assert a.dtype.kind in "OU" or a.dtype == b.dtype, (name, a.dtype, b.dtype)
        np.testing.assert_array_equal(_values(a), _values(b), err_msg=name)
        assert set(a.attrs) == set(b.attrs), (name, a.attrs, b.attrs)
        for k in a.attrs:
            np.testing.assert_array_equal(a.attrs[k], b.attrs[k], err_msg=f"{name}.{k}")


@pytest.fixture(scope="module")
def atlas(tmp_path_factory):
    out = tmp_path_factory.mktemp("netcdf") / "a.h5"
    run_atlas(SPEC, str(out), chunk_size=50, quiet=True, analyse_fn=fake_analyse)
    return out


def test_xarray_reads_an_atlas_as_open_atlas_does(atlas):
    with xr.open_dataset(atlas, engine="h5netcdf") as theirs:
        assert_same_dataset(open_atlas(str(atlas)), theirs)
        assert_same_dataset(open_atlas(str(atlas), lazy=True), theirs)
        assert theirs["motion"].dims == ("damping", "B0", "B1", "ic")
        assert theirs["section"].dims[-2:] == ("point", "state")
        assert list(theirs["done"].values) == [1, 1, 1, 1]  # 192 rotors, chunks of 50
        # a zipped axis: its labels are the index, its members coordinates along it
        assert list(theirs.indexes["damping"]) == ["he=0.05,hi=0", "he=0,hi=0.05"]
        assert theirs["he"].dims == ("damping",) and "he" in theirs.coords
        # CF attributes, and the code tables as CF flags
        assert theirs["B1"].attrs["units"] == "1"
        motion = theirs["motion"].attrs
        meanings = dict(zip(motion["flag_values"], motion["flag_meanings"].split(), strict=True))
        assert meanings[0] == "not_computed" and meanings[5] == "chaotic"
        picked = theirs.sel(B0=0.04, B1=0.18).isel(damping=0, ic=0)
        assert int(picked["motion"]) == 1 + (4 + 9) % 5  # as test_atlas's oracle
    # the rotorjax layout is as it was: the results per lane, the coordinates in /coords
    with h5py.File(atlas) as f:
        assert f["results/motion"].shape == (192,) and not f["results/motion"].is_virtual
        assert f["motion"].is_virtual and f["coords/B0"].shape == (4,)
        np.testing.assert_array_equal(f["motion"][()].reshape(-1), f["results/motion"][()])
        # text is copied, not virtual: netCDF-C crashes closing a file with a text VDS
        assert not f["damping"].is_virtual and not f["ic"].is_virtual


def test_netcdf_c_reads_and_closes_an_atlas(atlas):
    """netCDF-C itself (through netCDF4-python, when installed; not a dependency), in a
    process of its own: the dimensions, a variable, and a clean exit."""
    pytest.importorskip("netCDF4")
    code = (
        "import sys, netCDF4\n"
        "with netCDF4.Dataset(sys.argv[1]) as nc:\n"
        "    print(nc['motion'].dimensions, nc['motion'][:].sum(), list(nc['ic'][:]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(atlas)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with h5py.File(atlas) as f:
        total = int(f["results/motion"][()].sum())
    assert proc.stdout.split("\n")[0] == f"('damping', 'B0', 'B1', 'ic') {total} ['S1', 'S2']"


def test_a_physical_grid_keeps_its_units_and_its_dimensionless_parameters(tmp_path):
    out = tmp_path / "p.h5"
    run_atlas(PHYSICAL, str(out), quiet=True, analyse_fn=fake_analyse)
    ours = open_atlas(str(out))
    with xr.open_dataset(out, engine="h5netcdf") as theirs:
        assert_same_dataset(ours, theirs)
        assert theirs["omega"].attrs["units"] == "rad/s" and theirs["L"].attrs["units"] == "m"
        assert theirs["r"].attrs["units"] == "1" and theirs["r"].dims == ("T0", "omega")


def test_an_unfinished_run_has_the_same_view_in_memory(tmp_path):
    """An unfinished run has no file for xarray to open (its chunks are pieces in
    ``<out>.parts/``); the in-memory assembly that open_atlas reads has the same view."""
    full, part = tmp_path / "full.h5", tmp_path / "part.h5"
    run_atlas(SPEC, str(full), chunk_size=50, quiet=True, analyse_fn=fake_analyse)
    done = []

    def two_chunks(*a, **k):
        done.append(1)
        if len(done) > 2:
            raise KeyboardInterrupt  # as a Ctrl-C would stop the run
        return fake_analyse(*a, **k)

    with pytest.raises(KeyboardInterrupt):
        run_atlas(SPEC, str(part), chunk_size=50, quiet=True, analyse_fn=two_chunks)
    assert not part.exists()
    ours = open_atlas(str(part))
    assert 0 < ours.attrs["chunks_done"] < 4
    with open_file(str(part)) as f, h5netcdf.File(f, "r") as nc:
        theirs = xr.open_dataset(xr.backends.H5NetCDFStore(nc)).load()
    assert_same_dataset(ours, theirs)
    assert int(theirs["done"].sum()) == ours.attrs["chunks_done"]
    assert (theirs["motion"].values == 0).sum() == (ours["motion_label"] == "not computed").sum()


def test_xarray_reads_a_sweep_as_open_atlas_does(tmp_path):
    """A bifurcation-sweep file: the same variables as open_sweep's, and the root datasets
    it has always had (``values``, ``directions``, ``y0``: the coordinates' and the initial
    states' stored forms; ``done``) on their dimensions."""
    spec = {
        "model": "coupled",
        "sweep": {"parameter": "B1", "values": [0.05, 0.06], "mode": "continuation-both"},
        "grid": {"r": 1.3, "he": 0.1},
        "integration": {"transient_cycles": 10, "record_cycles": 4},
        "analysis": {"lyapunov": "none"},
    }
    out = tmp_path / "s.h5"
    run_sweep(spec, str(out))
    ours = open_atlas(str(out))
    with xr.open_dataset(out, engine="h5netcdf") as theirs:
        stored = {"values", "directions", "y0", "done"}
        assert_same_dataset(ours, theirs, only_theirs=stored)
        assert list(theirs.indexes["direction"]) == ["up", "down"]
        assert theirs["section"].dims == ("direction", "B1", "ic", "k", "component")
        assert list(theirs["component"].values) == ["u", "u'", "v", "v'"]

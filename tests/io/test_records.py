"""Tests of rotorjax._io.records: CSV/HDF5 readers, validation naming the file and column."""

import numpy as np
import pytest

from rotorjax._io.records import (
    Record,
    pulse_times,
    read_csv,
    read_hdf5,
    read_record,
    write_csv,
    write_hdf5,
)


def _record(units="physical", n=50, pulse=False):
    t = np.linspace(0.0, 1.0, n)
    return Record(
        t,
        1e-3 * np.cos(8 * t),
        -2e-3 + 1e-3 * np.sin(8 * t),
        units=units,
        pulse=(np.sin(2 * np.pi * 5 * t) > 0).astype(float) if pulse else None,
    )


def _write(path, text):
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("units", ["physical", "scaled"])
def test_csv_round_trip_is_exact(tmp_path, units):
    rec = _record(units, pulse=True)
    path = tmp_path / "rec.csv"
    write_csv(path, rec)
    back = read_record(path)
    assert back.units == units and back.columns == rec.columns
    for a in ("time", "x", "y", "pulse"):
        np.testing.assert_array_equal(getattr(back, a), getattr(rec, a))


def test_hdf5_round_trip_and_group(tmp_path):
    rec = _record("scaled")
    path = tmp_path / "rec.h5"
    write_hdf5(path, rec, group="run1")
    back = read_hdf5(path, group="run1")
    assert back.units == "scaled" and back.pulse is None
    np.testing.assert_array_equal(back.data, rec.data)
    with pytest.raises(ValueError, match="no group 'nope'"):
        read_record(path, group="nope")


def test_csv_columns_any_order_extra_ignored_comments(tmp_path):
    path = _write(tmp_path / "r.csv", "# rig run 3\ny,note,t,x\n2,a,0,1\n3,b,1,2\n4,c,2,3\n")
    rec = read_csv(path)
    np.testing.assert_array_equal(rec.time, [0, 1, 2])
    np.testing.assert_array_equal(rec.x, [1, 2, 3])
    np.testing.assert_array_equal(rec.y, [2, 3, 4])


def test_missing_column_names_file_and_column(tmp_path):
    path = _write(tmp_path / "bad.csv", "t,x\n0,1\n1,2\n2,3\n")
    with pytest.raises(ValueError, match=r"bad\.csv.*missing column\(s\) 'y'"):
        read_record(path)
    path = _write(tmp_path / "notime.csv", "x,y\n0,1\n1,2\n2,3\n")
    with pytest.raises(ValueError, match=r"notime\.csv.*missing time column"):
        read_record(path)
    path = _write(tmp_path / "sc.csv", "tau,u\n0,1\n1,2\n2,3\n")
    with pytest.raises(ValueError, match=r"missing column\(s\) 'v'"):
        read_record(path)


def test_nan_names_file_column_and_row(tmp_path):
    path = _write(tmp_path / "nan.csv", "t,x,y\n0,1,2\n1,nan,3\n2,3,4\n")
    with pytest.raises(ValueError, match=r"nan\.csv: column 'x' has 1 NaN.*sample 1"):
        read_record(path)
    path = _write(tmp_path / "empty.csv", "t,x,y\n0,1,2\n1,,3\n2,3,4\n")
    with pytest.raises(ValueError, match=r"column 'x'"):
        read_record(path)
    path = _write(tmp_path / "text.csv", "t,x,y\n0,1,2\n1,abc,3\n2,3,4\n")
    with pytest.raises(ValueError, match=r"text\.csv: column 'x' row 3: not a number"):
        read_record(path)


def test_unsorted_and_non_uniform_times(tmp_path):
    path = _write(tmp_path / "uns.csv", "t,x,y\n0,1,2\n2,2,3\n1,3,4\n")
    with pytest.raises(ValueError, match=r"uns\.csv: column 't' is not strictly increasing"):
        read_record(path)
    path = _write(tmp_path / "dup.csv", "tau,u,v\n0,1,2\n1,2,3\n1,3,4\n")
    with pytest.raises(ValueError, match=r"column 'tau' is not strictly increasing"):
        read_record(path)
    path = _write(tmp_path / "jit.csv", "t,x,y\n0,1,2\n1,2,3\n2.5,3,4\n3.5,1,1\n")
    rec = read_record(path)
    assert not rec.is_uniform()
    with pytest.raises(ValueError, match=r"jit\.csv: column 't' is not uniformly sampled"):
        rec.require_uniform()
    assert _record().require_uniform().is_uniform()


def test_other_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.csv"):
        read_record(tmp_path / "nothere.csv")
    path = _write(tmp_path / "nohdr.csv", "0,1,2\n1,2,3\n2,3,4\n")
    with pytest.raises(ValueError, match="header"):
        read_record(path)
    path = _write(
        tmp_path / "both.csv", "t,tau,x,y,u,v\n" + "".join(f"{i},{i},0,0,0,0\n" for i in range(3))
    )
    with pytest.raises(ValueError, match="both 't' and 'tau'"):
        read_record(path)
    assert read_record(path, units="scaled").units == "scaled"
    path = _write(tmp_path / "short.csv", "t,x,y\n0,1,2\n1,2,3\n")
    with pytest.raises(ValueError, match="at least 3 samples"):
        read_record(path)
    with pytest.raises(ValueError, match="unknown record format"):
        read_record(tmp_path / "x.parquet")
    with pytest.raises(ValueError, match="different lengths"):
        Record([0, 1, 2], [0, 1, 2], [0, 1])
    with pytest.raises(ValueError, match="units"):
        Record([0, 1, 2], [0, 1, 2], [0, 1, 2], units="metric")


def test_pulse_times_interpolate_rising_edges():
    t = np.linspace(0.0, 1.0, 1001)
    rec = Record(t, np.zeros_like(t), np.zeros_like(t), pulse=np.sin(2 * np.pi * 4 * t))
    # upward zero crossings of sin(8 pi t) at t = 0.25 k (t = 0 itself is not an edge)
    np.testing.assert_allclose(pulse_times(rec, threshold=0.0), [0.25, 0.5, 0.75], atol=1e-6)
    with pytest.raises(ValueError, match="no 'pulse' column"):
        pulse_times(_record())


def test_slice_and_dt():
    rec = _record(n=101)
    assert rec.dt == pytest.approx(0.01)
    sub = rec.slice(10, 20)
    assert len(sub) == 10 and sub.time[0] == rec.time[10]

"""The Dask path: the same spec on a LocalCluster over loopback gives the same file contents."""

import pytest

pytest.importorskip("distributed")

from helpers import assert_same_results  # noqa: E402

from rotorjax._studies.atlas import open_atlas, run_atlas  # noqa: E402

SPEC = {
    "model": "coupled",
    "grid": {"r": 3.5, "he": 0.05, "hi": 0.0, "B0": [0.03, 0.045], "B1": [0.06, 0.179]},
    "integration": {"transient_cycles": 20, "record_cycles": 40},
    "analysis": {"lyapunov": "largest", "section_points_kept": 8, "max_period": 8},
}


@pytest.mark.slow
def test_local_cluster_matches_local_run(tmp_path):
    here, there = tmp_path / "local.h5", tmp_path / "dask.h5"
    run_atlas(SPEC, str(here), chunk_size=2, quiet=True)
    report = run_atlas(SPEC, str(there), chunk_size=2, quiet=True, scheduler="local")
    assert report.complete and report.computed == 4 and report.num_chunks == 2
    assert_same_results(here, there)
    assert open_atlas(str(there)).attrs["complete"]


def test_bad_scheduler_address_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="scheduler tcp://127.0.0.1:1: cannot connect"):
        run_atlas(SPEC, str(tmp_path / "x.h5"), quiet=True, scheduler="tcp://127.0.0.1:1")

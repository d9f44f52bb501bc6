"""The README's python tour runs, at short horizons, and shows what its comments say.

The tour (the block that imports rotorjax) runs as one script in a fresh float64 process, with
its horizons of 2000 cycles cut to :data:`CYCLES` and beside a small stand-in for the main
job's atlas (``fig4_quick.h5``: the shipped example on a 2 x 2 grid per damping set);
then :data:`CLAIMS` assert, on the names it defined, what its comments claim: the shapes, the
sum rule, eq. (32) of the rig, the stable whirl, one label per damping set. The README's
other python blocks are the float64 switch (run in every test's prelude) and the explorers
(notebooks/04_interactive.ipynb, tests/notebooks and tests/interactive).
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```(\S*)[^\n]*\n(.*?)^```\s*$", re.M | re.S)  # as in test_docs.py
#: The tour's horizons (2000 + 2000 cycles, the paper's) cut to this.
CYCLES = 100

SETUP = """
import jax
jax.config.update("jax_enable_x64", True)
import rotorjax as _rj
_spec = _rj.load_example("fig4_quick")  # the main job's spec, on a 2 x 2 grid
_spec["grid"]["B0"], _spec["grid"]["B1"] = [0.04, 0.06], [0.2, 0.24]
_spec["integration"].update(transient_cycles=50, record_cycles=50)
_rj.run_atlas(_spec, "fig4_quick.h5", quiet=True)
"""

CLAIMS = f"""
import numpy as np
assert traj.section.shape == ({CYCLES}, 4) and int(traj.status) == rj.Status.ok
assert a.labels.shape == (7, 12) and np.asarray(a.period).shape == (7, 12)
assert np.asarray(lyap.exponents).shape == (4,) and abs(float(lyap.sum_residual)) < 1e-8
e = np.asarray(lyap.exponents)
assert np.all(np.diff(e) <= 0)  # largest first
q = rig.params(115.2)
np.testing.assert_allclose([float(q.r), float(q.B0), float(q.B1)], [2.16, 0.029, 0.02], atol=6e-3)
sc = rig.scales(115.2)
np.testing.assert_allclose([float(sc.u_per_x), float(sc.uprime_per_xdot)], [40.3, 0.350],
                           atol=0.05)
assert bool(orbit.converged) and bool(orbit.stable) and orbit.bifurcation_hint == "none"
labels = ds.sel(B0=0.04, B1=0.2, method="nearest")["motion_label"]
assert dict(labels.sizes)["damping"] == 3 and labels.size == 3  # one label per damping set
"""


def _tour() -> str:
    blocks = [b for kind, b in FENCE.findall((ROOT / "README.md").read_text()) if kind == "python"]
    tours = [b for b in blocks if "import rotorjax as rj" in b]
    assert len(tours) == 1, "the README has one python tour (the block importing rotorjax)"
    return tours[0]


def test_the_tour_is_cut_to_short_horizons():
    """Every horizon of the tour is one :data:`CYCLES` replaces (a new one must be too)."""
    tour = _tour()
    horizons = re.findall(r"(transient|record)_cycles=(\d+)", tour)
    assert horizons and {n for _, n in horizons} == {"2000"}, horizons


@pytest.mark.slow
def test_readme_tour_runs_and_shows_what_it_says(tmp_path):
    tour = re.sub(r"(transient|record)_cycles=2000", rf"\1_cycles={CYCLES}", _tour())
    script = tmp_path / "tour.py"
    script.write_text(SETUP + tour + "\n# the tour's claims\n" + CLAIMS)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, f"{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"

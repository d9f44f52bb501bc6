"""The ``python`` code blocks of the hand-written documentation pages run, page by page, as
one script in a fresh float64 process (test_docs.py checks the other kinds of block, and that
every block is of a known kind). A file of its own, so that pytest-xdist (``--dist loadfile``)
can run it on one worker while the site is built on the other."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(
    p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if p.name != "REPRODUCTION.md"
)
FENCE = re.compile(r"^```(\S*)[^\n]*\n(.*?)^```\s*$", re.M | re.S)  # as in test_docs.py


def _blocks(page: str) -> list[tuple[str, str]]:
    return FENCE.findall((DOCS / page).read_text())


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["MPLBACKEND"] = "Agg"
    return env


PYTHON_PAGES = [p for p in PAGES if any(kind == "python" for kind, _ in _blocks(p))]
PRELUDE = 'import jax\njax.config.update("jax_enable_x64", True)\n'

#: What each page's examples claim to show, asserted after its blocks in the same script (on
#: the names the blocks define): the resonance, the hysteresis, the labels, the numbers the
#: text or its comments give. A page with python blocks must have an entry (None: nothing to
#: assert beyond running, with the reason in a comment).
CLAIMS = {
    "getting-started.md": """
assert report.num_lanes == 4 and report.complete  # "4 True"
""",
    "guides/atlases.md": """
assert report.num_lanes == 8 and report.complete  # "8 True"
assert dict(ds.sizes)["damping"] == 2 and dict(ds.sizes)["B0"] == 2
""",
    "guides/identification.md": None,  # its fits' claims are tests/identify's
    "guides/one-rotor.md": """
assert traj.section.shape == (100, 4) and a.labels.shape == (2, 2)
assert np.asarray(lyap.exponents).shape == (4,) and abs(float(lyap.sum_residual)) < 1e-6
assert np.array_equal(traj2.section, traj.section)  # "True"
""",
    "guides/orbits.md": """
import math
assert bool(orbit.converged) and bool(orbit.stable)
assert orbit.bifurcation_hint == "none" and np.all(np.abs(np.asarray(orbit.multipliers)) < 1)
folds = [b.value for b in branch.bifurcations if b.kind == "fold"]
assert branch.end == "stop_reached" and len(folds) == 2  # "the two folds"
np.testing.assert_allclose(sorted(folds), rj.backbone_folds(np.linspace(0.9, 1.6, 7001),
                           0.1, 0.05), atol=2e-4)
assert branch.values.min() >= 0.9 and branch.values.max() <= 1.6  # stops at its bounds
(cusp,) = [c for c in curve.codim2 if c.type == "cusp"]
assert abs(cusp.p1 - 1 / math.sqrt(1 - math.sqrt(3) * 0.1)) < 1e-6  # r = 1/sqrt(1 - sqrt(3) he)
pts = np.asarray(curve.points)  # the box [[0.9, 1.6], [0, 0.07]] holds the whole curve
assert np.all((pts[:, 0] >= 0.9) & (pts[:, 0] <= 1.6) & (pts[:, 1] >= 0) & (pts[:, 1] <= 0.07))
""",
    "guides/performance.md": """
assert 0 < float(traj.efficiency) <= 1 and int(traj.num_steps) > 0
""",
    "guides/sweeps.md": """
# Fig. 6: S1 at r = 3.5 is case (26), chaotic
assert sweep.motion_label(0, 1, 0) == "chaotic"
# the hysteresis: up and down differ between the folds, agree outside them
lo, hi = folds
inside = (r > lo) & (r < hi)
assert inside.sum() >= 3 and np.all(up[inside] > down[inside] + 0.1), (up, down)
np.testing.assert_allclose(up[~inside], down[~inside], atol=1e-4)
# two coexisting whirls, each with a basin
assert len(b.attractors) == 2 and min(b.fractions) > 0.1 and abs(sum(b.fractions) - 1) < 1e-12
# the run-up passes through the resonance: an interior peak near the critical speeds
k = int(np.argmax(radius))
assert 0.1 * len(radius) < k < 0.9 * len(radius) and 55.0 < omega[k] < 66.0, omega[k]
assert radius[k] > 1.5 * max(radius[0], radius[-1])
assert int(run.status) == rj.Status.ok
""",
    "models.md": """
np.testing.assert_allclose([float(p.r), float(p.B0), float(p.B1)], [2.16, 0.029, 0.02],
                           atol=6e-3)  # eq. (32)
np.testing.assert_allclose([float(s.u_per_x), float(s.uprime_per_xdot)], [40.3, 0.350],
                           atol=0.05)
r = np.array([1.75, 3.5, 7.0])
np.testing.assert_allclose(np.asarray(path.he), 0.05 * 3.5 / r, rtol=1e-12)
np.testing.assert_allclose(np.asarray(path.B0), 0.045 * (3.5 / r) ** 3, rtol=1e-12)
""",
}


def test_every_page_with_examples_says_what_they_claim():
    """A page with python blocks has an entry in :data:`CLAIMS` (a new page must say what its
    examples show, or why there is nothing to assert)."""
    assert sorted(CLAIMS) == PYTHON_PAGES


@pytest.mark.slow
@pytest.mark.parametrize("page", PYTHON_PAGES)
def test_python_blocks_run(page, tmp_path):
    """The python blocks of one page run in order, as one script, in a fresh process (in a
    temporary folder that sees the repository's ``scripts/``), then the page's
    :data:`CLAIMS` on what they computed."""
    (tmp_path / "scripts").symlink_to(ROOT / "scripts")
    code = [block for kind, block in _blocks(page) if kind == "python"]
    script = tmp_path / "page.py"
    script.write_text(PRELUDE + "\n".join(code) + "\n# the page's claims\n" + (CLAIMS[page] or ""))
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, f"{page}:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"

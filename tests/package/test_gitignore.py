"""The checkout stays clean after the README's commands: what the main job writes in the
root is ignored by git, the documentation's committed figures are not."""

import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.skipif(
    shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs a git checkout"
)
def test_the_main_jobs_outputs_are_ignored_and_the_docs_figures_are_not():
    outputs = [  # README's first command, and what an interrupted run of it leaves
        "fig4_quick.h5", "fig4_quick.png", "fig4_quick_lyapunov.png",
        "fig4_quick.h5.parts/layout.h5", "fig4_quick.h5.part", "fig4_quick.h5.lock",
    ]  # fmt: skip
    kept = ["docs/figures/case26_orbit.png", "tests/data/record.h5"]
    proc = subprocess.run(
        ["git", "check-ignore", "--no-index", *outputs, *kept],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert set(proc.stdout.split()) == set(outputs), proc.stdout

"""The package installs like a real one: ``python -m build`` makes an sdist and, from it, a
wheel; the wheel goes into a fresh virtual environment outside the repository (not
editable), whose ``rotorjax`` command lists the example specs shipped inside the package,
prints one, resolves ``--example NAME``, and runs the main job on the printed ``fig4_quick``
(with tiny cycle counts).

The environment sees the dependencies of the interpreter running the tests, so that they
need no download, whether that interpreter is a system python (as in ``.ci/run``) or a
virtual environment (as for a user who followed the README): :func:`venvs.isolated_venv`
lists its import directories, the checkout excluded, in a ``.pth`` file (``python -m venv
--system-site-packages`` would see the base interpreter's packages, not a virtual
environment's). The test checks that the ``rotorjax`` it imports is the wheel's, inside
the environment, and not the checkout. The build itself runs in build's isolated
environment (``build-system.requires`` comes from the package index, as for ``pip
install``).
"""

from __future__ import annotations

import pathlib
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile

import pytest
from venvs import clean_env, isolated_venv

pytest.importorskip("build", reason="the wheel test needs `build` (in the test extra)")

ROOT = pathlib.Path(__file__).resolve().parents[2]
IGNORE = shutil.ignore_patterns(
    ".git", ".venv", "venv", "build", "dist", "site", "*.egg-info", "__pycache__",
    ".pytest_cache", ".ruff_cache", ".cache", "*.h5", "*.h5.parts", "out",
)  # fmt: skip


def _run(args, cwd, timeout=900):
    proc = subprocess.run(
        [str(a) for a in args], cwd=cwd, env=clean_env(), capture_output=True, text=True,
        timeout=timeout,
    )  # fmt: skip
    assert proc.returncode == 0, f"{args}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def _fails(args, cwd) -> str:
    """stderr of a command that must fail with a usage error (exit status 2)."""
    proc = subprocess.run(
        [str(a) for a in args], cwd=cwd, env=clean_env(), capture_output=True, text=True
    )
    assert proc.returncode == 2, f"{args}: {proc.returncode}\n{proc.stderr[-3000:]}"
    return proc.stderr


PURELIB = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
EXAMPLE_PATH = "import rotorjax as rj\nwith rj.example_file('fig4_quick') as p: print(p)"


def _version() -> str:
    text = (ROOT / "rotorjax" / "_version.py").read_text()
    return re.search(r'__version__ = "([^"]+)"', text).group(1)


@pytest.mark.slow
def test_wheel_installs_and_runs_the_main_job(tmp_path):
    source = tmp_path / "source"  # a copy, so the build leaves nothing in the checkout
    shutil.copytree(ROOT, source, ignore=IGNORE, symlinks=True)
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "build", "--outdir", dist, source], cwd=tmp_path)
    version = _version()
    wheel = dist / f"rotorjax-{version}-py3-none-any.whl"
    sdist = dist / f"rotorjax-{version}.tar.gz"
    assert wheel.is_file() and sdist.is_file(), sorted(p.name for p in dist.iterdir())

    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        assert "rotorjax/__init__.py" in names and "rotorjax/_cli/__init__.py" in names
        assert "rotorjax/examples/fig4_quick.toml" in names  # package data
        assert not any(n.startswith(("tests/", "scripts/", "docs/")) for n in names)
        assert any(
            n.endswith(".dist-info/licenses/LICENSE") or n.endswith("/LICENSE") for n in names
        )
        entry = zf.read(f"rotorjax-{version}.dist-info/entry_points.txt").decode()
        assert "rotorjax = rotorjax._cli:entry" in entry
    with tarfile.open(sdist) as tf:
        members = {m.name.split("/", 1)[1] for m in tf.getmembers() if "/" in m.name}
    assert "rotorjax/examples/fig4_quick.toml" in members
    for name in ("pyproject.toml", "README.md", "LICENSE", "CITATION.cff", "CHANGELOG.md"):
        assert name in members, name

    venv = tmp_path / "venv"
    python, rotorjax = isolated_venv(venv), venv / "bin" / "rotorjax"
    _run([python, "-m", "pip", "install", "--no-deps", "--no-index", wheel], cwd=tmp_path)

    work = tmp_path / "work"  # outside the repository
    work.mkdir()
    where = _run(
        [python, "-c", "import rotorjax; print(rotorjax.__file__, rotorjax.__version__)"], work
    )
    path, got = where.split()
    assert pathlib.Path(path).resolve().is_relative_to(venv.resolve()), path
    assert not pathlib.Path(path).resolve().is_relative_to(ROOT), path
    assert got == version
    seen = _run([python, "-c", "import sys; print(*sys.path, sep=chr(10))"], work).split("\n")
    assert not [p for p in seen if p and pathlib.Path(p).resolve().is_relative_to(ROOT)], seen

    # the example specs come with the wheel: listed, printed, resolved by --example
    listing = _run([rotorjax, "example"], work)
    names = {line.split()[0] for line in listing.splitlines()[1:]}
    assert names == {p.stem for p in (ROOT / "rotorjax" / "examples").glob("*.toml")}
    where = _run([python, "-c", EXAMPLE_PATH], work).strip()
    assert pathlib.Path(where).resolve().is_relative_to(venv.resolve()), where
    refused = _fails([rotorjax, "atlas", "run", "--example", "fig6", "--out", "x.h5"], work)
    assert "example 'fig6' is a sweep spec, not an atlas spec" in refused  # found, checked
    assert not (work / "x.h5").exists()

    # the main job on the shipped fig4_quick, printed and run with tiny cycle counts
    spec = _run([rotorjax, "example", "fig4_quick"], work)
    assert spec == (ROOT / "rotorjax" / "examples" / "fig4_quick.toml").read_text()
    spec = re.sub(r"transient_cycles = \d+", "transient_cycles = 30", spec)
    spec = re.sub(r"record_cycles = \d+", "record_cycles = 30", spec)
    (work / "fig4_quick.toml").write_text(spec)
    _run([rotorjax, "atlas", "run", "fig4_quick.toml", "--out", "q.h5", "--quiet"], work)
    info = _run([rotorjax, "atlas", "info", "q.h5"], work)
    assert "72" in info
    check = (
        "import rotorjax as rj; ds = rj.open_atlas('q.h5'); "
        "print(ds.attrs['complete'], ds['motion_label'].size, rj.__file__)"
    )
    complete, size, file = _run([python, "-c", check], work).split()
    assert complete == "True" and size == "72"
    assert pathlib.Path(file).resolve().is_relative_to(venv.resolve())


@pytest.mark.slow
def test_the_wheels_environment_sees_the_packages_of_a_virtual_environment(tmp_path):
    """The README's test command run from a virtual environment (issue 30): the environment
    the wheel goes into imports what the running environment has installed, not only what
    the base interpreter has (``--system-site-packages``), and never the checkout."""
    user = tmp_path / "user"  # a user's virtual environment, made from this interpreter
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", user], check=True)
    user_python = user / "bin" / "python"
    purelib = _run([user_python, "-c", PURELIB], tmp_path).strip()
    package = pathlib.Path(purelib) / "installed_in_the_user_venv"  # as pip would put it
    package.mkdir()
    (package / "__init__.py").write_text("WHERE = 'the user venv'\n")

    # the wheel test's environment, made from inside the user's environment
    helper = pathlib.Path(__file__).with_name("venvs.py")
    inner = pathlib.Path(_run([user_python, helper, tmp_path / "inner"], tmp_path).strip())
    assert inner.is_relative_to(tmp_path / "inner")
    got = _run([inner, "-c", "import installed_in_the_user_venv as m; print(m.WHERE)"], tmp_path)
    assert got.strip() == "the user venv"
    probe = "import importlib.util as u; print(u.find_spec('rotorjax'))"
    assert _run([inner, "-c", probe], tmp_path).strip() == "None"  # not the checkout

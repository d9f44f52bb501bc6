"""docs/notebook_cache.py on small notebooks of its own: the reduced sizes are inserted after
the parameters cell, an execution is cached by (notebook, reduced sizes, package source) and
reused, two processes asking for one notebook execute it once, a failure caches nothing, and
bad notebooks are refused before anything runs, naming the notebook."""

import pathlib
import subprocess
import sys
import textwrap

import pytest

nbformat = pytest.importorskip("nbformat")
pytest.importorskip("nbclient")


def _notebook(path: pathlib.Path, body: str, reduced: str | None = "N = 2\n", params="N = 5"):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("# A title"), nbformat.v4.new_code_cell(params)]
    nb.cells[1].metadata["tags"] = ["parameters"]
    nb.cells.append(nbformat.v4.new_code_cell(body))
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    if reduced is not None:
        nb.metadata["rotorjax"] = {"reduced": reduced}
    nbformat.write(nb, path)
    return path


def _printed(executed) -> str:
    nb = executed.read()
    return "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.output_type == "stream")


def test_bad_notebooks_are_refused_naming_them(nbcache, tmp_path):
    for reduced, params, match in [
        (None, "N = 5", 'nb.ipynb: metadata\\["rotorjax"\\]\\["reduced"\\] must hold'),
        ("M = 2\n", "N = 5", "must assign names of the parameters cell"),
        ("N = (\n", "N = 5", "is not Python"),
    ]:
        source = _notebook(tmp_path / "nb.ipynb", "print(N)", reduced, params)
        with pytest.raises(ValueError, match=match):
            nbcache.execute(source, tmp_path / "cache")
    source = _notebook(tmp_path / "nb.ipynb", "print(N)")
    nb = nbformat.read(source, as_version=4)
    nb.cells[1].metadata["tags"] = []
    nbformat.write(nb, source)
    with pytest.raises(ValueError, match="nb.ipynb: needs exactly one cell tagged 'parameters'"):
        nbcache.execute(source, tmp_path / "cache")
    assert not (tmp_path / "cache").exists()  # refused before anything ran


@pytest.mark.slow
def test_executed_once_per_key_with_the_reduced_sizes(nbcache, tmp_path):
    source = _notebook(tmp_path / "nb.ipynb", "import os\nprint(N, os.getcwd())")
    cache = tmp_path / "cache"
    first = nbcache.execute(source, cache)
    assert not first.cached and first.seconds > 0
    n, cwd = _printed(first).split()
    assert n == "2" and pathlib.Path(cwd) == first.work  # the reduced N, run in work/
    nb = first.read()
    assert nb.cells[1].metadata["tags"] == [nbcache.NOTE_TAG] and "nb.ipynb" in nb.cells[1].source
    again = nbcache.execute(source, cache)
    assert again.cached and again.path == first.path and again.seconds == 0.0
    # other reduced sizes: another entry, executed
    nb = nbformat.read(source, as_version=4)
    nb.metadata["rotorjax"]["reduced"] = "N = 3\n"
    nbformat.write(nb, source)
    other = nbcache.execute(source, cache)
    assert not other.cached and other.path != first.path and _printed(other).split()[0] == "3"
    assert first.path.is_file()  # the first entry is still there


def test_a_locked_notebook_is_left_to_its_holder(nbcache, tmp_path):
    source = _notebook(tmp_path / "nb.ipynb", "print(N)")
    entry = nbcache.entry_of(source, tmp_path / "cache")
    with nbcache._locked(entry.with_name(entry.name + ".lock")) as held:
        assert held
        assert nbcache.execute(source, tmp_path / "cache", blocking=False) is None


@pytest.mark.slow
def test_two_processes_execute_a_notebook_once(nbcache, tmp_path):
    counter = tmp_path / "runs.txt"
    body = f"import time\nopen({str(counter)!r}, 'a').write('run\\n')\ntime.sleep(3)\nprint(N)"
    source = _notebook(tmp_path / "nb.ipynb", body)
    script = textwrap.dedent(
        f"""
        import importlib.util, sys
        spec = importlib.util.spec_from_file_location("nc", {str(nbcache.__file__)!r})
        nc = importlib.util.module_from_spec(spec)
        sys.modules["nc"] = nc
        spec.loader.exec_module(nc)
        (done,) = nc.execute_all([{str(source)!r}], {str(tmp_path / "cache")!r})
        print(done.cached, done.path)
        """
    )
    procs = [
        subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = [p.communicate(timeout=300)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert counter.read_text() == "run\n"  # executed once
    assert sorted(cached for cached, _ in results) == ["False", "True"]
    assert results[0][1] == results[1][1]


@pytest.mark.slow
def test_a_failing_notebook_raises_and_caches_nothing(nbcache, tmp_path):
    source = _notebook(tmp_path / "nb.ipynb", "raise RuntimeError('boom')")
    with pytest.raises(nbcache.NotebookError, match="(?s)notebooks/nb.ipynb failed.*boom"):
        nbcache.execute(source, tmp_path / "cache")
    assert not (nbcache.entry_of(source, tmp_path / "cache") / "notebooks/nb.ipynb").exists()

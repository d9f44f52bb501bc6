"""The notebooks of ``notebooks/``, executed at reduced size into a cache, for the documentation
site and the notebook tests (so that in the test suite each notebook runs once for both).

Every notebook carries its reduced sizes once, in its metadata: ``metadata["rotorjax"]["reduced"]``
is Python code (assignments of some of the names of the cell tagged ``parameters``) that is
inserted as a new cell right after that cell, tagged ``injected-parameters``. A note at the top
of the executed copy tells the reader that it ran at reduced size and how to run it at full
size. :func:`execute` runs one notebook so prepared with nbclient in a folder of the cache keyed
by a hash of (the notebook file, its reduced code, every file of the ``rotorjax`` source tree,
:data:`FORMAT`): the same notebook of the same package is executed once, and a file lock makes
a second process (another pytest-xdist worker, a ``mkdocs build``) wait for the first instead of
executing it again. :func:`execute_all` executes several, taking first those no other process is
executing (the docs build and the notebook tests then share the work instead of queueing).

The cache folder is ``$ROTORJAX_NOTEBOOK_CACHE``, else ``$XDG_CACHE_HOME/rotorjax/notebooks``
(``~/.cache/rotorjax/notebooks``); the test suite points it at a folder of its own session. An
entry is ``<cache>/<stem>-<hash>/``: the executed notebook ``notebooks/<name>.ipynb`` (written
last, so its presence means complete; under ``notebooks/`` as in the site, which reads it from
the entry as its source folder) and ``work/``, the kernel's working directory (the files the
notebook wrote). A failed execution raises :class:`NotebookError` and caches nothing.

This is build tooling, not part of the ``rotorjax`` package (it needs nbclient and a Jupyter
kernel, which the package does not): docs/gen_pages.py and the tests load it by its path.
"""

from __future__ import annotations

import ast
import contextlib
import copy
import dataclasses
import hashlib
import os
import pathlib
import shutil
import time

try:
    import fcntl
except ImportError:  # not POSIX: no lock (two processes may then execute one notebook twice)
    fcntl = None

ROOT = pathlib.Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
PACKAGE = ROOT / "rotorjax"
#: Part of the cache key: bump it when what an executed copy holds changes.
FORMAT = 1
#: The tag of the cell holding the notebook's sizes, and of the cell inserted after it.
PARAMETERS_TAG = "parameters"
INJECTED_TAG = "injected-parameters"
NOTE_TAG = "reduced-size-note"
#: Seconds any one cell may run.
CELL_TIMEOUT = 900

NOTE = """> **Executed at reduced size.** This page was executed when the documentation was built,
> with the smaller sizes of the cell tagged `injected-parameters` below (they replace values
> of the `parameters` cell above it; the notebook keeps them in its metadata,
> `rotorjax.reduced`), so its figures and numbers are quick previews, not the horizons of the
> paper. To run it at full
> size, open `notebooks/{name}` of the repository in Jupyter and run all its cells as they are
> (the reduced cell is not in the notebook), or run
> `jupyter nbconvert --to notebook --execute notebooks/{name}` (add `--inplace` to keep the
> outputs in place of the cleared ones)."""

INJECTED_HEADER = (
    "# reduced sizes (the notebook's metadata rotorjax.reduced), inserted\n"
    "# for the docs and the tests; the notebook runs the cell above\n"
)


class NotebookError(RuntimeError):
    """A notebook failed to execute (the error names the notebook and the cell's error)."""


@dataclasses.dataclass(frozen=True)
class Executed:
    """A notebook executed at reduced size.

    **Arguments:**

    - `source`: the notebook of the repository.
    - `path`: the executed copy (``<entry>/notebooks/<name>``), what the site renders.
    - `work`: the kernel's working directory (the files the notebook wrote).
    - `seconds`: how long the execution took (0 for a cache hit).
    - `cached`: True if this call found it in the cache.
    """

    source: pathlib.Path
    path: pathlib.Path
    work: pathlib.Path
    seconds: float
    cached: bool

    def read(self):
        """The executed notebook (an ``nbformat`` NotebookNode)."""
        import nbformat

        return nbformat.read(self.path, as_version=4)


def cache_root() -> pathlib.Path:
    """The cache folder: ``$ROTORJAX_NOTEBOOK_CACHE``, else the user's cache folder."""
    explicit = os.environ.get("ROTORJAX_NOTEBOOK_CACHE")
    if explicit:
        return pathlib.Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base) / "rotorjax" / "notebooks"


def notebooks() -> list[pathlib.Path]:
    """Every notebook of the repository's ``notebooks/`` folder, sorted by name."""
    return sorted(NOTEBOOKS.glob("*.ipynb"))


def parameters_index(nb, name: str) -> int:
    """The index of the one cell tagged ``parameters``; ValueError naming the notebook if it
    has none or several."""
    found = [i for i, c in enumerate(nb.cells) if PARAMETERS_TAG in c.metadata.get("tags", [])]
    if len(found) != 1:
        raise ValueError(
            f"{name}: needs exactly one cell tagged {PARAMETERS_TAG!r} (found {len(found)})"
        )
    return found[0]


def assigned_names(code: str) -> set[str]:
    """The names a block of code assigns at its top level (``A = 1``, ``A: int = 1``)."""
    names = set()
    for node in ast.parse(code).body:
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return names


def reduced_code(nb, name: str) -> str:
    """The notebook's reduced sizes, ``metadata["rotorjax"]["reduced"]``, checked: valid Python
    that only assigns names the ``parameters`` cell assigns.

    **Raises:** ValueError naming the notebook and the key if it is missing, not a string, not
    valid Python, or assigns a name the ``parameters`` cell does not.
    """
    code = nb.metadata.get("rotorjax", {}).get("reduced")
    if not isinstance(code, str) or not code.strip():
        raise ValueError(
            f'{name}: metadata["rotorjax"]["reduced"] must hold the reduced sizes '
            "(Python assignments to names of the parameters cell)"
        )
    try:
        names = assigned_names(code)
    except SyntaxError as exc:
        raise ValueError(f'{name}: metadata["rotorjax"]["reduced"] is not Python: {exc}') from exc
    params = assigned_names(nb.cells[parameters_index(nb, name)].source)
    if not names or names - params:
        raise ValueError(
            f'{name}: metadata["rotorjax"]["reduced"] must assign names of the parameters cell '
            f"({sorted(params)}); it assigns {sorted(names)}"
        )
    return code


def source_digest(package: pathlib.Path = PACKAGE) -> str:
    """A sha256 of every file of the package's source tree (paths and contents; no caches)."""
    h = hashlib.sha256()
    for path in sorted(package.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            h.update(path.relative_to(package).as_posix().encode() + b"\0")
            h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


#: The libraries whose versions an executed notebook depends on (part of its cache key).
LIBRARIES = ("jax", "jaxlib", "diffrax", "equinox", "numpy", "scipy", "matplotlib", "h5py")


def library_versions() -> str:
    """``name==version`` of each of :data:`LIBRARIES` that is installed, one per line."""
    from importlib import metadata

    out = []
    for name in LIBRARIES:
        try:
            out.append(f"{name}=={metadata.version(name)}")
        except metadata.PackageNotFoundError:
            out.append(f"{name} missing")
    return "\n".join(out)


def cache_key(source: pathlib.Path, reduced: str, digest: str) -> str:
    """The hash of (notebook file, reduced code, package digest, the libraries' versions,
    :data:`FORMAT` and the texts inserted)."""
    h = hashlib.sha256()
    text = source.read_bytes().decode()
    parts = (str(FORMAT), NOTE, INJECTED_HEADER, text, reduced, digest, library_versions())
    for part in parts:
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:20]


def prepared(nb, name: str):
    """A copy of the notebook to execute: the reduced cell after the ``parameters`` cell and
    the note after the first cell (the title)."""
    import nbformat

    reduced = reduced_code(nb, name)
    nb = copy.deepcopy(nb)
    i = parameters_index(nb, name)
    cell = nbformat.v4.new_code_cell(INJECTED_HEADER + reduced.strip() + "\n")
    cell.metadata["tags"] = [INJECTED_TAG]
    nb.cells.insert(i + 1, cell)
    note = nbformat.v4.new_markdown_cell(NOTE.format(name=name))
    note.metadata["tags"] = [NOTE_TAG]
    nb.cells.insert(1, note)
    return nb


def entry_of(source: pathlib.Path, cache: pathlib.Path | None = None) -> pathlib.Path:
    """The cache entry folder of a notebook (whether or not it is executed yet)."""
    import nbformat

    nb = nbformat.read(source, as_version=4)
    key = cache_key(source, reduced_code(nb, source.name), source_digest())
    return pathlib.Path(cache or cache_root()) / f"{source.stem}-{key}"


@contextlib.contextmanager
def _locked(path: pathlib.Path, blocking: bool = True):
    """An exclusive lock on ``path`` (yields False, without waiting, if ``blocking`` is False
    and another process holds it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        if fcntl is None:
            yield True
            return
        try:
            fcntl.flock(f, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _kernel_env() -> dict:
    """The kernel's environment: this repository's rotorjax first on the path (the source the
    key hashed), figures inline."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    return env


def _run(source: pathlib.Path, entry: pathlib.Path) -> float:
    """Execute the prepared notebook in ``entry/work``; write ``entry/notebooks/<name>`` last."""
    import nbclient
    import nbformat

    nb = prepared(nbformat.read(source, as_version=4), source.name)
    work = entry / "work"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    start = time.perf_counter()
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(work)}},
        # the kernel's own log (ipykernel warns of TCP without encryption at every start) on
        # stderr would read as a warning of the build; cells' outputs are all kept
        extra_arguments=["--IPKernelApp.log_level=ERROR"],
    )
    try:
        client.execute(env=_kernel_env())  # in work/: resources' path
    except nbclient.exceptions.CellExecutionError as exc:
        raise NotebookError(f"notebooks/{source.name} failed at reduced size:\n{exc}") from exc
    seconds = time.perf_counter() - start
    done = entry / "notebooks" / source.name
    done.parent.mkdir(exist_ok=True)
    partial = done.with_name(f".{source.name}.partial")
    nbformat.write(nb, partial)
    os.replace(partial, done)
    return seconds


def execute(
    source: str | os.PathLike, cache: str | os.PathLike | None = None, *, blocking: bool = True
) -> Executed | None:
    """Execute one notebook at its reduced size, or find it in the cache.

    **Arguments:**

    - `source`: the notebook (normally one of :func:`notebooks`).
    - `cache`: the cache folder (default :func:`cache_root`).
    - `blocking`: if False and another process is executing it, return None at once.

    **Returns:** an :class:`Executed` (or None, see `blocking`).

    **Raises:** ValueError naming the notebook if it has no single ``parameters`` cell or no
    valid reduced sizes (before anything runs); :class:`NotebookError` if a cell fails.
    """
    source = pathlib.Path(source).resolve()
    entry = entry_of(source, cache)
    done = entry / "notebooks" / source.name
    if done.is_file():
        return Executed(source, done, entry / "work", 0.0, True)
    with _locked(entry.with_name(entry.name + ".lock"), blocking) as held:
        if not held:
            return None
        if done.is_file():  # another process executed it while this one waited
            return Executed(source, done, entry / "work", 0.0, True)
        seconds = _run(source, entry)
    return Executed(source, done, entry / "work", seconds, False)


def execute_all(sources=None, cache=None) -> list[Executed]:
    """Execute several notebooks (default: every one of :func:`notebooks`), those that no other
    process is executing first, then wait for the others; in the order given."""
    sources = [pathlib.Path(s).resolve() for s in (notebooks() if sources is None else sources)]
    for source in sources:  # every notebook's sizes are checked before any runs
        entry_of(source, cache)
    done = {s: execute(s, cache, blocking=False) for s in sources}
    return [done[s] or execute(s, cache) for s in sources]

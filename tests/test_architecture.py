"""The house rules of ARCHITECTURE.md, checked by walking every import of the package.

- data flows one way: a subpackage imports only from the layers below it (``LAYERS``);
- another subpackage is reached through its interface (its ``__init__``), never a module
  inside it, and no private name (``_x``) crosses a subpackage boundary;
- no function is longer than ``MAX_FUNCTION_LINES`` (its docstring not counted) unless a
  comment on its ``def`` line or the line above says why it must be one piece
  (``# one piece: ...``).
"""

import ast
import pathlib

import pytest

import rotorjax

PACKAGE = pathlib.Path(rotorjax.__file__).parent

#: The layers, lowest first. A unit may import from its own layer's foundations and below:
#: ``_io``, ``_version`` and ``_setup`` are the ground every other unit stands on.
LAYERS = [
    {"_version", "_setup", "_io"},
    {"_model"},
    {"paper"},
    {"_engine"},
    {"_orbits"},
    {"_analysis"},
    {"_specs"},
    {"_studies", "_identify"},
    {"plot"},
    {"interactive"},
    {"_cli"},
    {"__init__", "__main__"},
]
LAYER = {unit: i for i, units in enumerate(LAYERS) for unit in units}
MAX_FUNCTION_LINES = 80


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        yield path, parts, is_package


def _unit(parts):
    """The top-level unit a module belongs to: ``_engine`` for ``_engine/loop.py``."""
    return parts[0]


def _imports():
    """(importing module, its unit, the imported module's parts, names, line) for every
    relative import in the package."""
    for path, parts, is_package in _modules():
        package = parts if is_package else parts[:-1]
        if parts == ["__init__"]:
            package = []
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom) or not node.level:
                continue
            base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
            target = [*base, *(node.module.split(".") if node.module else [])]
            names = [alias.name for alias in node.names]
            yield path, _unit(parts), target, names, node.lineno


def test_every_unit_is_placed_in_a_layer():
    units = {_unit(parts) for _, parts, _ in _modules()}
    assert units <= set(LAYER), f"units with no layer: {sorted(units - set(LAYER))}"


def test_data_flows_one_way():
    wrong = [
        f"{path.relative_to(PACKAGE)}:{line} ({unit}) imports {'.'.join(target)}"
        for path, unit, target, _, line in _imports()
        if target and target[0] != unit and LAYER[target[0]] > LAYER[unit]
    ]
    assert not wrong, "imports that run upwards:\n" + "\n".join(wrong)


def test_other_subpackages_are_reached_through_their_interface():
    wrong = []
    for path, unit, target, names, line in _imports():
        if not target or target[0] == unit:
            continue
        where = f"{path.relative_to(PACKAGE)}:{line}"
        if len(target) > 1:
            wrong.append(f"{where} reaches inside {'.'.join(target)}")
        private = [n for n in names if n.startswith("_") and n != "__version__"]
        if private:
            wrong.append(f"{where} imports private {private} from {target[0]}")
    assert not wrong, "\n".join(wrong)


def test_the_public_api_is_reached_through_the_interfaces():
    """``rotorjax/__init__.py`` re-exports from subpackage interfaces, like everyone else."""
    inside = [
        ".".join(target)
        for path, unit, target, _, _ in _imports()
        if path == PACKAGE / "__init__.py" and len(target) > 1
    ]
    assert not inside


def _long_functions():
    for path, _, _ in _modules():
        source = path.read_text()
        lines = source.splitlines()
        for node in ast.walk(ast.parse(source)):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            length = node.end_lineno - start + 1
            body = node.body[0]
            if isinstance(body, ast.Expr) and isinstance(body.value, ast.Constant):
                length -= body.end_lineno - body.lineno + 1  # the docstring does not count
            if length <= MAX_FUNCTION_LINES:
                continue
            said = " ".join(lines[max(start - 2, 0) : node.lineno])
            if "# one piece:" not in said:
                yield f"{path.relative_to(PACKAGE)}:{node.lineno} {node.name} ({length} lines)"


def test_no_function_is_longer_than_the_limit_without_saying_why():
    long = list(_long_functions())
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


@pytest.mark.parametrize(
    "unit", sorted({parts[0] for _, parts, is_pkg in _modules() if is_pkg and len(parts) == 2})
)
def test_every_subpackage_interface_says_what_it_is(unit):
    init = PACKAGE / unit / "__init__.py"
    doc = ast.get_docstring(ast.parse(init.read_text()))
    assert doc and len(doc.split()) >= 8, f"{unit}/__init__.py needs a docstring"


def test_the_walk_sees_real_imports():
    """The checks above would pass vacuously if the walk found nothing."""
    found = list(_imports())
    crossing = [t for _, unit, t, _, _ in found if t and t[0] != unit]
    assert len(found) > 100 and len(crossing) > 50


def test_importing_rotorjax_draws_in_no_plotting_or_widget_library():
    """`import rotorjax` (what every command and task pays) loads matplotlib and the widget
    libraries only where a figure or an explorer is made, and diffrax and optimistix only
    where the reference backend or a fit runs (the fused loop has its tableaux)."""
    import subprocess
    import sys

    code = (
        "import sys, rotorjax; "
        "print(sorted(m for m in ('matplotlib', 'ipywidgets', 'ipympl', 'dask', 'xarray', "
        "'diffrax', 'optimistix') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[]"], out.stdout

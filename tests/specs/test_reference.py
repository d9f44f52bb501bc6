"""The spec reference (rotorjax._specs.reference, docs/guides/spec-reference.md) lists exactly
the keys the parsers accept: each parser is asked, with an unknown key in each of its tables,
which keys it allows (its own error message), and the answer is compared with the reference;
the defaults the reference states are those the parsers fill in; every kind of spec is on the
page, and the committed page is the one the key tables give (scripts/spec_reference.py)."""

import copy
import importlib.util
import re

import pytest
from helpers import ROOT

import rotorjax as rj
from rotorjax._specs import (
    ATLAS_REFERENCE,
    CLUSTER_REFERENCE,
    CONTINUATION_REFERENCE,
    CURVE_REFERENCE,
    NO_DEFAULT,
    REQUIRED,
    names,
    parse_analysis,
    parse_cluster,
    parse_continuation_spec,
    parse_curve_spec,
    parse_integration,
    reference_markdown,
)
from rotorjax._studies import BASINS_REFERENCE, SWEEP_REFERENCE, parse_basins_spec
from rotorjax._studies.sweeps import parse_sweep_spec
from rotorjax.paper import RIG, RIG_OMEGA

REFERENCES = (
    ATLAS_REFERENCE,
    SWEEP_REFERENCE,
    BASINS_REFERENCE,
    CONTINUATION_REFERENCE,
    CURVE_REFERENCE,
    CLUSTER_REFERENCE,
)
PAGE = reference_markdown(REFERENCES)

ATLAS = {"grid": {"r": 3.5}}
PHYSICAL = {"grid": {**RIG, "omega": RIG_OMEGA}}
SWEEP = {"sweep": {"parameter": "r", "values": [1.0, 2.0]}, "grid": {"he": 0.1}}
SWEEP_PATH = {
    "sweep": {"parameter": "r", "values": [1.0, 2.0]},
    "path": {"law": "fixed_rotor", "reference": {"r": 3.5, "he": 0.05}},
}
SWEEP_RIG = {
    "sweep": {"parameter": "omega", "values": [100.0]},
    "path": {"law": "physical", "rotor": dict(RIG)},
}
BASINS = {
    "grid": {"r": 1.3, "he": 0.1, "B1": 0.07},
    "basins": {
        "x": {"component": "u", "values": [0.0, 0.1]},
        "y": {"component": "v", "values": [0.0]},
    },
}
CONT = {"params": {"r": 1.0}, "continuation": {"parameter": "r", "start": 0.9, "stop": 1.0}}
CONT_PATH = {
    "path": {"law": "fixed_rotor", "reference": {"r": 3.5}},
    "continuation": {"start": 3.0, "stop": 2.0},
}
CURVE = {
    "params": {"r": 1.0, "he": 0.1, "B1": 0.05},
    "curve": {
        "kind": "fold",
        "parameters": ["r", "B1"],
        "start": {"r": 1.16, "B1": 0.05},
        "guess": [0.0, 0.0, 0.0, 0.0],
        "bounds": {"r": [0.9, 1.6], "B1": [0.0, 0.08]},
    },
}
CURVE_PATH = {**CURVE, "path": {"law": "fixed_rotor", "reference": {"r": 3.5}}}
del CURVE_PATH["params"]
CLUSTER = {"cluster": {"kind": "local", "adaptive": {"maximum": 2}}}


def cluster_file(data: dict):
    """What ``load_cluster`` parses of a file: its ``[cluster]`` table."""
    return parse_cluster(data["cluster"])


#: (the parser, a valid spec, the table an unknown key goes into, the reference, its section)
PROBES = [
    (rj.parse_spec, ATLAS, "", ATLAS_REFERENCE, "Top level"),
    (rj.parse_spec, ATLAS, "grid", ATLAS_REFERENCE, "`[grid]`"),
    (rj.parse_spec, PHYSICAL, "grid", ATLAS_REFERENCE, "`[grid]`, physical"),
    (rj.parse_spec, ATLAS, "integration", ATLAS_REFERENCE, "`[integration]`"),
    (rj.parse_spec, ATLAS, "analysis", ATLAS_REFERENCE, "`[analysis]`"),
    (rj.parse_spec, ATLAS, "analysis.classifier", ATLAS_REFERENCE, "`[analysis.classifier]`"),
    (rj.parse_spec, {"grid": {"r": 3.5, "B0": {"start": 0, "stop": 1, "num": 2}}}, "grid.B0",
     ATLAS_REFERENCE, "Ranges `{ start, stop, step | num }`"),
    (parse_sweep_spec, SWEEP, "", SWEEP_REFERENCE, "Top level"),
    (parse_sweep_spec, SWEEP, "sweep", SWEEP_REFERENCE, "`[sweep]`"),
    (parse_sweep_spec, SWEEP_PATH, "path", SWEEP_REFERENCE, "`[path]`"),
    (parse_sweep_spec, SWEEP_PATH, "path.reference", SWEEP_REFERENCE, "`[path.reference]`"),
    (parse_sweep_spec, SWEEP_RIG, "path.rotor", SWEEP_REFERENCE, "`[path.rotor]`"),
    (parse_sweep_spec, SWEEP, "grid", SWEEP_REFERENCE, "`[grid]`"),
    (parse_basins_spec, BASINS, "", BASINS_REFERENCE, "Top level"),
    (parse_basins_spec, BASINS, "basins", BASINS_REFERENCE, "`[basins]`"),
    (parse_basins_spec, BASINS, "basins.x", BASINS_REFERENCE, "`[basins.x]`"),
    (parse_basins_spec, BASINS, "basins.y", BASINS_REFERENCE, "`[basins.x]`"),
    (parse_continuation_spec, CONT, "", CONTINUATION_REFERENCE, "Top level"),
    (parse_continuation_spec, CONT, "params", CONTINUATION_REFERENCE, "`[params]`"),
    (parse_continuation_spec, CONT, "continuation", CONTINUATION_REFERENCE, "`[continuation]`"),
    (parse_continuation_spec, CONT_PATH, "path", CONTINUATION_REFERENCE, "`[path]`"),
    (parse_continuation_spec, CONT_PATH, "path.reference", CONTINUATION_REFERENCE,
     "`[path.reference]`"),
    (parse_continuation_spec, CONT, "integration", CONTINUATION_REFERENCE, "`[integration]`"),
    (parse_curve_spec, CURVE, "", CURVE_REFERENCE, "Top level"),
    (parse_curve_spec, CURVE, "curve", CURVE_REFERENCE, "`[curve]`"),
    (parse_curve_spec, CURVE, "params", CURVE_REFERENCE, "`[params]`"),
    (parse_curve_spec, CURVE_PATH, "path", CURVE_REFERENCE, "`[path]`"),
    (parse_curve_spec, CURVE_PATH, "path.reference", CURVE_REFERENCE, "`[path.reference]`"),
    (parse_curve_spec, CURVE, "integration", CURVE_REFERENCE, "`[integration]`"),
    (cluster_file, CLUSTER, "cluster", CLUSTER_REFERENCE, "`[cluster]`"),
    (cluster_file, CLUSTER, "cluster.adaptive", CLUSTER_REFERENCE, "`[cluster.adaptive]`"),
]  # fmt: skip


def _allowed(parse, spec: dict, table: str) -> set[str]:
    """The keys ``parse`` allows in ``table``: its message for an unknown key there."""
    data = copy.deepcopy(spec)
    node = data
    for part in [p for p in table.split(".") if p]:
        node = node.setdefault(part, {})
    node["zz_unknown"] = 1.0
    with pytest.raises(ValueError, match="zz_unknown") as err:
        parse(data)
    match = re.search(r"allowed: ([\w, ]+)\)?$", str(err.value))
    assert match, str(err.value)
    return set(match.group(1).split(", "))


def _section(reference, heading):
    return next(s for s in reference.sections if s.heading == heading)


@pytest.mark.parametrize("probe", PROBES, ids=[f"{p[3].title}:{p[2] or 'top'}" for p in PROBES])
def test_the_reference_lists_what_the_parser_allows(probe):
    parse, spec, table, reference, heading = probe
    parse(copy.deepcopy(spec))  # the probe's spec itself is valid
    section = _section(reference, heading)
    assert _allowed(parse, spec, table) == set(names(section.keys))
    for key in section.keys:
        assert f"| `{key.name}` | {key.type} |" in PAGE, (heading, key.name)


def test_every_section_is_probed_and_every_key_explained():
    probed = {(p[3].title, p[4]) for p in PROBES}
    for reference in REFERENCES:
        for section in reference.sections:
            # a table of free names (NAME, P1, P2: the states, the curve's parameters) has
            # no unknown key to probe
            if not all(key.name.isupper() for key in section.keys):
                assert (reference.title, section.heading) in probed or any(
                    section is s
                    for r in REFERENCES
                    for s in r.sections
                    if (r.title, s.heading) in probed
                ), (reference.title, section.heading)
            for key in section.keys:
                assert key.type and key.meaning, (reference.title, section.heading, key)
                assert len(key.meaning) < 300, key


def test_the_stated_defaults_are_the_parsers():
    integration = parse_integration({})
    for key in _section(ATLAS_REFERENCE, "`[integration]`").keys:
        if key.default is not NO_DEFAULT:
            assert getattr(integration, key.name) == key.default, key.name
    analysis = parse_analysis({})
    for key in _section(ATLAS_REFERENCE, "`[analysis]`").keys:
        assert getattr(analysis, key.name) == key.default, key.name
    spec = parse_continuation_spec(copy.deepcopy(CONT))
    for key in _section(CONTINUATION_REFERENCE, "`[continuation]`").keys:
        if key.default not in (REQUIRED, NO_DEFAULT):
            assert spec.options[key.name] == key.default, key.name
    for key in _section(CONTINUATION_REFERENCE, "`[integration]`").keys:
        assert getattr(spec.integrator, key.name) == key.default, key.name
    curve = parse_curve_spec(copy.deepcopy(CURVE))
    for key in _section(CURVE_REFERENCE, "`[curve]`").keys:
        if key.name in curve.options and key.default not in (REQUIRED, NO_DEFAULT):
            assert curve.options[key.name] == key.default, key.name
    cluster = cluster_file(copy.deepcopy({"cluster": {"kind": "local"}}))
    for key in _section(CLUSTER_REFERENCE, "`[cluster]`").keys:
        if key.default is not NO_DEFAULT and key.default is not REQUIRED:
            assert getattr(cluster, key.name) == key.default, key.name
    basins = parse_basins_spec(copy.deepcopy(BASINS))
    assert list(basins["base_state"]) == _section(BASINS_REFERENCE, "`[basins]`").keys[2].default
    assert basins["tol"] == _section(BASINS_REFERENCE, "`[basins]`").keys[3].default
    assert parse_sweep_spec(copy.deepcopy(SWEEP)).mode == "independent"
    grid = dict(rj.parse_spec(copy.deepcopy(ATLAS)).fixed)
    for key in _section(ATLAS_REFERENCE, "`[grid]`").keys:
        if key.default not in (REQUIRED, NO_DEFAULT):
            assert grid[key.name] == key.default, key.name


def _load(name: str, path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_kind_of_spec_is_on_the_page():
    script = _load("spec_reference", ROOT / "scripts" / "spec_reference.py")
    kinds = script.spec_references()
    assert tuple(kinds) == REFERENCES
    page = script.page_text()
    titles = [line[3:] for line in page.splitlines() if line.startswith("## ")]
    assert titles == [
        "Atlas specs", "Sweep specs", "Basin specs", "Continuation specs", "Curve specs",
        "Cluster tables",
    ]  # fmt: skip
    assert "four kinds" not in page
    # a shared table is written once and linked: [integration] under the sweep specs, the
    # shooting's [integration] under the curve specs
    assert "As in [atlas specs, `[integration]`](#atlas-specs-integration)." in page
    assert "As in [continuation specs, `[integration]`](#continuation-specs-integration)." in page
    assert "`[integrator]`" not in page.replace("old name, `[integrator]`", "")


def test_the_committed_page_is_the_one_the_key_tables_give():
    """docs/guides/spec-reference.md is committed; it must be what the key tables give now."""
    script = _load("spec_reference", ROOT / "scripts" / "spec_reference.py")
    committed = script.PAGE.read_text(encoding="utf-8")
    assert committed == script.page_text(), (
        f"{script.PAGE.relative_to(ROOT)} is stale (a key table changed): run "
        f"`{script.REGENERATE}` and commit the page"
    )
    assert script.main(["--check"]) == 0


def test_the_docs_hook_checks_the_committed_page(tmp_path, monkeypatch, caplog):
    gen_pages = _load("gen_pages", ROOT / "docs" / "gen_pages.py")
    committed = (ROOT / "docs" / gen_pages.SPEC_REFERENCE_PAGE).read_text()
    assert gen_pages.spec_reference_page() == committed
    script = gen_pages.spec_reference_script()
    stale = tmp_path / "spec-reference.md"
    stale.write_text(script.page_text().replace("| `rtol` |", "| `rtol_old` |"))
    monkeypatch.setattr(script, "PAGE", stale)
    with caplog.at_level("WARNING"):
        gen_pages.check_spec_reference()
    assert "python scripts/spec_reference.py" in caplog.text
    assert script.main(["--check"]) == 1

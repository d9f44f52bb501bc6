"""The example specs shipped inside the package (rotorjax._specs.examples): listed from the
package data, read back byte for byte, each a valid spec of the kind it is listed as."""

import tomllib

import numpy as np
import pytest
from helpers import SPECS

import rotorjax as rj
from rotorjax._specs import EXAMPLE_KINDS, parse_continuation_spec
from rotorjax._specs.curve import parse_curve_spec
from rotorjax._studies import parse_basins_spec
from rotorjax._studies.sweeps import parse_sweep_spec

FILES = sorted(p.stem for p in SPECS.glob("*.toml"))
PARSERS = {
    "atlas": rj.parse_spec,
    "sweep": parse_sweep_spec,
    "basins": parse_basins_spec,
    "continuation": parse_continuation_spec,
    "curve": parse_curve_spec,
}


def test_every_file_is_listed_once():
    listed = rj.list_examples()
    assert [e.name for e in listed] == FILES
    assert len(FILES) == 12 and {"fig4_quick", "fig4a", "fig6", "orbits_backbone"} <= set(FILES)
    assert {e.kind for e in listed} == set(EXAMPLE_KINDS)
    for e in listed:
        assert e.description and "\n" not in e.description, e


@pytest.mark.parametrize("name", FILES)
def test_each_example_is_a_valid_spec_of_its_kind(name):
    kind = {e.name: e.kind for e in rj.list_examples()}[name]
    text = (SPECS / f"{name}.toml").read_text()
    assert rj.example_text(name) == text
    assert rj.load_example(name) == tomllib.loads(text)
    PARSERS[kind](rj.load_example(name))  # raises, naming the key, if the example is stale
    with rj.example_file(name, kind) as path:
        assert open(path).read() == text


def test_descriptions_are_titles_or_first_comment_lines():
    d = {e.name: e.description for e in rj.list_examples()}
    assert d["fig4a"] == "Fig. 4a of the seed paper: r = 3.5, he = 0.05, hi = 0"  # its title
    assert d["orbits_backbone"] == (  # no title: the first comment line
        "The synchronous whirl at B0 = 0, continued in r through the hardening jump (period 1)"
    )


def test_the_fig4_examples_are_the_papers_grids():
    spec = rj.parse_spec(rj.load_example("fig4a"))
    assert spec.shape == (7, 12, 1)  # eq. (25): 84 rotors per damping set
    assert np.allclose(spec.grid_values()["B0"][:, 0], np.arange(0.02, 0.0801, 0.01))
    quick = rj.parse_spec(rj.load_example("fig4_quick"))
    assert quick.dims == ("damping", "B0", "B1", "ic") and quick.num_lanes == 72


def test_an_unknown_name_names_the_examples():
    for call in (rj.example_text, rj.load_example, lambda n: rj.example_file(n).__enter__()):
        with pytest.raises(ValueError, match=r"unknown example 'fig5'.*fig4_quick, fig4a"):
            call("fig5")
    with pytest.raises(ValueError, match="unknown example '../fig4a'"):
        rj.example_text("../fig4a")  # a name, not a path


def test_an_example_of_another_kind_is_refused():
    with pytest.raises(ValueError, match="example 'fig6' is a sweep spec, not an atlas spec"):
        with rj.example_file("fig6", "atlas"):
            pass
    with pytest.raises(ValueError, match="kind: must be one of"):
        with rj.example_file("fig6", "sweeps"):
            pass

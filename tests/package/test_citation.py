"""CITATION.cff: valid Citation File Format 1.2.0 in the parts the format requires, the version
and license of pyproject.toml and the package, the software's authors as the entity that also
holds the LICENSE's copyright, and the seed paper in its references."""

import pathlib
import re
import tomllib

import pytest

import rotorjax

yaml = pytest.importorskip("yaml")

ROOT = pathlib.Path(__file__).resolve().parents[2]
SEED_TITLE = "Non-Periodic Motions of a Jeffcott Rotor with Non-Linear Elastic Restoring Forces"


@pytest.fixture(scope="module")
def cff():
    return yaml.safe_load((ROOT / "CITATION.cff").read_text())


def test_required_keys_and_types(cff):
    assert cff["cff-version"] == "1.2.0"
    assert cff["type"] == "software"
    for key in ("message", "title", "authors"):
        assert isinstance(cff[key], str | list) and cff[key], key
    for person in cff["authors"] + [a for r in cff["references"] for a in r["authors"]]:
        # a person has family-names, an entity a name
        assert set(person) & {"family-names", "name"}, person


def test_version_and_license_match_the_package(cff):
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert str(cff["version"]) == rotorjax.__version__
    assert cff["license"] == project["license"]["text"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_the_software_authors_hold_the_license(cff):
    assert cff["authors"] == [{"name": "The rotorjax developers"}]
    holder = re.search(r"Copyright \(c\) \d{4} (.+)", (ROOT / "LICENSE").read_text()).group(1)
    assert holder.strip() == cff["authors"][0]["name"]


def test_cites_the_seed_paper(cff):
    (paper,) = [r for r in cff["references"] if r["title"] == SEED_TITLE]
    assert paper["type"] == "article"
    assert paper["journal"] == "Nonlinear Dynamics" and paper["year"] == 1996
    assert "29 June 1995" in paper["notes"] and "28 November 1995" in paper["notes"]
    assert SEED_TITLE in rotorjax.paper.__doc__.replace("\n", " ")  # the package names it too

"""The case-file reference: generated from the schema, complete, in step with docs/case_reference.md."""
from __future__ import annotations

import importlib.resources
import re
from pathlib import Path

from warpcat.cli import main
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.load import case_from_dict, parse_toml, shipped_cases
from warpcat.spec.reference import EXAMPLE_CASE, REGENERATE, case_reference_markdown, section_paths, unit_of
from warpcat.spec.schema import Key, Section

DOCS = Path(__file__).resolve().parent.parent / "docs" / "case_reference.md"


def _entries(sec: Section, prefix: str = ""):
    """(dotted path, entry) of every key and section below ``sec``."""
    for name, entry in sec.entries.items():
        path = f"{prefix}.{name}" if prefix else name
        yield path, entry
        if isinstance(entry, Section):
            yield from _entries(entry, path)


def test_docs_case_reference_is_the_generated_text():
    generated = case_reference_markdown()
    assert DOCS.read_text(encoding="utf-8") == generated, (
        f"docs/case_reference.md differs from the schema's reference: regenerate it with `{REGENERATE}`")


def test_every_key_and_section_has_a_description():
    missing = [path for path, entry in _entries(SCHEMA) if not entry.doc.strip()]
    assert not missing, f"schema entries without a doc: {missing}"


def test_every_key_is_in_the_reference_with_its_unit_and_default():
    text = case_reference_markdown()
    for path, entry in _entries(SCHEMA):
        if not isinstance(entry, Key):
            continue
        section, key = path.rsplit(".", 1)
        block = case_reference_markdown(section)
        row = next((line for line in block.splitlines() if line.startswith(f"| `{key}` |")), None)
        assert row is not None, f"{path} is not in the reference of [{section}]"
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        assert cells[1] == unit_of(key)
        assert ("**required**" in cells[3]) == entry.required, path
        assert entry.doc in row.replace("\\|", "|"), path
        assert f"## [{section}]" in text


def test_units_follow_the_key_suffix():
    assert unit_of("tension_N") == "N"
    assert unit_of("steady_arm_stiffness_N_per_m") == "N/m"
    assert unit_of("damping_N_s_per_m") == "N s/m"
    assert unit_of("mass_per_length_kg_per_m") == "kg/m"
    assert unit_of("EI_N_m2") == "N m^2"
    assert unit_of("rayleigh_alpha_per_s") == "1/s"
    assert unit_of("speeds_kmh") == "km/h"
    assert unit_of("aero_a_N_per_kmh2") == "N/(km/h)^2"
    assert unit_of("lowpass_hz") == "Hz"
    assert unit_of("pantographs") == "-"


def test_the_rules_between_keys_are_stated():
    text = case_reference_markdown()
    for phrase in ("exactly one of `catenary.droppers.EA_N`", "clamp_mass_kg", "at_droppers_m",
                   "a list of one length per span", "at most one height profile", "at most one wear source",
                   "defaults to `\"spring\"` when", "defaults to `\"hinged\"` when",
                   "`scenario.speed_kmh` defaults to the first of `case.speeds_kmh`", "reference speeds",
                   "speed of one run"):
        assert phrase in text, phrase


def test_provenance_tags_of_the_shipped_cases_are_documented():
    text = case_reference_markdown()
    documented = set(re.findall(r"^\| `([A-Z])` \|", text, flags=re.M))
    assert documented == {"R", "S", "M", "A"}
    used = set()
    for name in shipped_cases():
        body = importlib.resources.files("warpcat").joinpath("cases", f"{name}.toml").read_text(encoding="utf-8")
        for tags in re.findall(r"=.*#\s+([RSMA](?:/[RSMA])*)(?:\s|$)", body, flags=re.M):
            used |= set(tags.split("/"))
    assert used and used <= documented


def test_the_example_case_loads_with_the_documented_defaults():
    case = case_from_dict(parse_toml(EXAMPLE_CASE, "<example>"), "<example>")
    assert case.catenary.supports.messenger_support == "spring"  # selected by its stiffness
    assert case.catenary.supports.steady_arm == "spring"
    assert case.catenary.droppers.clamp_mass_contact_kg == case.catenary.droppers.clamp_mass_messenger_kg == 0.18
    assert "```toml\n" + EXAMPLE_CASE.rstrip() + "\n```" in case_reference_markdown()


def test_schema_command_prints_the_reference_and_one_section(capsys):
    assert main(["schema"]) == 0
    assert capsys.readouterr().out == case_reference_markdown()
    assert main(["schema", "catenary.droppers"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("## [catenary.droppers]") and "`stiffness_N_per_m`" in out and "exactly one" in out
    assert "[catenary.supports]" not in out
    assert main(["schema", "catenary"]) == 0  # a section with its subsections
    out = capsys.readouterr().out
    assert "## [catenary.droppers]" in out and "## [pantograph]" not in out


def test_schema_command_refuses_an_unknown_section(capsys):
    assert main(["schema", "catenary.dropper"]) == 2
    err = capsys.readouterr().err
    assert "SECTION" in err and "catenary.dropper" in err and "catenary.droppers" in err
    assert all(p in err for p in section_paths())

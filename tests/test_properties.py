"""Property-based tests (hypothesis) of the input checks: case files and sweep files with random wrong
types, missing and unknown fields, zero or negative physical values, droppers outside their spans,
speeds at or above the wave speed and absurd sizes. Every file must end, through ``warpcat.cli.main``,
either in exit code 2 with one line on stderr naming the file and the field, or in a valid run whose
output is finite; never in a traceback, a hang or a NaN.

The number of examples is small by default (the file runs in about a minute on two busy cores);
``HYPOTHESIS_PROFILE=thorough`` draws many more, at random (different examples on every run).
"""
from __future__ import annotations

import copy
import json
import math
import os
import re
import tempfile
import textwrap
import tomllib
from importlib.resources import files
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st

from warpcat.cli import main
from warpcat.spec import schema
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.load import shipped_cases
from tests.conftest import TINY_SWEEP

settings.register_profile("default", derandomize=True, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
THOROUGH = os.environ.get("HYPOTHESIS_PROFILE") == "thorough"


def examples(n: int) -> int:
    """``n`` examples in the default profile, the profile's own number when thorough."""
    return settings().max_examples if THOROUGH else n


# --------------------------------------------------------------------------------------------------
# A small TOML writer (tomllib reads only): tables, arrays, inline tables, all TOML scalars
# --------------------------------------------------------------------------------------------------

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string (JSON escapes are TOML escapes)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps_toml(doc: dict) -> str:
    out: list[str] = []

    def table(d: dict, prefix: list[str]):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in d.items() if isinstance(v, dict)}
        if prefix and (scalars or not subs):
            out.append("[" + ".".join(_key(p) for p in prefix) + "]")
        for k, v in scalars.items():
            out.append(f"{_key(k)} = {_value(v)}")
        for k, v in subs.items():
            table(v, prefix + [k])

    table(doc, [])
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------------------------
# Base documents and the paths of the case schema
# --------------------------------------------------------------------------------------------------

TINY = {"catenary.spans": 3, "scenario.element_length_m": 1.0, "evaluation.analysis_spans": [2, 2]}


def shipped_raw(name: str, tiny: bool = True) -> dict:
    """A shipped case as a TOML dict; shortened to 3 spans on a 1 m mesh (its reference data dropped)."""
    raw = tomllib.loads(files("warpcat").joinpath("cases", f"{name}.toml").read_text())
    raw.pop("reference", None)
    if tiny:
        for path, value in TINY.items():
            a, b = path.split(".")
            raw.setdefault(a, {})[b] = value
    return raw


def schema_leaves(section=SCHEMA, prefix="") -> list[tuple[str, object]]:
    """(dotted path, Key) of every value of the case schema (not below [reference])."""
    out = []
    for k, entry in section.entries.items():
        path = f"{prefix}.{k}" if prefix else k
        if isinstance(entry, schema.Section):
            if not entry.free:
                out.extend(schema_leaves(entry, path))
        else:
            out.append((path, entry))
    return out


def schema_sections(section=SCHEMA, prefix="") -> list[str]:
    out = [prefix] if prefix else []
    for k, entry in section.entries.items():
        if isinstance(entry, schema.Section) and not entry.free:
            out.extend(schema_sections(entry, f"{prefix}.{k}" if prefix else k))
    return out


LEAVES = schema_leaves()
LEAF_PATHS = [p for p, _ in LEAVES]
SECTIONS = schema_sections()
FIELD_NAMES = sorted({p.split(".")[-1] for p in LEAF_PATHS} | {s.split(".")[-1] for s in SECTIONS})


def get_path(doc: dict, path: str):
    node = doc
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def set_path(doc: dict, path: str, value) -> None:
    parts = path.split(".")
    node = doc
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[parts[-1]] = value


def del_path(doc: dict, path: str) -> None:
    parts = path.split(".")
    node = doc
    for part in parts[:-1]:
        node = node.get(part)
        if not isinstance(node, dict):
            return
    node.pop(parts[-1], None)


# --------------------------------------------------------------------------------------------------
# Strategies: bad (and some good) values
# --------------------------------------------------------------------------------------------------

SPECIAL_NUMBERS = [0, 0.0, -0.0, -1, -1.0, 1, 1e-300, -1e-300, 5e-324, 1e300, -1e300, 1e20, 1e-12,
                   float("nan"), float("inf"), float("-inf"), 2 ** 63 - 1, -(2 ** 63)]

wrong_types = st.one_of(
    st.text(max_size=8), st.booleans(), st.just([]), st.just({}), st.just({"x": 1.0}),
    st.lists(st.text(max_size=3), min_size=1, max_size=3), st.just([[1.0]]), st.just("1.0"),
)
numbers = st.one_of(st.sampled_from(SPECIAL_NUMBERS), st.integers(-10 ** 6, 10 ** 6),
                    st.floats(allow_nan=True, allow_infinity=True))


@st.composite
def scaled(draw, current):
    """The current value times a factor (1e-12 .. 1e12, either sign), element-wise for lists."""
    factor = draw(st.sampled_from([0.0, -1.0, 1e-12, 1e-6, 1e-3, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3, 1e6, 1e12]))
    if isinstance(current, bool) or current is None:
        return draw(numbers)
    if isinstance(current, (int, float)):
        v = current * factor
        return int(v) if isinstance(current, int) and abs(v) < 2 ** 62 else float(v)
    if isinstance(current, list) and current and all(isinstance(x, (int, float)) for x in current):
        i = draw(st.integers(0, len(current) - 1))
        out = list(current)
        out[i] = type(current[i])(current[i] * factor) if abs(current[i] * factor) < 2 ** 62 else current[i] * factor
        return out
    return draw(numbers)


@st.composite
def plausible(draw, current):
    """A value near the current one (0.7 .. 1.4 times; small integers for counts): mostly valid."""
    if isinstance(current, bool) or current is None:
        return current
    if isinstance(current, int):
        return draw(st.integers(1, 4))
    if isinstance(current, float):
        return current * draw(st.floats(0.7, 1.4))
    if isinstance(current, list) and current and all(isinstance(x, (int, float)) for x in current):
        i = draw(st.integers(0, len(current) - 1))
        out = list(current)
        out[i] = type(current[i])(current[i] * draw(st.floats(0.7, 1.4)))
        return out
    return current


NUMERIC_LEAVES = [p for p, k in LEAVES if isinstance(k.kind, (schema.Number, schema.Integer,
                                                                schema.NumberList, schema.NumberOrList))]


@st.composite
def list_changes(draw, current):
    """Lists of the wrong length or with a wrong element."""
    base = list(current) if isinstance(current, list) else [1.0, 2.0]
    kind = draw(st.sampled_from(["short", "long", "empty", "bad_element", "reversed", "duplicate"]))
    if kind == "short":
        return base[:-1]
    if kind == "long":
        return base + [base[-1] if base else 1.0]
    if kind == "empty":
        return []
    if kind == "reversed":
        return base[::-1]
    if kind == "duplicate" and base:
        return [base[0]] + base
    out = list(base) or [1.0]
    out[draw(st.integers(0, len(out) - 1))] = draw(st.one_of(wrong_types, st.sampled_from(SPECIAL_NUMBERS)))
    return out


@st.composite
def mutation(draw, doc: dict):
    """One change of a case document: (description, changed document)."""
    doc = copy.deepcopy(doc)
    kind = draw(st.sampled_from(["value", "value", "value", "scale", "scale", "list", "missing", "unknown",
                                 "section", "plausible", "plausible"]))
    path = draw(st.sampled_from(NUMERIC_LEAVES if kind == "plausible" else LEAF_PATHS))
    current = get_path(doc, path)
    if kind == "plausible":
        v = draw(plausible(current))
        if v is None:
            return "no change", doc
        set_path(doc, path, v)
        return f"{path} = {v!r}", doc
    if kind == "value":
        v = draw(st.one_of(wrong_types, numbers))
        set_path(doc, path, v)
        return f"{path} = {v!r}", doc
    if kind == "scale":
        v = draw(scaled(current))
        set_path(doc, path, v)
        return f"{path} = {v!r}", doc
    if kind == "list":
        v = draw(list_changes(current))
        set_path(doc, path, v)
        return f"{path} = {v!r}", doc
    if kind == "missing":
        section = draw(st.sampled_from([path] + SECTIONS))
        del_path(doc, section)
        return f"{section} removed", doc
    if kind == "unknown":
        section = draw(st.sampled_from([""] + SECTIONS))
        key = draw(st.sampled_from(["tension_kN", "mass_kg", "spam", "speed", "Spans", "positions", "EA",
                                    "element_length", "x"]))
        where = f"{section}.{key}" if section else key
        if get_path(doc, where) is not None:
            return "no change", doc
        set_path(doc, where, 1.0)
        return f"{where} = 1.0 (unknown)", doc
    section = draw(st.sampled_from(SECTIONS))
    v = draw(st.one_of(numbers, st.text(max_size=4), st.just([])))
    set_path(doc, section, v)
    return f"{section} = {v!r} (a value for a table)", doc


# --------------------------------------------------------------------------------------------------
# The checks
# --------------------------------------------------------------------------------------------------

_FIELD_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?)*$")


def check_input_error(err: str, file: Path, changed: list[str]) -> str:
    """An exit-2 message: one line ``error: <file>: <field> = <value>: <allowed>`` naming a real field
    of the file format (a dotted path, or the line and column of a TOML syntax error)."""
    lines = [ln for ln in err.splitlines() if ln.strip() and "CUDA" not in ln]
    assert len(lines) == 1, err
    line = lines[0]
    assert "Traceback" not in err and "internal error" not in line, err
    prefix = f"error: {file}: "
    assert line.startswith(prefix), line
    rest = line[len(prefix):]
    field, sep, tail = rest.partition(" = ")
    assert sep and tail, line
    assert _FIELD_RE.match(field) or re.match(r"^line \d+, column \d+$", field) or field == "(top level)", line
    return field


def changed_names(changes: list[str]) -> set[str]:
    names = set()
    for c in changes:
        path = c.split(" ", 1)[0]
        names.update(path.split("."))
    return names


def check_statics_json(path: Path) -> None:
    doc = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in {path}"))

    def walk(x):
        if isinstance(x, float):
            assert math.isfinite(x)
        elif isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)

    walk(doc)


def run_case(doc: dict, tmp_path: Path, capsys) -> tuple[int, str, Path]:
    f = tmp_path / "case.toml"
    f.write_text(dumps_toml(doc))
    js = tmp_path / "statics.json"
    if js.exists():
        js.unlink()
    capsys.readouterr()
    rc = main(["statics", str(f), "--json", str(js)])
    return rc, capsys.readouterr().err, f


def test_toml_writer_round_trips():
    for name in shipped_cases():
        raw = tomllib.loads(files("warpcat").joinpath("cases", f"{name}.toml").read_text())
        assert tomllib.loads(dumps_toml(raw)) == raw
    odd = {"a": {"b c": [1, 2.5, "x", True, {"k": -1e300}], "n": float("inf")}, "t": "q\"\\\n"}
    assert tomllib.loads(dumps_toml(odd)) == odd


# --------------------------------------------------------------------------------------------------
# Case files
# --------------------------------------------------------------------------------------------------

BASES = {name: shipped_raw(name) for name in ("benchmark-55m", "en50318-2002", "wuguang")}


@settings(max_examples=examples(150))
@given(data=st.data())
def test_mutated_case_files_fail_cleanly_or_give_finite_statics(data, tmp_path, capsys):
    """One to three random changes of a shipped case; ``warpcat statics``: exit 2 naming the file and a
    field of the format (the changed one, or the one the cross-check compares it with), or exit 0 with
    finite dropper lengths and heights; or, for valid values whose combination has no static
    equilibrium (the checks cannot foresee every one), exit 1 with one line naming the file."""
    name = data.draw(st.sampled_from(sorted(BASES)), label="base")
    doc = BASES[name]
    changes = []
    for _ in range(data.draw(st.integers(1, 3), label="n_changes")):
        what, doc = data.draw(mutation(doc))
        changes.append(what)
    note(f"{name}: {changes}")
    rc, err, f = run_case(doc, tmp_path, capsys)
    event(f"exit {rc}")
    assert rc in (0, 1, 2), (rc, err)
    if rc == 1:  # valid values whose combination has no static equilibrium: one line naming the file
        lines = [ln for ln in err.splitlines() if ln.strip() and "CUDA" not in ln]
        assert len(lines) == 1 and lines[0].startswith(f"error: {f}: static equilibrium"), err
    elif rc == 2:
        field = check_input_error(err, f, changes)
        names = changed_names(changes)
        named = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", err))
        assert names & named or field in ("(top level)",) or field.startswith("line "), (changes, err)
    else:
        check_statics_json(tmp_path / "statics.json")


@pytest.mark.parametrize("path, value, field", [
    ("catenary.contact_wire.mass_per_length_kg_per_m", 0.0, "catenary.contact_wire.mass_per_length_kg_per_m"),
    ("catenary.contact_wire.tension_N", -22000.0, "catenary.contact_wire.tension_N"),
    ("catenary.messenger_wire.EA_N", 0, "catenary.messenger_wire.EA_N"),
    ("catenary.span_length_m", 0.0, "catenary.span_length_m"),
    ("catenary.span_length_m", [55.0, -55.0, 55.0], "catenary.span_length_m[1]"),
    ("catenary.encumbrance_m", -1.2, "catenary.encumbrance_m"),
    ("catenary.droppers.EA_N", -2.0e5, "catenary.droppers.EA_N"),
    ("catenary.droppers.positions_m", [4.5, 60.0], "catenary.droppers.positions_m[1]"),
    ("catenary.droppers.positions_m", [0.0, 10.0], "catenary.droppers.positions_m[0]"),
    ("catenary.droppers.positions_m", [-1.0, 10.0], "catenary.droppers.positions_m[0]"),
    ("catenary.supports.messenger_support_stiffness_N_per_m", 0.0,
     "catenary.supports.messenger_support_stiffness_N_per_m"),
    ("pantograph.masses_kg", [7.5, 0.0, 6.0], "pantograph.masses_kg[1]"),
    ("pantograph.masses_kg", [7.5, -9.0, 6.0], "pantograph.masses_kg[1]"),
    ("pantograph.stiffness_N_per_m", [7000.0, -1.0, 160.0], "pantograph.stiffness_N_per_m[1]"),
    ("pantograph.static_force_N", 0.0, "pantograph.static_force_N"),
    ("scenario.speed_kmh", 0.0, "scenario.speed_kmh"),
    ("scenario.speed_kmh", 460.0, "scenario.speed_kmh"),          # above the wave speed (459.57 km/h)
    ("scenario.speed_kmh", 459.6, "scenario.speed_kmh"),          # just above it
    ("scenario.contact_stiffness_N_per_m", 0.0, "scenario.contact_stiffness_N_per_m"),
    ("scenario.element_length_m", 0.0, "scenario.element_length_m"),
    ("scenario.element_length_m", 100.0, "scenario.element_length_m"),
    ("scenario.sample_rate_hz", -2000.0, "scenario.sample_rate_hz"),
    ("scenario.time_step_safety", 1.5, "scenario.time_step_safety"),
    ("scenario.pantographs", 0, "scenario.pantographs"),
    ("catenary.spans", 0, "catenary.spans"),
    ("catenary.spans", 2.5, "catenary.spans"),
    ("catenary.spans", "3", "catenary.spans"),
    ("catenary.contact_wire.tension_N", True, "catenary.contact_wire.tension_N"),
    ("catenary.contact_wire.tension_N", float("nan"), "catenary.contact_wire.tension_N"),
    ("catenary.contact_wire.tension_N", float("inf"), "catenary.contact_wire.tension_N"),
    ("evaluation.analysis_spans", [2, 5], "evaluation.analysis_spans"),
    ("evaluation.analysis_spans", [2], "evaluation.analysis_spans"),
    ("evaluation.lowpass_hz", 1500.0, "evaluation.lowpass_hz"),
    # cross-checks: the strain of a wire, the messenger's sag within the encumbrance, the pre-sag, gaps
    ("catenary.contact_wire.EA_N", 1.0e5, "catenary.contact_wire.tension_N"),
    ("catenary.messenger_wire.tension_N", 1000.0, "catenary.messenger_wire.tension_N"),
    ("catenary.contact_wire.mass_per_length_kg_per_m", 20.0, "catenary.messenger_wire.tension_N"),
    ("catenary.presag.at_droppers_m", [0.0, 0.024, 0.041, 0.052, 0.8, 0.052, 0.041, 0.024, 0.0],
     "catenary.presag.at_droppers_m[4]"),
    ("catenary.droppers.positions_m", [0.05, 10.25, 16.0, 21.75, 27.5, 33.25, 39.0, 44.75, 50.5],
     "catenary.droppers.positions_m[0]"),
    ("catenary.droppers.positions_m", [4.5, 4.55, 16.0, 21.75, 27.5, 33.25, 39.0, 44.75, 50.5],
     "catenary.droppers.positions_m[1]"),
    ("catenary.droppers.EA_N", 1.0, "catenary.droppers.EA_N"),
    ("catenary.stagger_m", 48.0, "catenary.stagger_m"),
    ("catenary.damping.rayleigh_beta_s", 100.0, "catenary.damping.rayleigh_beta_s"),
    ("scenario.time_step_safety", 1e-9, "scenario.time_step_safety"),
    # absurd sizes: refused before any mesh or array is made
    ("catenary.spans", 10000, "catenary.spans"),
    ("catenary.spans", 10 ** 9, "catenary.spans"),
    ("catenary.span_length_m", 1.0e9, "catenary.span_length_m"),
    ("scenario.element_length_m", 1e-6, "scenario.element_length_m"),
    ("scenario.pantographs", 10 ** 6, "scenario.pantographs"),
    ("scenario.sample_rate_hz", 1e9, "scenario.sample_rate_hz"),
    ("evaluation.filter_order", 10 ** 6, "evaluation.filter_order"),
])
def test_each_bad_value_names_its_field(path, value, field, tmp_path, capsys):
    doc = copy.deepcopy(BASES["benchmark-55m"])
    set_path(doc, path, value)
    rc, err, f = run_case(doc, tmp_path, capsys)
    assert rc == 2, (rc, err)
    assert check_input_error(err, f, [path]) == field, err


def test_too_fine_a_mesh_is_refused_before_it_is_made(tmp_path, capsys):
    doc = copy.deepcopy(BASES["benchmark-55m"])
    set_path(doc, "catenary.spans", 300)            # 16.5 km
    set_path(doc, "scenario.element_length_m", 0.05)  # 330000 elements per wire
    rc, err, f = run_case(doc, tmp_path, capsys)
    assert rc == 2 and check_input_error(err, f, []) == "scenario.element_length_m", err
    assert "3.3e+05 elements per wire" in err and "at most 200000" in err


def test_missing_and_unknown_fields_are_named(tmp_path, capsys):
    for path in ("case.name", "catenary.contact_wire.tension_N", "pantograph.masses_kg", "evaluation",
                 "catenary.droppers"):
        doc = copy.deepcopy(BASES["benchmark-55m"])
        del_path(doc, path)
        rc, err, f = run_case(doc, tmp_path, capsys)
        assert rc == 2 and check_input_error(err, f, [path]) == path and "required" in err, err
    doc = copy.deepcopy(BASES["benchmark-55m"])
    set_path(doc, "catenary.contact_wire.tension_kN", 22.0)
    rc, err, f = run_case(doc, tmp_path, capsys)
    assert rc == 2 and check_input_error(err, f, []) == "catenary.contact_wire.tension_kN", err
    assert "did you mean 'tension_N'" in err and "unit" in err
    f = tmp_path / "broken.toml"
    f.write_text("[case]\nname = \"x\"\nspeeds_kmh = [300.0\n")
    capsys.readouterr()
    assert main(["statics", str(f)]) == 2
    err = capsys.readouterr().err
    assert check_input_error(err, f, []).startswith("line 3"), err
    f.write_bytes(b"\xff\xfe[case]\n")
    assert main(["statics", str(f)]) == 2
    assert "UTF-8" in capsys.readouterr().err
    assert main(["statics", str(tmp_path / "absent.toml")]) == 2
    assert "cannot read the case file" in capsys.readouterr().err
    assert main(["statics", str(tmp_path)]) == 2  # a directory
    assert "Traceback" not in capsys.readouterr().err


# --------------------------------------------------------------------------------------------------
# Sweep files
# --------------------------------------------------------------------------------------------------

SWEEP_BASE = {
    "sweep": {"base": "benchmark-55m"},
    "fixed": {"catenary": {"spans": 3}, "scenario": {"element_length_m": 1.0},
              "evaluation": {"analysis_spans": [2, 2]}},
    "axes": [{"path": "scenario.speed_kmh", "values": [300.0, 320.0]}],
    "output": {"max_variants": 4},
    "execution": {"max_batch_size": 2},
}
SWEEP_TABLES = ("sweep", "fixed", "axes", "sampling", "derived", "evaluation", "output", "execution")


@st.composite
def axis_entry(draw):
    path = draw(st.one_of(st.sampled_from(LEAF_PATHS), st.sampled_from(
        ["pantograph.masses_kg[0]", "pantograph.masses_kg[7]", "scenario.speed_kmh[0]", "reference.x",
         "catenary.contact_wire", "catenary.contact_wire.tension_kN", "no.such.path", "a..b", ""]),
        st.text(max_size=6)))
    form = draw(st.sampled_from(["values", "range", "distribution", "broken"]))
    ax: dict = {"path": path}
    if form == "values":
        ax["values"] = draw(st.lists(st.one_of(numbers, wrong_types), max_size=3))
    elif form == "range":
        ax["start"] = draw(numbers)
        ax["stop"] = draw(numbers)
        ax[draw(st.sampled_from(["step", "count"]))] = draw(numbers)
        if draw(st.booleans()):
            ax["spacing"] = draw(st.sampled_from(["log", "linear", "cubic", 1]))
    elif form == "distribution":
        ax["distribution"] = draw(st.sampled_from(["uniform", "loguniform", "normal", "cauchy", 3]))
        for k in draw(st.lists(st.sampled_from(["low", "high", "mean", "std"]), unique=True, max_size=4)):
            ax[k] = draw(numbers)
    else:
        ax[draw(st.sampled_from(["value", "zip", "step", "low"]))] = draw(st.one_of(numbers, wrong_types))
    if draw(st.integers(0, 5)) == 0:
        ax["zip"] = draw(st.one_of(st.just("z"), wrong_types))
    return ax


def _table_of(doc: dict, name: str) -> dict:
    """``doc[name]`` as a table (an earlier change may have made it something else)."""
    if not isinstance(doc.get(name), dict):
        doc[name] = {}
    return doc[name]


@st.composite
def sweep_mutation(draw, doc: dict):
    doc = copy.deepcopy(doc)
    kind = draw(st.sampled_from(["fixed", "fixed", "axis", "axis", "table", "sampling", "derived", "evaluation",
                                 "output", "execution", "remove", "unknown_table", "plausible", "plausible",
                                 "plausible_axis"]))
    if kind in ("plausible", "plausible_axis"):
        path = draw(st.sampled_from(NUMERIC_LEAVES))
        current = get_path(BASES["benchmark-55m"], path)
        if current is None:
            return "no change", doc
        v = draw(plausible(current))
        if kind == "plausible":
            set_path(_table_of(doc, "fixed"), path, v)
            return f"fixed.{path} = {v!r}", doc
        doc["axes"] = [{"path": path, "values": [v]}]
        return f"axes: {path} = [{v!r}]", doc
    if kind == "fixed":
        path = draw(st.sampled_from(LEAF_PATHS))
        current = get_path(BASES["benchmark-55m"], path)
        v = draw(st.one_of(wrong_types, numbers, scaled(current), list_changes(current)))
        set_path(_table_of(doc, "fixed"), path, v)
        return f"fixed.{path} = {v!r}", doc
    if kind == "axis":
        ax = draw(axis_entry())
        if not isinstance(doc.get("axes"), list):
            doc["axes"] = []
        axes = doc["axes"]
        if draw(st.booleans()) and axes:
            axes[0] = ax
        else:
            axes.append(ax)
        return f"axes: {ax!r}", doc
    if kind == "table":
        t = draw(st.sampled_from(SWEEP_TABLES))
        v = draw(st.one_of(numbers, st.text(max_size=3), st.just([1, 2]), st.just({"spam": 1})))
        doc[t] = v
        return f"{t} = {v!r}", doc
    if kind == "sampling":
        v = {k: draw(st.one_of(numbers, wrong_types, st.sampled_from(["lhs", "sobol", "random"])))
             for k in draw(st.lists(st.sampled_from(["method", "samples", "seed", "scramble", "n"]), unique=True))}
        doc["sampling"] = v
        return f"sampling = {v!r}", doc
    if kind == "derived":
        d = {"path": draw(st.sampled_from(LEAF_PATHS + ["x.y"])),
             "formula": draw(st.one_of(st.sampled_from(
                 ["scenario.speed_kmh * 2", "1/0", "__import__('os')", "nope + 1", "70 +", "sqrt(-1)",
                  "1e308 * 1e308", "scenario.speed_kmh ** 1000", "catenary.spans"]), wrong_types))}
        doc["derived"] = [d]
        return f"derived = {d!r}", doc
    if kind == "evaluation":
        key = draw(st.sampled_from(["window", "lowpass_hz", "filter_order", "criteria", "statistics", "spam"]))
        v = draw(st.one_of(numbers, wrong_types, st.sampled_from(
            [[2, 2], [0, 5], [3, 2], ["mean_N"], ["nope"], "no-such-file.toml", True, False])))
        _table_of(doc, "evaluation")[key] = v
        return f"evaluation.{key} = {v!r}", doc
    if kind == "output":
        key = draw(st.sampled_from(["timeseries", "timeseries_rate_hz", "max_timeseries_mb", "spam"]))
        v = draw(st.one_of(numbers, wrong_types, st.sampled_from([True, 500.0, 300.0, 1e-9])))
        _table_of(doc, "output")[key] = v
        return f"output.{key} = {v!r}", doc
    if kind == "execution":
        key = draw(st.sampled_from(["max_batch_size", "max_batch_memory_mb", "spam"]))
        v = draw(st.one_of(numbers, wrong_types))
        _table_of(doc, "execution")[key] = v
        return f"execution.{key} = {v!r}", doc
    if kind == "remove":
        t = draw(st.sampled_from(["sweep", "sweep.base", "fixed", "axes"]))
        del_path(doc, t)
        return f"{t} removed", doc
    doc["spam"] = {"x": 1}
    return "spam (unknown table)", doc


def _toml_with_arrays(doc: dict) -> str:
    """dumps_toml, with ``axes`` and ``derived`` as arrays of tables where they are lists of tables."""
    plain = {k: v for k, v in doc.items() if not (k in ("axes", "derived") and isinstance(v, list)
                                                  and all(isinstance(x, dict) for x in v))}
    text = dumps_toml(plain)
    for k in ("axes", "derived"):
        v = doc.get(k)
        if isinstance(v, list) and all(isinstance(x, dict) for x in v):
            for entry in v:
                text += f"[[{k}]]\n" + "".join(f"{_key(a)} = {_value(b)}\n" for a, b in entry.items())
    return text


def _cheap_enough(spec) -> bool:
    """Whether a valid sweep is small enough to simulate here (a few seconds)."""
    from warpcat.model.system import build_system
    from warpcat.sweep import expand
    from warpcat.sweep.batch import MAX_STEPS
    from warpcat.sweep.plan import variant_case

    if spec.n_variants > 4:
        return False
    for row in expand(spec).to_dict("records"):
        try:
            case = variant_case(spec, row)
        except Exception:  # noqa: BLE001 -- an invalid variant costs nothing
            continue
        sc = case.scenario
        seconds = (case.catenary.length_m + (sc.pantographs - 1) * sc.pantograph_spacing_m) / (sc.speed_kmh / 3.6)
        elements = case.catenary.length_m / sc.element_length_m
        if seconds > 10 or elements > 1000 or sc.pantographs > 2 or sc.sample_rate_hz > 1e4:
            return False
        try:
            system = build_system(case)
        except Exception:  # noqa: BLE001 -- the run reports it (statics_failed, invalid_input)
            continue
        if system.n_steps * system.statics.mesh.n_nodes > 3e8 and system.n_steps <= MAX_STEPS:
            return False  # valid, but tens of seconds here (beyond MAX_STEPS the run refuses it at once)
    return True


@settings(max_examples=examples(150))
@given(data=st.data())
def test_mutated_sweep_files_fail_cleanly_or_run(data, tmp_path, capsys):
    """One or two random changes of a tiny sweep; ``warpcat sweep``: exit 2 naming the sweep file (or
    the base case) and a field, or a run (exit 0, or 1 when no variant succeeded) whose summary has a
    status for every row and finite statistics in the rows that are ok."""
    from warpcat.errors import InputError
    from warpcat.sweep import parse_sweep, read_summary

    doc = SWEEP_BASE
    changes = []
    for _ in range(data.draw(st.integers(1, 2), label="n_changes")):
        what, doc = data.draw(sweep_mutation(doc))
        changes.append(what)
    note(repr(changes))
    text = _toml_with_arrays(doc)
    here = Path(tempfile.mkdtemp(dir=tmp_path))  # tmp_path is shared by the examples
    f = here / "sweep.toml"
    f.write_text(text)
    out = here / "out"
    try:
        spec = parse_sweep(text, str(f), here)
    except InputError:
        spec = None
    event("invalid" if spec is None else "valid, run" if _cheap_enough(spec) else "valid, planned only")
    if spec is not None and not _cheap_enough(spec):  # valid but too long to run here: plan it only
        from warpcat.sweep import expand
        from warpcat.sweep.plan import plan_batches

        design = expand(spec)
        batch_of, batches = plan_batches(spec, design)
        assert len(design) == spec.n_variants and (batch_of >= 0).all()
        return
    capsys.readouterr()
    rc = main(["sweep", str(f), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    if spec is None:
        assert rc == 2, (rc, err)
        lines = [ln for ln in err.splitlines() if ln.strip() and "CUDA" not in ln]
        assert len(lines) == 1 and lines[0].startswith(f"error: {f}: "), err
        assert not out.exists()
        return
    assert rc in (0, 1), (rc, err)
    summary = read_summary(out)
    assert len(summary) >= spec.n_variants and summary["status"].notna().all()
    ok = summary[summary["status"] == "ok"]
    stats = [c for c in ("mean_N", "std_N", "stat_max_N", "actual_max_N", "max_uplift_mm") if c in ok]
    assert ok[stats].notna().all().all() and all(ok[c].map(math.isfinite).all() for c in stats)
    assert (rc == 0) == (len(ok) > 0)
    bad = summary[summary["status"] != "ok"]
    assert bad["message"].str.len().gt(0).all()
    assert not list(out.rglob("*.tmp")) and not (out / ".warpcat-sweep.lock").exists()


@pytest.mark.parametrize("body, field", [
    ('[[axes]]\npath = "pantograph.masses_kg[0]"\nvalues = [0.0]\n', "axes[0].values[0]"),
    ('[[axes]]\npath = "catenary.contact_wire.tension_N"\nvalues = [-1.0]\n', "axes[0].values[0]"),
    ('[[axes]]\npath = "scenario.speed_kmh"\nstart = 1.0\nstop = 400.0\nstep = 1e-9\n', "axes[0].step"),
    ('[[axes]]\npath = "scenario.speed_kmh"\nvalues = [300.0]\n[sampling]\nmethod = "lhs"\n', "sampling"),
    ('[fixed.catenary]\nspans = 0\n', "fixed.catenary.spans"),
    ('[[derived]]\npath = "pantograph.static_force_N"\nformula = "__import__(\'os\')"\n', "derived[0].formula"),
    ('[output]\nmax_variants = 0\n', "output.max_variants"),
    ('[execution]\nmax_batch_size = 0\n', "execution.max_batch_size"),
])
def test_bad_sweep_values_name_their_field(body, field, tmp_path, capsys):
    """Values that the case schema refuses, checked per axis value before any variant runs."""
    text = TINY_SWEEP.lstrip("\n") + body
    text = text.replace("[fixed]\ncatenary.spans = 3\n", "[fixed]\n") if "[fixed.catenary]" in body else text
    f = tmp_path / "s.toml"
    f.write_text(text)
    capsys.readouterr()
    assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert check_input_error(err, f, []) == field, err
    assert not (tmp_path / "out").exists()


def test_values_invalid_only_with_the_rest_of_a_variant_fail_that_variant(tmp_path, capsys):
    """Cross-field checks (a dropper outside the span, a speed above the wave speed of the variant's
    tension) depend on the whole variant: such a variant gets status invalid_input and a message naming
    the field; the others run."""
    from warpcat.sweep import read_summary

    f = tmp_path / "s.toml"
    f.write_text(TINY_SWEEP + textwrap.dedent("""
        [[axes]]
        path = "scenario.speed_kmh"
        values = [300.0, 440.0]
        [[axes]]
        path = "catenary.contact_wire.tension_N"
        values = [22000.0, 18000.0]        # wave speed 459.6 and 415.7 km/h
        [[axes]]
        path = "catenary.droppers.positions_m"
        values = [[4.5, 10.25, 16.0, 21.75, 27.5, 33.25, 39.0, 44.75, 50.5],
                  [4.5, 10.25, 16.0, 21.75, 27.5, 33.25, 39.0, 44.75, 70.0]]
        [execution]
        max_batch_size = 8
    """))
    capsys.readouterr()
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    s = read_summary(tmp_path / "out")
    assert len(s) == 8 and s["status"].notna().all()
    ok = s[s["status"] == "ok"]
    assert len(ok) == 3 and ok["mean_N"].map(math.isfinite).all()
    bad = s[s["status"] != "ok"]
    assert (bad["status"] == "invalid_input").all()
    outside = bad["catenary.droppers.positions_m"].map(lambda v: 70.0 in list(v))
    assert bad[outside]["message"].str.contains("catenary.droppers.positions_m[8] = 70.0", regex=False).all()
    fast = bad[~outside]
    message = fast["message"].iloc[0] if len(fast) else ""
    assert len(fast) == 1 and "scenario.speed_kmh" in message and "wave speed" in message

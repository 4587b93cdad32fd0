"""The case-file reference, generated from the one schema (:data:`~warpcat.spec.case_schema.SCHEMA`).

:func:`case_reference_markdown` writes every section and key with its unit (the key's suffix), type
and range, whether it is required or its default, and its meaning (the ``doc`` of each
:class:`~warpcat.spec.schema.Key` and :class:`~warpcat.spec.schema.Section`), after the conventions
that hold for every case file (units, provenance tags, speeds, exclusive alternatives) and before a
complete example. ``docs/case_reference.md`` is its output (``warpcat schema > docs/case_reference.md``;
a test fails when they differ); ``warpcat schema SECTION`` prints one section.
"""
from __future__ import annotations

from typing import Any, Optional

from warpcat.errors import InputError
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.schema import Key, Section

__all__ = ["case_reference_markdown", "section_paths", "unit_of", "EXAMPLE_CASE", "REGENERATE"]

#: the command that regenerates docs/case_reference.md
REGENERATE = "warpcat schema > docs/case_reference.md"

# Unit suffixes of key names, longest first: (suffix, unit as written in the reference).
_UNITS = (
    ("_N_s_per_m", "N s/m"), ("_N_per_kmh2", "N/(km/h)^2"), ("_N_per_kmh", "N/(km/h)"), ("_N_per_m", "N/m"),
    ("_kg_per_m", "kg/m"), ("_m_per_s", "m/s"), ("_N_m2", "N m^2"), ("_per_s", "1/s"), ("_per_m", "1/m"),
    ("_kmh", "km/h"), ("_hz", "Hz"), ("_kg", "kg"), ("_N", "N"), ("_m", "m"), ("_s", "s"),
)


def unit_of(key: str) -> str:
    """The unit of a key from its suffix (``tension_N`` -> ``N``, ``stiffness_N_per_m`` -> ``N/m``); ``-``
    for keys without a unit (counts, names, switches, fractions)."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return "-"


def _toml(value: Any) -> str:
    """A default as it is written in a case file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def _default_text(key: Key) -> str:
    if key.required:
        return "**required**"
    if key.default_doc:
        return key.default_doc
    if key.default is not None:
        return f"`{_toml(key.default)}`"
    return "optional"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def section_paths(schema: Section = SCHEMA, prefix: str = "") -> list[str]:
    """The dotted paths of every section of the case file (``case``, ``catenary.droppers``, ...), in order."""
    out = []
    for name, entry in schema.entries.items():
        if isinstance(entry, Section):
            path = f"{prefix}.{name}" if prefix else name
            out.append(path)
            out += section_paths(entry, path)
    return out


def _find(path: str) -> Section:
    entry: Any = SCHEMA
    for part in path.split("."):
        entry = entry.entries[part]
    return entry


def _section_markdown(path: str, sec: Section, recurse: bool) -> list[str]:
    need = "required section" if sec.required else "optional section"
    lines = [f"## [{path}]", "", f"*{need}.* {sec.doc}", ""]
    keys = [(k, e) for k, e in sec.entries.items() if isinstance(e, Key)]
    if keys:
        lines += ["| key | unit | type and range | required / default | meaning |", "|---|---|---|---|---|"]
        for name, key in keys:
            lines.append(f"| `{name}` | {unit_of(name)} | {_cell(key.describe())} | {_cell(_default_text(key))} "
                         f"| {_cell(key.doc)} |")
        lines.append("")
    subs = [k for k, e in sec.entries.items() if isinstance(e, Section)]
    if subs:
        lines += ["Sections: " + ", ".join(f"[{path}.{k}]" for k in subs), ""]
        if recurse:
            for k in subs:
                lines += _section_markdown(f"{path}.{k}", sec.entries[k], recurse)
    return lines


_INTRO = f"""# Case-file reference

<!-- Generated from warpcat/spec/case_schema.py by warpcat.spec.reference.case_reference_markdown();
     do not edit by hand: run `{REGENERATE}`. -->

A case is one TOML file: one line, one pantograph type and one scenario. Start from a shipped case
(`warpcat cases` lists them; `warpcat/cases/*.toml`) or from the example at the end, check it with
`warpcat show CASE` (every value, defaults marked, and the derived quantities: wave speeds, v/c,
static elasticity, stable time step) and try changes without editing the file with
`--set PATH=VALUE` (`warpcat show CASE --set catenary.contact_wire.tension_N=22000`). `warpcat schema`
prints this reference, `warpcat schema SECTION` one section (`warpcat schema catenary.droppers`).

Every value is checked when the file is read: an unknown key (with a hint at a unit-suffix mistake such
as `tension_kN`), a wrong type, a value out of range or a rule between keys broken is refused with one
message naming the file, the key, the value and what is allowed (exit code 2).

## Units

SI units (m, s, N, kg), speeds in km/h. **The unit is the key's suffix**, and a key without a unit
suffix has no unit (a count, a name, a switch, a fraction):

| suffix | unit | example |
|---|---|---|
| `_m` | m | `span_length_m` |
| `_N` | N | `tension_N` |
| `_kg` | kg | `clamp_mass_kg` |
| `_s` | s | `time_step_s` |
| `_hz` | Hz | `sample_rate_hz` |
| `_kmh` | km/h | `speed_kmh` |
| `_per_s` | 1/s | `rayleigh_alpha_per_s` |
| `_per_m` | 1/m | |
| `_kg_per_m` | kg/m | `mass_per_length_kg_per_m` |
| `_N_per_m` | N/m | `steady_arm_stiffness_N_per_m` |
| `_N_s_per_m` | N s/m | `damping_N_s_per_m` |
| `_N_m2` | N m^2 | `EI_N_m2` |
| `_m_per_s` | m/s | `friction_velocity_m_per_s` |
| `_N_per_kmh`, `_N_per_kmh2` | N/(km/h), N/(km/h)^2 | `aero_a_N_per_kmh2` |

## Provenance tags

Every number of the shipped cases carries a trailing comment tag that says where it comes from
(the convention of the project's reference data, `shared/reference/README.md`):

| tag | meaning |
|---|---|
| `R` | read in a named source (the seed paper, or a published paper or table named beside it) |
| `S` | stated in a secondary public source (code or notes) that gives no provenance of its own |
| `M` | widely restated in the literature, but not read in a primary source here |
| `A` | an assumption: a physically reasonable value chosen because no source gives one |

For example `tension_N = 22000.0  # S` or `EA_N = 1.44e7  # A (CuAg 120 mm2)`; combined tags such as
`S/M` are allowed, and the comment may say more in parentheses. The tags are comments: the reader
ignores them, but `warpcat validate CASE --sensitivity` varies every numeric value tagged `S`, `S/M`
or `A` to show how much the uncertain data move the results, and `warpcat validate CASE --uncertainty`
draws them all at once (uniform within +-20 %) to give the 5-95 % band of every statistic beside the
reference values. Tag the values of your own cases the same way.

## Speeds

- `case.speeds_kmh` (required): the case's **reference speeds**, the speeds at which the case is
  meant to be assessed: `warpcat validate` and `--sensitivity` run every one of them, `warpcat show`
  gives v/c at each, and the first is the default of `scenario.speed_kmh`. A reference speed at or
  above the wave speed is refused by the commands that run it, not when the case is read.
- `scenario.speed_kmh` (optional, default: the first of `case.speeds_kmh`): the **speed of one run**
  (`warpcat run`, `plot`, `show`; `--speed` overrides it). This is the speed that must stay below the
  contact wire's wave speed 3.6 sqrt(T / rho) km/h; a run is never refused because of another speed of
  `case.speeds_kmh`.

## Alternatives and defaults that depend on other keys

- Dropper stiffness: exactly one of `catenary.droppers.EA_N` (EA of the dropper wire; each dropper's
  stiffness is EA / L0) and `catenary.droppers.stiffness_N_per_m` (one stiffness for every dropper).
- Clamp masses: `catenary.droppers.clamp_mass_kg` sets both clamps; or give
  `clamp_mass_messenger_kg` and/or `clamp_mass_contact_kg` (each 0 when absent); not both forms.
- Pre-sag: `catenary.presag.midspan_m` (a parabola) or `catenary.presag.at_droppers_m` (one value per
  dropper), not both; neither: no pre-sag.
- Span lengths: `catenary.span_length_m` is one number (every span) or a list of one length per span
  (`catenary.spans` values).
- Line as built (`[catenary.irregularity]`): at most one height profile (`profile_file`,
  `profile_rms_m` with its band `profile_wavelength_min_m` / `profile_wavelength_max_m`, or
  `profile_psd_file`) and at most one wear source (`wear_fraction` or `wear_file`).
- `catenary.supports.messenger_support` defaults to `"spring"` when
  `messenger_support_stiffness_N_per_m` is given, else `"fixed"`; `catenary.supports.steady_arm`
  defaults to `"hinged"` when `[catenary.locator]` is given, else `"spring"`.
- `scenario.speed_kmh` defaults to the first of `case.speeds_kmh`; `pantograph.friction_N` to zeros.
- With `--set`, setting one of two exclusive keys removes the other (and setting a specific clamp
  mass splits `clamp_mass_kg` into the two).
- Stitched catenary: `[catenary.stitch_wire]` is required with `catenary.type = "stitched"` and not
  allowed with `"simple"`; a hinged steady arm needs `[catenary.locator]` and `catenary.stagger_m > 0`.

## Command-line what-ifs

`run`, `plot`, `statics`, `validate` and `show` take `--set PATH=VALUE` (repeatable; PATH a dotted key
path as in the tables below, VALUE a TOML value: `--set catenary.contact_wire.tension_N=22000`,
`--set 'catenary.droppers.positions_m=[4.5, 10.0]'`, `--set catenary.type=simple`) with the same
checks as the file, and `--spans N` for `--set catenary.spans=N`. When the analysis window
`evaluation.analysis_spans` does not fit in N spans, `--spans` moves it to the central spans, keeping
its width where N leaves a span at each end, and says so; set it with
`--set 'evaluation.analysis_spans=[a, b]'` to choose another.
"""

#: a complete case file, the example of the reference (a test loads it)
EXAMPLE_CASE = """\
[case]
name = "my-line"
description = "8 x 50 m simple catenary, 27/21 kN, six droppers, 3-mass pantograph"
speeds_kmh = [250.0, 300.0]          # A

[catenary]
type = "simple"
spans = 8
span_length_m = 50.0                 # or one per span: [50.0, 50.0, 48.0, ...]
encumbrance_m = 1.2                  # A
stagger_m = 0.2                      # A

[catenary.presag]
midspan_m = 0.05                     # A (span/1000)

[catenary.contact_wire]
mass_per_length_kg_per_m = 1.35      # A (CuAg 120 mm2)
tension_N = 27000.0                  # A
EA_N = 1.44e7                        # A
EI_N_m2 = 195.0                      # A

[catenary.messenger_wire]
mass_per_length_kg_per_m = 1.08      # A (Bz 120 mm2)
tension_N = 21000.0                  # A
EA_N = 1.2e7                         # A

[catenary.droppers]
positions_m = [5.0, 13.0, 21.0, 29.0, 37.0, 45.0]   # A (from the span's left support)
EA_N = 2.0e5                         # A (or stiffness_N_per_m)
mass_per_length_kg_per_m = 0.117     # A
clamp_mass_kg = 0.18                 # A (both clamps; or the two specific masses)

[catenary.supports]
messenger_support_stiffness_N_per_m = 5.0e5   # A (selects messenger_support = "spring")
steady_arm_stiffness_N_per_m = 2500.0         # A (steady_arm = "spring" by default)
steady_arm_mass_kg = 1.0                      # A

[catenary.damping]
rayleigh_alpha_per_s = 0.0125        # M
rayleigh_beta_s = 1.0e-4             # M

[pantograph]
name = "3-mass"
masses_kg = [7.5, 9.0, 6.0]                     # A (head first)
stiffness_N_per_m = [7000.0, 15500.0, 160.0]    # A
damping_N_s_per_m = [0.0, 0.0, 100.0]           # A
static_force_N = 70.0                           # M
aero_a_N_per_kmh2 = 0.00097                     # M

[scenario]
speed_kmh = 300.0                    # the speed of a run (default: the first of case.speeds_kmh)

[evaluation]
analysis_spans = [4, 5]              # central spans, numbered from 1
lowpass_hz = 20.0                    # M
"""


def case_reference_markdown(section: Optional[str] = None) -> str:
    """The case-file reference as Markdown: the whole of it (``section`` None: the text of
    docs/case_reference.md), or one section and its subsections (``section`` a dotted path such as
    ``"catenary.droppers"``; an :class:`InputError` naming the allowed ones otherwise)."""
    if section is not None:
        name = str(section).strip().strip("[]")
        paths = section_paths()
        if name not in paths:
            raise InputError("<api>", "section", section, f"one of {', '.join(paths)}")
        return "\n".join(_section_markdown(name, _find(name), recurse=True)).rstrip() + "\n"
    lines = [_INTRO.rstrip(), "", "# Sections and keys", ""]
    for name, entry in SCHEMA.entries.items():
        lines += _section_markdown(name, entry, recurse=True)
    lines += ["# Example", "", "A complete case file (tags as in the shipped cases):", "", "```toml",
              EXAMPLE_CASE.rstrip(), "```"]
    return "\n".join(lines).rstrip() + "\n"

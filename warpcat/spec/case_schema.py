"""The schema of a case file: every section and key with its kind, whether it is required, its
default and its allowed range.

All values are SI (m, s, N, kg) with the unit in the key name (``tension_N``, ``span_length_m``);
speeds are km/h (``speed_kmh``). The ranges have upper bounds far above real lines, so that an
absurd value (a typo, a wrong unit) is refused while the file is read instead of exhausting the
memory, running for days or leaving the statics without a solution. Checks that involve several
keys are in :mod:`warpcat.spec.build` and :mod:`warpcat.spec.checks`; the primitives
(:class:`~warpcat.spec.schema.Key`, :class:`~warpcat.spec.schema.Section`, the value kinds) are in
:mod:`warpcat.spec.schema`.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any

from warpcat.spec.parts import EvaluationSpec, IrregularitySpec, LocatorSpec, PantographSpec, ScenarioSpec
from warpcat.spec.schema import (
    ANY,
    AT_LEAST_ONE,
    NON_NEGATIVE,
    POSITIVE,
    Check,
    Choice,
    Integer,
    IntegerList,
    Key,
    Number,
    NumberList,
    NumberOrList,
    Section,
    Text,
)

__all__ = ["SCHEMA", "FILTER_ORDER", "MAX_WEAR_FRACTION"]

# An upper bound on the span count keeps a typo (spans = 1000000) from allocating huge tuples.
SPAN_COUNT = Check(lambda n: 1 <= n <= 10000, "must satisfy 1 <= spans <= 10000")
ELEMENT_LENGTH = Check(lambda x: 0 < x <= 5.0, "must satisfy 0 < element_length_m <= 5")
SAFETY = Check(lambda x: 1e-3 <= x <= 1.0, "must satisfy 0.001 <= time_step_safety <= 1")
# Upper bounds that keep absurd values (a typo, a wrong unit) from allocating huge arrays or running for
# days; they are far above any real line (spans of 30-80 m, 1-4 pantographs, 1-10 kHz, orders 2-8).
SPAN_LENGTH = Check(lambda x: 0 < x <= 1000.0, "must be > 0 and <= 1000 m")
PANTOGRAPH_COUNT = Check(lambda n: 1 <= n <= 16, "must be >= 1 and <= 16")
#: stages of a lumped pantograph model (real ones: 2 to 4); the engine holds at most this many
MAX_PANTOGRAPH_STAGES = 8
SAMPLE_RATE = Check(lambda x: 0 < x <= 1.0e6, "must be > 0 and <= 1e6 Hz")
FILTER_ORDER = Check(lambda n: 1 <= n <= 20, "must be >= 1 and <= 20")
ENCUMBRANCE = Check(lambda x: 0 < x <= 10.0, "must be > 0 and <= 10 m (real lines: 0.8-2 m)")
PRESAG = Check(lambda x: 0 <= x <= 5.0, "must be >= 0 and <= 5 m (real lines: up to 1/1000 of the span)")
ARM_LENGTH = Check(lambda x: 0 < x <= 10.0, "must be > 0 and <= 10 m (real steady arms: about 1 m)")
# Rayleigh damping far above real values (alpha ~ 0.01 /s, beta ~ 1e-4 s) shrinks the stable time step
# by orders of magnitude (beta = 1 s: a thousand-fold) and makes a run last for days.
RAYLEIGH_ALPHA = Check(lambda x: 0 <= x <= 100.0, "must be >= 0 and <= 100 /s (real: about 0.01)")
RAYLEIGH_BETA = Check(lambda x: 0 <= x <= 0.01, "must be >= 0 and <= 0.01 s (real: about 1e-4)")
# Wire stiffnesses: far above real ones they make the statics' rounding floor exceed its tolerance
# and the stable time step absurdly small.
WIRE_EA = Check(lambda x: 0 < x <= 1.0e9, "must be > 0 and <= 1e9 N (real wires: about 1e7)")
WIRE_EI = Check(lambda x: 0 <= x <= 1.0e5, "must be >= 0 and <= 1e5 N m^2 (real wires: 100-200)")
ARM_MASS = Check(lambda x: 0 <= x <= 100.0, "must be >= 0 and <= 100 kg (real steady arms: 1-3 kg)")
# Droppers: softer than 1e3 N/m they stretch by tenths of a metre under their load, stiffer than 1e9 they
# are beyond what the statics resolves.
DROPPER_STIFFNESS = Check(lambda x: 1e3 <= x <= 1e9, "must be >= 1000 and <= 1e9 (real droppers: about 1e5-2e5)")
STAGGER = Check(lambda x: 0 <= x <= 2.0, "must be >= 0 and <= 2 m (real lines: 0.2-0.4 m)")
# Lines as built: installation tolerances of millimetres to centimetres; beyond these bounds an error
# is a different line (a dropper 15 cm short), not a tolerance.
SEED = Check(lambda n: 0 <= n < 2**63, "must be >= 0 and < 2**63")
LENGTH_TOLERANCE = Check(lambda x: 0 <= x <= 0.05, "must be >= 0 and <= 0.05 m (real tolerances: 2-10 mm)")
STAGGER_TOLERANCE = Check(lambda x: 0 <= x <= 0.1, "must be >= 0 and <= 0.1 m (real tolerances: 10-30 mm)")
PROFILE_RMS = Check(lambda x: 0 <= x <= 0.05, "must be >= 0 and <= 0.05 m (measured lines: 2-10 mm)")
WAVELENGTH = Check(lambda x: 0.5 <= x <= 10000.0, "must be >= 0.5 and <= 10000 m")
HARMONICS = Check(lambda n: 1 <= n <= 4096, "must be >= 1 and <= 4096")
#: largest lost fraction of the contact wire's cross-section (wear limits of real lines: 20-30 %)
MAX_WEAR_FRACTION = 0.5
WEAR = Check(lambda x: 0 <= x <= MAX_WEAR_FRACTION,
             f"must be >= 0 and <= {MAX_WEAR_FRACTION} (the lost fraction of the cross-section; limits: 0.2-0.3)")


def _default(cls: type, name: str) -> Any:
    """The dataclass default of ``cls.name`` (so that defaults live in one place, spec/parts.py)."""
    for f in fields(cls):
        if f.name == name:
            return f.default
    raise KeyError(name)


def _wire_keys(stitch: bool = False) -> dict:
    keys = {
        "mass_per_length_kg_per_m": Key(Number(POSITIVE), required=True),
        "tension_N": Key(Number(POSITIVE), required=True),
        "EA_N": Key(Number(WIRE_EA), required=True),
        "EI_N_m2": Key(Number(WIRE_EI), default=0.0),
    }
    if stitch:
        keys["length_m"] = Key(Number(POSITIVE), required=True)
    return keys


SCHEMA = Section(
    {
        "case": Section(
            {
                "name": Key(Text(), required=True),
                "description": Key(Text(), default=""),
                "speeds_kmh": Key(NumberList(POSITIVE, min_len=1), required=True),
            },
            required=True,
        ),
        "catenary": Section(
            {
                "type": Key(Choice(("simple", "stitched")), required=True),
                "spans": Key(Integer(SPAN_COUNT), required=True),
                "span_length_m": Key(NumberOrList(SPAN_LENGTH), required=True),
                "encumbrance_m": Key(Number(ENCUMBRANCE), required=True),
                "stagger_m": Key(Number(STAGGER), default=0.0),
                "wire_ends": Key(Choice(("compensated", "anchored")), default="compensated"),
                "presag": Section(
                    {
                        "midspan_m": Key(Number(PRESAG)),
                        "at_droppers_m": Key(NumberList(PRESAG, min_len=1)),
                    }
                ),
                "contact_wire": Section(_wire_keys(), required=True),
                "messenger_wire": Section(_wire_keys(), required=True),
                "stitch_wire": Section(_wire_keys(stitch=True)),
                "droppers": Section(
                    {
                        "positions_m": Key(NumberList(ANY, min_len=1), required=True),
                        "EA_N": Key(Number(DROPPER_STIFFNESS)),
                        "stiffness_N_per_m": Key(Number(DROPPER_STIFFNESS)),
                        "mass_per_length_kg_per_m": Key(Number(NON_NEGATIVE), default=0.0),
                        "clamp_mass_messenger_kg": Key(Number(NON_NEGATIVE)),
                        "clamp_mass_contact_kg": Key(Number(NON_NEGATIVE)),
                        "clamp_mass_kg": Key(Number(NON_NEGATIVE)),
                    },
                    required=True,
                ),
                "supports": Section(
                    {
                        "messenger_support": Key(Choice(("fixed", "spring"))),
                        "messenger_support_stiffness_N_per_m": Key(Number(POSITIVE)),
                        "steady_arm": Key(Choice(("spring", "hinged"))),
                        "steady_arm_stiffness_N_per_m": Key(Number(NON_NEGATIVE)),
                        "steady_arm_mass_kg": Key(Number(ARM_MASS)),
                    }
                ),
                "locator": Section(
                    {
                        "mass_per_length_kg_per_m": Key(Number(NON_NEGATIVE), required=True),
                        "length_m": Key(Number(ARM_LENGTH), required=True),
                        "EA_N": Key(Number(POSITIVE), default=_default(LocatorSpec, "EA_N")),
                    }
                ),
                "damping": Section(
                    {
                        "rayleigh_alpha_per_s": Key(Number(RAYLEIGH_ALPHA), default=0.0),
                        "rayleigh_beta_s": Key(Number(RAYLEIGH_BETA), default=0.0),
                    }
                ),
                # the line as built (spec/parts.py IrregularitySpec); files are CSV, relative to the case file
                "irregularity": Section(
                    {
                        "seed": Key(Integer(SEED), default=0),
                        "dropper_length_std_m": Key(Number(LENGTH_TOLERANCE), default=0.0),
                        "support_height_std_m": Key(Number(LENGTH_TOLERANCE), default=0.0),
                        "stagger_std_m": Key(Number(STAGGER_TOLERANCE), default=0.0),
                        "profile_file": Key(Text()),          # columns x_m, dz_m
                        "profile_rms_m": Key(Number(PROFILE_RMS)),
                        "profile_wavelength_min_m": Key(Number(WAVELENGTH)),
                        "profile_wavelength_max_m": Key(Number(WAVELENGTH)),
                        "profile_psd_file": Key(Text()),      # columns frequency_per_m, psd_m3
                        "profile_harmonics": Key(Integer(HARMONICS), default=_default(IrregularitySpec,
                                                                                      "profile_harmonics")),
                        "wear_fraction": Key(Number(WEAR)),
                        "wear_file": Key(Text()),             # columns x_m, wear_fraction
                    }
                ),
            },
            required=True,
        ),
        "pantograph": Section(
            {
                "name": Key(Text(), default=""),
                "masses_kg": Key(NumberList(POSITIVE, min_len=1, max_len=MAX_PANTOGRAPH_STAGES), required=True),
                "stiffness_N_per_m": Key(NumberList(NON_NEGATIVE, min_len=1), required=True),
                "damping_N_s_per_m": Key(NumberList(NON_NEGATIVE, min_len=1), required=True),
                "friction_N": Key(NumberList(NON_NEGATIVE, min_len=1)),
                "static_force_N": Key(Number(POSITIVE), required=True),
                "aero_a_N_per_kmh2": Key(Number(ANY), default=0.0),
                "aero_b_N_per_kmh": Key(Number(ANY), default=0.0),
                "aero_c_N": Key(Number(ANY), default=0.0),
                "friction_velocity_m_per_s": Key(
                    Number(POSITIVE), default=_default(PantographSpec, "friction_velocity_m_per_s")
                ),
            },
            required=True,
        ),
        "scenario": Section(
            {
                "speed_kmh": Key(Number(POSITIVE)),  # default: the first of case.speeds_kmh
                "pantographs": Key(Integer(PANTOGRAPH_COUNT), default=_default(ScenarioSpec, "pantographs")),
                "pantograph_spacing_m": Key(
                    Number(NON_NEGATIVE), default=_default(ScenarioSpec, "pantograph_spacing_m")
                ),
                "contact_stiffness_N_per_m": Key(
                    Number(POSITIVE), default=_default(ScenarioSpec, "contact_stiffness_N_per_m")
                ),
                "element_length_m": Key(Number(ELEMENT_LENGTH), default=_default(ScenarioSpec, "element_length_m")),
                "sample_rate_hz": Key(Number(SAMPLE_RATE), default=_default(ScenarioSpec, "sample_rate_hz")),
                "time_step_s": Key(Number(NON_NEGATIVE), default=_default(ScenarioSpec, "time_step_s")),
                "time_step_safety": Key(Number(SAFETY), default=_default(ScenarioSpec, "time_step_safety")),
                "precision": Key(Choice(("float32", "float64")), default=_default(ScenarioSpec, "precision")),
            }
        ),
        "evaluation": Section(
            {
                "analysis_spans": Key(IntegerList(AT_LEAST_ONE, length=2), required=True),
                "lowpass_hz": Key(Number(POSITIVE), required=True),
                "filter_order": Key(Integer(FILTER_ORDER), default=_default(EvaluationSpec, "filter_order")),
            },
            required=True,
        ),
        "reference": Section(free=True),
    },
    required=True,
)
"""The case-file schema: section -> key -> :class:`Key` (kind, required, default) or nested :class:`Section`."""

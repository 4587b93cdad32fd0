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

from warpcat.spec.parts import (EvaluationSpec, IrregularitySpec, LocatorSpec, PantographSpec, ScenarioSpec,
                                TwinContactWireSpec)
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
    NumberListOrLists,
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
# Twin contact wires run side by side, centimetres apart; beyond a metre they would be two lines.
TWIN_SPACING = Check(lambda x: 0 <= x <= 1.0, "must be >= 0 and <= 1 m (0: both wires at the same place)")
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


_WIRE_DOC = {
    "contact_wire": "The contact wire, on which the pantographs run.",
    "messenger_wire": "The messenger (catenary) wire, which carries the contact wire through the droppers.",
    "stitch_wire": ("The stitch wire of a stitched catenary: one at every support, centred on it, hung from the "
                    "messenger; the droppers within its reach hang from it. Required with catenary.type = "
                    "'stitched', not allowed otherwise."),
}


def _wire(name: str, required: bool = False) -> Section:
    """The section of one wire (``contact_wire``, ``messenger_wire``, ``stitch_wire``)."""
    keys = {
        "mass_per_length_kg_per_m": Key(Number(POSITIVE), required=True, doc="mass per unit length of the wire"),
        "tension_N": Key(Number(POSITIVE), required=True, doc="horizontal tension of the wire in the static state"),
        "EA_N": Key(Number(WIRE_EA), required=True,
                    doc="axial stiffness: Young's modulus times cross-section (static strain tension_N / EA_N < 0.1)"),
        "EI_N_m2": Key(Number(WIRE_EI), default=0.0, doc="bending stiffness (0: a string without bending)"),
    }
    if name == "stitch_wire":
        keys["length_m"] = Key(Number(POSITIVE), required=True,
                               doc="length of one stitch wire, centred on its support; shorter than the shortest span "
                                   "and reaching at least one dropper on each side")
    return Section(keys, required=required, doc=_WIRE_DOC[name])


_SAME_AS_CONTACT = "catenary.contact_wire's value"

TWIN_CONTACT_WIRE = Section(
    {
        "spacing_m": Key(Number(TWIN_SPACING), required=True,
                         doc="lateral distance between the two contact wires: contact wire k (0: "
                             "[catenary.contact_wire], 1: this one) runs at y = zig-zag + (k - 1/2) spacing_m"),
        "mass_per_length_kg_per_m": Key(Number(POSITIVE), doc="mass per unit length of the second contact wire",
                                        default_doc=_SAME_AS_CONTACT),
        "tension_N": Key(Number(POSITIVE), doc="horizontal tension of the second contact wire in the static state",
                         default_doc=_SAME_AS_CONTACT),
        "EA_N": Key(Number(WIRE_EA), doc="axial stiffness of the second contact wire", default_doc=_SAME_AS_CONTACT),
        "EI_N_m2": Key(Number(WIRE_EI), doc="bending stiffness of the second contact wire",
                       default_doc=_SAME_AS_CONTACT),
        "droppers": Key(Choice(("own", "yoke")), default=_default(TwinContactWireSpec, "droppers"),
                        doc='"own": each wire its own dropper at every dropper position; "yoke": one dropper per '
                            "position, from the messenger (or stitch wire) to the middle of a yoke whose two ends "
                            "are clamped to the two wires (the yoke pinned to the dropper, free to roll: each wire "
                            "carries half the dropper's force; form-finding sets the yoke's middle to the design "
                            "height); needs spacing_m > 0"),
        "yoke_mass_kg": Key(Number(NON_NEGATIVE), default=_default(TwinContactWireSpec, "yoke_mass_kg"),
                            doc='mass of one yoke with its two clamps (droppers = "yoke")'),
        "yoke_stiffness_N_per_m": Key(
            Number(POSITIVE), default=_default(TwinContactWireSpec, "yoke_stiffness_N_per_m"),
            doc='stiffness of the yoke\'s middle against the mean of its clamps, vertically (bending) and '
                'laterally (droppers = "yoke"); rigid next to a dropper (25-50 times its EA / L): a larger '
                "value changes the results little (at first order in 1 / k) and shortens the stable time step "
                "(the default by 17 % on benchmark-55m-twin)"),
    },
    doc="A second contact wire in the same tension section (twin contact wire, as on DC and heavy-current AC "
        "lines), side by side with [catenary.contact_wire] over the whole line. Both wires have the same design "
        "heights (pre-sag) and their own droppers at every dropper position, hung from the same messenger (or "
        "stitch-wire) node, each with the [catenary.droppers] data (or shared droppers with a yoke: droppers = "
        "'yoke'); their own steady arm at every interior support (the [catenary.supports] spring or one "
        "[catenary.locator] each) and their own tensioning (catenary.wire_ends). Every wire key left out takes "
        "the first contact wire's value. Without the section the line has one contact wire.",
)

#: the [catenary] tables and keys a tension section may give its own values of
SECTION_OVERRIDE_KEYS = ("contact_wire", "twin_contact_wire", "messenger_wire", "stitch_wire", "wire_ends")

# Overlap geometry: heights of decimetres (a wire raised by 2 m would not be an overlap).
OVERLAP_HEIGHT = Check(lambda x: 0 <= x <= 2.0, "must be >= 0 and <= 2 m (real overlaps: 0.05-0.5 m, anchors to 1.5 m)")
ANCHOR_SPAN = Check(lambda x: 10.0 <= x <= 100.0, "must be >= 10 and <= 100 m (real anchor spans: 20-70 m)")
ANCHOR_DROPPER = Check(lambda x: 0 < x < 100.0, "must be > 0 and < 100 m (inside the anchor span)")
OVERLAP_OFFSET = Check(lambda x: 0 <= x <= 2.0, "must be >= 0 and <= 2 m (real overlaps: 0.1-0.2 m between the wires)")

SECTIONS = Section(
    {
        "overlap_first_spans": Key(IntegerList(AT_LEAST_ONE, min_len=1), required=True,
                                   doc="the first span (from 1, on the line) of each overlap; the line has one "
                                       "tension section more than overlaps"),
        "overlap_spans": Key(Integer(Check(lambda n: n in (3, 5), "must be 3 or 5")), default=3,
                             doc="spans of every overlap (3 or 5); the head hands over in the middle one"),
        "overlap_offset_m": Key(Number(OVERLAP_OFFSET), required=True,
                                doc="lateral distance between the two sections' contact wires over an overlap"),
        "raise_inner_m": Key(Number(OVERLAP_HEIGHT), required=True,
                             doc="design height of the out-of-running contact wire above the running height at the "
                                 "overlap's inner supports (beside the middle span)"),
        "raise_outer_m": Key(Number(OVERLAP_HEIGHT), required=True,
                             doc="the same at the overlap's outer supports"),
        "anchor_height_m": Key(NumberOrList(OVERLAP_HEIGHT), required=True,
                               doc="height of the contact wire's anchor above the running height, at the end of "
                                   "the anchor span beyond the overlap (the messenger's anchor: encumbrance_m "
                                   "higher); one value for every anchor, or one per anchor in their order along the "
                                   "line (per overlap: the incoming section's anchor before it, then the outgoing "
                                   "section's beyond it)"),
        "anchor_offset_m": Key(NumberOrList(OVERLAP_OFFSET), required=True,
                               doc="lateral offset of a section's wires at their anchor from the zig-zag, outwards "
                                   "(the outgoing section to one side, the incoming one to the other); one value, "
                                   "or one per anchor as anchor_height_m"),
        "anchor_span_m": Key(NumberOrList(ANCHOR_SPAN), default=None,
                             doc="length of each anchor span, from the overlap's outer support to the anchor "
                                 "(its droppers: the line's dropper layout there, stretched to this length); one "
                                 "value, or one per anchor as anchor_height_m",
                             default_doc="the line's span there: the anchor at its next support"),
        "anchor_droppers_m": Key(NumberListOrLists(ANCHOR_DROPPER), default=None,
                                 doc="the anchor spans' own droppers: each one's distance from the overlap's "
                                     "outer support towards the anchor, increasing, at least 0.1 m from either "
                                     "end and from the next (an empty list: no droppers); one list for every "
                                     "anchor span, or one list per anchor as anchor_height_m",
                                 default_doc="the line's dropper layout, stretched to the anchor span's length"),
        "anchor_dropper_heights_m": Key(NumberListOrLists(OVERLAP_HEIGHT), default=None,
                                        doc="the contact wire's design height above the running height at each of "
                                            "anchor_droppers_m (the same shape: one list for every anchor span, or "
                                            "one per anchor); no pre-sag comes on top",
                                        default_doc="the rise to the anchor (linear from raise_outer_m at the "
                                                    "overlap's outer support to anchor_height_m), without pre-sag"),
        "overrides": Section(free=True, doc=(
            "the tension sections' own data: a table per section, named by its number from 1 "
            "([catenary.sections.overrides.2]), holding any of " + ", ".join(SECTION_OVERRIDE_KEYS) +
            " with the keys to change from the line's ([catenary])")),
    },
    doc="A line of several tension sections joined by overlaps (absent: the line is one tension section). "
        "Section k runs from the anchor beyond overlap k - 1 to the anchor beyond overlap k (the line's ends "
        "for the first and last), with the line's data where [catenary.sections.overrides] does not give its "
        "own. Over an overlap the outgoing contact wire runs at the running height up to the middle of the "
        "middle span and then rises through raise_inner_m and raise_outer_m to its anchor; the incoming one "
        "mirrors it; both move aside by half of overlap_offset_m (docs/engine.md, \"Tension sections\").",
)

_ONE_STIFFNESS = "exactly one of EA_N and stiffness_N_per_m"
_CLAMPS = "clamp_mass_kg sets both clamp masses; not allowed with clamp_mass_messenger_kg or clamp_mass_contact_kg"
_NO_PRESAG = "no pre-sag, unless at_droppers_m is given"

SCHEMA = Section(
    {
        "case": Section(
            {
                "name": Key(Text(), required=True, doc="the case's name (shown in outputs and result metadata)"),
                "description": Key(Text(), default="", doc="one line on what the case is"),
                "speeds_kmh": Key(NumberList(POSITIVE, min_len=1), required=True,
                                  doc="the case's reference speeds: the speeds `warpcat validate` and `warpcat "
                                      "validate --sensitivity` run, and at which `warpcat show` gives v/c; the "
                                      "first is the default of scenario.speed_kmh"),
            },
            required=True,
            doc="What the case is, and its reference speeds.",
        ),
        "catenary": Section(
            {
                "type": Key(Choice(("simple", "stitched")), required=True,
                            doc="'simple' (messenger, droppers, contact wire) or 'stitched' (with "
                                "[catenary.stitch_wire] at every support)"),
                "spans": Key(Integer(SPAN_COUNT), required=True,
                             doc="number of spans (the line is at most 20 km long); `--spans N` sets it on the "
                                 "command line"),
                "span_length_m": Key(NumberOrList(SPAN_LENGTH), required=True,
                                     doc="length of every span: one number for equal spans, or a list of one "
                                         "length per span (catenary.spans values), first span first"),
                "encumbrance_m": Key(Number(ENCUMBRANCE), required=True,
                                     doc="system height: the messenger wire above the contact wire at the supports"),
                "stagger_m": Key(Number(STAGGER), default=0.0,
                                 doc="zig-zag amplitude of the wires at the supports, alternating in sign "
                                     "(> 0 with a hinged steady arm)"),
                "wire_ends": Key(Choice(("compensated", "anchored")), default="compensated",
                                 doc="'compensated' (constant tension, the ends free along the line) or 'anchored' "
                                     "(the ends fixed)"),
                "presag": Section(
                    {
                        "midspan_m": Key(Number(PRESAG), doc="pre-sag at mid-span: a parabola through zero at the "
                                                             "first and the last dropper", default_doc=_NO_PRESAG),
                        "at_droppers_m": Key(NumberList(PRESAG, min_len=1),
                                             doc="pre-sag at every dropper, one value per entry of "
                                                 "catenary.droppers.positions_m (positive downwards)",
                                             default_doc="from midspan_m"),
                    },
                    doc="Design height of the contact wire below the support level at the droppers (pre-sag). Give "
                        "midspan_m or at_droppers_m, not both (with `--set`, setting one removes the other); "
                        "without the section the contact wire is level. The largest pre-sag is at most 1/100 of "
                        "the shortest span.",
                ),
                "contact_wire": _wire("contact_wire", required=True),
                "twin_contact_wire": TWIN_CONTACT_WIRE,
                "sections": SECTIONS,
                "messenger_wire": _wire("messenger_wire", required=True),
                "stitch_wire": _wire("stitch_wire"),
                "droppers": Section(
                    {
                        "positions_m": Key(NumberList(ANY, min_len=1), required=True,
                                           doc="dropper positions from the span's left support, strictly "
                                               "increasing, the same in every span, inside the shortest span and "
                                               "at least 0.1 m from the supports and from each other"),
                        "EA_N": Key(Number(DROPPER_STIFFNESS),
                                    doc="axial stiffness EA of the dropper wire: each dropper's stiffness is EA / L0, "
                                        "L0 its unstretched length", default_doc=_ONE_STIFFNESS),
                        "stiffness_N_per_m": Key(Number(DROPPER_STIFFNESS),
                                                 doc="one axial stiffness for every dropper, whatever its length",
                                                 default_doc=_ONE_STIFFNESS),
                        "mass_per_length_kg_per_m": Key(Number(NON_NEGATIVE), default=0.0,
                                                        doc="dropper wire mass per length, lumped half on each end"),
                        "clamp_mass_messenger_kg": Key(Number(NON_NEGATIVE),
                                                       doc="mass of the clamp on the messenger (or stitch) wire",
                                                       default_doc="clamp_mass_kg, else 0"),
                        "clamp_mass_contact_kg": Key(Number(NON_NEGATIVE), doc="mass of the clamp on the contact wire",
                                                     default_doc="clamp_mass_kg, else 0"),
                        "clamp_mass_kg": Key(Number(NON_NEGATIVE), doc="mass of each of the two clamps (sets both)",
                                             default_doc="the two specific clamp masses"),
                    },
                    required=True,
                    doc="Droppers between the messenger (or stitch) wire and the contact wire; tension only (no force "
                        f"when slack). Stiffness: {_ONE_STIFFNESS} (EA_N = 2e5 N and stiffness_N_per_m = 2e5 N/m are "
                        f"the same only for a 1 m dropper). Clamp masses: {_CLAMPS}.",
                ),
                "supports": Section(
                    {
                        "messenger_support": Key(Choice(("fixed", "spring")),
                                                 doc="the messenger wire at a support: 'fixed', or 'spring' (a "
                                                     "vertical spring about its static position)",
                                                 default_doc="'spring' if messenger_support_stiffness_N_per_m is "
                                                             "given, else 'fixed'"),
                        "messenger_support_stiffness_N_per_m": Key(
                            Number(POSITIVE), doc="vertical stiffness of a spring messenger support",
                            default_doc="none: required with messenger_support = 'spring', not allowed with 'fixed'"),
                        "steady_arm": Key(Choice(("spring", "hinged")),
                                          doc="the contact wire at a support: 'spring' (a vertical spring and a lumped "
                                              "mass, no static load) or 'hinged' (a locator bar pinned on the mast "
                                              "side: [catenary.locator])",
                                          default_doc="'hinged' if [catenary.locator] is given, else 'spring'"),
                        "steady_arm_stiffness_N_per_m": Key(
                            Number(NON_NEGATIVE), doc="vertical stiffness of a spring steady arm",
                            default_doc="0 (spring arm only; not allowed with 'hinged')"),
                        "steady_arm_mass_kg": Key(Number(ARM_MASS), doc="mass of a spring steady arm, lumped at the "
                                                                        "contact wire",
                                                  default_doc="0 (spring arm only; not allowed with 'hinged')"),
                    },
                    doc="Supports at every mast. Without this section: a fixed messenger support and a spring steady "
                        "arm of zero stiffness and mass (or a hinged arm when [catenary.locator] is given). In the "
                        "statics the messenger is held at its design height and a spring steady arm carries "
                        "nothing; their springs act about the static position in the dynamics.",
                ),
                "locator": Section(
                    {
                        "mass_per_length_kg_per_m": Key(Number(NON_NEGATIVE), required=True, doc="arm mass per length"),
                        "length_m": Key(Number(ARM_LENGTH), required=True, doc="arm length from its pin to the "
                                                                               "contact wire"),
                        "EA_N": Key(Number(POSITIVE), default=_default(LocatorSpec, "EA_N"),
                                    doc="axial stiffness of the arm"),
                    },
                    doc="The hinged steady arm (locator): a bar from a pin on the mast side to the contact wire. "
                        "Required with catenary.supports.steady_arm = 'hinged' (and selects it when steady_arm "
                        "is not given); not allowed with 'spring'; needs catenary.stagger_m > 0.",
                ),
                "damping": Section(
                    {
                        "rayleigh_alpha_per_s": Key(Number(RAYLEIGH_ALPHA), default=0.0,
                                                    doc="mass-proportional coefficient alpha of C = alpha M + beta K"),
                        "rayleigh_beta_s": Key(Number(RAYLEIGH_BETA), default=0.0,
                                               doc="stiffness-proportional coefficient beta (on the wires' transverse "
                                                   "stiffness and bending, the droppers and the support springs)"),
                    },
                    doc="Rayleigh damping C = alpha M + beta K of the catenary; without the section the line is "
                        "undamped (alpha = beta = 0). A large beta shrinks the stable time step.",
                ),
                "irregularity": Section(
                    {
                        "seed": Key(Integer(SEED), default=0,
                                    doc="the realisation: the same seed gives the same line bit for bit"),
                        "dropper_length_std_m": Key(Number(LENGTH_TOLERANCE), default=0.0,
                                                    doc="standard deviation of each dropper's length error "
                                                        "(normal, truncated at +-3 sigma)"),
                        "support_height_std_m": Key(Number(LENGTH_TOLERANCE), default=0.0,
                                                    doc="standard deviation of the contact wire's height at each "
                                                        "interior steady arm (needs a steady arm that holds the wire)"),
                        "stagger_std_m": Key(Number(STAGGER_TOLERANCE), default=0.0,
                                             doc="standard deviation of the contact wire's lateral position at "
                                                 "each interior steady arm"),
                        "profile_file": Key(Text(), doc="CSV file (columns x_m, dz_m; relative to the case file) of "
                                                        "a height profile relative to the design height",
                                            default_doc="no profile (one profile source at most)"),
                        "profile_rms_m": Key(Number(PROFILE_RMS),
                                             doc="rms of a random height profile over the band "
                                                 "profile_wavelength_min_m to profile_wavelength_max_m",
                                             default_doc="no profile"),
                        "profile_wavelength_min_m": Key(Number(WAVELENGTH),
                                                        doc="shortest wavelength of the random profile (needs "
                                                            "profile_rms_m)", default_doc="required with "
                                                                                          "profile_rms_m"),
                        "profile_wavelength_max_m": Key(Number(WAVELENGTH),
                                                        doc="longest wavelength of the random profile, above the "
                                                            "shortest", default_doc="required with profile_rms_m"),
                        "profile_psd_file": Key(Text(), doc="CSV file (columns frequency_per_m, psd_m3) of a one-sided "
                                                            "power spectral density of the height profile",
                                                default_doc="no profile"),
                        "profile_harmonics": Key(Integer(HARMONICS),
                                                 default=_default(IrregularitySpec, "profile_harmonics"),
                                                 doc="number of harmonics of a random profile (profile_rms_m or "
                                                     "profile_psd_file)"),
                        "wear_fraction": Key(Number(WEAR), doc="uniform lost fraction of the contact wire's "
                                                               "cross-section", default_doc="0 (one wear source at "
                                                                                           "most)"),
                        "wear_file": Key(Text(), doc="CSV file (columns x_m, wear_fraction) of a wear profile along "
                                                     "the line", default_doc="no wear profile"),
                    },
                    doc="The line as built, not as designed; every key optional, zero = the design line. A height "
                        "profile (at most one of profile_file, profile_rms_m, profile_psd_file) is imposed through "
                        "form-finding; installation errors and wear (at most one of wear_fraction, wear_file) come "
                        "after it, with the droppers as cut (docs/engine.md, \"Lines as built\"). CSV files are "
                        "read relative to the case file.",
                ),
            },
            required=True,
            doc="The overhead contact line: its geometry, wires, droppers, supports and damping.",
        ),
        "pantograph": Section(
            {
                "name": Key(Text(), default="", doc="the pantograph's name"),
                "masses_kg": Key(NumberList(POSITIVE, min_len=1, max_len=MAX_PANTOGRAPH_STAGES), required=True,
                                 doc="stage masses, from the head (top) down (1 to 8 stages)"),
                "stiffness_N_per_m": Key(NumberList(NON_NEGATIVE, min_len=1), required=True,
                                         doc="spring of each stage to the stage below it (the last one to the roof), "
                                             "one per stage"),
                "damping_N_s_per_m": Key(NumberList(NON_NEGATIVE, min_len=1), required=True,
                                         doc="damper in parallel with each spring, one per stage"),
                "friction_N": Key(NumberList(NON_NEGATIVE, min_len=1),
                                  doc="Coulomb friction force in parallel with each spring, one per stage",
                                  default_doc="0 at every stage"),
                "static_force_N": Key(Number(POSITIVE), required=True, doc="static uplift force on the lowest stage"),
                "aero_a_N_per_kmh2": Key(Number(ANY), default=0.0,
                                         doc="aerodynamic uplift a v^2 + b v + c (v in km/h): coefficient a"),
                "aero_b_N_per_kmh": Key(Number(ANY), default=0.0, doc="aerodynamic uplift: coefficient b"),
                "aero_c_N": Key(Number(ANY), default=0.0, doc="aerodynamic uplift: constant c"),
                "friction_velocity_m_per_s": Key(
                    Number(POSITIVE), default=_default(PantographSpec, "friction_velocity_m_per_s"),
                    doc="regularisation velocity of the Coulomb friction"
                ),
                "contact_strip_length_m": Key(
                    Number(POSITIVE), default=_default(PantographSpec, "contact_strip_length_m"),
                    doc="length of the head's contact strip across the track; a contact wire touches the head only "
                        "where it lies within half of it of the track centre (default 1.2 m: A, the working length "
                        "of a 1600 mm head is about 1.0-1.3 m)"
                ),
            },
            required=True,
            doc="A lumped-mass pantograph, stages listed from the head down; every per-stage list holds one value "
                "per entry of masses_kg. The uplift on the lowest stage is static_force_N + a v^2 + b v + c.",
        ),
        "scenario": Section(
            {
                "speed_kmh": Key(Number(POSITIVE), doc="the train speed of a run (`run`, `plot`, `show`); "
                                                       "`--speed` overrides it",
                                 default_doc="the first of case.speeds_kmh"),
                "pantographs": Key(Integer(PANTOGRAPH_COUNT), default=_default(ScenarioSpec, "pantographs"),
                                   doc="number of pantographs on the train"),
                "pantograph_spacing_m": Key(
                    Number(NON_NEGATIVE), default=_default(ScenarioSpec, "pantograph_spacing_m"),
                    doc="distance between consecutive pantographs (> 0 with more than one)"
                ),
                "contact_stiffness_N_per_m": Key(
                    Number(POSITIVE), default=_default(ScenarioSpec, "contact_stiffness_N_per_m"),
                    doc="penalty stiffness of the contact between the head and the contact wire"
                ),
                "element_length_m": Key(Number(ELEMENT_LENGTH), default=_default(ScenarioSpec, "element_length_m"),
                                        doc="target length of the wire elements (at most 200000 per wire)"),
                "sample_rate_hz": Key(Number(SAMPLE_RATE), default=_default(ScenarioSpec, "sample_rate_hz"),
                                      doc="rate of the recorded channels"),
                "time_step_s": Key(Number(NON_NEGATIVE), default=_default(ScenarioSpec, "time_step_s"),
                                   doc="integration time step; 0 selects the automatic stable step (a given step "
                                       "must not exceed the stable limit)"),
                "time_step_safety": Key(Number(SAFETY), default=_default(ScenarioSpec, "time_step_safety"),
                                        doc="fraction of the stable step used by the automatic step"),
                "precision": Key(Choice(("float32", "float64")), default=_default(ScenarioSpec, "precision"),
                                 doc="floating-point precision of the engine's state"),
            },
            doc="How one simulation runs. speed_kmh is the speed of a run, which must stay below the contact "
                "wire's wave speed 3.6 sqrt(T / rho); without it a run goes at the first of case.speeds_kmh. "
                "Without the section every key takes its default.",
        ),
        "evaluation": Section(
            {
                "analysis_spans": Key(IntegerList(AT_LEAST_ONE, length=2), required=True,
                                      doc="[first, last] analysed span, numbered from 1, inclusive, within "
                                          "catenary.spans"),
                "lowpass_hz": Key(Number(POSITIVE), required=True,
                                  doc="cut-off of the zero-phase low-pass filter of the contact force (below half "
                                      "scenario.sample_rate_hz)"),
                "filter_order": Key(Integer(FILTER_ORDER), default=_default(EvaluationSpec, "filter_order"),
                                    doc="order of the Butterworth filter (applied forwards and backwards)"),
            },
            required=True,
            doc="How the contact force is evaluated (EN 50317/50318 statistics).",
        ),
        "reference": Section(free=True, doc="Free-form reference results of the case (ranges, other codes, "
                                            "measurements), read by `warpcat validate`; not checked."),
    },
    required=True,
)
"""The case-file schema: section -> key -> :class:`Key` (kind, required, default, doc) or nested :class:`Section`."""

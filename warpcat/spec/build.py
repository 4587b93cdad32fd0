"""Building the parts of a case from a parsed case file, with the checks that involve several keys.

:func:`case_fields` reads the file's dict against :data:`~warpcat.spec.case_schema.SCHEMA` (per-key
checks), then builds the catenary, pantograph, scenario and evaluation dataclasses of
:mod:`warpcat.spec.parts`, checking what concerns several keys while it does so (dropper positions
inside the span, exactly one dropper stiffness, stitch wire length, the steady-arm and
messenger-support options, one value per stage, the analysis window, the low-pass cut-off, ...),
and finally runs the physical checks of :mod:`warpcat.spec.checks`. Every problem raises
:class:`~warpcat.errors.InputError` naming the file, the field, the value and what is allowed.
"""
from __future__ import annotations

import copy
import dataclasses
from typing import Optional

from warpcat.errors import InputError
from warpcat.spec.case_schema import MAX_WEAR_FRACTION, SCHEMA, SECTION_OVERRIDE_KEYS
from warpcat.spec.checks import (MIN_DROPPER_GAP_M, check_dropper_positions, check_size, check_speeds,
                                 check_twin_contact_wire, check_wires)
from warpcat.spec.parts import (
    CatenarySpec,
    DampingSpec,
    DropperSpec,
    EvaluationSpec,
    IrregularitySpec,
    LocatorSpec,
    PantographSpec,
    PresagSpec,
    ScenarioSpec,
    SectionsSpec,
    SupportSpec,
    TwinContactWireSpec,
    WireSpec,
)
from warpcat.spec.schema import MISSING, check_keys, read_section
from warpcat.spec.sections import section_catenaries
from warpcat.spec.tables import read_table

__all__ = ["case_fields", "MIN_DROPPER_GAP_M"]

def _given(section: Optional[dict], *keys: str) -> list[str]:
    """The keys of ``keys`` that were set in ``section`` (not None)."""
    if section is None:
        return []
    return [k for k in keys if section.get(k) is not None]


def _build_wire(w: dict) -> WireSpec:
    return WireSpec(
        mass_per_length_kg_per_m=w["mass_per_length_kg_per_m"],
        tension_N=w["tension_N"],
        EA_N=w["EA_N"],
        EI_N_m2=w["EI_N_m2"],
        length_m=w.get("length_m") or 0.0,
    )


def _build_twin(t: Optional[dict], contact: WireSpec) -> Optional[TwinContactWireSpec]:
    """The second contact wire: every wire key left out takes the first contact wire's value."""
    if t is None:
        return None
    keys = ("mass_per_length_kg_per_m", "tension_N", "EA_N", "EI_N_m2")
    wire = WireSpec(**{k: t[k] if t[k] is not None else getattr(contact, k) for k in keys})
    return TwinContactWireSpec(spacing_m=t["spacing_m"], wire=wire, droppers=t["droppers"],
                               yoke_mass_kg=t["yoke_mass_kg"], yoke_stiffness_N_per_m=t["yoke_stiffness_N_per_m"])


def _span_lengths(c: dict, src: str) -> tuple[float, ...]:
    """Span lengths [m], one per span: a single span_length_m is repeated ``spans`` times."""
    lengths = c["span_length_m"]
    spans = c["spans"]
    if isinstance(lengths, float):
        return (lengths,) * spans
    if len(lengths) != spans:
        raise InputError(
            src, "catenary.span_length_m", list(lengths),
            f"a list must hold one length per span: catenary.spans = {spans}, got {len(lengths)}",
        )
    return lengths


def _build_droppers(d: dict, shortest_span: float, src: str) -> DropperSpec:
    """Droppers: positions strictly increasing inside the shortest span; exactly one stiffness."""
    pos = d["positions_m"]
    check_dropper_positions(pos, shortest_span, "the shortest span length", src, "catenary.droppers.positions_m")
    stiffness = _given(d, "EA_N", "stiffness_N_per_m")
    if len(stiffness) != 1:
        shown = MISSING if not stiffness else {k: d[k] for k in stiffness}
        raise InputError(
            src, "catenary.droppers.EA_N", shown,
            "give exactly one of catenary.droppers.EA_N (> 0) or catenary.droppers.stiffness_N_per_m (> 0)",
        )
    both = d["clamp_mass_kg"]
    specific = _given(d, "clamp_mass_messenger_kg", "clamp_mass_contact_kg")
    if both is not None and specific:
        raise InputError(
            src, f"catenary.droppers.{specific[0]}", d[specific[0]],
            "not allowed together with catenary.droppers.clamp_mass_kg (which sets both clamp masses)",
        )
    messenger_clamp = both if both is not None else (d["clamp_mass_messenger_kg"] or 0.0)
    contact_clamp = both if both is not None else (d["clamp_mass_contact_kg"] or 0.0)
    return DropperSpec(
        positions_m=pos,
        EA_N=d["EA_N"],
        stiffness_N_per_m=d["stiffness_N_per_m"],
        mass_per_length_kg_per_m=d["mass_per_length_kg_per_m"],
        clamp_mass_messenger_kg=messenger_clamp,
        clamp_mass_contact_kg=contact_clamp,
    )


def _build_presag(p: Optional[dict], n_droppers: int, src: str) -> PresagSpec:
    """Pre-sag: midspan_m or at_droppers_m (one value per dropper), not both; none = no pre-sag."""
    if p is None:
        return PresagSpec()
    if p["midspan_m"] is not None and p["at_droppers_m"] is not None:
        raise InputError(
            src, "catenary.presag.at_droppers_m", list(p["at_droppers_m"]),
            "give either catenary.presag.midspan_m or catenary.presag.at_droppers_m, not both",
        )
    at = p["at_droppers_m"]
    if at is not None and len(at) != n_droppers:
        raise InputError(
            src, "catenary.presag.at_droppers_m", list(at),
            f"must hold one value per dropper ({n_droppers} droppers in catenary.droppers.positions_m), got {len(at)}",
        )
    return PresagSpec(midspan_m=p["midspan_m"] or 0.0, at_droppers_m=at)


def _build_stitch(c: dict, lengths: tuple[float, ...], positions: tuple[float, ...], src: str) -> Optional[WireSpec]:
    """Stitch wire: required iff type = "stitched"; must reach a dropper on each side of every support."""
    s = c["stitch_wire"]
    if c["type"] != "stitched":
        if s is not None:
            raise InputError(
                src, "catenary.stitch_wire", "[catenary.stitch_wire]",
                f"only allowed with catenary.type = 'stitched' (type is {c['type']!r})",
            )
        return None
    if s is None:
        raise InputError(src, "catenary.stitch_wire", MISSING, "required section when catenary.type = 'stitched'")
    length = s["length_m"]
    path = "catenary.stitch_wire.length_m"
    shortest = min(lengths)
    if length >= shortest:
        raise InputError(src, path, length, f"must be shorter than the shortest span ({shortest:g} m)")
    half = 0.5 * length
    first, last_gap = positions[0], max(span - positions[-1] for span in lengths)
    if not (first < half and last_gap < half):
        raise InputError(
            src, path, length,
            "must reach at least one dropper on each side of the support: length_m / 2 must exceed the first "
            f"dropper position ({first:g} m) and the distance from the last dropper to the next support "
            f"({last_gap:g} m)",
        )
    return _build_wire(s)


def _build_supports(c: dict, src: str) -> tuple[SupportSpec, Optional[LocatorSpec]]:
    """Supports and locator; resolves the defaults of messenger_support and steady_arm."""
    s = c["supports"] or {key: None for key in SCHEMA.entries["catenary"].entries["supports"].entries}
    base = "catenary.supports"
    k_messenger = s["messenger_support_stiffness_N_per_m"]
    messenger = s["messenger_support"] or ("spring" if k_messenger is not None else "fixed")
    if messenger == "spring" and k_messenger is None:
        raise InputError(
            src, f"{base}.messenger_support_stiffness_N_per_m", MISSING,
            "required (> 0) when catenary.supports.messenger_support = 'spring'",
        )
    if messenger == "fixed" and k_messenger is not None:
        raise InputError(
            src, f"{base}.messenger_support_stiffness_N_per_m", k_messenger,
            "only allowed with catenary.supports.messenger_support = 'spring' (it is 'fixed')",
        )

    loc = c["locator"]
    arm = s["steady_arm"] or ("hinged" if loc is not None else "spring")
    if arm == "hinged":
        if loc is None:
            raise InputError(
                src, "catenary.locator", MISSING, "required section when catenary.supports.steady_arm = 'hinged'"
            )
        spring_keys = _given(s, "steady_arm_stiffness_N_per_m", "steady_arm_mass_kg")
        if spring_keys:
            key = spring_keys[0]
            raise InputError(
                src, f"{base}.{key}", s[key],
                "only used by a spring steady arm; with steady_arm = 'hinged' the arm is [catenary.locator]",
            )
        if c["stagger_m"] <= 0.0:
            raise InputError(
                src, "catenary.stagger_m", c["stagger_m"],
                "must be > 0 with a hinged steady arm ([catenary.locator]): without a lateral pull-off a "
                "pinned arm has no static equilibrium",
            )
    elif loc is not None:
        raise InputError(
            src, "catenary.locator", "[catenary.locator]",
            "only allowed with catenary.supports.steady_arm = 'hinged' (it is 'spring')",
        )
    supports = SupportSpec(
        messenger_support=messenger,
        messenger_support_stiffness_N_per_m=k_messenger or 0.0,
        steady_arm=arm,
        steady_arm_stiffness_N_per_m=s["steady_arm_stiffness_N_per_m"] or 0.0,
        steady_arm_mass_kg=s["steady_arm_mass_kg"] or 0.0,
    )
    locator = None
    if loc is not None:
        locator = LocatorSpec(
            mass_per_length_kg_per_m=loc["mass_per_length_kg_per_m"], length_m=loc["length_m"], EA_N=loc["EA_N"]
        )
    return supports, locator


def _build_irregularity(r: Optional[dict], supports: SupportSpec, src: str) -> Optional[IrregularitySpec]:
    """The line as built: at most one profile source and one wear source; the CSV tables read here."""
    if r is None:
        return None
    base = "catenary.irregularity"
    for group in (("profile_file", "profile_rms_m", "profile_psd_file"), ("wear_fraction", "wear_file")):
        given = _given(r, *group)
        if len(given) > 1:
            raise InputError(src, f"{base}.{given[1]}", r[given[1]],
                             f"give at most one of {', '.join(base + '.' + g for g in group)} (also set: {given[0]})")
    band = _given(r, "profile_wavelength_min_m", "profile_wavelength_max_m")
    rms = r["profile_rms_m"]
    if rms is not None and len(band) != 2:
        raise InputError(src, f"{base}.profile_wavelength_min_m", MISSING if not band else r[band[0]],
                         "a random profile (profile_rms_m) needs its band: profile_wavelength_min_m and "
                         "profile_wavelength_max_m [m] (e.g. the dropper spacing and the span length)")
    if rms is None and band:
        raise InputError(src, f"{base}.{band[0]}", r[band[0]], "only used with catenary.irregularity.profile_rms_m")
    lo, hi = r["profile_wavelength_min_m"] or 0.0, r["profile_wavelength_max_m"] or 0.0
    if rms is not None and not lo < hi:
        raise InputError(src, f"{base}.profile_wavelength_max_m", hi,
                         f"must exceed catenary.irregularity.profile_wavelength_min_m ({lo:g} m)")
    if r["support_height_std_m"] > 0 and supports.steady_arm == "spring" and supports.steady_arm_stiffness_N_per_m <= 0:
        raise InputError(src, f"{base}.support_height_std_m", r["support_height_std_m"],
                         "needs a steady arm that holds the contact wire: "
                         "catenary.supports.steady_arm_stiffness_N_per_m > 0 (a spring arm of zero stiffness has no "
                         "registration height to be in error)")
    profile = psd = wear = None
    if r["profile_file"] is not None:
        profile = read_table(r["profile_file"], ("x_m", "dz_m"), f"{base}.profile_file", src, increasing="x_m")
        worst = max(abs(v) for v in profile["dz_m"])
        if worst > 0.5:
            raise InputError(src, f"{base}.profile_file", r["profile_file"],
                             f"dz_m must stay within +-0.5 m of the design height (largest: {worst:g} m)")
    if r["profile_psd_file"] is not None:
        psd = read_table(r["profile_psd_file"], ("frequency_per_m", "psd_m3"), f"{base}.profile_psd_file", src,
                         increasing="frequency_per_m")
        if min(psd["frequency_per_m"]) <= 0 or min(psd["psd_m3"]) <= 0:
            raise InputError(src, f"{base}.profile_psd_file", r["profile_psd_file"],
                             "frequency_per_m and psd_m3 must be > 0 (the table is interpolated log-log)")
    if r["wear_file"] is not None:
        wear = read_table(r["wear_file"], ("x_m", "wear_fraction"), f"{base}.wear_file", src, increasing="x_m")
        bad = [w for w in wear["wear_fraction"] if not 0 <= w <= MAX_WEAR_FRACTION]
        if bad:
            raise InputError(src, f"{base}.wear_file", r["wear_file"],
                             f"wear_fraction must be >= 0 and <= {MAX_WEAR_FRACTION} (found {bad[0]:g})")
    return IrregularitySpec(
        seed=r["seed"],
        dropper_length_std_m=r["dropper_length_std_m"],
        support_height_std_m=r["support_height_std_m"],
        stagger_std_m=r["stagger_std_m"],
        profile_x_m=profile["x_m"] if profile else None,
        profile_dz_m=profile["dz_m"] if profile else None,
        profile_rms_m=rms or 0.0,
        profile_wavelength_min_m=lo,
        profile_wavelength_max_m=hi,
        profile_harmonics=r["profile_harmonics"],
        psd_frequency_per_m=psd["frequency_per_m"] if psd else None,
        psd_m3=psd["psd_m3"] if psd else None,
        wear_fraction=r["wear_fraction"] or 0.0,
        wear_x_m=wear["x_m"] if wear else None,
        wear_values=wear["wear_fraction"] if wear else None,
    )


def _build_catenary(c: dict, src: str) -> CatenarySpec:
    lengths = _span_lengths(c, src)
    droppers = _build_droppers(c["droppers"], min(lengths), src)
    stitch = _build_stitch(c, lengths, droppers.positions_m, src)
    supports, locator = _build_supports(c, src)
    damping = c["damping"]
    contact = _build_wire(c["contact_wire"])
    return CatenarySpec(
        type=c["type"],
        spans=c["spans"],
        span_lengths_m=lengths,
        encumbrance_m=c["encumbrance_m"],
        contact_wire=contact,
        messenger_wire=_build_wire(c["messenger_wire"]),
        droppers=droppers,
        supports=supports,
        presag=_build_presag(c["presag"], len(droppers.positions_m), src),
        stitch_wire=stitch,
        locator=locator,
        damping=DampingSpec(**damping) if damping is not None else DampingSpec(),
        stagger_m=c["stagger_m"],
        wire_ends=c["wire_ends"],
        irregularity=_build_irregularity(c["irregularity"], supports, src),
        twin_contact_wire=_build_twin(c["twin_contact_wire"], contact),
    )


def _merged(base: dict, changes: dict) -> dict:
    """``base`` with the tables and keys of ``changes`` put in (nested tables merged, a copy)."""
    out = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _build_sections(raw: dict, c: dict, line: CatenarySpec, src: str) -> CatenarySpec:
    """The line ``line`` with its tension sections ([catenary.sections]; ``raw``: the file's [catenary]
    table, ``c``: its parsed values). Each section's own data is the line's [catenary] table with the
    section's overrides, parsed and checked as the line's; a bad value is named by its override's path."""
    sec = c["sections"]
    n_sections = len(sec["overlap_first_spans"]) + 1
    overrides = sec["overrides"] or {}
    path = "catenary.sections.overrides"
    allowed = [str(k + 1) for k in range(n_sections)]
    check_keys(overrides, allowed, path, src, noun="section")
    base = {k: v for k, v in raw.items() if k != "sections"}
    per_section = []
    for k in range(n_sections):
        own = overrides.get(str(k + 1), {})
        here = f"{path}.{k + 1}"
        if not isinstance(own, dict):
            raise InputError(src, here, own, "a table of the section's own [catenary] values")
        check_keys(own, SECTION_OVERRIDE_KEYS, here, src)
        try:
            values = read_section(_merged(base, own), SCHEMA.entries["catenary"], "catenary", src)
            cat_k = _build_catenary(values, src)
            check_twin_contact_wire(cat_k, src)
            check_wires(cat_k, src)
        except InputError as e:
            if not own:
                raise
            raise InputError(src, f"{here} (section {k + 1}: {e.field})", e.value, e.allowed) from None
        per_section.append(cat_k)
    spec = SectionsSpec(overlap_first_spans=tuple(sec["overlap_first_spans"]), overlap_spans=sec["overlap_spans"],
                        overlap_offset_m=sec["overlap_offset_m"], raise_inner_m=sec["raise_inner_m"],
                        raise_outer_m=sec["raise_outer_m"], anchor_height_m=sec["anchor_height_m"],
                        anchor_offset_m=sec["anchor_offset_m"], anchor_span_m=sec["anchor_span_m"],
                        anchor_droppers_m=sec["anchor_droppers_m"],
                        anchor_dropper_heights_m=sec["anchor_dropper_heights_m"])
    catenaries = section_catenaries(line, spec, per_section, src)
    return dataclasses.replace(line, sections=dataclasses.replace(spec, catenaries=catenaries))


def _build_pantograph(p: dict, src: str) -> PantographSpec:
    """Pantograph: every per-stage list has one value per mass; friction defaults to zeros."""
    n = len(p["masses_kg"])
    friction = p["friction_N"] if p["friction_N"] is not None else (0.0,) * n
    per_stage = {
        "stiffness_N_per_m": p["stiffness_N_per_m"],
        "damping_N_s_per_m": p["damping_N_s_per_m"],
        "friction_N": friction,
    }
    for key, values in per_stage.items():
        if len(values) != n:
            raise InputError(
                src, f"pantograph.{key}", list(values),
                f"must hold one value per stage ({n} stages in pantograph.masses_kg), got {len(values)}",
            )
    return PantographSpec(
        masses_kg=p["masses_kg"],
        stiffness_N_per_m=p["stiffness_N_per_m"],
        damping_N_s_per_m=p["damping_N_s_per_m"],
        friction_N=friction,
        static_force_N=p["static_force_N"],
        aero_a_N_per_kmh2=p["aero_a_N_per_kmh2"],
        aero_b_N_per_kmh=p["aero_b_N_per_kmh"],
        aero_c_N=p["aero_c_N"],
        friction_velocity_m_per_s=p["friction_velocity_m_per_s"],
        contact_strip_length_m=p["contact_strip_length_m"],
        name=p["name"],
    )


def _build_scenario(s: Optional[dict], speeds: tuple[float, ...], src: str) -> ScenarioSpec:
    """Scenario: all keys optional; speed_kmh defaults to the first of case.speeds_kmh."""
    if s is None:
        s = {key: entry.default for key, entry in SCHEMA.entries["scenario"].entries.items()}
    if s["pantographs"] > 1 and s["pantograph_spacing_m"] <= 0.0:
        raise InputError(
            src, "scenario.pantograph_spacing_m", s["pantograph_spacing_m"],
            f"must be > 0 with more than one pantograph (scenario.pantographs = {s['pantographs']})",
        )
    values = dict(s)
    if values["speed_kmh"] is None:
        values["speed_kmh"] = speeds[0]
    return ScenarioSpec(**values)


def _build_evaluation(e: dict, spans: int, sample_rate_hz: float, src: str) -> EvaluationSpec:
    """Evaluation: 1 <= first <= last <= spans; the low-pass cut-off below the Nyquist frequency."""
    first, last = e["analysis_spans"]
    if not 1 <= first <= last <= spans:
        raise InputError(
            src, "evaluation.analysis_spans", [first, last],
            f"must be [first, last] with 1 <= first <= last <= catenary.spans = {spans} (1-based, inclusive)",
        )
    if e["lowpass_hz"] >= 0.5 * sample_rate_hz:
        raise InputError(
            src, "evaluation.lowpass_hz", e["lowpass_hz"],
            f"must be below half the sample rate (scenario.sample_rate_hz / 2 = {0.5 * sample_rate_hz:g} Hz)",
        )
    return EvaluationSpec(analysis_spans=(first, last), lowpass_hz=e["lowpass_hz"], filter_order=e["filter_order"])


def case_fields(data: dict, src: str) -> dict:
    """The fields of a :class:`~warpcat.spec.case.Case` (all but ``source`` and ``raw``) from the
    parsed case file ``data``; ``src`` names it in error messages. Raises InputError on the first
    problem found."""
    values = read_section(data, SCHEMA, "", src)
    catenary = _build_catenary(values["catenary"], src)
    if values["catenary"]["sections"] is not None:
        catenary = _build_sections(data["catenary"], values["catenary"], catenary, src)
    speeds = values["case"]["speeds_kmh"]
    scenario = _build_scenario(values["scenario"], speeds, src)
    out = dict(
        name=values["case"]["name"],
        catenary=catenary,
        pantograph=_build_pantograph(values["pantograph"], src),
        scenario=scenario,
        evaluation=_build_evaluation(values["evaluation"], catenary.spans, scenario.sample_rate_hz, src),
        speeds_kmh=speeds,
        description=values["case"]["description"],
        reference=values["reference"] if values["reference"] is not None else {},
    )
    check_twin_contact_wire(catenary, src)
    check_wires(catenary, src)
    speed_given = values["scenario"] is not None and values["scenario"]["speed_kmh"] is not None
    for cat in catenary.tension_sections:  # every section's wires against the speeds
        check_speeds(cat, scenario, speeds, src, speed_given)
    check_size(catenary, scenario, src)
    return out

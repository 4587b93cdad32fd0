"""Physical plausibility checks of a case, across keys: the run's speed below the wave speed, wire strain,
pre-sag and messenger sag, and the size of the line and its mesh.

They run after the per-key checks of the schema, on the built parts (:mod:`warpcat.spec.build`
calls them), and raise :class:`~warpcat.errors.InputError` naming the key to change.
"""
from __future__ import annotations

import math

from warpcat.errors import InputError
from warpcat.spec.parts import CatenarySpec, ScenarioSpec, WireSpec

__all__ = ["wave_speed_kmh", "check_speeds", "check_reference_speeds", "check_wires", "check_twin_contact_wire",
           "check_size", "check_dropper_positions", "MAX_STRAIN", "MIN_DROPPER_GAP_M",
           "MAX_PRESAG_PER_SPAN", "MAX_ELEMENTS_PER_WIRE", "MAX_LINE_LENGTH_M"]

#: Smallest gap [m] of a dropper to a support or to the previous dropper: a shorter one makes a tiny
#: wire element that the statics cannot resolve.
MIN_DROPPER_GAP_M = 0.1

#: Largest pre-sag as a fraction of the shortest span (real lines: up to 1/1000; beyond about 1/100
#: the droppers near mid-span would have to push).
MAX_PRESAG_PER_SPAN = 0.01
#: Largest static strain tension_N / EA_N of a wire (real contact and messenger wires: about 0.002).
MAX_STRAIN = 0.1
#: Largest mesh: elements per wire (line length / element length), and the longest line [m] (the
#: statics resolves forces to its 1e-4 N tolerance in float64 coordinates up to a few tens of km;
#: real simulations: 0.5-6 km).
MAX_ELEMENTS_PER_WIRE = 200_000
MAX_LINE_LENGTH_M = 20_000.0


def wave_speed_kmh(wire: WireSpec) -> float:
    """Transverse wave speed of a wire, 3.6 sqrt(T / rho) [km/h]."""
    return 3.6 * math.sqrt(wire.tension_N / wire.mass_per_length_kg_per_m)


def _speed_rule(catenary: CatenarySpec) -> tuple[float, str]:
    """The contact wire's wave speed [km/h] and the text of the rule a speed must satisfy (with a twin
    contact wire: the lower of the two wires' wave speeds)."""
    c_kmh = wave_speed_kmh(catenary.contact_wire)
    name = "contact_wire"
    twin = catenary.twin_contact_wire
    if twin is not None and wave_speed_kmh(twin.wire) < c_kmh:
        c_kmh, name = wave_speed_kmh(twin.wire), "twin_contact_wire"
    return c_kmh, (
        f"must be below the contact wire wave speed 3.6*sqrt(T/rho) = {c_kmh:.1f} km/h "
        f"(catenary.{name}.tension_N / mass_per_length_kg_per_m)"
    )


def check_speeds(catenary: CatenarySpec, scenario: ScenarioSpec, speeds_kmh: tuple[float, ...], src: str,
                 speed_given: bool = True) -> None:
    """The speed of a run, ``scenario.speed_kmh``, must stay below the contact wire's wave speed.

    Only the run's own speed is checked: the reference speeds ``case.speeds_kmh`` are checked where they
    are run (:func:`check_reference_speeds`), so that a run at one speed is never refused because of
    another speed of the list. ``speed_given``: False when scenario.speed_kmh is not in the file and took
    its default, the first of ``speeds_kmh`` (the message then names that entry)."""
    c_kmh, allowed = _speed_rule(catenary)
    if scenario.speed_kmh >= c_kmh:
        if speed_given:
            raise InputError(src, "scenario.speed_kmh", scenario.speed_kmh, allowed)
        raise InputError(src, "case.speeds_kmh[0]", speeds_kmh[0],
                         f"{allowed}; it is the speed of a run because scenario.speed_kmh is not given")


def check_reference_speeds(catenary: CatenarySpec, speeds_kmh: tuple[float, ...], src: str) -> None:
    """Every reference speed ``case.speeds_kmh`` below the contact wire's wave speed: for the commands that
    run all of them (``warpcat validate``, ``--sensitivity``), before they start."""
    c_kmh, allowed = _speed_rule(catenary)
    for i, v in enumerate(speeds_kmh):
        if v >= c_kmh:
            raise InputError(src, f"case.speeds_kmh[{i}]", v, allowed)


G = 9.81  # [m/s^2]


def check_wires(cat: CatenarySpec, src: str) -> None:
    """Each wire's static strain below :data:`MAX_STRAIN`; the pre-sag at most
    :data:`MAX_PRESAG_PER_SPAN` of the shortest span; the messenger able to carry the line within the
    encumbrance (else the droppers would need a negative length and the statics has no solution). The
    sag is the uniform-load estimate w L^2 / (8 T), about 10 % above the exact one."""
    twin = cat.twin_contact_wire.wire if cat.twin_contact_wire is not None else None
    for name, wire in (("contact_wire", cat.contact_wire), ("twin_contact_wire", twin),
                       ("messenger_wire", cat.messenger_wire), ("stitch_wire", cat.stitch_wire)):
        if wire is None:
            continue
        strain = wire.tension_N / wire.EA_N
        if strain >= MAX_STRAIN:
            raise InputError(
                src, f"catenary.{name}.tension_N", wire.tension_N,
                f"must be below {MAX_STRAIN:g} * catenary.{name}.EA_N = {MAX_STRAIN * wire.EA_N:.4g} N: the static "
                f"strain tension_N / EA_N would be {strain:.3g} (real wires: about 0.002)",
            )
    d = cat.droppers
    presag = cat.presag.midspan_m
    presag_field = "catenary.presag.midspan_m"
    if cat.presag.at_droppers_m is not None:
        presag = max(cat.presag.at_droppers_m)
        presag_field = f"catenary.presag.at_droppers_m[{cat.presag.at_droppers_m.index(presag)}]"
    shortest = min(cat.span_lengths_m)
    if presag > MAX_PRESAG_PER_SPAN * shortest:
        raise InputError(
            src, presag_field, presag,
            f"must be at most {MAX_PRESAG_PER_SPAN:g} times the shortest span (catenary.span_length_m = "
            f"{shortest:g} m): {MAX_PRESAG_PER_SPAN * shortest:.4g} m (real lines: about 1/1000 of the span)",
        )
    per_dropper = d.clamp_mass_contact_kg + d.clamp_mass_messenger_kg + d.mass_per_length_kg_per_m * cat.encumbrance_m
    stitch = 0.0  # the stitch wires' weight hangs on the messenger too (one stitch wire per span)
    if cat.stitch_wire is not None:
        stitch = cat.stitch_wire.mass_per_length_kg_per_m * cat.stitch_wire.length_m * G
    contact = cat.contact_wire.mass_per_length_kg_per_m
    n_droppers = len(d.positions_m)
    if twin is not None:  # the messenger carries both contact wires and a dropper for each at every position
        contact = contact + twin.mass_per_length_kg_per_m
        n_droppers = 2 * n_droppers
    for length in sorted(set(cat.span_lengths_m)):
        w = (contact + cat.messenger_wire.mass_per_length_kg_per_m) * G \
            + (n_droppers * per_dropper * G + stitch) / length
        sag = w * length ** 2 / (8.0 * cat.messenger_wire.tension_N)
        if sag >= cat.encumbrance_m + presag:  # the mid-span dropper: encumbrance - sag + pre-sag
            raise InputError(
                src, "catenary.messenger_wire.tension_N", cat.messenger_wire.tension_N,
                f"too low for this line: carrying both wires and the droppers ({w:.4g} N/m) over a span of "
                f"catenary.span_length_m = {length:g} m, the messenger would sag about w L^2 / (8 T) = {sag:.4g} m, "
                f"more than catenary.encumbrance_m = {cat.encumbrance_m:g} m plus the contact wire's pre-sag "
                f"({presag:g} m): the droppers would need a negative length",
            )


def check_twin_contact_wire(cat: CatenarySpec, src: str) -> None:
    """A twin contact wire's spacing finite and >= 0, and its wire data positive (EI >= 0). The case file's
    schema checks the same per key; this catches a :class:`~warpcat.spec.parts.CatenarySpec` built in code."""
    twin = cat.twin_contact_wire
    if twin is None:
        return
    base = "catenary.twin_contact_wire"
    if not (math.isfinite(twin.spacing_m) and twin.spacing_m >= 0.0):
        raise InputError(src, f"{base}.spacing_m", twin.spacing_m,
                         "must be a finite number >= 0 (the lateral distance between the two contact wires [m]; "
                         "0: both at the same place)")
    w = twin.wire
    for key in ("mass_per_length_kg_per_m", "tension_N", "EA_N"):
        value = getattr(w, key)
        if not (math.isfinite(value) and value > 0.0):
            raise InputError(src, f"{base}.{key}", value, "must be a finite number > 0")
    if not (math.isfinite(w.EI_N_m2) and w.EI_N_m2 >= 0.0):
        raise InputError(src, f"{base}.EI_N_m2", w.EI_N_m2, "must be a finite number >= 0")
    if twin.droppers not in ("own", "yoke"):
        raise InputError(src, f"{base}.droppers", twin.droppers, '"own" or "yoke"')
    if twin.yoke:
        if twin.spacing_m <= 0.0:
            raise InputError(src, f"{base}.spacing_m", twin.spacing_m,
                             'must be > 0 with droppers = "yoke" (the yoke spans the two wires)')
        if not (math.isfinite(twin.yoke_mass_kg) and twin.yoke_mass_kg >= 0.0):
            raise InputError(src, f"{base}.yoke_mass_kg", twin.yoke_mass_kg, "must be a finite number >= 0")
        if not (math.isfinite(twin.yoke_stiffness_N_per_m) and twin.yoke_stiffness_N_per_m > 0.0):
            raise InputError(src, f"{base}.yoke_stiffness_N_per_m", twin.yoke_stiffness_N_per_m,
                             "must be a finite number > 0")


def check_size(cat: CatenarySpec, sc: ScenarioSpec, src: str) -> None:
    """The line within :data:`MAX_LINE_LENGTH_M` and the mesh within :data:`MAX_ELEMENTS_PER_WIRE` (an
    absurd size is refused here, before any array is made). The run length is not checked here (the
    verification runs a case at 1e-6 km/h for a set time); the sweep refuses variants of more than
    :data:`warpcat.model.system.MAX_STEPS` time steps."""
    if cat.length_m > MAX_LINE_LENGTH_M:
        raise InputError(
            src, "catenary.spans", cat.spans,
            f"gives a line of {cat.length_m:g} m (catenary.spans times catenary.span_length_m); at most "
            f"{MAX_LINE_LENGTH_M:g} m",
        )
    elements = cat.length_m / sc.element_length_m
    if elements > MAX_ELEMENTS_PER_WIRE:
        raise InputError(
            src, "scenario.element_length_m", sc.element_length_m,
            f"gives {elements:.3g} elements per wire on a line of {cat.length_m:g} m (catenary.spans = {cat.spans} "
            f"times catenary.span_length_m); at most {MAX_ELEMENTS_PER_WIRE}: use longer elements or fewer spans",
        )


def check_dropper_positions(pos, span_m: float, span_name: str, src: str, field: str) -> None:
    """InputError naming ``field[i]`` unless the dropper positions ``pos`` [m] (from one end of a span of
    ``span_m`` [m], which ``span_name`` names) increase strictly, inside the span, at least
    MIN_DROPPER_GAP_M from its ends and from each other."""
    for i, x in enumerate(pos):
        if not 0.0 < x < span_m:
            raise InputError(src, f"{field}[{i}]", x, f"must lie inside the span: 0 < x < {span_m:g} m ({span_name})")
        if i > 0 and x <= pos[i - 1]:
            raise InputError(src, f"{field}[{i}]", x,
                             f"positions must be strictly increasing (previous position is {pos[i - 1]:g} m)")
        gap = MIN_DROPPER_GAP_M
        if x < gap or span_m - x < gap:
            raise InputError(
                src, f"{field}[{i}]", x,
                f"must be at least {gap:g} m from the supports (0 and {span_m:g} m, {span_name}): a shorter gap "
                "makes a tiny wire element that the statics cannot resolve")
        if i > 0 and x - pos[i - 1] < gap:
            raise InputError(
                src, f"{field}[{i}]", x,
                f"must be at least {gap:g} m after the previous dropper ({pos[i - 1]:g} m): a shorter gap makes "
                "a tiny wire element that the statics cannot resolve")

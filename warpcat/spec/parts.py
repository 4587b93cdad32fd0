"""The typed parts of a case: wires, droppers, supports, locator, damping, pre-sag, catenary,
pantograph, scenario and evaluation settings.

Every class is a frozen dataclass in SI units (m, s, N, kg); speeds are km/h only where the
field name says so (``speed_kmh``), because that is how the standards quote them. The dataclasses
do no validation: :func:`warpcat.spec.case.case_from_dict` checks every field before it builds them.
Their defaults are the defaults of the case file (:mod:`warpcat.spec.case_schema` reads them here).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

__all__ = ["WireSpec", "TwinContactWireSpec", "SectionsSpec", "OwnDroppers", "DropperSpec",
           "SupportSpec", "LocatorSpec", "DampingSpec", "PresagSpec", "IrregularitySpec",
           "CatenarySpec", "PantographSpec", "ScenarioSpec", "EvaluationSpec"]


@dataclass(frozen=True)
class WireSpec:
    """A tensioned wire (contact, messenger or stitch wire).

    mass_per_length_kg_per_m: mass per unit length [kg/m]
    tension_N: horizontal tension of the wire in the static state [N]
    EA_N: axial stiffness, Young's modulus times cross-section [N]
    EI_N_m2: bending stiffness [N m^2]
    length_m: stitch wire only: total length of one stitch wire, centred on its support [m]
    """

    mass_per_length_kg_per_m: float
    tension_N: float
    EA_N: float
    EI_N_m2: float = 0.0
    length_m: float = 0.0


@dataclass(frozen=True)
class TwinContactWireSpec:
    """A second contact wire in the same tension section ([catenary.twin_contact_wire]), as DC and
    heavy-current AC lines have.

    spacing_m: lateral distance between the two contact wires [m] (>= 0; 0: both at the same place).
        Contact wire k (0: [catenary.contact_wire], 1: this one) runs at y = zig-zag(x) + (k - 1/2) spacing_m.
    wire: the second wire's data, each field the first contact wire's where the case does not give it.
        Both wires have the same design heights (pre-sag), their own droppers at the same dropper positions
        (hung from the same messenger nodes, with the [catenary.droppers] data each), their own steady arms
        (the [catenary.supports] / [catenary.locator] data each) and their own tensioning.
    droppers: "own" (each wire its own dropper at every dropper position, as above) or "yoke" (one dropper
        per position, from the messenger to the middle of a yoke whose ends are clamped to the two wires).
    yoke_mass_kg: mass of one yoke with its clamps [kg] ("yoke" only).
    yoke_stiffness_N_per_m: stiffness of the yoke's middle against the mean of its two clamps, vertically
        (bending) and laterally (axially) [N/m] ("yoke" only): the yoke is a short beam clamp - middle - clamp,
        pinned to the dropper (free to roll), much stiffer than the dropper.
    """

    spacing_m: float
    wire: WireSpec
    droppers: str = "own"
    yoke_mass_kg: float = 0.5
    yoke_stiffness_N_per_m: float = 1.0e7

    @property
    def yoke(self) -> bool:
        """Whether the two wires hang from shared droppers with a yoke."""
        return self.droppers == "yoke"


@dataclass(frozen=True)
class DropperSpec:
    """Droppers between the messenger (or stitch) wire and the contact wire; tension only.

    positions_m: dropper positions from the span's left support [m]; the same in every span
    EA_N: axial stiffness [N]; the dropper stiffness is EA/L0 with L0 its unstretched length.
        Exactly one of ``EA_N`` and ``stiffness_N_per_m`` is set (the other is None).
    stiffness_N_per_m: fixed axial stiffness of every dropper [N/m], when given instead of EA
    mass_per_length_kg_per_m: dropper wire mass per length [kg/m], lumped half on each end
    clamp_mass_messenger_kg: clamp mass on the messenger (or stitch) wire [kg]
    clamp_mass_contact_kg: clamp mass on the contact wire [kg]
    """

    positions_m: tuple[float, ...]
    EA_N: Optional[float] = None
    stiffness_N_per_m: Optional[float] = None
    mass_per_length_kg_per_m: float = 0.0
    clamp_mass_messenger_kg: float = 0.0
    clamp_mass_contact_kg: float = 0.0


@dataclass(frozen=True)
class SupportSpec:
    """Supports at every mast.

    messenger_support: "fixed" or "spring" (vertical spring of ``messenger_support_stiffness_N_per_m``
        about the static position; the messenger is held along the line and laterally)
    messenger_support_stiffness_N_per_m: vertical stiffness of the messenger support [N/m]
    steady_arm: "spring" (vertical spring plus lumped mass at the contact wire, no static load)
        or "hinged" (a locator bar pinned at the mast side, see :class:`LocatorSpec`)
    steady_arm_stiffness_N_per_m: vertical stiffness of a spring steady arm [N/m]
    steady_arm_mass_kg: mass of a spring steady arm, lumped at the contact wire [kg]
    """

    messenger_support: str = "fixed"
    messenger_support_stiffness_N_per_m: float = 0.0
    steady_arm: str = "spring"
    steady_arm_stiffness_N_per_m: float = 0.0
    steady_arm_mass_kg: float = 0.0


@dataclass(frozen=True)
class LocatorSpec:
    """Hinged steady arm (the paper's locator): a bar from a pin on the mast side to the contact wire.

    mass_per_length_kg_per_m: arm mass per length [kg/m]
    length_m: arm length from pin to contact wire [m]
    EA_N: axial stiffness of the arm [N]
    """

    mass_per_length_kg_per_m: float = 0.0
    length_m: float = 1.0
    EA_N: float = 2.0e7


@dataclass(frozen=True)
class DampingSpec:
    """Rayleigh damping C = alpha M + beta K of the catenary.

    rayleigh_alpha_per_s: mass-proportional coefficient [1/s]
    rayleigh_beta_s: stiffness-proportional coefficient [s]; applied to the transverse (tension)
        stiffness and bending of the wires, the droppers and the support springs, not to the
        wires' axial stiffness (see docs/engine.md)
    """

    rayleigh_alpha_per_s: float = 0.0
    rayleigh_beta_s: float = 0.0


@dataclass(frozen=True)
class PresagSpec:
    """Design height of the contact wire below the support level at the droppers (pre-sag).

    midspan_m: pre-sag at mid-span [m]; a parabola through zero at the first and last dropper
    at_droppers_m: explicit pre-sag at every dropper [m] (positive downwards); overrides midspan_m
    """

    midspan_m: float = 0.0
    at_droppers_m: Optional[tuple[float, ...]] = None


@dataclass(frozen=True)
class IrregularitySpec:
    """The line as built, not as designed ([catenary.irregularity]); every field optional, zero = perfect.

    Two kinds of imperfection (docs/engine.md, "Lines as built"):
    - a contact-wire height profile is imposed through form-finding: the droppers are cut so that
      the static contact wire passes through design + profile at every dropper;
    - installation errors and wear come after form-finding: the line is then solved as built with
      the droppers as cut (the contact wire no longer passes through its design heights).

    seed: the realisation [-]; the same seed gives the same line bit for bit (independent random
        streams per quantity, so that adding one imperfection leaves the others' draws unchanged)
    dropper_length_std_m: standard deviation of each dropper's unstretched-length error [m]
        (normal, truncated at +-3 sigma)
    support_height_std_m: standard deviation of the contact wire's registration height at each
        interior steady arm [m] (a spring arm's rest position, a hinged arm's pin), truncated at +-3 sigma
    stagger_std_m: standard deviation of the contact wire's lateral position at each interior
        steady arm [m], truncated at +-3 sigma
    profile_x_m, profile_dz_m: a given height profile relative to the design height [m] along x [m]
        (from ``profile_file``; linear interpolation, zero outside), shape (n,) each
    profile_rms_m: rms [m] of a random profile: ``profile_harmonics`` harmonics of equal amplitude,
        evenly spaced in spatial frequency over [1/profile_wavelength_max_m, 1/profile_wavelength_min_m],
        with random phases
    psd_frequency_per_m, psd_m3: a random profile from a one-sided power spectral density table
        (from ``profile_psd_file``): spatial frequency [1/m] and PSD [m^2 per 1/m = m^3], interpolated
        log-log; ``profile_harmonics`` harmonics over the table's band, amplitude sqrt(2 S df)
    wear_fraction: uniform loss of contact-wire cross-section [-] (0: new wire)
    wear_x_m, wear_values: a wear profile along the line: x [m] and the lost fraction [-] (from
        ``wear_file``; linear interpolation, the end values beyond the ends)
    """

    seed: int = 0
    dropper_length_std_m: float = 0.0
    support_height_std_m: float = 0.0
    stagger_std_m: float = 0.0
    profile_x_m: Optional[tuple[float, ...]] = None
    profile_dz_m: Optional[tuple[float, ...]] = None
    profile_rms_m: float = 0.0
    profile_wavelength_min_m: float = 0.0
    profile_wavelength_max_m: float = 0.0
    profile_harmonics: int = 32
    psd_frequency_per_m: Optional[tuple[float, ...]] = None
    psd_m3: Optional[tuple[float, ...]] = None
    wear_fraction: float = 0.0
    wear_x_m: Optional[tuple[float, ...]] = None
    wear_values: Optional[tuple[float, ...]] = None

    @property
    def has_profile(self) -> bool:
        """Whether form-finding has a height profile to impose."""
        return self.profile_x_m is not None or self.profile_rms_m > 0 or self.psd_m3 is not None

    @property
    def has_wear(self) -> bool:
        return self.wear_fraction > 0 or (self.wear_values is not None and max(self.wear_values) > 0)

    @property
    def has_installation_errors(self) -> bool:
        return self.dropper_length_std_m > 0 or self.support_height_std_m > 0 or self.stagger_std_m > 0

    @property
    def is_perfect(self) -> bool:
        """True when the line is its design (every tolerance, profile and wear zero)."""
        return not (self.has_profile or self.has_wear or self.has_installation_errors)


@dataclass(frozen=True)
class OwnDroppers:
    """The droppers of a span with a layout of its own (an anchor span's, ``anchor_droppers_m``).

    positions_m: dropper positions from the span's left support [m], increasing, shape (n,) (empty: the
        span has no droppers)
    design_heights_m: the contact wire's design height above the running height at each dropper [m],
        shape (n,); None: the section's rise profile there. No pre-sag comes on top: the line's pre-sag
        belongs to its own dropper layout.
    """

    positions_m: tuple[float, ...]
    design_heights_m: Optional[tuple[float, ...]] = None


@dataclass(frozen=True)
class SectionsSpec:
    """A line of several tension sections joined by overlaps ([catenary.sections]).

    overlap_first_spans: the first span (from 1, on the line) of each overlap; sections = overlaps + 1
    overlap_spans: spans of each overlap (3 or 5)
    overlap_offset_m: lateral distance between the two sections' wires over an overlap [m]
    raise_inner_m, raise_outer_m: design height of the out-of-running contact wire above the running
        height at the overlap's inner supports (next to the middle span) and at its outer supports [m]
    anchor_height_m: height of the contact wire's anchor above the running height [m] (the messenger's
        anchor: encumbrance_m higher); the anchor is at the support beyond the overlap; one value for
        every anchor or one per anchor (two per overlap: the incoming section's before it, then the
        outgoing section's beyond it)
    anchor_offset_m: lateral offset of the wires at their anchor from the zig-zag, outwards [m]; the same
    anchor_span_m: length of each anchor span, from the overlap's outer support to the anchor [m]; None:
        the line's span there (the anchor at the line's next support); one value or one per anchor
    anchor_droppers_m: the anchor spans' own droppers, one tuple per anchor of their distances [m] from the
        overlap's outer support towards the anchor (empty: no droppers); None: the line's dropper layout,
        stretched to the anchor span's length
    anchor_dropper_heights_m: the contact wire's design height above the running height at each of
        ``anchor_droppers_m`` [m], the same shape; None: the rise to the anchor there, without pre-sag
    catenaries: the catenary of every section (its supports from its anchor, or the line's end, to the
        next; its rise and lateral-offset profiles; the section's own wire data), built from the line's
        with the section's overrides
    """

    overlap_first_spans: tuple[int, ...]
    overlap_spans: int
    overlap_offset_m: float
    raise_inner_m: float
    raise_outer_m: float
    anchor_height_m: float | tuple
    anchor_offset_m: float | tuple
    catenaries: tuple = ()
    anchor_span_m: float | tuple | None = None
    anchor_droppers_m: tuple | None = None
    anchor_dropper_heights_m: tuple | None = None


@dataclass(frozen=True)
class CatenarySpec:
    """The overhead contact line.

    type: "simple" or "stitched"
    spans: number of spans [-]
    span_lengths_m: length of every span [m], shape (spans,)
    encumbrance_m: system height, messenger above contact wire at the supports [m]
    stagger_m: zig-zag amplitude of the wires at the supports, alternating sign [m]
    wire_ends: "compensated" (constant tension, ends free along the line) or "anchored"
    irregularity: the line as built (None: as designed), see :class:`IrregularitySpec`
    twin_contact_wire: a second contact wire (None: one contact wire), see :class:`TwinContactWireSpec`
    sections: the line's tension sections and overlaps (None: the line is one tension section), see
        :class:`SectionsSpec`
    The geometry of one tension section of a longer line (:func:`warpcat.model.sections.section_catenaries`
    sets it; a one-section line keeps the defaults):
    x0_m: position of the first support [m]
    stagger_first_sign: side (+1, -1) of the zig-zag at the first support
    rise_points_m: the contact wire's design height above the running height, as (x [m], dz [m]) points,
        interpolated linearly (empty: 0, the running height everywhere); the messenger's supports and the
        wire ends rise with it
    offset_points_m: lateral offset of the section's wires from the zig-zag, as (x [m], dy [m]) points,
        interpolated linearly (empty: none)
    dropper_scale: per span, the factor on ``droppers.positions_m`` (empty: 1 in every span): an anchor
        span of its own length keeps the dropper layout of the line's span there, stretched to its length
    own_droppers: per span, None (the line's layout, ``droppers.positions_m`` and the pre-sag) or the
        :class:`OwnDroppers` of an anchor span with a dropper layout of its own (empty: none has)
    """

    type: str
    spans: int
    span_lengths_m: tuple[float, ...]
    encumbrance_m: float
    contact_wire: WireSpec
    messenger_wire: WireSpec
    droppers: DropperSpec
    supports: SupportSpec
    presag: PresagSpec = field(default_factory=PresagSpec)
    stitch_wire: Optional[WireSpec] = None
    locator: Optional[LocatorSpec] = None
    damping: DampingSpec = field(default_factory=DampingSpec)
    stagger_m: float = 0.0
    wire_ends: str = "compensated"
    irregularity: Optional[IrregularitySpec] = None
    twin_contact_wire: Optional[TwinContactWireSpec] = None
    sections: Optional[SectionsSpec] = None
    x0_m: float = 0.0
    stagger_first_sign: float = 1.0
    rise_points_m: tuple = ()
    offset_points_m: tuple = ()
    dropper_scale: tuple = ()
    own_droppers: tuple = ()

    @property
    def tension_sections(self) -> tuple:
        """The catenary of every tension section: (self,) for a line of one section."""
        return self.sections.catenaries if self.sections is not None else (self,)

    @property
    def contact_wires(self) -> tuple[WireSpec, ...]:
        """The contact wires in wire order: (contact_wire,) or (contact_wire, twin_contact_wire.wire)."""
        if self.twin_contact_wire is None:
            return (self.contact_wire,)
        return (self.contact_wire, self.twin_contact_wire.wire)

    @property
    def contact_wire_offsets_m(self) -> tuple[float, ...]:
        """Lateral offset of each contact wire from the zig-zag line [m]: (0,) or (-spacing/2, +spacing/2)."""
        if self.twin_contact_wire is None:
            return (0.0,)
        half = 0.5 * self.twin_contact_wire.spacing_m
        return (-half, half)

    @property
    def support_x_m(self) -> tuple[float, ...]:
        """Positions of the supports along the line [m], shape (spans + 1,)."""
        x = [self.x0_m]
        for length in self.span_lengths_m:
            x.append(x[-1] + length)
        return tuple(x)

    @property
    def length_m(self) -> float:
        """Total line length [m]."""
        return float(sum(self.span_lengths_m))


@dataclass(frozen=True)
class PantographSpec:
    """Lumped-mass pantograph, stages listed from the head (top) down.

    masses_kg: stage masses [kg], shape (n,)
    stiffness_N_per_m: spring of stage i to the stage below it (the last one to the roof) [N/m]
    damping_N_s_per_m: damper in parallel with each spring [N s/m]
    friction_N: Coulomb friction force in parallel with each spring [N]
    static_force_N: static uplift force on the lowest stage [N]
    aero_a_N_per_kmh2, aero_b_N_per_kmh, aero_c_N: aerodynamic uplift a v^2 + b v + c with v in km/h [N]
    friction_velocity_m_per_s: regularisation velocity of the Coulomb friction [m/s]
    contact_strip_length_m: length of the head's contact strip across the track [m]; a contact wire is
        in contact with the head only where it lies on the strip (within half of it of the track centre)
    """

    masses_kg: tuple[float, ...]
    stiffness_N_per_m: tuple[float, ...]
    damping_N_s_per_m: tuple[float, ...]
    friction_N: tuple[float, ...] = ()
    static_force_N: float = 0.0
    aero_a_N_per_kmh2: float = 0.0
    aero_b_N_per_kmh: float = 0.0
    aero_c_N: float = 0.0
    friction_velocity_m_per_s: float = 1.0e-3
    contact_strip_length_m: float = 1.2
    name: str = ""

    @property
    def stages(self) -> int:
        return len(self.masses_kg)

    def uplift_force_N(self, speed_kmh: float) -> float:
        """Total uplift force on the lowest stage at ``speed_kmh`` [N]: static plus aerodynamic."""
        v = float(speed_kmh)
        return self.static_force_N + self.aero_a_N_per_kmh2 * v * v + self.aero_b_N_per_kmh * v + self.aero_c_N


@dataclass(frozen=True)
class ScenarioSpec:
    """How one simulation runs.

    speed_kmh: train speed [km/h]
    pantographs: number of pantographs on the train [-]
    pantograph_spacing_m: distance between consecutive pantographs [m]
    contact_stiffness_N_per_m: penalty contact stiffness k_c [N/m]
    element_length_m: target wire element length [m]
    sample_rate_hz: rate of the recorded channels [Hz]
    time_step_s: integration time step [s]; 0 selects the automatic stable step
    time_step_safety: fraction of the estimated stable step used by the automatic step [-]
    precision: "float32" or "float64" state in the engine
    """

    speed_kmh: float = 300.0
    pantographs: int = 1
    pantograph_spacing_m: float = 200.0
    contact_stiffness_N_per_m: float = 50000.0
    element_length_m: float = 0.25
    sample_rate_hz: float = 2000.0
    time_step_s: float = 0.0
    time_step_safety: float = 0.8
    precision: str = "float32"


@dataclass(frozen=True)
class EvaluationSpec:
    """How the contact force is evaluated (EN 50317/50318).

    analysis_spans: first and last analysed span, 1-based and inclusive [-]
    lowpass_hz: cut-off of the zero-phase low-pass filter [Hz]
    filter_order: order of the Butterworth filter (applied forwards and backwards) [-]
    """

    analysis_spans: tuple[int, int] = (1, 1)
    lowpass_hz: float = 20.0
    filter_order: int = 4

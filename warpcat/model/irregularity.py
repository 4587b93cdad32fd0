"""One realisation of a line as built: the numbers that turn the design into the line in the field.

:func:`realise` draws, from a case's :class:`~warpcat.spec.parts.IrregularitySpec` and its mesh,
every imperfection of one seed: the dropper-length errors, the steady arms' height and stagger
errors, the contact wire's height profile and its wear. :mod:`warpcat.model.statics` applies them:
the profile through form-finding, the rest to the line as built.

Randomness: one independent stream per quantity, ``numpy.random.Generator(PCG64)`` seeded with
``SeedSequence(seed, spawn_key=(stream,))``, so that the same seed gives the same numbers bit for
bit on every machine and in any batch, and that adding one imperfection to a case leaves the draws
of the others unchanged. Errors are normal, truncated at +-3 sigma (redrawn beyond).

Wear removes a fraction ``w`` of the contact wire's cross-section. Mass per length and EA are
proportional to the area: factor (1 - w). The bending stiffness falls faster: the wire wears flat
from below, and the second moment of the remaining section about its own centroid is computed for
a round wire (:func:`worn_bending_ratio`); grooved profiles differ by a few per cent (an assumption,
tag A).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpcat.model.mesh import CONTACT, Mesh
from warpcat.spec.parts import IrregularitySpec

__all__ = ["Realisation", "realise", "truncated_normal", "profile_at", "wear_at", "worn_bending_ratio",
           "TRUNCATION_SIGMAS"]

#: installation errors are normal, truncated at this many standard deviations
TRUNCATION_SIGMAS = 3.0
# one random stream per quantity (never renumber: a seed's lines would change)
_DROPPERS, _SUPPORT_HEIGHT, _STAGGER, _PROFILE = 0, 1, 2, 3


@dataclass(frozen=True)
class Realisation:
    """The imperfections of one line as built.

    dropper_dL0_m: error of each dropper's unstretched length [m], shape (n_droppers,), mesh order
        (with a twin contact wire: one error per dropper of each wire)
    support_dz_m: registration height error at each interior steady arm [m], shape (W * (spans - 1),),
        W the number of contact wires (each contact wire has its own steady arms), wire-major
    support_dy_m: lateral (stagger) error at each interior steady arm [m], same shape
    profile_dz_at_droppers_m: imposed height profile at the droppers [m], shape (n_droppers,)
    element_area_ratio: remaining cross-section of each wire element [-], shape (n_elements,)
        (1 for the messenger and stitch wires and for unworn contact wire)
    node_wear: lost fraction of the contact wire's section at each node [-], shape (n_nodes,)
        (0 for other nodes); the bending stiffness of a triplet follows its middle node
    """

    dropper_dL0_m: np.ndarray
    support_dz_m: np.ndarray
    support_dy_m: np.ndarray
    profile_dz_at_droppers_m: np.ndarray
    element_area_ratio: np.ndarray
    node_wear: np.ndarray

    @property
    def changes_as_built(self) -> bool:
        """Whether anything acts after form-finding (errors or wear)."""
        return bool(np.any(self.dropper_dL0_m) or np.any(self.support_dz_m) or np.any(self.support_dy_m)
                    or np.any(self.element_area_ratio != 1.0))


def _stream(seed: int, stream: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(stream,))))


def truncated_normal(rng: np.random.Generator, std: float, n: int) -> np.ndarray:
    """``n`` draws of a normal of standard deviation ``std``, truncated at +-3 std (redrawn beyond)."""
    z = rng.standard_normal(n)
    outside = np.abs(z) > TRUNCATION_SIGMAS
    while np.any(outside):
        z[outside] = rng.standard_normal(int(outside.sum()))
        outside = np.abs(z) > TRUNCATION_SIGMAS
    return std * z


def _harmonics(irr: IrregularitySpec) -> tuple[np.ndarray, np.ndarray]:
    """Spatial frequencies [1/m] and amplitudes [m] of a random profile (band or PSD table)."""
    n = irr.profile_harmonics
    if irr.psd_m3 is not None:
        f_table = np.asarray(irr.psd_frequency_per_m)
        lo, hi = f_table[0], f_table[-1]
        df = (hi - lo) / n
        f = lo + df * (np.arange(n) + 0.5)  # bin centres: the sum of a^2/2 is the integral of S
        s = np.exp(np.interp(np.log(f), np.log(f_table), np.log(np.asarray(irr.psd_m3))))
        return f, np.sqrt(2.0 * s * df)
    f = np.linspace(1.0 / irr.profile_wavelength_max_m, 1.0 / irr.profile_wavelength_min_m, n)
    # n harmonics of amplitude a have the rms a sqrt(n / 2)
    return f, np.full(n, irr.profile_rms_m * math.sqrt(2.0 / n))


def profile_at(irr: IrregularitySpec, x_m: np.ndarray) -> np.ndarray:
    """The imposed contact-wire height profile [m] at positions ``x_m`` [m] (zero without one)."""
    x = np.asarray(x_m, float)
    if irr.profile_x_m is not None:
        return np.interp(x, irr.profile_x_m, irr.profile_dz_m, left=0.0, right=0.0)
    if irr.profile_rms_m > 0 or irr.psd_m3 is not None:
        f, a = _harmonics(irr)
        phase = _stream(irr.seed, _PROFILE).uniform(0.0, 2.0 * math.pi, len(f))
        return np.sum(a[None, :] * np.cos(2.0 * math.pi * f[None, :] * x[:, None] + phase[None, :]), axis=1)
    return np.zeros_like(x)


def wear_at(irr: IrregularitySpec, x_m: np.ndarray) -> np.ndarray:
    """The lost fraction of the contact wire's cross-section [-] at positions ``x_m`` [m]."""
    x = np.asarray(x_m, float)
    if irr.wear_values is not None:
        return np.interp(x, irr.wear_x_m, irr.wear_values)
    return np.full_like(x, irr.wear_fraction)


def _remaining_section(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Area and second moment about its own centroid of the part y >= c of the unit disc (-1 <= c < 1)."""
    root = np.sqrt(np.maximum(0.0, 1.0 - c * c))
    area = np.arccos(c) - c * root
    first = 2.0 / 3.0 * root ** 3                       # integral of y over the part
    second = 0.25 * (np.pi / 2 - np.arcsin(c) + c * root * (1.0 - 2.0 * c * c))  # of y^2
    return area, second - first * first / area


def worn_bending_ratio(wear) -> np.ndarray:
    """EI of a round wire worn flat from below over its unworn EI, for lost area fractions ``wear``.

    The flat's height c is found by bisection on the remaining area (1 - wear) pi of the unit disc
    (the area falls from pi to 0 as c rises from -1 to 1); the ratio is the remaining section's
    second moment about its own centroid over pi/4. Array in, array out (a float for a float).
    """
    w = np.asarray(wear, float)
    target = (1.0 - w) * np.pi
    lo, hi = np.full(w.shape, -1.0), np.full(w.shape, 1.0)
    for _ in range(60):  # 2 / 2^60: below float64 resolution
        mid = 0.5 * (lo + hi)
        above = _remaining_section(mid)[0] > target
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    ratio = np.where(w > 0.0, _remaining_section(0.5 * (lo + hi))[1] / (np.pi / 4), 1.0)
    return ratio if ratio.ndim else float(ratio)


def realise(irr: IrregularitySpec, mesh: Mesh) -> Realisation:
    """Every imperfection of the line of ``mesh`` for the seed of ``irr`` (module docstring)."""
    n_dropper = len(mesh.dropper_lower)
    n_arm = max(0, len(mesh.support_x_m) - 2) * mesh.n_contact_wires
    x = mesh.node_x_m
    contact = np.zeros(mesh.n_nodes, bool)
    for c in mesh.contact_chains:  # wear: every contact wire
        contact[c] = True
    node_wear = np.where(contact, wear_at(irr, x), 0.0) if irr.has_wear else np.zeros(mesh.n_nodes)
    ratio = np.ones(len(mesh.elem_i))
    if irr.has_wear:
        on_contact = mesh.elem_kind == CONTACT
        x_mid = 0.5 * (x[mesh.elem_i] + x[mesh.elem_j])
        ratio[on_contact] = 1.0 - wear_at(irr, x_mid[on_contact])

    def errors(std: float, stream: int, n: int) -> np.ndarray:
        return truncated_normal(_stream(irr.seed, stream), std, n) if std > 0 else np.zeros(n)

    return Realisation(
        dropper_dL0_m=errors(irr.dropper_length_std_m, _DROPPERS, n_dropper),
        support_dz_m=errors(irr.support_height_std_m, _SUPPORT_HEIGHT, n_arm),
        support_dy_m=errors(irr.stagger_std_m, _STAGGER, n_arm),
        profile_dz_at_droppers_m=profile_at(irr, x[mesh.dropper_lower]),
        element_area_ratio=ratio,
        node_wear=node_wear,
    )

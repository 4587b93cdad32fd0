"""A validated case: :class:`Case`, made from a parsed case file by :func:`case_from_dict`.

A Case is one line, one pantograph type and one scenario; its parts are the dataclasses of
:mod:`warpcat.spec.parts` (re-exported here). :func:`case_from_dict` checks every field
(:mod:`warpcat.spec.build`) before it builds the Case; the dataclasses themselves do no validation.
Files are read by :func:`warpcat.spec.load.load_case`.

The dotted paths used by :meth:`Case.with_overrides` and by sweeps are the TOML paths, e.g.
``catenary.contact_wire.tension_N`` or ``scenario.speed_kmh``.
"""
from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Any

from warpcat.spec.build import case_fields
from warpcat.spec.overrides import overridden
from warpcat.spec.parts import (CatenarySpec, DampingSpec, DropperSpec, EvaluationSpec,  # re-exported
                                 IrregularitySpec, LocatorSpec, PantographSpec, PresagSpec, ScenarioSpec,
                                 SupportSpec, WireSpec)

__all__ = ["Case", "case_from_dict", "WireSpec", "DropperSpec", "SupportSpec", "LocatorSpec", "DampingSpec",
           "PresagSpec", "IrregularitySpec", "CatenarySpec", "PantographSpec", "ScenarioSpec", "EvaluationSpec"]


@dataclass(frozen=True)
class Case:
    """One line, one pantograph type, one scenario.

    name: the case's name; source: the file it came from (for error messages)
    speeds_kmh: the case's reference speeds [km/h]
    reference: the raw reference results of the case (ranges, other codes, measurements)
    raw: the parsed case file (the dict from ``tomllib``) that the case was built from
    """

    name: str
    catenary: CatenarySpec
    pantograph: PantographSpec
    scenario: ScenarioSpec
    evaluation: EvaluationSpec
    speeds_kmh: tuple[float, ...] = ()
    description: str = ""
    source: str = ""
    reference: Any = None
    raw: Any = None

    def with_overrides(self, overrides: dict[str, Any]) -> "Case":
        """A new case with values set by dotted TOML path in a copy of :attr:`raw`, re-validated.

        ``case.with_overrides({"catenary.contact_wire.tension_N": 20000.0, "scenario.speed_kmh": 300})``.
        The original case is untouched. Setting one of two exclusive keys (droppers ``EA_N`` /
        ``stiffness_N_per_m``, presag ``midspan_m`` / ``at_droppers_m``, ``clamp_mass_kg`` / the two
        specific clamp masses) replaces the other; a value of None removes a key. Unknown paths raise
        :class:`~warpcat.errors.InputError` listing the valid keys at that level
        (see :mod:`warpcat.spec.overrides`).
        """
        return case_from_dict(overridden(self.raw, overrides, self.source), self.source)

    def with_scenario(self, **changes: Any) -> "Case":
        """Return a copy with scenario fields replaced (no re-validation of the rest)."""
        return dataclasses.replace(self, scenario=dataclasses.replace(self.scenario, **changes))


def case_from_dict(data: dict, source: str) -> Case:
    """Validate a parsed case file and build the :class:`Case`.

    ``data`` is the dict from ``tomllib``; ``source`` names it in error messages (a path or
    ``"<shipped:name>"``). Raises :class:`~warpcat.errors.InputError` on the first problem found.
    """
    src = str(source)
    return Case(**case_fields(data, src), source=src, raw=copy.deepcopy(data))

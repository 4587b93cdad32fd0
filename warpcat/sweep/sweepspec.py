"""A validated sweep: :class:`SweepSpec` and its parts (axes, derived parameters, sampling, settings).

The data classes do no validation: :func:`warpcat.sweep.spec.parse_sweep` checks a sweep file and
builds them. :func:`factor_sizes` gives the factors of the grid, from which the variant count follows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from warpcat.formula import Formula
from warpcat.spec.case import Case

__all__ = ["SweepSpec", "Axis", "Derived", "Sampling", "EvaluationSettings", "OutputSettings", "ExecutionSettings",
           "STATISTICS", "DISTRIBUTIONS", "METHODS", "MAX_REPLICATES", "SEED_PATH", "REPLICATE_COLUMNS",
           "factor_label", "factor_sizes"]

#: Statistics of :func:`warpcat.evaluate` that ``evaluation.statistics`` may select (unit in the name).
STATISTICS = ("mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N",
              "loss_of_contact_percent", "max_uplift_mm", "vertical_range_mm")

DISTRIBUTIONS = ("uniform", "loguniform", "normal")
METHODS = ("random", "lhs", "sobol", "saltelli")

#: ``[sampling] replicates``: at most this many realisations of the line per design point
MAX_REPLICATES = 100_000
#: the case parameter that every replicate sets (its derived seed, see :func:`warpcat.sweep.design.replicate_seed`)
SEED_PATH = "catenary.irregularity.seed"
#: the id columns of a sweep with replicates, after ``variant`` (design table and summary)
REPLICATE_COLUMNS = ("design_point", "replicate")


@dataclass(frozen=True)
class Axis:
    """One swept parameter.

    path: dotted path of the case parameter, optionally indexed (``pantograph.masses_kg[0]``)
    kind: "values", "range" or "distribution"
    values: the values (values and range axes), in order
    distribution: "uniform", "loguniform" or "normal" (distribution axes)
    params: the distribution's parameters (low, high, mean, std; as given)
    zip: name of the zip group (axes of one group vary together), or None
    index: position of the axis in the file's ``[[axes]]`` list
    dtype: "float", "int", "str" or "list": the column type in the variants table
    """

    path: str
    kind: str
    values: tuple = ()
    distribution: Optional[str] = None
    params: dict = field(default_factory=dict)
    zip: Optional[str] = None
    index: int = 0
    dtype: str = "float"

    @property
    def field(self) -> str:
        return f"axes[{self.index}]"


@dataclass(frozen=True)
class Derived:
    """A parameter set by a formula of the variant's other parameters (evaluated in file order)."""

    path: str
    formula: Formula
    index: int
    dtype: str = "float"

    @property
    def field(self) -> str:
        return f"derived[{self.index}]"


@dataclass(frozen=True)
class Sampling:
    """The ``[sampling]`` table: the design of the distribution axes and the replicates.

    method: "random", "lhs", "sobol" or "saltelli"; samples: points of the random design, for "saltelli"
        the base points N of Saltelli's scheme (both None without distribution axes)
    seed: the seed of the random design and of the replicates' line seeds
    replicates: realisations of the line per design point (None: no replicates, the case's own seed)
    dimensions: the number d of distribution axes (0 without them)
    """

    method: Optional[str]
    samples: Optional[int]
    seed: int
    scramble: bool = True
    replicates: Optional[int] = None
    dimensions: int = 0

    @property
    def points(self) -> Optional[int]:
        """Points of the random design: ``samples``, for "saltelli" N (2d + 2) (Saltelli's scheme with the
        second-order terms: the matrices A, B, d matrices AB_i and d matrices BA_i, N rows each)."""
        if self.method == "saltelli":
            return self.samples * (2 * self.dimensions + 2)
        return self.samples


@dataclass(frozen=True)
class EvaluationSettings:
    """How each variant is evaluated (None: the case's own setting)."""

    window: Optional[tuple[int, int]] = None
    lowpass_hz: Optional[float] = None
    filter_order: Optional[int] = None
    criteria: Optional[dict] = None          # the loaded criteria (None when criteria_enabled is False)
    criteria_enabled: bool = True
    criteria_source: str = "packaged"
    statistics: tuple[str, ...] = STATISTICS


@dataclass(frozen=True)
class OutputSettings:
    timeseries: bool = False
    timeseries_rate_hz: float = 200.0
    max_variants: int = 100_000
    max_timeseries_mb: float = 2048.0


@dataclass(frozen=True)
class ExecutionSettings:
    max_batch_size: Optional[int] = None
    max_batch_memory_mb: Optional[float] = None
    layout: Optional[str] = None  # the engine's kernel layout (warpcat.engine.LAYOUTS); None: its default


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep.

    name, description: from ``[sweep]``; source: the file (for messages); text: its text, sha256 the hash of
    its parsed content (:func:`warpcat.sweep.specdiff.spec_sha256`: comments and formatting do not count)
    base_name: the base as written; base_case: the base case with the fixed overrides applied
    base_sha256: hash of the base case's content (with the fixed overrides)
    fixed: dotted path -> value; axes, derived: in file order; sampling: the random design or None
    constants: values of the base case that formulas read (dotted path -> number)
    """

    name: str
    description: str
    source: str
    text: str
    sha256: str
    base_name: str
    base_case: Case
    base_sha256: str
    fixed: dict
    axes: tuple[Axis, ...]
    derived: tuple[Derived, ...]
    sampling: Optional[Sampling]
    evaluation: EvaluationSettings
    output: OutputSettings
    execution: ExecutionSettings
    constants: dict = field(default_factory=dict)

    @property
    def replicates(self) -> Optional[int]:
        """``[sampling] replicates``: realisations of the line per design point, or None (no replicates)."""
        return self.sampling.replicates if self.sampling is not None else None

    @property
    def id_columns(self) -> list[str]:
        """The id columns after ``variant``: :data:`REPLICATE_COLUMNS` with replicates, else none."""
        return list(REPLICATE_COLUMNS) if self.replicates is not None else []

    @property
    def parameters(self) -> list[str]:
        """Columns of the variants table after the ids: the axes' paths, then the derived ones, then (with
        replicates) :data:`SEED_PATH`, each replicate's line seed. Every one of them is set in the variant's case."""
        seed = [SEED_PATH] if self.replicates is not None else []
        return [a.path for a in self.axes] + [d.path for d in self.derived] + seed

    @property
    def n_design_points(self) -> int:
        """Number of design points (product of the factor sizes of the axes)."""
        return math.prod(size for _, size in factor_sizes(self.axes, self.sampling))

    @property
    def n_variants(self) -> int:
        """Number of variants: the design points times the replicates (1 without replicates)."""
        return self.n_design_points * (self.replicates or 1)

    def dtype_of(self, path: str) -> str:
        if path == SEED_PATH and self.replicates is not None:
            return "int"
        for a in self.axes:
            if a.path == path:
                return a.dtype
        for d in self.derived:
            if d.path == path:
                return d.dtype
        raise KeyError(path)


def factor_label(axis: Axis) -> str:
    """The grid factor of ``axis``: ``"<sampling>"`` (all distribution axes), ``"zip:NAME"`` (the axes
    of a zip group) or ``"axis:I"`` (a plain axis, its own factor)."""
    if axis.kind == "distribution":
        return "<sampling>"
    if axis.zip is not None:
        return f"zip:{axis.zip}"
    return f"axis:{axis.index}"


def factor_sizes(axes, sampling) -> list[tuple[str, int]]:
    """(factor label, size) of the grid's factors in order of first appearance (see :func:`factor_label`;
    the distribution axes' factor has ``sampling.points`` points)."""
    out: list[tuple[str, int]] = []
    seen = set()
    for a in axes:
        label = factor_label(a)
        size = sampling.points if label == "<sampling>" else len(a.values)
        if label not in seen:
            seen.add(label)
            out.append((label, size))
    return out

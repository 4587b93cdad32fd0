"""The ``[optimize]`` table of a sweep file: what ``warpcat optimize`` minimises or maximises.

::

    [optimize]
    objective = "std_N"                    # a summary column or a formula of columns (warpcat.formula),
                                           #   e.g. "mean_N + 3 * std_N"
    direction = "minimize"                 # "minimize" | "maximize"
    constraints = ["crit_all_pass",        # criteria flags (a boolean summary column that must be true)
                   "max_uplift_mm <= 100"] #   or bounds: EXPR <= | < | >= | > NUMBER (EXPR: a column or formula)
    budget = 96                            # evaluations (variants), a multiple of population
    population = 12                        # designs per generation (one engine batch each)
    seed = 1                               # the optimiser's seed (default: sampling.seed)
    sigma0 = 0.3                           # CMA-ES's initial step on the unit cube (optional)
    aggregate = "q95"                      # with [sampling] replicates only: the objective of a design
                                           #   over its realisations: "mean", "median", "min", "max" or
                                           #   "qNN" (the NN % quantile, e.g. q95)
    pass_probability = 0.9                 # with replicates only: the share of realisations in which
                                           #   every constraint must hold (default 1: all of them)

The design variables are the sweep's axes with a ``uniform`` or ``loguniform`` distribution (their
``low``/``high`` are the bounds); grid axes and normal distributions are refused. Every problem raises
:class:`~warpcat.errors.InputError` naming the file, the field, the value and what is allowed.

Robust objectives (``[sampling] replicates = N`` and ``seed``, a line with ``[catenary.irregularity]``
tolerances): every design runs N realisations of the line as built, the same N for every design
(common random numbers, :func:`warpcat.optimize.run.design_variants`); ``aggregate`` turns the
design's N objective values into its objective (e.g. the 95 % quantile of Fm + 3 sigma over 16
realisations) and ``pass_probability`` says how often the constraints must hold.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Optional

from warpcat.errors import InputError
from warpcat.formula import FormulaError, compile_formula
from warpcat.optimize.robust import AGGREGATES, quantile_of
from warpcat.spec.load import parse_toml
from warpcat.spec.schema import AT_LEAST_ONE, MISSING, NON_NEGATIVE, Check, Choice, Integer, Number, Text, check_keys
from warpcat.sweep.sweepspec import SweepSpec

__all__ = ["OptimizeSpec", "Constraint", "parse_optimize", "summary_columns", "OPTIMIZE_KEYS", "DIRECTIONS"]

OPTIMIZE_KEYS = ("objective", "direction", "constraints", "budget", "population", "seed", "sigma0", "aggregate",
                 "pass_probability")
DIRECTIONS = ("minimize", "maximize")
_BOUND = re.compile(r"^(?P<expr>.+?)\s*(?P<op><=|>=|<|>)\s*(?P<num>[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)\s*$")
_COLUMN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Constraint:
    """One constraint: a flag (``op`` None: the boolean column ``text`` must be true) or a bound
    ``formula op limit`` on a column or formula of the summary's columns."""

    text: str
    op: Optional[str] = None
    limit: float = 0.0
    formula: object = None

    @property
    def is_flag(self) -> bool:
        return self.op is None


@dataclass(frozen=True)
class OptimizeSpec:
    """A validated ``[optimize]`` table with its sweep.

    sweep: the SweepSpec (the random axes are the design variables, in file order)
    objective: the text; formula: it compiled; direction: "minimize" or "maximize"
    constraints: Constraint objects; budget: evaluations; population: designs per generation;
    seed: the optimiser's seed; sigma0: CMA-ES's initial step on the unit cube [0, 1]^d
    replicates: realisations of the line per design ([sampling] replicates; None: one run per design)
    aggregate: with replicates, how a design's realisations make its objective ("mean", "median",
        "min", "max" or "qNN"; None without replicates)
    pass_probability: with replicates, the share of realisations in which every constraint must hold
    """

    sweep: SweepSpec
    objective: str
    formula: object
    direction: str
    constraints: tuple
    budget: int
    population: int
    seed: int
    sigma0: float
    replicates: Optional[int] = None
    aggregate: Optional[str] = None
    pass_probability: float = 1.0

    @property
    def variables(self) -> list:
        """The design variables: the sweep's distribution axes, in file order."""
        return [a for a in self.sweep.axes if a.kind == "distribution"]

    @property
    def generations(self) -> int:
        return self.budget // self.population


def summary_columns(sweep: SweepSpec) -> list:
    """The numeric and boolean columns of the sweep's summary that an objective or constraint may use."""
    from warpcat.sweep.evaluate import _eval_columns

    return [c for c in _eval_columns(sweep) if c not in ("window_first_span", "window_last_span", "filter_order",
                                                         "n_samples_window", "lowpass_hz")]


def _columns(formula, fld: str, text: str, src: str, allowed: list) -> None:
    for name in formula.names:
        if name not in allowed:
            raise InputError(src, fld, text, f"{name!r} is not a column of the summary: a column or a formula of "
                                             f"columns ({', '.join(allowed)})")


def _constraint(item, k: int, src: str, allowed: list) -> Constraint:
    fld = f"optimize.constraints[{k}]"
    text = Text().parse(item, fld, src).strip()
    m = _BOUND.match(text)
    if m is None:
        if not _COLUMN.match(text):
            raise InputError(src, fld, text, "a criteria flag (a boolean summary column such as crit_all_pass or "
                                             "crit_std_pass) or a bound 'EXPR <= NUMBER' (also <, >=, >), e.g. "
                                             "'max_uplift_mm <= 100'")
        flags = [c for c in allowed if c.startswith("crit_") and c.endswith("_pass")]
        if text not in flags:
            raise InputError(src, fld, text, "a criteria flag of the summary (" + (", ".join(flags) or
                                             "none: [evaluation] criteria = false") + "), or a bound such as "
                                             "'max_uplift_mm <= 100'")
        return Constraint(text=text)
    try:
        formula = compile_formula(m.group("expr"))
    except FormulaError as e:
        raise InputError(src, fld, text, f"a bound 'EXPR <= NUMBER' (or <, >=, >) whose left side is a column or "
                                         f"formula of columns ({e})") from None
    _columns(formula, fld, text, src, allowed)
    return Constraint(text=text, op=m.group("op"), limit=float(m.group("num")), formula=formula)


def parse_optimize(sweep: SweepSpec) -> OptimizeSpec:
    """The ``[optimize]`` table of the sweep file of ``sweep`` (its stored text), checked."""
    src = sweep.source
    raw = parse_toml(sweep.text, src).get("optimize")
    if raw is None:
        raise InputError(src, "optimize", MISSING, "warpcat optimize needs an [optimize] table (objective, "
                                                   "direction, constraints, budget, population, seed)")
    if not isinstance(raw, dict):
        raise InputError(src, "optimize", raw, "a table ([optimize])")
    check_keys(raw, OPTIMIZE_KEYS, "optimize", src)
    for key in ("objective", "budget", "population"):
        if key not in raw:
            raise InputError(src, f"optimize.{key}", MISSING, "required: objective, budget and population")
    objective = Text().parse(raw["objective"], "optimize.objective", src).strip()
    try:
        formula = compile_formula(objective)
    except FormulaError as e:
        raise InputError(src, "optimize.objective", objective,
                         f"a summary column (e.g. std_N) or a formula of columns: {e}") from None
    allowed = summary_columns(sweep)
    _columns(formula, "optimize.objective", objective, src, allowed)
    direction = Choice(DIRECTIONS).parse(raw.get("direction", "minimize"), "optimize.direction", src)
    cons = raw.get("constraints", [])
    if not isinstance(cons, list):
        raise InputError(src, "optimize.constraints", cons, "a list of strings, e.g. [\"crit_all_pass\"]")
    constraints = tuple(_constraint(c, k, src, allowed) for k, c in enumerate(cons))
    population = Integer(Check(lambda n: n >= 2, "must be >= 2")).parse(raw["population"], "optimize.population", src)
    budget = Integer(AT_LEAST_ONE).parse(raw["budget"], "optimize.budget", src)
    if budget % population or budget < population:
        raise InputError(src, "optimize.budget", budget,
                         f"a multiple of population = {population} (whole generations), e.g. "
                         f"{max(1, budget // population) * population}")
    default_seed = sweep.sampling.seed if sweep.sampling is not None else None
    if "seed" not in raw and default_seed is None:
        raise InputError(src, "optimize.seed", MISSING, "required (an integer >= 0)")
    seed = Integer(NON_NEGATIVE).parse(raw.get("seed", default_seed), "optimize.seed", src)
    sigma0 = Number(Check(lambda x: 0 < x <= 1, "must be > 0 and <= 1")).parse(raw.get("sigma0", 0.3),
                                                                            "optimize.sigma0", src)
    variables = [a for a in sweep.axes if a.kind == "distribution"]
    if not variables:
        raise InputError(src, "axes", "no distribution axes",
                         "the design variables of warpcat optimize are the axes with distribution = 'uniform' or "
                         "'loguniform' (low, high: the bounds); give at least one")
    for a in sweep.axes:
        if a.kind != "distribution":
            raise InputError(src, f"{a.field}.path", a.path,
                             "warpcat optimize varies only the axes with a distribution (the design variables); set "
                             "this parameter in [fixed], or optimise once per value")
        if a.distribution not in ("uniform", "loguniform"):
            raise InputError(src, f"{a.field}.distribution", a.distribution,
                             "a design variable needs bounds: 'uniform' or 'loguniform' with low and high")
    aggregate, pass_probability = _robust(raw, sweep.replicates, src)
    return OptimizeSpec(sweep=sweep, objective=objective, formula=formula, direction=direction,
                        constraints=constraints, budget=budget, population=population, seed=seed, sigma0=sigma0,
                        replicates=sweep.replicates, aggregate=aggregate, pass_probability=pass_probability)


def _robust(raw: dict, replicates: Optional[int], src: str) -> tuple:
    """``aggregate`` and ``pass_probability``: both only with ``[sampling] replicates``; ``aggregate``
    then required (how N realisations make one objective is the designer's choice, not a default)."""
    if replicates is None:
        for key in ("aggregate", "pass_probability"):
            if key in raw:
                raise InputError(src, f"optimize.{key}", raw[key],
                                 "only with [sampling] replicates = N (realisations of the line per design); "
                                 "add replicates and seed to [sampling], or remove this key")
        return None, 1.0
    if "aggregate" not in raw:
        raise InputError(src, "optimize.aggregate", MISSING,
                         f"required with [sampling] replicates = {replicates}: how a design's realisations make "
                         "its objective: " + ", ".join(f'"{a}"' for a in AGGREGATES) + ' or "qNN" (the NN % '
                         'quantile, e.g. "q95")')
    aggregate = Text().parse(raw["aggregate"], "optimize.aggregate", src).strip()
    try:
        quantile_of(aggregate)
    except ValueError:
        raise InputError(src, "optimize.aggregate", aggregate,
                         ", ".join(f'"{a}"' for a in AGGREGATES) + ' or "qNN" with NN from 01 to 99 (the NN % '
                         'quantile over the realisations, e.g. "q95")') from None
    pass_probability = Number(Check(lambda x: 0 < x <= 1, "must be > 0 and <= 1")).parse(
        raw.get("pass_probability", 1.0), "optimize.pass_probability", src)
    return aggregate, pass_probability

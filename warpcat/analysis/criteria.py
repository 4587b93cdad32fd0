"""Contact-force quality criteria (EN 50367 / EN 50119, as quoted by the seed paper).

Each criterion is defined once, in :data:`CRITERIA` (its limit key, margin formula, strict or
inclusive boundary and label); :func:`check_criteria` (one row) and :func:`criteria_margins` /
:func:`criteria_pass` (columns of a table, used by :mod:`warpcat.report`) both apply it.

The limits live in ``warpcat/cases/criteria.toml``::

    target_mean_force = "0.00097*v_kmh**2 + 70"   # N, AC lines (EN 50367)
    max_std_fraction_of_mean = 0.3                # sigma < 0.3 * Fm
    max_stat_force_N = 350.0                      # Fm + 3 sigma < 350 N (v > 230 km/h)
    min_stat_force_N = 0.0                        # Fm - 3 sigma > 0
    max_uplift_at_locating_point_mm = 120.0       # d_up <= 120 mm
    max_pantograph_vertical_range_mm = 80.0       # Delta z <= 80 mm
    max_arcing_rate_percent = 0.2                 # NQ <= 0.2 % (loss of contact in simulation)

The target-mean formula is compiled and evaluated by :mod:`warpcat.formula` (the
one formula evaluator) in a grammar that accepts only numbers, the name ``v_kmh``,
``+ - * / **``, unary ``+ -`` and parentheses: nothing from the file is ever passed
to ``eval``.
"""
from __future__ import annotations

import ast
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from warpcat.formula import Formula, FormulaError, Grammar, compile_formula

__all__ = [
    "load_criteria",
    "parse_formula",
    "evaluate_formula",
    "target_mean_force_N",
    "check_criteria",
    "STAT_MAX_MIN_SPEED_KMH",
    "Criterion",
    "CRITERIA",
    "criteria_limits",
    "criteria_margins",
    "criteria_pass",
]

#: Speed above which the file's Fm + 3 sigma < 350 N limit is stated [km/h]
#: (criteria.toml comment "v > 230 km/h"); overridable by the optional key
#: ``max_stat_force_min_speed_kmh``.
STAT_MAX_MIN_SPEED_KMH = 230.0

REQUIRED_KEYS = (
    "target_mean_force",
    "max_std_fraction_of_mean",
    "max_stat_force_N",
    "min_stat_force_N",
    "max_uplift_at_locating_point_mm",
    "max_pantograph_vertical_range_mm",
    "max_arcing_rate_percent",
)

_VARIABLE = "v_kmh"
#: The formulas of the criteria file: numbers, v_kmh, + - * / ** (and unary + -), at most 200 characters.
_GRAMMAR = Grammar(binops=(ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow), comparisons=False, logic=False,
                   conditional=False, functions=False, constants=False, names=(_VARIABLE,), max_chars=200)


def parse_formula(text: str) -> Formula:
    """Parse and validate a formula in ``v_kmh`` [km/h] (with :func:`warpcat.formula.compile_formula`).

    Allowed: int/float literals, the name ``v_kmh``, binary ``+ - * / **``, unary
    ``+ -`` and parentheses.  Anything else (calls, attributes, other names,
    subscripts, strings, ...) is rejected.

    Parameters
    ----------
    text : the formula, e.g. ``"0.00097*v_kmh**2 + 70"``

    Returns
    -------
    warpcat.formula.Formula: the compiled formula (for :func:`evaluate_formula`)

    Raises
    ------
    ValueError : (a :class:`warpcat.formula.FormulaError`) syntax error or a disallowed construct
    """
    try:
        return compile_formula(text, _GRAMMAR)
    except FormulaError as exc:
        shown = text if not isinstance(text, str) or len(text) <= 60 else text[:57] + "..."
        raise FormulaError(f"formula {shown!r}: {exc}") from None


def evaluate_formula(formula: str | Formula, v_kmh):
    """Evaluate a validated formula for speed(s) ``v_kmh`` [km/h].

    Parameters
    ----------
    formula : formula text or the Formula from :func:`parse_formula`
    v_kmh : speed [km/h], scalar or array

    Returns
    -------
    float or ndarray (float64), the formula's value (unit as the formula's, e.g. [N]); IEEE
    float64 arithmetic, so an overflow gives inf instead of an error
    """
    f = parse_formula(formula) if isinstance(formula, str) else formula
    v = np.asarray(v_kmh, dtype=float)
    out = np.array([f.evaluate_ieee({_VARIABLE: x}) for x in v.ravel()], dtype=float).reshape(v.shape)
    return float(out) if out.ndim == 0 else out


def load_criteria(path: str | Path | None = None) -> dict:
    """Read the criteria file [TOML].

    Parameters
    ----------
    path : a TOML file; None reads the packaged ``warpcat/cases/criteria.toml``
        (through :mod:`importlib.resources`)

    Returns
    -------
    dict: the file's keys (limits in the units of their names: N, mm, %, -);
    ``target_mean_force`` stays a string, validated by :func:`parse_formula`.

    Raises
    ------
    ValueError : missing keys, non-numeric limits or a disallowed formula
    FileNotFoundError : the file does not exist
    """
    if path is None:
        text, where = _read_packaged()
    else:
        where = str(path)
        text = Path(path).read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where}: not valid TOML ({exc})") from None
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ValueError(f"{where}: missing criteria key(s): {', '.join(missing)}")
    numeric = [k for k in REQUIRED_KEYS[1:] + ("max_stat_force_min_speed_kmh",) if k in data]
    for k in numeric:
        if isinstance(data[k], bool) or not isinstance(data[k], (int, float)):
            raise ValueError(f"{where}: {k} = {data[k]!r}: must be a number")
        data[k] = float(data[k])
    try:
        parse_formula(data["target_mean_force"])
    except ValueError as exc:
        raise ValueError(f"{where}: target_mean_force: {exc}") from None
    data.setdefault("max_stat_force_min_speed_kmh", STAT_MAX_MIN_SPEED_KMH)
    return data


def _read_packaged() -> tuple[str, str]:
    """Text and a label of the packaged criteria.toml."""
    try:
        from importlib.resources import files

        res = files("warpcat.cases").joinpath("criteria.toml")
        return res.read_text(encoding="utf-8"), "warpcat/cases/criteria.toml"
    except (ImportError, FileNotFoundError, ModuleNotFoundError, TypeError, AttributeError):
        # warpcat/__init__ not importable (or namespace-package quirks): same file by path
        p = Path(__file__).resolve().parent.parent / "cases" / "criteria.toml"
        return p.read_text(encoding="utf-8"), str(p)


def target_mean_force_N(speed_kmh, criteria: dict | None = None):
    """Target mean contact force of EN 50367 for AC lines, Fm(v) = 0.00097 v**2 + 70 [N].

    Parameters
    ----------
    speed_kmh : train speed [km/h], scalar or array
    criteria : dict from :func:`load_criteria`; None loads the packaged file

    Returns
    -------
    float or ndarray: target mean force [N]
    """
    crit = load_criteria() if criteria is None else criteria
    return evaluate_formula(crit["target_mean_force"], speed_kmh)


@dataclass(frozen=True)
class Criterion:
    """One EN 50367 / EN 50119 criterion: the one place of its limit, margin, boundary and label.

    key: the name in the result columns (``crit_<key>_pass``, ``crit_<key>_margin_<unit>``);
    limit_key: its key in ``criteria.toml``; limit: its key in :func:`criteria_limits`;
    statistics: the columns the margin is computed from; unit: the margin's unit;
    strict: passes when the margin is ``> 0`` (a limit written "<" or ">") rather than ``>= 0``
    ("<="); label: the criterion as written, ``{limit}`` standing for the limit's value;
    margin: ``margin(limit, s)`` with ``s[column]`` the statistic, positive = inside the limit.
    """

    key: str
    limit_key: str
    limit: str
    statistics: tuple
    unit: str
    strict: bool
    label: str
    margin: Callable[[float, Mapping], Any]

    @property
    def pass_column(self) -> str:
        return f"crit_{self.key}_pass"

    @property
    def margin_column(self) -> str:
        return f"crit_{self.key}_margin_{self.unit}"

    def text(self, lim: dict) -> str:
        """The label with the limit of ``lim`` (a dict of :func:`criteria_limits`), e.g. ``σ < 0.3·Fm``."""
        return self.label.format(limit=f"{lim[self.limit]:g}")


#: The criteria, in the order of the result columns (the table of :func:`check_criteria`).
CRITERIA = (
    Criterion("std", "max_std_fraction_of_mean", "std_fraction", ("mean_N", "std_N"), "N", True,
              "σ < {limit}·Fm", lambda lim, s: lim * s["mean_N"] - s["std_N"]),
    Criterion("stat_max", "max_stat_force_N", "stat_max_N", ("stat_max_N",), "N", True,
              "Fm + 3σ < {limit} N", lambda lim, s: lim - s["stat_max_N"]),
    Criterion("stat_min", "min_stat_force_N", "stat_min_N", ("stat_min_N",), "N", True,
              "Fm − 3σ > {limit} N", lambda lim, s: s["stat_min_N"] - lim),
    Criterion("uplift", "max_uplift_at_locating_point_mm", "uplift_mm", ("max_uplift_mm",), "mm", False,
              "uplift ≤ {limit} mm", lambda lim, s: lim - s["max_uplift_mm"]),
    Criterion("vertical_range", "max_pantograph_vertical_range_mm", "vertical_range_mm", ("vertical_range_mm",),
              "mm", False, "Δz ≤ {limit} mm", lambda lim, s: lim - s["vertical_range_mm"]),
    Criterion("loss_of_contact", "max_arcing_rate_percent", "loss_percent", ("loss_of_contact_percent",),
              "percent", False, "loss of contact ≤ {limit} %", lambda lim, s: lim - s["loss_of_contact_percent"]),
)


def criteria_limits(criteria: dict | None = None) -> dict:
    """The limits of the criteria by :attr:`Criterion.limit`: ``std_fraction`` [-], ``stat_max_N``,
    ``stat_min_N`` [N], ``uplift_mm``, ``vertical_range_mm`` [mm], ``loss_percent`` [%].

    criteria: a dict of :func:`load_criteria`; None loads the packaged file.
    """
    crit = load_criteria() if criteria is None else criteria
    return {c.limit: float(crit[c.limit_key]) for c in CRITERIA}


def _columns(data, names) -> dict:
    """``{name: values as float}`` of a DataFrame (Series) or a dict (floats or float arrays)."""
    out = {}
    for n in names:
        v = data[n]
        if hasattr(v, "astype") and hasattr(v, "index"):  # a pandas Series keeps its index
            out[n] = v.astype(float)
        else:
            out[n] = float(v) if np.ndim(v) == 0 else np.asarray(v, dtype=float)
    return out


def criteria_margins(data, lim: dict | None = None) -> dict:
    """The margin of each criterion whose statistics ``data`` has (positive = inside the limit).

    data: a DataFrame or a dict of columns (scalars or arrays) with the statistics of
    :attr:`Criterion.statistics`; lim: a dict of :func:`criteria_limits` (None: the packaged limits).
    Returns ``{key: margin}`` in the order of :data:`CRITERIA`, each a float, an array or (for a
    DataFrame) a Series; NaN where a statistic is NaN.
    """
    lim = criteria_limits() if lim is None else lim
    have = set(data.columns) if hasattr(data, "columns") else set(data)
    return {c.key: c.margin(lim[c.limit], _columns(data, c.statistics))
            for c in CRITERIA if all(s in have for s in c.statistics)}


def _flag(margin, strict: bool):
    """Pass flag from a margin (positive = inside): strict ``> 0`` or inclusive ``>= 0``; NaN fails.
    A float gives a bool, an array or Series gives bools of the same shape."""
    with np.errstate(invalid="ignore"):
        passed = margin > 0.0 if strict else margin >= 0.0
    return bool(passed) if np.ndim(passed) == 0 else passed


def criteria_pass(data, lim: dict | None = None) -> dict:
    """The pass flag of each criterion whose statistics ``data`` has: ``{key: flag}`` (bool, or bools
    of the shape of the columns), from :func:`criteria_margins` with each criterion's boundary
    (:attr:`Criterion.strict`); a NaN statistic fails."""
    strict = {c.key: c.strict for c in CRITERIA}
    return {k: _flag(m, strict[k]) for k, m in criteria_margins(data, lim).items()}


def check_criteria(stats: dict, speed_kmh: float, criteria: dict | None = None) -> dict:
    """Check the EN 50367 / EN 50119 criteria for one pantograph and one speed.

    Each criterion gives a pass flag and a margin in the statistic's unit, with the
    sign convention **positive margin = inside the limit**:

    ================================ ============================== ==========
    key (``crit_...``)               margin                         pass if
    ================================ ============================== ==========
    ``std`` [N]                      0.3 Fm - sigma                 > 0 (strict)
    ``stat_max`` [N]                 350 - (Fm + 3 sigma)           > 0 (strict)
    ``stat_min`` [N]                 (Fm - 3 sigma) - 0             > 0 (strict)
    ``uplift`` [mm]                  120 - uplift                   >= 0
    ``vertical_range`` [mm]          80 - Delta z                   >= 0
    ``loss_of_contact`` [%]          0.2 - loss of contact          >= 0
    ================================ ============================== ==========

    (strict / inclusive as the limits are written: "<", ">" vs. "<="; the table is
    :data:`CRITERIA`, which the report's flags apply too).  A NaN
    statistic (e.g. no support inside the window for the uplift) gives a NaN
    margin and a failed flag: compliance is not demonstrated.

    The 350 N limit is stated for v > 230 km/h.  Below that speed it is **still
    applied** (conservative: the file gives no other value), and
    ``crit_stat_max_speed_in_scope`` = False tells that the limit is outside the
    speed range it is quoted for.

    The target mean force Fm(v) (EN 50367) is reported as ``target_mean_N`` and
    ``mean_deviation_from_target_N`` = Fm - target, **informative only**: EN 50367
    gives the target as the curve the pantograph's mean force should follow (it is
    a property of the pantograph's static/aerodynamic setting, not of the
    interaction quality), and the seed paper lists it among the criteria without a
    tolerance, so no pass/fail can be derived from it.

    Parameters
    ----------
    stats : dict with ``mean_N, std_N, stat_max_N, stat_min_N`` [N],
        ``max_uplift_mm, vertical_range_mm`` [mm], ``loss_of_contact_percent`` [%]
    speed_kmh : speed [km/h]
    criteria : dict from :func:`load_criteria`; None loads the packaged file

    Returns
    -------
    dict: ``target_mean_N, mean_deviation_from_target_N, crit_std_pass,
    crit_std_margin_N, crit_stat_max_pass, crit_stat_max_margin_N,
    crit_stat_max_speed_in_scope, crit_stat_min_pass, crit_stat_min_margin_N,
    crit_uplift_pass, crit_uplift_margin_mm, crit_vertical_range_pass,
    crit_vertical_range_margin_mm, crit_loss_of_contact_pass,
    crit_loss_of_contact_margin_percent, crit_all_pass``
    """
    crit = load_criteria() if criteria is None else criteria
    needed = list(dict.fromkeys(n for c in CRITERIA for n in c.statistics))
    missing = [k for k in needed if k not in stats]
    if missing:
        raise ValueError(f"stats: missing key(s) {', '.join(missing)}")
    s = {k: float(stats[k]) for k in needed}
    v = float(speed_kmh)
    target = float(target_mean_force_N(v, crit))
    min_speed = float(crit.get("max_stat_force_min_speed_kmh", STAT_MAX_MIN_SPEED_KMH))
    margins = criteria_margins(s, criteria_limits(crit))

    out = {
        "target_mean_N": target,
        "mean_deviation_from_target_N": s["mean_N"] - target,
    }
    for c in CRITERIA:
        out[c.pass_column] = _flag(margins[c.key], c.strict)
        out[c.margin_column] = margins[c.key]
        if c.key == "stat_max":
            out["crit_stat_max_speed_in_scope"] = bool(v > min_speed)
    out["crit_all_pass"] = all(out[c.pass_column] for c in CRITERIA)
    return out

"""The EN 50367 / EN 50119 verdicts of a statistics table as text: one line per criterion, one column
per pantograph, each ``pass`` or ``FAIL`` with its margin (positive = inside the limit).

The criteria, limits and margins are those of :mod:`warpcat.analysis.criteria` (the ``crit_*`` columns
of :func:`~warpcat.analysis.evaluate`); this module only formats them.
"""
from __future__ import annotations

import math

import pandas as pd

from .criteria import CRITERIA, criteria_limits, load_criteria

__all__ = ["verdict_table", "verdicts_text"]

_UNIT = {"percent": "%"}


def _cell(passed, margin, unit: str) -> str:
    word = "pass" if bool(passed) else "FAIL"
    if margin is None or not math.isfinite(float(margin)):
        return f"{word} (no value)"
    return f"{word} {float(margin):+.1f} {_UNIT.get(unit, unit)}"


def verdict_table(stats: pd.DataFrame, criteria: dict | None = None) -> pd.DataFrame:
    """One row per criterion (its label with the limit) plus ``all``; one column per row of ``stats``
    (``pantograph P``, prefixed ``variant V,`` when ``stats`` holds several variants)."""
    lim = criteria_limits(load_criteria() if criteria is None else criteria)
    several = "variant" in stats and stats["variant"].nunique() > 1
    table = {}
    for _, row in stats.iterrows():
        name = f"pantograph {int(row['pantograph'])}"
        if several:
            name = f"variant {row['variant']}, {name}"
        cells = [_cell(row[c.pass_column], row[c.margin_column], c.unit) for c in CRITERIA]
        cells.append("pass" if bool(row["crit_all_pass"]) else "FAIL")
        table[name] = cells
    index = [c.text(lim) for c in CRITERIA] + ["all criteria"]
    return pd.DataFrame(table, index=pd.Index(index, name="EN 50367 criterion"))


def verdicts_text(stats: pd.DataFrame, criteria: dict | None = None) -> str:
    """:func:`verdict_table` as text, with a note where the 350 N limit lies outside its speed range."""
    text = "criteria (margin: positive = inside the limit)\n" + verdict_table(stats, criteria).to_string()
    if "crit_stat_max_speed_in_scope" in stats and not stats["crit_stat_max_speed_in_scope"].all():
        text += ("\nnote: the Fm + 3σ limit is quoted for v > 230 km/h; it is applied below that speed too "
                 "(conservative)")
    return text

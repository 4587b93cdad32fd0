"""``warpcat validate CASE --sensitivity``: how much each uncertain parameter moves each statistic.

The EN 50318:2002 model data are partly reconstructed: every value in the case file carries a
provenance tag in its comment (R read in a named source, S stated in a secondary source, M widely
restated, A assumed). Instead of tuning any of them, each uncertain numeric parameter (tag S, S/M
or A) is varied by -20 % and +20 % on its own, every other value as given, and the change of every
statistic against the base run is reported: the spread a reader should allow for when a statistic
misses its range.

Not varied, with the reason in the output: zero values (a relative change of zero is zero),
integers and strings (counts and model switches), and dropper positions (geometry whose scaling
would move droppers out of their span rather than express an uncertainty of the data).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from warpcat.validate import STATS

UNCERTAIN_TAGS = ("S", "S/M", "A")
_SECTION = re.compile(r"^\s*\[([A-Za-z0-9_.]+)\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=\s*([^#]+?)\s*#\s*([A-Z](?:/[A-Z])?)\b")
_GEOMETRY = ("catenary.droppers.positions_m",)


@dataclass
class Parameter:
    """One tagged parameter of a case file: its dotted path, tag and value, and whether it is varied."""

    path: str
    tag: str
    value: object
    varied: bool
    reason: str = ""


def case_text(source: str) -> str:
    """The TOML text of a case's source: a shipped case (``<shipped:NAME>``) or a file path."""
    m = re.fullmatch(r"<shipped:(.+)>", source)
    if m:
        import importlib.resources

        return importlib.resources.files("warpcat").joinpath("cases", f"{m.group(1)}.toml").read_text(encoding="utf-8")
    return Path(source).read_text(encoding="utf-8")


def tagged_parameters(source: str) -> list[Parameter]:
    """Every ``key = value  # TAG`` line of a case's file, with its dotted path (reference tables skipped)."""
    import tomllib

    section = ""
    out = []
    for line in case_text(source).splitlines():
        m = _SECTION.match(line)
        if m:
            section = m.group(1)
            continue
        m = _KEY.match(line)
        if not m or section.startswith("reference") or section == "case":
            continue
        key, text, tag = m.groups()
        path = f"{section}.{key}" if section else key
        value = tomllib.loads(f"v = {text}")["v"]
        varied, reason = True, ""
        if tag not in UNCERTAIN_TAGS:
            varied, reason = False, f"tag {tag} (not uncertain)"
        elif path in _GEOMETRY:
            varied, reason = False, "geometry (scaling would move droppers out of their span)"
        elif isinstance(value, (bool, str, int)) or (
                isinstance(value, list) and not all(isinstance(x, float) for x in value)):
            varied, reason = False, "not a real number"
        elif not np.any(np.asarray(value, float)):
            varied, reason = False, "zero"
        if varied and isinstance(value, list):
            # one entry per element: a pantograph's head and frame masses are separate uncertainties
            out.extend(Parameter(f"{path}[{i}]", tag, x, True) for i, x in enumerate(value))
        else:
            out.append(Parameter(path, tag, value, varied, reason))
    return out


@dataclass
class Effect:
    """Statistics of a run with one parameter scaled by ``factor``, and their change against the base."""

    path: str
    tag: str
    factor: float
    speed_kmh: float
    values: dict = field(default_factory=dict)    # statistic label -> value
    changes: dict = field(default_factory=dict)   # statistic label -> value - base value
    status: str = "ok"


_ELEMENT = re.compile(r"^(.+)\[(\d+)\]$")


def _override(case, path: str, factor: float) -> dict:
    """The override that scales parameter ``path`` (``a.b.c`` or ``a.b.c[i]`` for one list element)."""
    m = _ELEMENT.match(path)
    if not m:
        node = case.raw
        for part in path.split("."):
            node = node[part]
        return {path: float(node) * factor}
    node = case.raw
    for part in m.group(1).split("."):
        node = node[part]
    values = [float(x) for x in node]
    values[int(m.group(2))] *= factor
    return {m.group(1): values}


def sensitivity(case, rel_change: float = 0.2, device: str = "cpu", progress=None,
                only: Optional[list[str]] = None, speeds_kmh: Optional[list[float]] = None):
    """Base statistics and the effect of each uncertain parameter scaled by 1 -/+ ``rel_change``.

    case: a Case loaded from a tagged file (``case.source``); only: restrict to these dotted paths;
    speeds_kmh: default the case's reference speeds. All variants of one speed run as one batch.
    Returns (base: {speed: {label: value}}, effects: list[Effect], parameters: list[Parameter]).
    """
    import warpcat

    from warpcat.spec.checks import check_reference_speeds

    if not speeds_kmh and case.speeds_kmh:  # every reference speed is run: refuse one too fast before starting
        check_reference_speeds(case.catenary, case.speeds_kmh, case.source)
    params = tagged_parameters(case.source)
    varied = [p for p in params if p.varied and (only is None or p.path in only)]
    speeds = list(speeds_kmh or case.speeds_kmh or [case.scenario.speed_kmh])
    base, effects = {}, []
    for speed in speeds:
        variants, labels = [case], [None]
        for p in varied:
            for factor in (1 - rel_change, 1 + rel_change):
                try:
                    variants.append(case.with_overrides(_override(case, p.path, factor)))
                    labels.append((p, factor))
                except Exception as e:  # an invalid scaled value is reported, not fatal
                    effects.append(Effect(p.path, p.tag, factor, speed, status=f"invalid: {e}"))
        res = warpcat.simulate(variants, speed, device=device, progress=progress)
        stats = warpcat.evaluate(res)
        first = stats[stats["pantograph"] == 0].set_index("variant")
        row0 = first.loc[0]
        base[speed] = {label: float(row0[col]) for _, col, _, label in STATS}
        for v, lab in enumerate(labels):
            if lab is None:
                continue
            p, factor = lab
            e = Effect(p.path, p.tag, factor, speed)
            if res.status[v] != 0:
                e.status = f"unstable at t = {res.failure_time_s[v]:.3f} s"
            else:
                row = first.loc[v]
                e.values = {label: float(row[col]) for _, col, _, label in STATS}
                e.changes = {k: e.values[k] - base[speed][k] for k in e.values}
            effects.append(e)
    return base, effects, params


def format_sensitivity(base, effects, params, rel_change: float = 0.2) -> str:
    """The effects as a table: one line per parameter, factor and speed; changes of each statistic."""
    short = {"mean contact force": "dFm", "standard deviation": "dsigma", "statistical maximum Fm+3s": "dFm+3s",
             "statistical minimum Fm-3s": "dFm-3s", "actual maximum": "dmax", "actual minimum": "dmin",
             "uplift at steady arm": "duplift", "loss of contact": "dloss%"}
    labels = [label for _, _, _, label in STATS]
    lines = [f"sensitivity: each uncertain parameter scaled by {1 - rel_change:g} and {1 + rel_change:g}, "
             "the others as given; change of each statistic against the base run [N, mm, %]"]
    for speed, b in base.items():
        lines.append(f"base at {speed:g} km/h: " + ", ".join(f"{short[k][1:]} {v:.1f}" for k, v in b.items()))
    lines.append(f"{'parameter':48s} {'tag':>4s} {'factor':>6s} {'speed':>6s} " +
                 " ".join(f"{short[k]:>8s}" for k in labels))
    for e in effects:
        head = f"{e.path:48s} {e.tag:>4s} {e.factor:6.2f} {e.speed_kmh:6g} "
        if e.status != "ok":
            lines.append(head + e.status)
        else:
            lines.append(head + " ".join(f"{e.changes[k]:+8.1f}" for k in labels))
    skipped = [p for p in params if not p.varied and p.tag in UNCERTAIN_TAGS]
    if skipped:
        lines.append("not varied: " + "; ".join(f"{p.path} ({p.reason})" for p in skipped))
    return "\n".join(lines)


def sensitivity_as_json(base, effects, params) -> dict:
    return {
        "base": {f"{k:g}": v for k, v in base.items()},
        "effects": [dict(parameter=e.path, tag=e.tag, factor=e.factor, speed_kmh=e.speed_kmh, values=e.values,
                         changes=e.changes, status=e.status) for e in effects],
        "not_varied": [dict(parameter=p.path, tag=p.tag, reason=p.reason) for p in params if not p.varied],
    }

"""Mesh and time-step convergence of the contact-force statistics (``warpcat verify --convergence``).

The statistics of a run must not depend on the discretisation: halving the wire element length
(0.5, 0.25, 0.125 m) and, separately, halving the time step must change them less and less. The
table reports each statistic per refinement level and the change against the previous level; the
change of the last refinement is the discretisation error a result carries.

Mesh refinement also refines the time step (the explicit stable step scales with the element
length), so the mesh study is a joint space-time refinement; the time-step study keeps the mesh and
scales ``scenario.time_step_safety``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from warpcat.validate import STATS

MESH_LEVELS_M = (0.5, 0.25, 0.125)
STEP_SAFETY_LEVELS = (0.8, 0.4, 0.2)


@dataclass
class Level:
    """Statistics of one refinement level: ``setting`` is the element length [m] or the time-step
    safety factor [-]; ``dt_s`` the time step used [s]; ``values`` statistic label -> value."""

    study: str
    setting: float
    dt_s: float
    nodes: int
    values: dict = field(default_factory=dict)


def _statistics(case, speed_kmh, device, progress):
    import warpcat

    res = warpcat.simulate(case, speed_kmh, device=device, progress=progress)
    if res.status[0] != 0:
        raise RuntimeError(f"{case.name} became unstable at t = {res.failure_time_s[0]:.3f} s")
    row = warpcat.evaluate(res).iloc[0]
    return res, {label: float(row[col]) for _, col, _, label in STATS}


def mesh_convergence(case, speed_kmh, levels=MESH_LEVELS_M, device="cpu", progress=None) -> list[Level]:
    """Statistics of the first pantograph for each element length in ``levels`` [m]."""
    out = []
    for h in levels:
        c = case.with_overrides({"scenario.element_length_m": float(h)})
        res, values = _statistics(c, speed_kmh, device, progress)
        out.append(Level("mesh", h, res.dt_s, res.statics[0].mesh.n_nodes, values))
    return out


def time_step_convergence(case, speed_kmh, levels=STEP_SAFETY_LEVELS, device="cpu", progress=None) -> list[Level]:
    """Statistics of the first pantograph for each time-step safety factor in ``levels`` (same mesh)."""
    out = []
    for s in levels:
        c = case.with_overrides({"scenario.time_step_safety": float(s), "scenario.time_step_s": 0.0})
        res, values = _statistics(c, speed_kmh, device, progress)
        out.append(Level("time step", s, res.dt_s, res.statics[0].mesh.n_nodes, values))
    return out


def changes(levels: list[Level]) -> list[dict]:
    """Per level after the first: statistic label -> value minus the previous level's value."""
    return [{k: b.values[k] - a.values[k] for k in b.values} for a, b in zip(levels, levels[1:])]


def format_levels(levels: list[Level]) -> str:
    labels = [label for _, _, _, label in STATS]
    head = {"mean contact force": "Fm", "standard deviation": "sigma", "statistical maximum Fm+3s": "Fm+3s",
            "statistical minimum Fm-3s": "Fm-3s", "actual maximum": "max", "actual minimum": "min",
            "uplift at steady arm": "uplift", "loss of contact": "loss%"}
    name = "element [m]" if levels[0].study == "mesh" else "dt safety"
    lines = [f"{levels[0].study} convergence: statistics [N, mm, %] and (change against the previous level)",
             f"{name:>11s} {'dt [s]':>9s} {'nodes':>6s} " + " ".join(f"{head[k]:>15s}" for k in labels)]
    prev = None
    for lv in levels:
        cells = []
        for k in labels:
            d = "" if prev is None else f"({lv.values[k] - prev.values[k]:+.2f})"
            cells.append(f"{lv.values[k]:7.2f}{d:>8s}")
        lines.append(f"{lv.setting:11g} {lv.dt_s:9.3g} {lv.nodes:6d} " + " ".join(cells))
        prev = lv
    return "\n".join(lines)

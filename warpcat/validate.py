"""``warpcat validate CASE``: the seed paper's three comparisons, with an honest verdict.

- en50318-2002: every statistic at 250 and 300 km/h against the EN 50318:2002 ranges (paper Table 1);
- wuguang: front and rear pantograph against CATMOS (Table 4), EN 50318 clause 10.1 (standard
  deviation and uplift within +-20 % of the other system), and the maximum uplift at the locating
  point against the line measurements (Table 5);
- benchmark-55m: the statistics at its speeds (no ranges are known; for cross-checks).

Nothing is tuned: the case data are used as given, misses are reported with their size.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Optional

STATS = [  # (reference key, evaluate() column, unit, label)
    ("mean_N", "mean_N", "N", "mean contact force"),
    ("std_N", "std_N", "N", "standard deviation"),
    ("stat_max_N", "stat_max_N", "N", "statistical maximum Fm+3s"),
    ("stat_min_N", "stat_min_N", "N", "statistical minimum Fm-3s"),
    ("actual_max_N", "actual_max_N", "N", "actual maximum"),
    ("actual_min_N", "actual_min_N", "N", "actual minimum"),
    ("uplift_at_support_mm", "max_uplift_mm", "mm", "uplift at steady arm"),
    ("loss_of_contact_percent", "loss_of_contact_percent", "%", "loss of contact"),
]


@dataclass
class Row:
    """One compared statistic. ``reference`` is a [lo, hi] range or a single reference value."""

    case: str
    speed_kmh: float
    pantograph: str
    statistic: str
    unit: str
    value: float
    reference: object
    kind: str                 # "range", "clause 10.1", "measured", "info"
    passed: Optional[bool]
    paper: Optional[float] = None
    note: str = ""


def _in_range(v, lo, hi):
    return bool(lo - 1e-9 <= v <= hi + 1e-9)


def _miss(v, lo, hi):
    if v < lo:
        return f"{lo - v:.1f} below"
    if v > hi:
        return f"{v - hi:.1f} above"
    return ""


def _simulate(case, speed, device, progress, solver="explicit"):
    import warpcat

    res = warpcat.simulate(case, speed, device=device, progress=progress, solver=solver)
    if res.status[0] != 0:
        raise RuntimeError(f"{case.name} at {speed} km/h became unstable at t = {res.failure_time_s[0]:.3f} s")
    return warpcat.evaluate(res)


def validate_en50318(case, device="cpu", progress=None, solver="explicit") -> list[Row]:
    rows = []
    for speed in case.speeds_kmh:
        key = f"{speed:g}"
        stats = _simulate(case, speed, device, progress, solver).iloc[0]
        ranges, paper = case.reference["ranges"][key], case.reference["seed_results"][key]
        for ref_key, col, unit, label in STATS:
            lo, hi = ranges[ref_key]
            v = float(stats[col])
            ok = _in_range(v, lo, hi)
            rows.append(Row(case.name, speed, "single", label, unit, v, [lo, hi], "range", ok,
                            paper=paper.get(ref_key), note=_miss(v, lo, hi)))
    return rows


def validate_wuguang(case, device="cpu", progress=None, solver="explicit") -> list[Row]:
    rows = []
    ref = case.reference
    tol = float(ref["measured"].get("agreement_tolerance", 0.2))
    speed = case.speeds_kmh[0]
    stats = _simulate(case, speed, device, progress, solver)
    for p, name in enumerate(("front", "rear")):
        s = stats[stats["pantograph"] == p].iloc[0]
        for ref_key, col, unit, label in STATS:
            if ref_key not in ref["catmos"][name]:
                continue
            v = float(s[col])
            other = float(ref["catmos"][name][ref_key])
            rel = (v - other) / other
            clause = ref_key in ("std_N", "uplift_at_support_mm")
            rows.append(Row(case.name, speed, name, label, unit, v, other, "clause 10.1" if clause else "info",
                            bool(abs(rel) <= tol) if clause else None, paper=ref["seed_results"][name].get(ref_key),
                            note=f"{100 * rel:+.1f} % vs CATMOS"))
        measured = ref["measured"]
        for ms, mv in zip(measured["speeds_kmh"], measured[f"{name}_uplift_mm"]):
            v = float(s["max_uplift_mm"])
            rows.append(Row(case.name, speed, name, f"uplift vs measured at {ms:g} km/h", "mm", v, float(mv),
                            "measured", None, note=f"{100 * (v - mv) / mv:+.1f} % vs measured"))
    return rows


def validate_benchmark(case, device="cpu", progress=None, solver="explicit") -> list[Row]:
    rows = []
    for speed in case.speeds_kmh:
        s = _simulate(case, speed, device, progress, solver).iloc[0]
        for _, col, unit, label in STATS:
            rows.append(Row(case.name, speed, "single", label, unit, float(s[col]), None, "info", None))
    return rows


def validate(name, device="cpu", progress=None, solver="explicit") -> list[Row]:
    """Run the comparisons of one shipped case (module docstring): ``name`` is its name or path, or a
    :class:`~warpcat.spec.case.Case` (e.g. one changed by ``with_overrides``: its results are compared
    with the reference values of the unchanged case). :class:`InputError` (field ``name``) for a case
    without comparisons; for a reference speed (``case.speeds_kmh``) at or above the wave speed, before
    any run."""
    import warpcat
    from warpcat.errors import InputError
    from warpcat.spec.checks import check_reference_speeds

    case = name if isinstance(name, warpcat.Case) else warpcat.load_case(name)
    fn = {"en50318-2002": validate_en50318, "wuguang": validate_wuguang, "benchmark-55m": validate_benchmark}
    if case.name not in fn:
        raise InputError("<api>", "name", name if isinstance(name, str) else case.name,
                         "one of en50318-2002, wuguang, benchmark-55m")
    speeds = case.speeds_kmh[:1] if case.name == "wuguang" else case.speeds_kmh
    check_reference_speeds(case.catenary, speeds, case.source)
    return fn[case.name](case, device, progress, solver)


def format_rows(rows: list[Row]) -> str:
    lines = [f"{'statistic':36s} {'speed':>6s} {'panto':>6s} {'reference':>15s} {'paper':>8s} {'warpcat':>9s} "
             f"{'unit':>4s}  verdict"]
    for r in rows:
        if isinstance(r.reference, list):
            ref = f"[{r.reference[0]:g}, {r.reference[1]:g}]"
        elif r.reference is None:
            ref = "-"
        else:
            ref = f"{r.reference:g}"
        paper = "-" if r.paper is None else f"{r.paper:g}"
        verdict = {True: "yes", False: "NO", None: ""}[r.passed]
        lines.append(f"{r.statistic:36s} {r.speed_kmh:6g} {r.pantograph:>6s} {ref:>15s} {paper:>8s} {r.value:9.1f} "
                     f"{r.unit:>4s}  {verdict} {r.note}")
    checked = [r for r in rows if r.passed is not None]
    if checked:
        lines.append(f"{sum(r.passed for r in checked)} of {len(checked)} checks pass")
    else:
        lines.append("no reference values for this case: statistics only (for cross-checks)")
    return "\n".join(lines)


def rows_as_json(rows: list[Row]) -> list[dict]:
    return [asdict(r) for r in rows]

"""``warpcat validate CASE --uncertainty``: 5-95 % bands of the statistics under the case's stated uncertainty.

Every uncertain parameter of the case (tag S, S/M or A, found as :mod:`warpcat.sensitivity` finds them;
zero values, integers, strings and dropper positions are not varied) is drawn independently and
uniformly in ``[nominal * (1 - rel_range), nominal * (1 + rel_range)]`` (default +-20 %, the range of
``--sensitivity``), unless :data:`LITERATURE_RANGES` gives a range with its source. The design is a
Latin hypercube (``lhs``, default), a scrambled Sobol' sequence (``sobol``) or Saltelli's scheme
(``saltelli``, SALib, ``samples`` base points, ``samples * (d + 2)`` runs, first-order and total
indices without the second-order terms). Nothing is tuned: the nominal case is run as well and shown
beside the band.

For each statistic (and pantograph, and speed) the result holds the 5 %, 50 % and 95 % quantiles of
the stable runs, the nominal value, the case's reference (:mod:`warpcat.validate`: an EN 50318 range,
a CATMOS value, a measured uplift) and whether it lies inside the band: a single value when
``p5 <= ref <= p95``; a range when it overlaps ``[p5, p95]``. The parameters that explain most of the
band are ranked by their total Sobol' index ``ST`` (``saltelli``) or else by the squared Spearman rank
correlation ``rho^2`` with the statistic (a monotone, not a variance-based, measure: the share of
rank variance explained by that parameter alone).
"""
from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass, field
from typing import Optional

import numpy as np
import pandas as pd

from warpcat.io.jsonsafe import json_safe
from warpcat.sensitivity import _ELEMENT, tagged_parameters
from warpcat.validate import STATS

METHODS = ("lhs", "sobol", "saltelli")
QUANTILES = (0.05, 0.5, 0.95)
#: dotted path -> (low, high, source) for a parameter whose range a publication gives. None is known for the
#: shipped cases' uncertain (S, S/M, A) values: the seed paper and EN 50318:2002 give point values only, so
#: every one of them is varied by the default relative range.
LITERATURE_RANGES: dict[str, tuple[float, float, str]] = {}


@dataclass
class Uncertain:
    """One sampled parameter: dotted path, tag, nominal value and the uniform range [low, high] (same unit)."""

    path: str
    tag: str
    nominal: float
    low: float
    high: float
    source: str


@dataclass
class Band:
    """The band of one statistic [N, mm or %] at one speed [km/h] for one pantograph, with its reference."""

    speed_kmh: float
    pantograph: str
    statistic: str
    unit: str
    nominal: float
    p5: float
    p50: float
    p95: float
    n: int
    reference: object = None           # [lo, hi], a value or None
    kind: str = "info"                 # "range", "CATMOS", "measured at V km/h", "info"
    inside: Optional[bool] = None
    drivers: list = field(default_factory=list)  # [(parameter, score)], largest first


@dataclass
class UncertaintyResult:
    case: str
    method: str
    measure: str          # "ST" or "rho^2"
    samples: int          # runs per speed (without the nominal run)
    seed: int
    parameters: list      # [Uncertain]
    bands: list           # [Band]
    unstable: dict        # speed -> number of unstable or invalid runs
    not_varied: list      # [(path, tag, reason)]
    checkpoint: Optional[dict] = None  # the checkpoint's dir, batches reused and run, git commits (None: none)


def uncertain_parameters(case, rel_range: float = 0.2) -> list[Uncertain]:
    """The sampled parameters of a tagged case file, with their ranges (module docstring)."""
    out = []
    for p in tagged_parameters(case.source):
        if not p.varied:
            continue
        v = float(p.value)
        if p.path in LITERATURE_RANGES:
            lo, hi, src = LITERATURE_RANGES[p.path]
        else:
            lo, hi = sorted((v * (1 - rel_range), v * (1 + rel_range)))
            src = f"+-{100 * rel_range:g} % of the nominal value (no range in the literature)"
        out.append(Uncertain(p.path, p.tag, v, lo, hi, src))
    return out


def design(d: int, samples: int, method: str = "lhs", seed: int = 0) -> np.ndarray:
    """Points in the unit cube, shape (runs, d): ``samples`` runs, or ``samples * (d + 2)`` for ``saltelli``."""
    from scipy.stats import qmc

    if method == "lhs":
        return qmc.LatinHypercube(d, seed=seed).random(samples)
    if method == "sobol":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # balance properties want a power of 2; any n is a valid sample
            return qmc.Sobol(d, scramble=True, seed=seed).random(samples)
    if method == "saltelli":  # the sweep's Saltelli design, first and total indices only
        from warpcat.sweep.design import saltelli_unit_samples

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return saltelli_unit_samples(samples, d, seed, second_order=False)
    raise ValueError(f"method {method!r}: one of {', '.join(METHODS)}")


def overrides(case, params: list[Uncertain], values) -> dict:
    """The case overrides that set each parameter to its value (list elements ``a.b[i]`` merged per list)."""
    over: dict = {}
    for p, v in zip(params, values):
        m = _ELEMENT.match(p.path)
        if not m:
            over[p.path] = float(v)
            continue
        key, i = m.group(1), int(m.group(2))
        if key not in over:
            node = case.raw
            for part in key.split("."):
                node = node[part]
            over[key] = [float(x) for x in node]
        over[key][i] = float(v)
    return over


def run_design(case, params, values: np.ndarray, speed_kmh: float, device: str = "cpu", batch: int = 256,
               progress=None, checkpoint=None) -> pd.DataFrame:
    """Statistics of the nominal case (run -1) and of each row of ``values`` (runs 0..), one row per run and
    pantograph: columns run, pantograph, ok, and the evaluate() columns of :data:`STATS`. checkpoint: a
    :class:`~warpcat.uncertainty_checkpoint.Checkpoint` that keeps each finished batch and gives back those
    already there."""
    cases, runs, rows = [case], [-1], []
    for r, vals in enumerate(values):
        try:
            cases.append(case.with_overrides(overrides(case, params, vals)))
            runs.append(r)
        except Exception:  # an invalid drawn value is counted as a failed run, not fatal
            rows.append(dict(run=r, pantograph=0, ok=False))
    starts = range(0, len(cases), batch)
    kept = {k: checkpoint.load(speed_kmh, k) for k in range(len(starts))} if checkpoint is not None else {}
    missing = [k for k in range(len(starts)) if kept.get(k) is None]
    frames = [pd.DataFrame(rows, columns=["run", "pantograph", "ok"])]
    for_batch = _batch_progress(progress, len(missing))
    for j, k in enumerate(missing):
        start = starts[k]
        done = _run_batch(case, cases[start:start + batch], runs[start:start + batch], speed_kmh, device,
                          for_batch(j))
        if checkpoint is not None:
            checkpoint.save(speed_kmh, k, done)
        kept[k] = done
    frames += [kept[k] for k in range(len(starts))]
    table = pd.concat([f for f in frames if len(f)], ignore_index=True)
    return table.sort_values(["run", "pantograph"], kind="stable").reset_index(drop=True)


def _batch_progress(progress, n: int):
    """``for_batch(j)``: the progress callback of batch ``j`` of the ``n`` batches to run, reporting a share of
    all ``n`` (so that the ETA is that of the whole design at this speed) in units of the first batch's steps
    (the batches' step counts differ a little: each steps with its own smallest time step)."""
    unit = {}

    def for_batch(j: int):
        if progress is None:
            return None

        def report(done: int, total: int) -> None:
            steps = unit.setdefault("steps", total)
            progress(round((j + done / total) * steps), n * steps)

        return report

    return for_batch


def _run_batch(case, chunk, runs, speed_kmh: float, device: str, progress) -> pd.DataFrame:
    """One engine batch of :func:`run_design`: its rows (an unstable run is a row with ok False)."""
    import warpcat

    cols = [c for _, c, _, _ in STATS]
    res = warpcat.simulate(chunk, speed_kmh, device=device, progress=progress)
    stats = warpcat.evaluate(res)
    rows = []
    for v, run in enumerate(runs):
        if res.status[v] != 0:
            if run == -1:
                raise RuntimeError(f"{case.name} (nominal) at {speed_kmh:g} km/h became unstable")
            rows.append(dict(run=run, pantograph=0, ok=False))
            continue
        for _, s in stats[stats["variant"] == v].iterrows():
            rows.append(dict(run=run, pantograph=int(s["pantograph"]), ok=True, **{c: float(s[c]) for c in cols}))
    return pd.DataFrame(rows, columns=["run", "pantograph", "ok", *cols])


def band_of(y, quantiles=QUANTILES) -> tuple[float, float, float]:
    """The 5, 50 and 95 % quantiles of the finite values of ``y`` (linear interpolation; NaN when none)."""
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if y.size == 0:
        return (float("nan"),) * 3
    return tuple(float(q) for q in np.quantile(y, quantiles))


def inside(reference, p5: float, p95: float) -> Optional[bool]:
    """Whether a reference lies in the band [p5, p95]: a value inside it, a [lo, hi] range overlapping it;
    None without a reference or a band."""
    if reference is None or not (np.isfinite(p5) and np.isfinite(p95)):
        return None
    if isinstance(reference, (list, tuple)):
        lo, hi = float(reference[0]), float(reference[1])
        return bool(lo <= p95 + 1e-9 and hi >= p5 - 1e-9)
    return bool(p5 - 1e-9 <= float(reference) <= p95 + 1e-9)


def rank_importance(x: np.ndarray, y) -> np.ndarray:
    """Squared Spearman rank correlation of each column of ``x`` (runs, d) with ``y`` (NaN rows dropped);
    NaN for all when ``y`` is constant or has fewer than 3 values."""
    from scipy.stats import rankdata

    y = np.asarray(y, float)
    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    if y.size < 3 or np.ptp(y) == 0:  # a constant statistic has no drivers
        return np.full(x.shape[1], np.nan)
    ry = rankdata(y)
    out = []
    for j in range(x.shape[1]):
        rx = rankdata(x[:, j])
        c = np.corrcoef(rx, ry)[0, 1]
        out.append(0.0 if not np.isfinite(c) else c * c)
    return np.asarray(out)


def total_indices(y, d: int, seed: int = 0) -> np.ndarray:
    """Total Sobol' indices ST of ``y`` in SALib's Saltelli order (``calc_second_order=False``); NaN when a
    run failed (the scheme needs every run) or ``y`` is constant (no drivers)."""
    from SALib.analyze import sobol as salib_sobol

    y = np.asarray(y, float)
    if not np.isfinite(y).all() or np.ptp(y) == 0:
        return np.full(d, np.nan)
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = salib_sobol.analyze(problem, y, calc_second_order=False, num_resamples=100, seed=seed)
    return np.asarray(res["ST"], float)


def drivers(names, scores, top: int = 3) -> list:
    """The ``top`` parameters by score, largest first, as [(name, score)] (NaN scores left out)."""
    pairs = [(n, float(s)) for n, s in zip(names, scores) if np.isfinite(s)]
    return sorted(pairs, key=lambda t: -t[1])[:top]


def reference_targets(case) -> list[tuple]:
    """(speed, pantograph index, pantograph name, reference key, evaluate column, unit, label, reference, kind)
    of every statistic the case's [reference] compares (:mod:`warpcat.validate`); every statistic without one."""
    ref = case.reference or {}
    out = []
    if case.name == "wuguang" and "catmos" in ref:
        speed = case.speeds_kmh[0]
        for p, name in enumerate(("front", "rear")):
            for key, col, unit, label in STATS:
                value = ref["catmos"][name].get(key)
                out.append((speed, p, name, key, col, unit, label, value, "info" if value is None else "CATMOS"))
            for ms, mv in zip(ref["measured"]["speeds_kmh"], ref["measured"][f"{name}_uplift_mm"]):
                out.append((speed, p, name, "uplift_at_support_mm", "max_uplift_mm", "mm", "uplift at steady arm",
                            float(mv), f"measured at {ms:g} km/h"))
        return out
    ranges = ref.get("ranges", {})
    for speed in case.speeds_kmh or [case.scenario.speed_kmh]:
        r = ranges.get(f"{speed:g}", {})
        for key, col, unit, label in STATS:
            value = r.get(key)
            out.append((speed, 0, "single", key, col, unit, label, value, "info" if value is None else "range"))
    return out


def drawn_design(case, samples: int, method: str, rel_range: float, seed: int, only=None):
    """The sampled parameters ([:class:`Uncertain`]), the design in [0, 1] (runs, d) and the drawn values
    (runs, d; each column in its parameter's unit) of :func:`uncertainty`."""
    from warpcat.errors import InputError

    params = [p for p in uncertain_parameters(case, rel_range) if only is None or p.path in only]
    if not params:
        raise InputError("<api>", "case", case.name, "a case file with uncertain (S, S/M, A) real values")
    unit = design(len(params), int(samples), method, seed)
    lo = np.array([p.low for p in params])
    hi = np.array([p.high for p in params])
    return params, unit, lo + unit * (hi - lo)


def uncertainty(case, samples: int = 256, method: str = "lhs", rel_range: float = 0.2, seed: int = 0,
                device: str = "cpu", batch: int = 256, progress=None, top: int = 3,
                only: Optional[list[str]] = None, checkpoint=None) -> UncertaintyResult:
    """Monte Carlo over the case's uncertain parameters (module docstring); ``samples`` runs per speed
    (``samples * (d + 2)`` for saltelli), in engine batches of ``batch`` variants. The case may be shortened
    (``with_overrides``): the file's tags and the unchanged case's references are used. only: sample just
    these dotted paths (the others at their nominal values); top: how many drivers each band keeps;
    checkpoint: a directory that keeps every finished batch, so that the same call run again after a kill
    runs only the batches still missing (:mod:`warpcat.uncertainty_checkpoint`)."""
    from warpcat.errors import InputError

    if method not in METHODS:
        raise InputError("<api>", "method", method, f"one of {', '.join(METHODS)}")
    if not isinstance(samples, (int, np.integer)) or samples < 2:
        raise InputError("<api>", "samples", samples, "an integer >= 2 (the number of Monte Carlo samples)")
    if not 0 < rel_range < 1:
        raise InputError("<api>", "rel_range", rel_range, "a fraction between 0 and 1, e.g. 0.2")
    if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
        raise InputError("<api>", "batch", batch, "an integer >= 1 (variants per engine batch)")
    params, unit, values = drawn_design(case, samples, method, rel_range, seed, only)
    targets = reference_targets(case)
    names = [p.path for p in params]
    speeds = list(dict.fromkeys(t[0] for t in targets))
    store = None
    if checkpoint is not None:
        from warpcat.uncertainty_checkpoint import Checkpoint, identity

        store = Checkpoint.open(checkpoint, identity(case, params, values, speeds, batch, device, method, seed))
    bands, unstable = [], {}
    for speed in speeds:
        table = run_design(case, params, values, speed, device=device, batch=batch, progress=progress,
                           checkpoint=store)
        speed_bands, unstable[speed] = bands_at(table, speed, targets, unit, names, method, seed, top)
        bands += speed_bands
    not_varied = [(p.path, p.tag, p.reason) for p in tagged_parameters(case.source)
                  if not p.varied and p.tag in ("S", "S/M", "A")]
    return UncertaintyResult(case.name, method, "ST" if method == "saltelli" else "rho^2", len(values), seed,
                             params, bands, unstable, not_varied, None if store is None else store.summary())


def bands_at(table: pd.DataFrame, speed: float, targets, unit: np.ndarray, names, method: str, seed: int,
             top: int = 3) -> tuple[list, int]:
    """The bands of every target at ``speed`` from the rows of :func:`run_design` (runs missing from ``table``
    count as not run: left out like unstable ones), and the number of unstable or invalid runs. unit: the
    design in [0, 1] (runs, d), whose rows the runs number; names: the parameters' paths."""
    failed = table[~table["ok"]]["run"].unique()
    bands = []
    for t_speed, p, pname, _key, col, unit_, label, ref, kind in targets:
        if t_speed != speed:
            continue
        rows = table[table["ok"] & (table["pantograph"] == p)].set_index("run")
        nominal = float(rows.loc[-1, col])
        y = np.full(len(unit), np.nan)
        sampled = rows.drop(index=-1)
        y[sampled.index.to_numpy()] = sampled[col].to_numpy()
        p5, p50, p95 = band_of(y)
        score = total_indices(y, unit.shape[1], seed) if method == "saltelli" else rank_importance(unit, y)
        bands.append(Band(speed, pname, label, unit_, nominal, p5, p50, p95, int(np.isfinite(y).sum()),
                          ref, kind, inside(ref, p5, p95), drivers(names, score, top)))
    return bands, int(len(failed))


def _ref_text(ref) -> str:
    if ref is None:
        return "-"
    if isinstance(ref, (list, tuple)):
        return f"[{ref[0]:g}, {ref[1]:g}]"
    return f"{ref:g}"


def format_uncertainty(res: UncertaintyResult) -> str:
    """The bands as a table: one line per statistic, pantograph and speed, with the reference and its verdict."""
    lines = [f"uncertainty of {res.case}: {len(res.parameters)} uncertain parameters, {res.method} design, "
             f"{res.samples} runs per speed (seed {res.seed}); band = 5-95 % of the stable runs [N, mm, %]; "
             f"drivers ranked by {res.measure}"]
    lines.append(f"{'statistic':28s} {'speed':>6s} {'panto':>6s} {'nominal':>8s} {'p5':>8s} {'p50':>8s} "
                 f"{'p95':>8s} {'reference':>14s} {'kind':>20s} inside  drivers")
    for b in res.bands:
        verdict = {True: "yes", False: "NO", None: ""}[b.inside]
        drv = ", ".join(f"{n} {s:.2f}" for n, s in b.drivers)
        lines.append(f"{b.statistic:28s} {b.speed_kmh:6g} {b.pantograph:>6s} {b.nominal:8.1f} {b.p5:8.1f} "
                     f"{b.p50:8.1f} {b.p95:8.1f} {_ref_text(b.reference):>14s} {b.kind:>20s} {verdict:>6s}  {drv}")
    checked = [b for b in res.bands if b.inside is not None]
    if checked:
        lines.append(f"{sum(b.inside for b in checked)} of {len(checked)} references inside the band")
    for speed, n in res.unstable.items():
        if n:
            lines.append(f"{n} of {res.samples} runs at {speed:g} km/h unstable or invalid (left out of the band)")
    lines.append("ranges: " + "; ".join(f"{p.path} [{p.low:.4g}, {p.high:.4g}]" for p in res.parameters))
    if res.not_varied:
        lines.append("not varied: " + "; ".join(f"{p} ({r})" for p, _t, r in res.not_varied))
    if res.checkpoint is not None:
        c = res.checkpoint
        lines.append(f"checkpoint {c['dir']}: {c['batches_reused']} batches read back, {c['batches_run']} run "
                     f"(git commits {', '.join(c['git_commits'])})")
    return "\n".join(lines)


def uncertainty_as_json(res: UncertaintyResult) -> dict:
    """A JSON-ready dict of the result (NaN written as null)."""
    return json_safe({
        "case": res.case, "method": res.method, "importance_measure": res.measure, "samples": res.samples,
        "seed": res.seed, "quantiles": list(QUANTILES),
        "parameters": [asdict(p) for p in res.parameters],
        "bands": [dict(asdict(b), drivers=[{"parameter": n, "score": s} for n, s in b.drivers]) for b in res.bands],
        "unstable": {f"{k:g}": v for k, v in res.unstable.items()},
        "not_varied": [dict(parameter=p, tag=t, reason=r) for p, t, r in res.not_varied],
        "checkpoint": res.checkpoint,
    })

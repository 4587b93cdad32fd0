"""Expansion of a sweep into its variants table.

The grid's factors are, in order of first appearance in ``[[axes]]``: every plain axis, every zip
group (its axes vary together) and the random design of all distribution axes (``[sampling]``:
``random`` = independent draws of ``numpy.random.default_rng(seed)``, ``lhs`` = Latin hypercube,
``sobol`` = scrambled Sobol' sequence, both of :mod:`scipy.stats.qmc` seeded with ``seed``;
``saltelli`` = Saltelli's scheme on a Sobol' sequence, :func:`SALib.sample.sobol.sample` with
``calc_second_order=True``: ``samples`` base points N give N (2d + 2) rows in SALib's order, the
order :func:`warpcat.analysis.sobol.sobol_indices` needs; the unit samples are mapped through the
inverse CDF of each axis' distribution). The variants are the
cartesian product of the factors, the first factor varying slowest; then the derived parameters are
evaluated, in file order, for every variant. The same spec always gives the same table.

Replicates (``[sampling] replicates = N``): each point of that product is a design point
(``design_point`` 0 .. P-1 in this order) and runs N variants (``replicate`` 0 .. N-1, varying
fastest: variant = design_point * N + replicate), equal but for the line's seed
``catenary.irregularity.seed``, which :func:`replicate_seed` derives from ``sampling.seed``, the
design point and the replicate alone (not from the batches, the device or the order of the run).

:func:`variants_table` takes a :class:`~warpcat.sweep.sweepspec.SweepSpec`;
:func:`warpcat.sweep.expand` also takes a sweep file or a shipped sweep's name.
"""
from __future__ import annotations

import itertools
import math
from typing import Optional

import numpy as np
import pandas as pd

from warpcat.formula import FormulaError
from warpcat.sweep.sweepspec import SEED_PATH, Axis, Sampling, SweepSpec, factor_label

__all__ = ["variants_table", "unit_samples", "saltelli_unit_samples", "derived_values", "replicate_seed"]

_SEED_MASK = (1 << 63) - 1


def replicate_seed(sweep_seed: int, design_point: int, replicate: int) -> int:
    """The line seed (``catenary.irregularity.seed``) of one replicate, 0 <= seed < 2**63.

    Two 32-bit words of ``numpy.random.SeedSequence([sweep_seed, design_point, replicate])``, the first
    one high, masked to 63 bits: a pure function of the three integers (each >= 0), so a replicate's
    seed does not depend on how the sweep is cut into batches, resumed or distributed, and different
    (design point, replicate) pairs get unrelated seeds (SeedSequence hashes its entropy).
    """
    hi, lo = np.random.SeedSequence([int(sweep_seed), int(design_point), int(replicate)]).generate_state(2, np.uint32)
    return ((int(hi) << 32) | int(lo)) & _SEED_MASK


def unit_samples(sampling: Sampling, d: int) -> np.ndarray:
    """``sampling.points`` points in [0, 1)^d of the sampling method, shape (points, d) (points =
    samples, for "saltelli" samples * (2d + 2), in Saltelli's order: per base point j the rows
    A_j, AB_j,1 .. AB_j,d, BA_j,1 .. BA_j,d, B_j)."""
    n, seed = sampling.samples, sampling.seed
    if sampling.method == "saltelli":
        return saltelli_unit_samples(n, d, seed, sampling.scramble)
    if sampling.method == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc

    def engine(cls, **kw):
        try:
            return cls(d, rng=np.random.default_rng(seed), **kw)
        except TypeError:  # scipy < 1.15
            return cls(d, seed=np.random.default_rng(seed), **kw)

    if sampling.method == "lhs":
        return engine(qmc.LatinHypercube).random(n)
    sobol = engine(qmc.Sobol, scramble=sampling.scramble)
    return sobol.random_base2(int(round(math.log2(n))))


def saltelli_unit_samples(n: int, d: int, seed: int, scramble: bool = True, second_order: bool = True) -> np.ndarray:
    """Saltelli's design on the unit hypercube [0, 1]^d with ``n`` base points (a power of 2), shape
    (n (2d + 2), d), or (n (d + 2), d) without the second-order rows: :func:`SALib.sample.sobol.sample`
    with ``calc_second_order=second_order`` and ``seed``. The same arguments always give the same matrix."""
    from SALib.sample import sobol as salib_sobol

    problem = {"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0.0, 1.0]] * d}
    return np.asarray(salib_sobol.sample(problem, n, calc_second_order=second_order, scramble=scramble, seed=seed),
                      float)


def _map_distribution(axis: Axis, u: np.ndarray) -> np.ndarray:
    """Values of ``axis``'s distribution at the unit samples ``u`` (inverse CDF)."""
    p = axis.params
    if axis.distribution == "uniform":
        return p["low"] + u * (p["high"] - p["low"])
    if axis.distribution == "loguniform":
        lo, hi = math.log(p["low"]), math.log(p["high"])
        return np.exp(lo + u * (hi - lo))
    from scipy import stats

    u = np.clip(u, 1e-12, 1 - 1e-12)  # an unscrambled Sobol' point at 0 would map to -inf
    mean, std = p["mean"], p["std"]
    if "low" in p or "high" in p:
        a = (p.get("low", -np.inf) - mean) / std
        b = (p.get("high", np.inf) - mean) / std
        return stats.truncnorm.ppf(u, a, b, loc=mean, scale=std)
    return stats.norm.ppf(u, loc=mean, scale=std)


def _factors(spec: SweepSpec) -> list[list[dict]]:
    """The factors of the grid: each a list of {path: value} rows."""
    factors: list[list[dict]] = []
    index: dict[str, int] = {}
    random_axes = [a for a in spec.axes if a.kind == "distribution"]
    for a in spec.axes:
        label = factor_label(a)
        if label in index:
            if label != "<sampling>":
                for row, v in zip(factors[index[label]], a.values):
                    row[a.path] = v
            continue
        index[label] = len(factors)
        if label == "<sampling>":
            u = unit_samples(spec.sampling, len(random_axes))
            cols = {r.path: _map_distribution(r, u[:, j]) for j, r in enumerate(random_axes)}
            factors.append([{p: float(c[k]) for p, c in cols.items()} for k in range(spec.sampling.points)])
        else:
            factors.append([{a.path: v} for v in a.values])
    return factors


def derived_values(spec: SweepSpec, row: dict) -> tuple[dict, Optional[str]]:
    """The derived parameters of one variant (path -> value, NaN after a failure) and the first error."""
    values = dict(spec.constants)
    values.update(row)
    out: dict = {}
    error = None
    for d in spec.derived:
        if error is not None:
            out[d.path] = math.nan
            continue
        try:
            v = d.formula.evaluate(values)
            if d.dtype == "int":
                if v != round(v):
                    raise FormulaError(f"formula {d.formula.text!r}: {v!r} is not an integer ({d.path} is one)")
                v = int(round(v))
        except FormulaError as e:
            error = f"{d.field} {d.path}: {e}"
            v = math.nan
        out[d.path] = v
        values[d.path] = v
    return out, error


def _with_replicates(spec: SweepSpec, points: list[dict]) -> list[dict]:
    """The rows of the design points ``points``, each repeated ``spec.replicates`` times with its
    ``design_point``, ``replicate`` and line seed (:data:`SEED_PATH`); the points as they are without replicates."""
    if spec.replicates is None:
        return points
    seed = spec.sampling.seed
    return [{**row, "design_point": p, "replicate": r, SEED_PATH: replicate_seed(seed, p, r)}
            for p, row in enumerate(points) for r in range(spec.replicates)]


def variants_table(spec: SweepSpec) -> pd.DataFrame:
    """The variants table: one row per variant, ``variant`` (0, 1, ...) and every varied parameter.

    Columns are ``variant``; with replicates ``design_point`` and ``replicate`` (int64); the axes'
    dotted paths in file order, then the derived parameters' (NaN where a formula failed for that
    variant: the run reports it as an invalid variant); with replicates :data:`SEED_PATH` (int64), the
    replicate's line seed. Float parameters are float64, integer ones int64 (nullable Int64 where a
    formula failed).
    """
    factors = _factors(spec)
    rows: list[dict] = []
    for combo in itertools.product(*factors):
        row: dict = {}
        for part in combo:
            row.update(part)
        rows.append(row)
    if not factors:
        rows = [{}]
    for row in rows:
        row.update(derived_values(spec, row)[0])
    rows = _with_replicates(spec, rows)
    cols = spec.parameters
    data = {"variant": np.arange(len(rows), dtype=np.int64)}
    for c in spec.id_columns:
        data[c] = np.asarray([r[c] for r in rows], dtype=np.int64)
    for c in cols:
        vals = [r[c] for r in rows]
        dtype = spec.dtype_of(c)
        if dtype == "float":
            data[c] = np.asarray(vals, dtype=np.float64)
        elif dtype == "int":
            if any(isinstance(v, float) and math.isnan(v) for v in vals):
                data[c] = pd.array([None if isinstance(v, float) else v for v in vals], dtype="Int64")
            else:
                data[c] = np.asarray(vals, dtype=np.int64)
        else:
            data[c] = pd.Series(vals, dtype=object)
    return pd.DataFrame(data)

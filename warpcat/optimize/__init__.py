"""Optimisation over a sweep file's random axes: ``warpcat optimize SPEC --out DIR [--device] [--resume]``.

* :mod:`warpcat.optimize.spec`: the ``[optimize]`` table (objective, direction, constraints, budget,
  population, seed, sigma0), :func:`parse_optimize`;
* :mod:`warpcat.optimize.loop`: CMA-ES (``cma``) on the unit cube with batched ask/tell and a
  rank penalty for infeasible designs, :func:`cma_loop` (no engine: test functions run it too);
* :mod:`warpcat.optimize.run`: :func:`run_optimize`, one engine batch per generation, stored as a
  sweep (``summary/`` parts with a ``generation`` column, ``variants.parquet``), ``best.json``,
  ``convergence.png``, resumable by replay.
"""
from warpcat.optimize.loop import Evaluation, cma_loop, penalised
from warpcat.optimize.run import BEST, CONVERGENCE, run_optimize
from warpcat.optimize.spec import Constraint, OptimizeSpec, parse_optimize

__all__ = ["run_optimize", "parse_optimize", "OptimizeSpec", "Constraint", "cma_loop", "penalised", "Evaluation",
           "BEST", "CONVERGENCE"]

"""The optimiser's loop: CMA-ES (:mod:`cma`) on the unit cube with batched ask/tell and a penalty for
infeasible designs. No engine here: :func:`cma_loop` calls an evaluator for each generation, so the
same loop runs warpcat batches (:mod:`warpcat.optimize.run`) and analytic test functions.

Determinism and resuming: CMA-ES draws its samples from numpy's global random state, which
``cma``'s ``seed`` option sets (``seed + 1``: cma reads 0 as "from the clock"). The loop saves and
restores that state around every call of the evaluator, so what the evaluator does (the engine,
other random numbers) does not change the next generation. The same seed, settings and evaluations
therefore give the same generations, and a run is resumed by replaying it: the generations already
evaluated are told again from their stored values (the evaluator returns them without running
anything, after checking that the replayed designs are the stored ones). numpy's global state is
put back as it was when the loop ends.

Constraints (the penalty): CMA-ES uses only the ranks of the fitness values within a generation.
A feasible design's fitness is its objective (negated when maximising); an infeasible one ranks
after every feasible design of its generation: worst feasible fitness + 1 + its total violation
(:func:`penalised`); a design that did not run (or whose objective is not finite) ranks last.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

__all__ = ["cma_loop", "penalised", "Evaluation", "FAILED_PENALTY"]

#: added to the worst feasible fitness for a design that did not run
FAILED_PENALTY = 1.0e12


@dataclass
class Evaluation:
    """What the evaluator returns for one generation of n designs.

    objective: (n,) float, the objective in its own sign (NaN where the design did not run)
    violation: (n,) float >= 0, the total constraint violation (0: feasible; NaN: did not run)
    """

    objective: np.ndarray
    violation: np.ndarray


def penalised(ev: Evaluation, sign: float) -> np.ndarray:
    """Fitness values to minimise, shape (n,): ``sign * objective`` for feasible designs, after them the
    infeasible ones ordered by violation, then the failed ones (see the module docstring)."""
    f = sign * np.asarray(ev.objective, float)
    v = np.asarray(ev.violation, float)
    ran = np.isfinite(f) & np.isfinite(v)
    feasible = ran & (v <= 0.0)
    worst = float(np.max(f[feasible])) if feasible.any() else (float(np.max(f[ran])) if ran.any() else 0.0)
    out = np.where(feasible, f, worst + 1.0 + np.where(ran, v, 0.0))
    return np.where(ran, out, worst + FAILED_PENALTY)


def cma_loop(evaluate: Callable[[int, np.ndarray], Evaluation], d: int, budget: int, population: int, seed: int,
             sign: float = 1.0, sigma0: float = 0.3, x0: Optional[np.ndarray] = None) -> list:
    """Run CMA-ES on [0, 1]^d; returns the generations [(U (population, d), Evaluation), ...].

    evaluate(generation, U): the Evaluation of the designs U (rows in [0, 1]^d) of a generation
    budget: evaluations: exactly budget // population generations (cma's own stopping criteria are not
        used: a flat generation, e.g. all infeasible, must not end the run)
    sign: +1 minimise the objective, -1 maximise it; sigma0: the initial step; x0: the start (default the centre)
    """
    import cma

    # cma refuses a one-dimensional problem ("not yet initialized (dimension needed)"): run it in two
    # dimensions and give the evaluator the first one only (the second is a free coordinate that CMA-ES
    # random-walks and that changes no fitness value).
    pad = 1 if int(d) == 1 else 0
    if pad and x0 is not None:
        x0 = np.append(np.asarray(x0, float), 0.5)
    outer = np.random.get_state()
    try:
        opts = {"bounds": [0.0, 1.0], "popsize": int(population), "seed": int(seed) + 1, "verbose": -9,
                "verb_log": 0, "verb_disp": 0}
        es = cma.CMAEvolutionStrategy(list(np.full(d + pad, 0.5) if x0 is None else x0), float(sigma0), opts)
        out = []
        for g in range(int(budget) // int(population)):
            U = np.asarray(es.ask(), float)
            state = np.random.get_state()
            ev = evaluate(g, U[:, :d])
            np.random.set_state(state)
            es.tell(list(U), list(penalised(ev, sign)))
            out.append((U[:, :d], ev))
        return out
    finally:
        np.random.set_state(outer)

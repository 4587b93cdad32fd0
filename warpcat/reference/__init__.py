"""Independent reference solvers for cross-checking the explicit Warp engine.

:mod:`warpcat.reference.newmark`: the implicit Newmark average-acceleration solver of the seed
paper (SciPy, CPU), for the same discrete model (docs/reference.md).
"""
from warpcat.reference.newmark import NewmarkModel, simulate_newmark

__all__ = ["NewmarkModel", "simulate_newmark"]

"""Command line: ``warpcat cases | schema | show | statics | run | plot | compare | sweep | validate | verify |
bench | report``.

* ``cases``: list the shipped cases (:mod:`warpcat.cli.cases`);
* ``schema [SECTION]``: the case-file reference, generated from the schema (:mod:`warpcat.cli.schema`);
* ``show CASE``: the resolved case, wave speeds, v/c, static elasticity, stable step (:mod:`warpcat.cli.show`);
* ``statics CASE``: static equilibrium and dropper lengths (:mod:`warpcat.cli.statics`);
* ``run CASE --out DIR``: simulate; the channels and statistics as Parquet (``--csv`` also CSV), the figures,
  the EN 50367 verdicts printed (:mod:`warpcat.cli.run`);
* ``plot CASE --out DIR``: simulate and plot contact force, uplift and head trajectory (:mod:`warpcat.cli.plot`);
* ``compare A B``: two runs, sweeps or a run and a validation JSON side by side (:mod:`warpcat.cli.compare`);
* ``sweep SPEC --out DIR``: a parametric sweep to a Parquet dataset (:mod:`warpcat.cli.sweep`);
* ``validate CASE``: the seed paper's comparisons, or ``--sensitivity`` (:mod:`warpcat.cli.validate`);
* ``verify``: verification against analytic solutions, or ``--convergence CASE`` (:mod:`warpcat.cli.verify`);
* ``bench``: throughput of the engine and its baselines (:mod:`warpcat.cli.bench`);
* ``report DIR --out REPORT_DIR``: figures and an HTML page of a sweep directory (:mod:`warpcat.cli.report`).

Each subcommand's module has ``add_parser(sub)`` and ``cmd_<name>(args)``; :mod:`warpcat.cli.main`
assembles the parser and runs one (:func:`main`, the console script ``warpcat`` and ``python -m
warpcat``). ``run``, ``plot``, ``statics``, ``validate`` and ``show`` take the what-ifs ``--set
PATH=VALUE`` and ``--spans N`` (:func:`warpcat.cli.common.case_from_args`). Bad input exits with code 2
and one message naming the file, the field, the value and what is allowed; a failed run or check (or
a file that could not be written) exits with 1, an interrupted one (Ctrl-C or SIGTERM) with 130. Every
output is checked before the work starts and is never silently replaced: an existing result needs
``--overwrite`` (:mod:`warpcat.io.outdir`; docs/outputs.md). No library module imports this package.
"""
from __future__ import annotations

from warpcat.cli.main import build_parser, main

__all__ = ["main", "build_parser"]

"""Performance measurement: ``warpcat bench`` (:mod:`warpcat.bench.run`) and its baselines."""

"""The bands of a ``validate --uncertainty --checkpoint DIR`` run that is still going (or was killed), from the
batches finished so far: an interim look, not the study's answer.

    python benchmarks/uncertainty_interim.py wuguang /work/runs/wg256/ck --samples 256 --batch 16

The arguments must be those of the run (case, --samples, --method, --seed, --rel-change, --batch, --device):
the checkpoint is opened as the run opens it, and refused when they differ. The runs not yet finished are
left out like unstable ones; the output says how many runs the bands hold. The rows of a Latin
hypercube are in random order, so a part of them is still a uniform random sample of every parameter, only
less evenly spread than the whole design.
"""
from __future__ import annotations

import argparse

import pandas as pd

import warpcat
from warpcat.uncertainty import (UncertaintyResult, bands_at, drawn_design, format_uncertainty,
                                 reference_targets)
from warpcat.uncertainty_checkpoint import Checkpoint, identity


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case")
    ap.add_argument("checkpoint")
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--method", default="lhs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rel-change", type=float, default=0.2)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--device", default="cpu")
    a = ap.parse_args()
    case = warpcat.load_case(a.case)
    params, unit, values = drawn_design(case, a.samples, a.method, a.rel_change, a.seed)
    targets = reference_targets(case)
    speeds = list(dict.fromkeys(t[0] for t in targets))
    store = Checkpoint.open(a.checkpoint, identity(case, params, values, speeds, a.batch, a.device, a.method,
                                                   a.seed))
    n_batches = -(-(len(values) + 1) // a.batch)  # the nominal run and the samples
    bands, unstable = [], {}
    for speed in speeds:
        parts = [store.load(speed, k) for k in range(n_batches)]
        done = [p for p in parts if p is not None]
        if not done or not (done[0]["run"] == -1).any():
            print(f"{speed:g} km/h: the first batch (with the nominal run) has not finished yet")
            continue
        table = pd.concat(done, ignore_index=True).sort_values(["run", "pantograph"], kind="stable")
        print(f"{speed:g} km/h: {len(done)} of {n_batches} batches finished, "
              f"{table['run'].nunique() - 1} of {len(values)} runs")
        speed_bands, unstable[speed] = bands_at(table, speed, targets, unit, [p.path for p in params], a.method,
                                                a.seed)
        bands += speed_bands
    res = UncertaintyResult(case.name, a.method, "ST" if a.method == "saltelli" else "rho^2", len(values), a.seed,
                            params, bands, unstable, [], store.summary())
    print("INTERIM: the bands of the finished batches only")
    print(format_uncertainty(res))
    if bands:
        print(f"runs in the bands: {min(b.n for b in bands)} to {max(b.n for b in bands)} of {len(values)}")


if __name__ == "__main__":
    main()

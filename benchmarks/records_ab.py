"""The records of two package versions compared bit for bit on the CPU (a refactor changes no result).

A set of small runs (benchmark-55m float32/float64 with two tensions or speeds, wuguang stitched
and hinged, with a stiff stitch wire (the block layout's node-slot scheme), en50318-2002, two
pantographs with friction), every layout; run it with the old package to save the records, then
with the new one to compare:

    PYTHONPATH=BASE python benchmarks/records_ab.py --save old.npz
    PYTHONPATH=.    python benchmarks/records_ab.py --compare old.npz

prints SAME or DIFF (with the largest difference of each differing channel) per case and layout,
and exits with 1 if any differs.
"""
import argparse
import sys

import numpy as np

import warpcat

CHANNELS = ("contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m", "slack_droppers",
            "dropper_slack_time_s", "dropper_slack_events", "status", "failure_node", "failure_time_s")
LAYOUTS = ("variant", "chain", "gather", "block")


def short(name, **over):
    return warpcat.load_case(name).with_overrides({"catenary.spans": 3, "evaluation.analysis_spans": [2, 2],
                                                   "scenario.element_length_m": 0.5, **over})


def configs() -> dict:
    four = {"catenary.spans": 4, "evaluation.analysis_spans": [2, 3]}
    f64 = {"scenario.precision": "float64"}
    return {
        "b55_f64": [short("benchmark-55m", **f64),
                    short("benchmark-55m", **f64, **{"catenary.contact_wire.tension_N": 20000.0})],
        "b55_f32": [short("benchmark-55m"), short("benchmark-55m", **{"scenario.speed_kmh": 320.0})],
        "wg_f64": [short("wuguang", **f64, **four)],
        "wg_f32_stiff_stitch": [short("wuguang", **four, **{"catenary.stitch_wire.EI_N_m2": 10.0})],
        "en_f32": [short("en50318-2002", **four)],
        "b55_2p_fric_f64": [short("benchmark-55m", **f64, **{"scenario.pantographs": 2,
                                                            "scenario.pantograph_spacing_m": 20.0,
                                                            "pantograph.friction_N": [0.5, 3.5, 3.5]})],
    }


def records() -> dict:
    out = {}
    for name, cases in configs().items():
        for layout in LAYOUTS:
            r = warpcat.simulate(cases, layout=layout)
            for k in CHANNELS:
                out[f"{name}/{layout}/{k}"] = np.asarray(getattr(r, k))
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--save", metavar="FILE", help="write this package's records (npz)")
    mode.add_argument("--compare", metavar="FILE", help="compare this package's records with FILE")
    args = ap.parse_args()
    new = records()
    if args.save:
        np.savez(args.save, **new)
        return 0
    old = np.load(args.compare)
    bad = 0
    for key in sorted({k.rsplit("/", 1)[0] for k in new}):
        diffs = []
        for k in CHANNELS:
            a, b = old[f"{key}/{k}"], new[f"{key}/{k}"]
            if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                d = np.nanmax(np.abs(a.astype(float) - b.astype(float))) if a.shape == b.shape else "shape"
                diffs.append(f"{k}: {d}")
        print(key, "SAME" if not diffs else "DIFF " + ", ".join(diffs), flush=True)
        bad += bool(diffs)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

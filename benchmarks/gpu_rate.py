"""The block layout's rate on a GPU, for side-by-side comparisons of two versions of the package.

Prints one JSON line per setting: runs/s of full benchmark-55m runs, extrapolated from ``--steps``
steps of ``--variants`` variants sharing one line and with a line each. Run it once per version
in one call on the lent machine, alternating, e.g. with a copy of the last commit's package in
BASE (``git archive HEAD warpcat | tar -x -C BASE``):

    for i in 1 2; do PYTHONPATH=BASE python benchmarks/gpu_rate.py --tag base
                     PYTHONPATH=. python benchmarks/gpu_rate.py --tag new; done

It works with both forms of the layout settings: a :class:`warpcat.engine.LayoutOptions` (this
package) and the module globals ``BLOCK_DIM``/``BLOCK_FAST_MATH`` of ``warpcat.engine`` (packages
before the options object).
"""
import argparse
import json

import warpcat.engine as eng
from warpcat.bench.run import measure_steps

ap = argparse.ArgumentParser()
ap.add_argument("--tag", default="")
ap.add_argument("--variants", type=int, default=528)
ap.add_argument("--steps", type=int, default=300)
ap.add_argument("--block-dims", default="384", help="threads per block, e.g. 384 or 384,512")
ap.add_argument("--fast-math", default="1", help="0, 1 or 0,1")
ap.add_argument("--device", default="cuda:0")
args = ap.parse_args()
has_options = hasattr(eng, "LayoutOptions")
(eng.init_warp if has_options else eng._init_warp)()
for fm in args.fast_math.split(","):
    for bd in args.block_dims.split(","):
        kw = {}
        if has_options:
            kw["options"] = eng.LayoutOptions(block_dim=int(bd), block_fast_math=fm == "1")
        else:
            eng.BLOCK_FAST_MATH, eng.BLOCK_DIM = fm == "1", int(bd)
        for share in (True, False):
            m = measure_steps("batch", {}, args.variants, args.steps, args.device, layout="block", share_lines=share,
                              **kw)
            print(json.dumps(dict(tag=args.tag, package=eng.__file__, fast_math=fm == "1", block_dim=int(bd),
                                  share_lines=share, variants=args.variants, runs_per_s=round(m.runs_per_s, 3))),
                  flush=True)

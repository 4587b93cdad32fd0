"""Registers and spills of the block layout's node-slot kernel per block size, without a GPU (issue 6).

Warp compiles the kernel to PTX for sm_90 with its own NVRTC (no GPU needed); ``ptxas -v`` then
reports registers per thread and spill stores/loads. ptxas comes with the CUDA toolkit or the
``nvidia-cuda-nvcc`` wheel (``pip download nvidia-cuda-nvcc --no-deps`` and unzip it); pass its
path with --ptxas or $PTXAS.

    python benchmarks/block_registers.py --ptxas PATH/bin/ptxas [--block-dims 256,384,512,1024] [--fast-math 0]

The kernel is the node-slot scheme's (:func:`warpcat.kernels.block_node.make_node_slot_kernel`, all
parts of the step) for benchmark-55m's line (4402 nodes, one pantograph, 3 + 3 node slots), float32,
without CUDA fast math unless ``--fast-math 1``.
"""
import argparse
import glob
import os
import subprocess
import sys
import tempfile

import warp as wp

from warpcat.engine import init_warp
from warpcat.kernels.block_node import make_node_slot_kernel
from warpcat.kernels.parts import BlockParts

ap = argparse.ArgumentParser()
ap.add_argument("--ptxas", default=os.environ.get("PTXAS", "ptxas"))
ap.add_argument("--block-dims", default="256,384,512,1024")
ap.add_argument("--nodes", type=int, default=4402)
ap.add_argument("--fast-math", default="0", help="1: CUDA fast math (the engine's default on a GPU), 0: without")
args = ap.parse_args()
init_warp()

for bd in [int(x) for x in args.block_dims.split(",")]:
    k = make_node_slot_kernel(args.nodes, 1, "float32", bd, 3, 3, args.fast_math == "1", BlockParts())
    with tempfile.TemporaryDirectory() as out:
        wp.compile_aot_module(k.module, arch=90, module_dir=out, use_ptx=True)
        ptx = glob.glob(out + "/*.ptx")[0]
        text = open(ptx).read().rstrip("\x00")  # Warp writes a terminating NUL, which ptxas refuses
        open(ptx, "w").write(text)
        try:
            r = subprocess.run([args.ptxas, "-arch=sm_90", "-v", ptx, "-o", os.devnull], capture_output=True, text=True)
        except FileNotFoundError:
            sys.exit(f"--ptxas {args.ptxas}: not found (see the docstring)")
    info = [line.split(":", 1)[-1].strip() for line in r.stderr.splitlines() if "spill" in line or "registers" in line]
    print(f"block_dim {bd:5d}: " + " | ".join(info) if info else r.stderr.strip())

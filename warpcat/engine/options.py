"""The settings of the kernel layouts, in one explicit object; the environment is read here only.

:class:`LayoutOptions` carries the CPU threads, the block layout's block size, arithmetic and
prefetching, its parts (for benchmarks) and the chain layout's block width and lag. None of them
changes a result except ``block_fast_math`` (CUDA's approximate division and square root, on a GPU
only: contact force within 0.01 N of the CPU's) and ``block_parts`` (a diagnostic that switches
physics off). :meth:`LayoutOptions.from_environment` reads ``WARPCAT_CPU_THREADS``,
``WARPCAT_BLOCK_DIM`` and ``WARPCAT_BLOCK_FAST_MATH``.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Mapping, Optional

from warpcat.errors import InputError
from warpcat.kernels.parts import BlockParts

#: threads per block of the block layout: the fastest of those measured from 256 to 1024 for one
#: line on an H100 (element-once scheme, fast math; docs/performance.md)
BLOCK_DIM = 384
#: CUDA fast math in the block kernels on a GPU: 1.04-1.15x the rate, contact force within 0.01 N of
#: the CPU's (docs/performance.md)
BLOCK_FAST_MATH = True
#: element-once scheme: each round issues the next round's loads (benchmarks/gpu_block.py)
BLOCK_PREFETCH = True
#: the block layout's schemes: "element" (each bar and triplet once per step) where the line fits
#: it, else "node" (every node computes the elements it touches); "auto" picks so
BLOCK_SCHEMES = ("auto", "element", "node")
ENV_CPU_THREADS = "WARPCAT_CPU_THREADS"
ENV_BLOCK_DIM = "WARPCAT_BLOCK_DIM"
ENV_BLOCK_FAST_MATH = "WARPCAT_BLOCK_FAST_MATH"


@dataclass(frozen=True)
class LayoutOptions:
    """Settings of the layouts (none of them changes a result except as noted).

    cpu_threads: CPU threads over the variants of a batch, None: the cores this process may use
    block_dim: threads per block of the block layout (a multiple of 32 from 32 to 1024)
    block_fast_math: CUDA fast math in the block kernels (GPU only; changes results by rounding)
    block_prefetch: the element-once scheme issues each round's loads a round ahead
    block_scheme: "auto", "element" or "node" (see :data:`BLOCK_SCHEMES`)
    block_parts: parts of the block step (benchmarks only; :class:`BlockParts`)
    chain_width: nodes per SIMD block of the chain layout (0: 16 in float32, 8 in float64)
    chain_lag: blocks by which the chain layout's update pass follows its element pass (0: default)
    """

    cpu_threads: Optional[int] = None
    block_dim: int = BLOCK_DIM
    block_fast_math: bool = BLOCK_FAST_MATH
    block_prefetch: bool = BLOCK_PREFETCH
    block_scheme: str = "auto"
    block_parts: BlockParts = field(default_factory=BlockParts)
    chain_width: int = 0
    chain_lag: int = 0

    def __post_init__(self):
        def bad(name, allowed):
            raise InputError("<api>", f"options.{name}", getattr(self, name), allowed)

        if self.cpu_threads is not None and (not _is_int(self.cpu_threads) or self.cpu_threads < 1):
            bad("cpu_threads", "None or an integer >= 1")
        if not _is_int(self.block_dim) or not 32 <= self.block_dim <= 1024 or self.block_dim % 32:
            bad("block_dim", "a multiple of 32 from 32 to 1024")
        for name in ("block_fast_math", "block_prefetch"):
            if not isinstance(getattr(self, name), bool):
                bad(name, "True or False")
        if self.block_scheme not in BLOCK_SCHEMES:
            bad("block_scheme", f"one of {', '.join(BLOCK_SCHEMES)}")
        if not isinstance(self.block_parts, BlockParts):
            bad("block_parts", "a BlockParts")
        if not _is_int(self.chain_width) or self.chain_width < 0:
            bad("chain_width", "0 (the default) or a positive integer")
        if not _is_int(self.chain_lag) or self.chain_lag < 0:
            bad("chain_lag", "0 (the default) or a positive integer")

    def replace(self, **changes) -> "LayoutOptions":
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_environment(cls, environ: Optional[Mapping[str, str]] = None, **overrides) -> "LayoutOptions":
        """The defaults, with ``WARPCAT_CPU_THREADS`` (an integer >= 1), ``WARPCAT_BLOCK_DIM`` (a
        multiple of 32 from 32 to 1024) and ``WARPCAT_BLOCK_FAST_MATH`` (1 or 0) where set (an
        empty value counts as unset); ``overrides`` win over both. A value that is not one of the
        allowed ones is an InputError naming the variable."""
        env = os.environ if environ is None else environ
        values = {}
        text = env.get(ENV_CPU_THREADS, "")
        if text:
            try:
                n = int(text)
            except ValueError:
                n = 0
            if n < 1:
                raise InputError("<environment>", ENV_CPU_THREADS, text, "an integer >= 1")
            values["cpu_threads"] = n
        text = env.get(ENV_BLOCK_DIM, "")
        if text:
            n = int(text) if text.isdigit() else 0
            if n < 32 or n > 1024 or n % 32:
                raise InputError("<environment>", ENV_BLOCK_DIM, text, "a multiple of 32 from 32 to 1024")
            values["block_dim"] = n
        text = env.get(ENV_BLOCK_FAST_MATH, "")
        if text:
            if text not in ("0", "1"):
                raise InputError("<environment>", ENV_BLOCK_FAST_MATH, text, "1 (on) or 0 (off)")
            values["block_fast_math"] = text == "1"
        values.update(overrides)
        return cls(**values)


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def usable_cores() -> int:
    """The CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)

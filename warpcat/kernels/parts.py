"""The parts of the block kernels' step, as compile-time flags of their factories (``wp.static``)."""
from dataclasses import dataclass


@dataclass(frozen=True)
class BlockParts:
    """Parts of the block kernels' step, all on for a simulation: a benchmark switches some off to
    see where a step's time goes (benchmarks/gpu_block_parts.py); the records are then wrong by
    construction.

    pantograph: lane 0 advances the pantographs; bars, bends: the bars and bending triplets are
    computed; frozen: every node's force is scaled by 1e-30 before it moves the node (everything
    is still computed, the line stays at rest); cached: every round of the element-once scheme
    loads the records of its first round (they stay in L1), so the streaming of the line's records
    is left out."""

    pantograph: bool = True
    bars: bool = True
    bends: bool = True
    frozen: bool = False
    cached: bool = False

    @property
    def complete(self) -> bool:
        return self == BlockParts()

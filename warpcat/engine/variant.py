"""The variant-loop layout's stepper (:mod:`warpcat.kernels.variant`): one thread per variant."""
from __future__ import annotations

from typing import Optional

import warp as wp

from warpcat.engine.stepper import Stepper
from warpcat.kernels.variant import make_variant_kernel


class VariantStepper(Stepper):
    """The variant loop: the reference layout, and the CPU layout for meshes without wire chains."""

    name = "variant"
    splits_variants = True

    def __init__(self, batch, options):
        super().__init__(batch, options)
        self.kernel = make_variant_kernel(batch.precision)

    def kernels(self) -> list:
        return [self.kernel]

    def advance(self, step0: int, n_steps: int, v0: int = 0, count: Optional[int] = None) -> None:
        count = len(self.batch.systems) - v0 if count is None else count
        inputs = self.arguments(self.kernel, step0, n_steps, v0)
        wp.launch(self.kernel, dim=count, inputs=inputs, device=self.batch.device)

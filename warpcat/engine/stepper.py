"""The small protocol every kernel layout implements (its registry is :mod:`warpcat.engine.layouts`)."""
from __future__ import annotations

from typing import ClassVar, Optional, Sequence

import warp as wp

from warpcat.engine.batch import Batch
from warpcat.engine.bind import kernel_arguments, named_values
from warpcat.engine.options import LayoutOptions
from warpcat.errors import InputError
from warpcat.model.system import System


class Stepper:
    """Advances a :class:`warpcat.engine.batch.Batch` with one layout's kernels.

    A subclass sets ``name`` and ``splits_variants`` (True: ``advance`` of disjoint variant
    ranges may run on several CPU threads at once), says in :meth:`unfit` why it cannot hold a
    batch, builds its own arrays (if any) in ``__init__``, and launches its kernels in
    :meth:`advance`. It reads and writes the batch's state and records only, so steppers of
    different layouts can take over from one another between launches."""

    name: ClassVar[str] = ""
    splits_variants: ClassVar[bool] = False

    def __init__(self, batch: Batch, options: LayoutOptions):
        reason = self.unfit(batch.systems, batch.device, options)
        if reason is not None:
            raise InputError("<api>", "layout", self.name, reason)
        self.batch = batch
        self.options = options

    @classmethod
    def unfit(cls, systems: Sequence[System], device: str, options: LayoutOptions) -> Optional[str]:
        """Why this layout cannot advance a batch of ``systems`` on ``device`` (what it would
        need), or None."""
        return None

    def kernels(self) -> list:
        """The kernels :meth:`advance` launches (compiled or loaded ahead with :meth:`load`)."""
        raise NotImplementedError

    def advance(self, step0: int, n_steps: int, v0: int = 0, count: Optional[int] = None) -> None:
        """Advance variants v0 .. v0 + count - 1 (default: all) by ``n_steps`` steps from ``step0``."""
        raise NotImplementedError

    def load(self) -> None:
        """Compile (or load from Warp's kernel cache) this layout's kernels for the batch's device."""
        for k in self.kernels():
            wp.load_module(k.module, device=self.batch.device)

    def launch_table(self, step0: int = 0, n_steps: int = 0, v0: int = 0) -> dict:
        """Name -> value of everything this layout's kernels may take for a launch from ``step0``:
        the batch's containers, the layout's own (:meth:`own_containers`) and the launch values
        (:meth:`launch_values`). :meth:`advance` binds its kernels' arguments from it."""
        b = self.batch
        return named_values(b.topology, b.line, b.variant, b.schedule, b.state, b.records, *self.own_containers(),
                            **self.launch_values(step0, n_steps, v0))

    def own_containers(self) -> tuple:
        """The layout's own typed containers (packed records, lanes, scratch), if any."""
        return ()

    def launch_values(self, step0: int = 0, n_steps: int = 0, v0: int = 0) -> dict:
        """The scalar launch values every layout's kernels may take."""
        b = self.batch
        return dict(n_panto=b.n_panto, n_stage=b.n_stage, n_wire=b.n_wire, step0=int(step0), n_steps=int(n_steps),
                    steps_per_sample=b.steps_per_sample, v0=int(v0))

    def arguments(self, kernel, step0: int = 0, n_steps: int = 0, v0: int = 0) -> list:
        """The inputs of ``kernel`` for a launch, bound by name from :meth:`launch_table`."""
        return kernel_arguments(kernel, self.launch_table(step0, n_steps, v0))

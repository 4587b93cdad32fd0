"""The kernel layouts: their registry, the default choice per device, and running a batch to its end.

| layout  | threads                                        | default on                                 |
|---------|------------------------------------------------|--------------------------------------------|
| variant | one per variant, one element at a time         | CPU, meshes without wire chains; the tests' reference |
| chain   | one per variant, the wires W nodes at a time (SIMD lanes) | CPU                             |
| gather  | one per (variant, node), two launches per step | GPU: float64, lines too large for a block  |
| block   | one thread block per variant, state in shared memory | GPU, float32                         |

docs/performance.md gives the workload where each is the fastest.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Optional, Sequence

import numpy as np
import warp as wp

from warpcat.engine.batch import Batch
from warpcat.engine.block import BlockStepper
from warpcat.engine.chain import ChainStepper
from warpcat.engine.gather import GatherStepper
from warpcat.engine.options import LayoutOptions, usable_cores
from warpcat.engine.stepper import Stepper
from warpcat.engine.variant import VariantStepper
from warpcat.errors import InputError
from warpcat.model.system import System

#: the layouts by name
LAYOUTS: dict[str, type[Stepper]] = {s.name: s for s in (VariantStepper, ChainStepper, GatherStepper, BlockStepper)}

#: chunk of steps per launch (a progress report and a Python-side check between chunks)
CHUNK_STEPS = 4000


def layout_choice(systems: Sequence[System], device: str, options: Optional[LayoutOptions] = None) -> tuple[str, str]:
    """The layout a batch of ``systems`` runs with on ``device`` unless asked, and a note ("" if none)
    when it is not the device's usual one because that one cannot hold the batch: on the CPU the chain
    layout (SIMD along the wires) where the mesh has its structure, else the variant loop; on a GPU
    the block layout for float32 lines that it can hold (its speed and agreement are measured in
    float32), else the gather layout (float64 runs there by design, without a note)."""
    options = options or LayoutOptions()
    if wp.get_device(device).is_cpu:
        why = ChainStepper.unfit(systems, device, options)
        return ("chain", "") if why is None else ("variant", f'layout "variant": the chain layout needs {why}')
    if systems[0].case.scenario.precision != "float32":
        return "gather", ""
    why = BlockStepper.unfit(systems, device, options)
    return ("block", "") if why is None else ("gather", f'layout "gather": the block layout needs {why}')


def default_layout(systems: Sequence[System], device: str, options: Optional[LayoutOptions] = None) -> str:
    """The layout of :func:`layout_choice`."""
    return layout_choice(systems, device, options)[0]


def make_stepper(batch: Batch, layout: Optional[str] = None, options: Optional[LayoutOptions] = None) -> Stepper:
    """The stepper of ``layout`` (default: :func:`default_layout`) for ``batch``; an InputError
    names the layout and what it needs when it cannot hold the batch."""
    options = options or LayoutOptions()
    name = layout or default_layout(batch.systems, batch.device, options)
    if name not in LAYOUTS:
        raise InputError("<api>", "layout", name, f"one of {', '.join(LAYOUTS)}")
    return LAYOUTS[name](batch, options)


def advance_steps(stepper: Stepper, step0: int, n_steps: int, threads: Optional[int] = None,
                  pool: Optional[ThreadPoolExecutor] = None) -> None:
    """Advance every variant of the stepper's batch by ``n_steps`` steps from ``step0``.

    On the CPU, a layout that splits variants runs ``threads`` ranges of them (default:
    ``options.cpu_threads``, else the usable cores; at most one per variant) from Python threads: a
    Warp CPU launch runs one thread per variant in sequence, inside a ctypes call that releases the
    GIL, so launches of disjoint variant ranges run on several cores at once. Variants are
    independent: the split changes no result. ``pool``: threads to reuse (else made here)."""
    V = len(stepper.batch.systems)
    threads = threads or stepper.options.cpu_threads or usable_cores()
    threads = max(1, min(threads, V))
    if threads == 1 or not (stepper.splits_variants and wp.get_device(stepper.batch.device).is_cpu):
        stepper.advance(step0, n_steps)
        return
    bounds = np.linspace(0, V, threads + 1).round().astype(int)
    own = pool is None
    pool = ThreadPoolExecutor(max_workers=threads) if own else pool
    try:
        futures = [pool.submit(stepper.advance, step0, n_steps, int(a), int(b - a))
                   for a, b in zip(bounds[:-1], bounds[1:])]
        for f in futures:
            f.result()
    finally:
        if own:
            pool.shutdown()


def run_to_end(stepper: Stepper, chunk_steps: int = CHUNK_STEPS,
               progress: Optional[Callable[[int, int], None]] = None) -> None:
    """Advance the stepper's batch to its end in chunks of :func:`advance_steps`;
    ``progress(done, total)`` after each chunk."""
    batch = stepper.batch
    threads = max(1, min(stepper.options.cpu_threads or usable_cores(), len(batch.systems)))
    done = 0
    chunk_steps += chunk_steps % 2  # the gather layout advances in pairs of steps
    with ThreadPoolExecutor(max_workers=threads) as pool:  # one pool for all chunks
        while done < batch.n_steps:
            n = min(chunk_steps, batch.n_steps - done)
            advance_steps(stepper, done, n, threads, pool)
            done += n
            if progress is not None:
                wp.synchronize_device(batch.device)
                progress(done, batch.n_steps)
    wp.synchronize_device(batch.device)

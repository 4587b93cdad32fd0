"""Run batches of variants on a Warp device and collect the recorded channels.

``simulate(cases, speed_kmh, device)``: the systems of every variant (statics, arrays), one
:class:`~warpcat.engine.batch.Batch` for their topology, advanced to its end by a layout's
stepper (:mod:`warpcat.engine.layouts`), and a :class:`warpcat.result.Result`.

Modules: ``options`` (the layouts' settings, the environment), ``batch`` (device arrays),
``arrays`` (schedule, state, records), ``bind`` (kernel arguments by name), ``stepper`` (the
protocol), ``layouts`` (the registry, the default layout, the run loop) and one stepper module per
layout (``variant``, ``chain``, ``gather``, ``block``).
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from typing import Callable, Iterable, Optional, Union

import numpy as np
import warp as wp

from warpcat.engine.batch import Batch
from warpcat.engine.layouts import LAYOUTS, advance_steps, default_layout, layout_choice, make_stepper, run_to_end
from warpcat.engine.options import LayoutOptions
from warpcat.errors import InputError
from warpcat.model.system import build_systems
from warpcat.result import Result
from warpcat.spec.case import Case

__all__ = ["simulate", "Batch", "LayoutOptions", "LAYOUTS", "SOLVERS", "default_layout", "layout_choice",
           "make_stepper",
           "advance_steps", "run_to_end", "init_warp", "check_device"]

SOLVERS = ("explicit", "newmark")


#: The line Warp's native library writes to stderr when a machine has no NVIDIA driver.
_NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"


def _wants_cuda(device: Optional[str]) -> bool:
    """Whether ``device`` names a CUDA device ("cuda", "cuda:N"), the only case the driver matters."""
    return isinstance(device, str) and device.strip().lower().startswith("cuda")


def _without_driver_warning(fn: Callable[[], None]) -> None:
    """Call ``fn`` with the process's stderr (file descriptor 2, where Warp's C++ code prints)
    captured; pass everything on to stderr except the no-CUDA-driver line."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no real stderr descriptor: nothing to filter
        fn()
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            fn()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", errors="replace")
    rest = "".join(line for line in text.splitlines(keepends=True) if _NO_DRIVER not in line)
    if rest:
        sys.stderr.write(rest)
        sys.stderr.flush()


def init_warp(device: Optional[str] = None) -> None:
    """Initialise Warp without its start-up banner or module-load lines on stdout.

    device: the device the caller will use. Unless it is a CUDA device, Warp's "Could not find or
    load the NVIDIA CUDA driver" warning of a machine without a GPU is not shown (a CPU run does not
    need the driver); for a CUDA device it is, and :func:`check_device` then refuses the device
    with a message that names the missing driver.
    """
    if hasattr(wp, "LOG_WARNING"):  # Warp >= 1.19
        wp.config.log_level = wp.LOG_WARNING
    else:
        wp.config.quiet = True
    if _wants_cuda(device):
        wp.init()
    else:
        _without_driver_warning(wp.init)


def check_device(device: str) -> str:
    """The Warp device name of ``device``, or an InputError naming the argument and the devices."""
    try:
        return str(wp.get_device(device))
    except Exception:
        n_cuda = wp.get_cuda_device_count()
        allowed = ["cpu"] + [f"cuda:{i}" for i in range(n_cuda)]
        why = ""
        if _wants_cuda(device) and n_cuda == 0:
            why = " (this machine has no usable CUDA device: Warp could not find or load the NVIDIA CUDA driver)"
        raise InputError("<api>", "device", device, f"one of {', '.join(allowed)}{why}") from None


def _as_cases(cases_or_case, speed_kmh) -> list[Case]:
    cases = [cases_or_case] if isinstance(cases_or_case, Case) else list(cases_or_case)
    if not cases:
        raise InputError("<api>", "cases", cases, "at least one case")
    if speed_kmh is None:
        return cases
    speeds = np.broadcast_to(np.asarray(speed_kmh, float), (len(cases),))
    out = []
    for c, v in zip(cases, speeds):
        out.append(c.with_overrides({"scenario.speed_kmh": float(v)}) if v != c.scenario.speed_kmh else c)
    return out


def simulate(cases_or_case: Union[Case, Iterable[Case]], speed_kmh=None, device: str = "cpu",
             progress: Optional[Callable[[int, int], None]] = None, solver: str = "explicit",
             threads: Optional[int] = None, layout: Optional[str] = None,
             options: Optional[LayoutOptions] = None) -> Result:
    """Simulate one case or a batch of cases; returns a :class:`Result`.

    cases_or_case: a Case or a list of Cases (the variants)
    speed_kmh: speed [km/h] for all variants (scalar) or per variant; None keeps each case's own
    device: "cpu" or "cuda:N"
    solver: "explicit" (this engine, Warp) or "newmark" (the implicit reference solver of
    :mod:`warpcat.reference`, SciPy on the CPU; ``device`` must then be "cpu")
    threads: CPU threads over the variants (default: ``options.cpu_threads``); results do not depend on it
    layout: "chain" or "variant" (CPU), "gather" or "block" (GPUs); default :func:`default_layout`
    options: the layouts' settings (default: :meth:`LayoutOptions.from_environment`)
    Variants of one topology run as one batch (an InputError for several); the Result keeps the
    input order.
    """
    if solver not in SOLVERS:
        raise InputError("<api>", "solver", solver, f"one of {', '.join(SOLVERS)}")
    if solver == "newmark":
        from warpcat.reference.newmark import simulate_newmark

        if device != "cpu":
            raise InputError("<api>", "device", device, '"cpu" (the Newmark reference solver runs on the CPU)')
        return simulate_newmark(_as_cases(cases_or_case, speed_kmh), progress=progress)
    init_warp(device)
    device = check_device(device)
    options = options or LayoutOptions.from_environment()
    if threads is not None:
        options = options.replace(cpu_threads=threads)
    cases = _as_cases(cases_or_case, speed_kmh)
    timings = {}
    t0 = time.perf_counter()
    systems = build_systems(cases)
    timings["statics_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch = Batch(systems, device)
    note = ""
    if layout is None:
        layout, note = layout_choice(systems, device, options)
    stepper = make_stepper(batch, layout, options)
    timings["setup_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_to_end(stepper, progress=progress)
    timings["dynamics_s"] = time.perf_counter() - t0
    result = Result.from_batch(batch, timings)
    result.layout, result.layout_note = stepper.name, note
    return result

"""Kernel arguments bound by name from typed containers, not by hand-written positional lists.

Every kernel argument is named after a field of one of the containers of a batch
(:mod:`warpcat.model.arrays`, :mod:`warpcat.engine.arrays`, a layout's own container) or after a
launch value (``step0``, ``n_steps``, ...); :func:`kernel_arguments` looks each one up, in the
kernel's own order, from ``kernel.adj.args``.
"""
from __future__ import annotations

import dataclasses
from typing import Any


class BindError(TypeError):
    """A kernel argument that no container or launch value provides (a programming error)."""


def named_values(*sources: Any, **values: Any) -> dict:
    """Field name -> value over ``sources`` (dataclass instances; None is skipped) and ``values``.
    A name given twice is a BindError: a kernel argument must have one meaning."""
    table: dict = {}
    for src in sources:
        if src is None:
            continue
        for f in dataclasses.fields(src):
            if f.metadata.get("host_only"):
                continue
            if f.name in table:
                raise BindError(f"{f.name!r} is a field of two containers ({type(src).__name__} and another)")
            table[f.name] = getattr(src, f.name)
    for name, value in values.items():
        if name in table:
            raise BindError(f"{name!r} is both a container field and a launch value")
        table[name] = value
    return table


def kernel_arguments(kernel, table: dict) -> list:
    """The inputs of ``kernel`` in its argument order, each looked up by name in ``table``
    (:func:`named_values`); a BindError names the kernel and every argument it cannot find."""
    names = [a.label for a in kernel.adj.args]
    missing = [n for n in names if n not in table]
    if missing:
        raise BindError(f"kernel {kernel.key}: no value for argument(s) {', '.join(missing)}")
    return [table[n] for n in names]

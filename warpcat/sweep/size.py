"""The size of a sweep's output: the variant count and the estimated time series, against the limits
of ``[output]`` (``max_variants``, ``max_timeseries_mb``).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from warpcat.errors import InputError
from warpcat.sweep.design import variants_table
from warpcat.sweep.parameters import split_index
from warpcat.sweep.sweepspec import SweepSpec

__all__ = ["estimate_timeseries_mb", "check_output_size"]

_DURATION_PATHS = ("scenario.speed_kmh", "catenary.spans", "catenary.span_length_m", "scenario.pantographs",
                   "scenario.pantograph_spacing_m")


def estimate_timeseries_mb(spec: SweepSpec) -> float:
    """Estimated size of the time-series output [MB] (uncompressed, float32 columns).

    Rows = sum over the variants of pantographs * run duration * ``output.timeseries_rate_hz``, the
    duration (line length + spacing of the pantographs, over the speed) from each variant's own values
    where the axes or derived parameters set them (speed, spans, span lengths, pantographs, spacing)."""
    case = spec.base_case
    sc, cat = case.scenario, case.catenary
    base = {"scenario.speed_kmh": sc.speed_kmh, "catenary.spans": cat.spans,
            "catenary.span_length_m": list(cat.span_lengths_m), "scenario.pantographs": sc.pantographs,
            "scenario.pantograph_spacing_m": sc.pantograph_spacing_m}
    varied = [p for p in spec.parameters if split_index(p)[0] in _DURATION_PATHS]
    if varied:
        rows = variants_table(spec)[varied].to_dict("records")
    else:
        rows = [{}]
    total = 0.0
    for row in rows:
        values = dict(base)
        lists: dict = {}
        for path, v in row.items():
            b, idx = split_index(path)
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            if idx is None:
                values[b] = v
            else:
                lists.setdefault(b, list(values[b]) if isinstance(values[b], list) else [values[b]] * cat.spans)
                if idx < len(lists[b]):
                    lists[b][idx] = v
        values.update(lists)
        lengths = values["catenary.span_length_m"]
        spans = int(values["catenary.spans"])
        if isinstance(lengths, (list, tuple)):
            line = float(sum(lengths)) if len(lengths) == spans else float(np.mean(lengths)) * spans
        else:
            line = float(lengths) * spans
        panto = int(values["scenario.pantographs"])
        speed = float(values["scenario.speed_kmh"])
        if speed <= 0:
            continue
        duration = (line + (panto - 1) * float(values["scenario.pantograph_spacing_m"])) / (speed / 3.6)
        total += panto * duration * spec.output.timeseries_rate_hz
    n_rows = total * (spec.n_variants / len(rows))
    return n_rows * 9 * 4 / 1e6


def check_output_size(spec: SweepSpec, timeseries: bool, src: Optional[str] = None) -> None:
    """InputError (file ``src``, default the sweep file) if the design has more variants than
    ``output.max_variants`` or, with ``timeseries``, more estimated time series than ``output.max_timeseries_mb``."""
    src = src or spec.source
    n = spec.n_variants
    if n > spec.output.max_variants:
        raise InputError(src, "axes", f"{n} variants",
                         f"at most output.max_variants = {spec.output.max_variants} variants; reduce the axes or raise "
                         "output.max_variants")
    if timeseries:
        mb = estimate_timeseries_mb(spec)
        if mb > spec.output.max_timeseries_mb:
            raise InputError(src, "output.timeseries", True,
                             f"about {mb:.4g} MB of time series (estimated) for {n} variants at "
                             f"{spec.output.timeseries_rate_hz:g} Hz, above output.max_timeseries_mb = "
                             f"{spec.output.max_timeseries_mb:g}; lower output.timeseries_rate_hz, use fewer variants, "
                             "raise output.max_timeseries_mb or switch the time series off")

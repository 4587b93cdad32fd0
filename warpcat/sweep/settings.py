"""The settings of a sweep file: ``[evaluation]``, ``[output]`` and ``[execution]``.

Every problem raises :class:`~warpcat.errors.InputError` naming the sweep file, the field, the
value and what is allowed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

from warpcat.errors import InputError
from warpcat.spec.case import Case
from warpcat.spec.case_schema import FILTER_ORDER
from warpcat.spec.schema import AT_LEAST_ONE, POSITIVE, Boolean, Choice, Integer, Number, check_keys, unknown_key_hint
from warpcat.sweep.sweepspec import STATISTICS, EvaluationSettings, ExecutionSettings, OutputSettings

__all__ = ["parse_evaluation", "parse_output", "parse_execution", "EVALUATION_KEYS", "OUTPUT_KEYS", "EXECUTION_KEYS"]

EVALUATION_KEYS = ("window", "lowpass_hz", "filter_order", "criteria", "statistics")
OUTPUT_KEYS = ("timeseries", "timeseries_rate_hz", "max_variants", "max_timeseries_mb")
EXECUTION_KEYS = ("max_batch_size", "max_batch_memory_mb", "layout")


def parse_evaluation(e: dict, base: Case, axes, derived, src: str, base_dir: Optional[Path]) -> EvaluationSettings:
    """The ``[evaluation]`` table: analysis window, low-pass, filter order, criteria (a file is looked
    up in ``base_dir`` first), statistics; checked against the ``base`` case where no axis varies them."""
    check_keys(e, EVALUATION_KEYS, "evaluation", src)
    varied = {a.path for a in axes} | {d.path for d in derived}
    window = None
    if "window" in e:
        w = e["window"]
        if not isinstance(w, list) or len(w) != 2 or not all(isinstance(x, int) and not isinstance(x, bool)
                                                             for x in w):
            raise InputError(src, "evaluation.window", w, "[first_span, last_span]: two integers, 1-based inclusive")
        spans = base.catenary.spans
        if "catenary.spans" not in varied and not 1 <= w[0] <= w[1] <= spans:
            raise InputError(src, "evaluation.window", w,
                             f"1 <= first <= last <= catenary.spans = {spans} (the base case with [fixed])")
        window = (int(w[0]), int(w[1]))
    lowpass = None
    if "lowpass_hz" in e:
        lowpass = Number(POSITIVE).parse(e["lowpass_hz"], "evaluation.lowpass_hz", src)
        fs = base.scenario.sample_rate_hz
        if lowpass >= 0.5 * fs:
            raise InputError(src, "evaluation.lowpass_hz", e["lowpass_hz"],
                             f"below half the sample rate (scenario.sample_rate_hz / 2 = {0.5 * fs:g} Hz)")
    order = None
    if "filter_order" in e:
        order = Integer(FILTER_ORDER).parse(e["filter_order"], "evaluation.filter_order", src)
    crit_value = e.get("criteria", True)
    criteria, enabled, crit_src = None, True, "packaged"
    from warpcat.analysis import load_criteria

    if isinstance(crit_value, bool):
        enabled = crit_value
        if enabled:
            criteria = load_criteria()
    elif isinstance(crit_value, str):
        p = Path(crit_value)
        if not p.is_absolute() and base_dir is not None and (base_dir / p).exists():
            p = base_dir / p
        try:
            criteria = load_criteria(p)
        except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError):  # '' is the directory
            raise InputError(src, "evaluation.criteria", crit_value, "an existing criteria TOML file") from None
        except ValueError as exc:
            raise InputError(src, "evaluation.criteria", crit_value, f"a valid criteria file: {exc}") from None
        crit_src = str(p)
    else:
        raise InputError(src, "evaluation.criteria", crit_value,
                         "true (the packaged EN 50367 limits), false (no criteria) or the path of a criteria TOML file")
    stats = STATISTICS
    if "statistics" in e:
        s = e["statistics"]
        if not isinstance(s, list) or not s:
            raise InputError(src, "evaluation.statistics", s, f"a non-empty list of: {', '.join(STATISTICS)}")
        for j, name in enumerate(s):
            if name not in STATISTICS:
                raise InputError(src, f"evaluation.statistics[{j}]", name,
                                 unknown_key_hint(str(name), STATISTICS, noun="statistic"))
        stats = tuple(dict.fromkeys(s))
    return EvaluationSettings(window=window, lowpass_hz=lowpass, filter_order=order, criteria=criteria,
                              criteria_enabled=enabled, criteria_source=crit_src, statistics=stats)


def parse_output(o: dict, base: Case, src: str) -> OutputSettings:
    """The ``[output]`` table: time series (their rate a divisor of the base case's sample rate) and
    the size limits."""
    check_keys(o, OUTPUT_KEYS, "output", src)
    ts = Boolean().parse(o.get("timeseries", False), "output.timeseries", src)
    fs = base.scenario.sample_rate_hz
    rate = OutputSettings.timeseries_rate_hz
    if "timeseries_rate_hz" in o:
        rate = Number(POSITIVE).parse(o["timeseries_rate_hz"], "output.timeseries_rate_hz", src)
    k = fs / rate
    if abs(k - round(k)) > 1e-9 * k or round(k) < 1:
        divisors = [fs / n for n in (1, 2, 4, 5, 10, 20) if fs / n == int(fs / n)]
        raise InputError(src, "output.timeseries_rate_hz", o.get("timeseries_rate_hz", rate),
                         f"a divisor of scenario.sample_rate_hz = {fs:g} Hz (block means of whole samples), e.g. "
                         + ", ".join(f"{d:g}" for d in divisors))
    maxv = Integer(AT_LEAST_ONE).parse(o.get("max_variants", OutputSettings.max_variants), "output.max_variants", src)
    maxmb = Number(POSITIVE).parse(o.get("max_timeseries_mb", OutputSettings.max_timeseries_mb),
                                   "output.max_timeseries_mb", src)
    return OutputSettings(timeseries=ts, timeseries_rate_hz=rate, max_variants=maxv, max_timeseries_mb=maxmb)


def parse_execution(x: dict, src: str) -> ExecutionSettings:
    """The ``[execution]`` table: batch size and memory, the engine's kernel layout."""
    check_keys(x, EXECUTION_KEYS, "execution", src)
    size = (Integer(AT_LEAST_ONE).parse(x["max_batch_size"], "execution.max_batch_size", src)
            if "max_batch_size" in x else None)
    mem = (Number(POSITIVE).parse(x["max_batch_memory_mb"], "execution.max_batch_memory_mb", src)
           if "max_batch_memory_mb" in x else None)
    layout = None
    if "layout" in x:
        from warpcat.engine import LAYOUTS

        layout = Choice(LAYOUTS).parse(x["layout"], "execution.layout", src)
    return ExecutionSettings(max_batch_size=size, max_batch_memory_mb=mem, layout=layout)

"""JSON-ready values: NaN and infinities as null (JSON has neither; ``json.dumps`` would write the
invalid tokens ``NaN``/``Infinity``), recursively through dicts, lists and tuples."""
from __future__ import annotations

import math

__all__ = ["json_safe"]


def json_safe(value):
    """``value`` with every non-finite float replaced by None (dicts, lists and tuples walked; tuples
    become lists); everything else as it is."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value

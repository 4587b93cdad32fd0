"""The argument checks of the Python API (:func:`warpcat.simulate`, :func:`warpcat.statics`,
:func:`warpcat.evaluate`, :func:`warpcat.sweep.run_sweep`), like the command line's: each raises
:class:`warpcat.errors.InputError` (file ``<api>``, field the argument's name, the value and what is
allowed) before any work starts, so that no raw numpy, attribute or type error reaches the user.
"""
from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from typing import Any, Optional, Sequence

import numpy as np

from warpcat.errors import InputError

__all__ = ["API", "check_case", "check_cases", "check_speeds", "check_progress", "check_flag", "check_optional_flag",
           "check_count", "check_choice", "check_path", "check_positive", "check_window", "check_result",
           "check_mapping"]

#: the ``file`` of an InputError about an argument of a library function
API = "<api>"

_CASE = "a Case, the name of a shipped case or the path of a case TOML file"


def _bad(name: str, value: Any, allowed: str) -> InputError:
    return InputError(API, name, value, allowed)


def _is_path(value) -> bool:
    return isinstance(value, (str, os.PathLike)) and bool(str(os.fspath(value)).strip())


def check_case(value, name: str = "case"):
    """A :class:`warpcat.Case`: ``value`` itself, or the shipped case or file it names (loaded)."""
    from warpcat.spec.case import Case
    from warpcat.spec.load import load_case

    if isinstance(value, Case):
        return value
    if not _is_path(value):
        raise _bad(name, value, _CASE)
    return load_case(value)


def check_cases(value, name: str = "cases_or_case") -> list:
    """One case or a non-empty sequence of them (each as :func:`check_case`) as a list of Cases."""
    from warpcat.spec.case import Case

    if isinstance(value, Case) or _is_path(value):
        return [check_case(value, name)]
    if not _is_sequence(value):
        raise _bad(name, value, f"{_CASE}, or a non-empty list of them")
    items = list(value)
    if not items:
        raise _bad(name, value, f"{_CASE}, or a non-empty list of them")
    return [check_case(v, f"{name}[{i}]") for i, v in enumerate(items)]


def _is_sequence(value) -> bool:
    """A list, tuple, array, Series or other iterable of items (not a str, bytes or a dict)."""
    if isinstance(value, (str, bytes, Mapping)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 1
    return isinstance(value, Sequence) or hasattr(value, "__iter__")


def _speed(value, name: str) -> float:
    """One speed: a real number > 0 and finite (a numeric string too); InputError naming ``name``."""
    allowed = "a speed > 0 km/h (a finite real number)"
    if isinstance(value, (bool, np.bool_)) or value is None:
        raise _bad(name, value, allowed)
    if isinstance(value, str):
        try:
            v = float(value)
        except ValueError:
            raise _bad(name, value, allowed) from None
    elif isinstance(value, numbers.Real):
        v = float(value)
    else:
        raise _bad(name, value, allowed)
    if not math.isfinite(v) or v <= 0:
        raise _bad(name, value, allowed)
    return v


def check_speeds(value, n: int, name: str = "speed_kmh", allow_none: bool = True):
    """None (where allowed: each case keeps its own), one speed, or a sequence of ``n`` speeds (a list of
    floats); each a finite real number > 0."""
    if value is None and allow_none:
        return None
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, np.ndarray) and value.ndim != 1:
        raise _bad(name, value, f"one speed, or a sequence of {n} speeds (one per case of the batch) [km/h]")
    if _is_sequence(value):
        items = list(value)
        if len(items) != n:
            raise _bad(name, value, f"one speed, or a sequence of {n} speeds (one per case of the batch) [km/h]")
        return [_speed(v, f"{name}[{i}]") for i, v in enumerate(items)]
    return _speed(value, name)


def check_progress(value, name: str = "progress") -> None:
    """None or a callable ``progress(done, total)``."""
    if value is not None and not callable(value):
        raise _bad(name, value, "None or a callable progress(done, total)")


def check_flag(value, name: str) -> bool:
    """True or False (not 0/1, not a string)."""
    if not isinstance(value, (bool, np.bool_)):
        raise _bad(name, value, "True or False")
    return bool(value)


def check_optional_flag(value, name: str) -> Optional[bool]:
    """None, True or False."""
    return None if value is None else check_flag(value, name)


def check_count(value, name: str, allow_none: bool = True) -> Optional[int]:
    """None (where allowed) or an integer >= 1 (not a bool, not a float)."""
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or value < 1:
        raise _bad(name, value, ("None or " if allow_none else "") + "an integer >= 1")
    return int(value)


def check_positive(value, name: str, allow_none: bool = True) -> Optional[float]:
    """None (where allowed) or a finite real number > 0."""
    if value is None and allow_none:
        return None
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
            or not math.isfinite(float(value)) or value <= 0):
        raise _bad(name, value, ("None or " if allow_none else "") + "a finite number > 0")
    return float(value)


def check_choice(value, name: str, choices: Sequence[str], allow_none: bool = False) -> Optional[str]:
    """One of ``choices`` (or None where allowed)."""
    if value is None and allow_none:
        return None
    if not isinstance(value, str) or value not in choices:
        raise _bad(name, value, ("None or " if allow_none else "") + f"one of {', '.join(choices)}")
    return value


def check_path(value, name: str):
    """A non-empty str or os.PathLike."""
    if not _is_path(value):
        raise _bad(name, value, "a path (a non-empty str or a pathlib.Path)")
    return value


def check_device(value, name: str = "device") -> str:
    """A device name: "cpu" or "cuda" / "cuda:N" (whether it exists is the engine's check)."""
    if not isinstance(value, str) or not (value == "cpu" or value == "cuda" or
                                          (value.startswith("cuda:") and value[5:].isdigit())):
        raise _bad(name, value, '"cpu" or "cuda:N"')
    return value


def check_window(value, name: str = "window"):
    """None or (first, last): two integers, 1 <= first <= last (analysed spans, 1-based)."""
    if value is None:
        return None
    allowed = "None or (first, last): two integers with 1 <= first <= last (the analysed spans, 1-based)"
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
        raise _bad(name, value, allowed)
    items = list(value)
    if (len(items) != 2 or any(isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) for v in items)
            or not 1 <= items[0] <= items[1]):
        raise _bad(name, value, allowed)
    return (int(items[0]), int(items[1]))


#: what :func:`warpcat.evaluate` reads of a result
_RESULT_FIELDS = ("time_s", "sample_rate_hz", "head_x_m", "contact_force_N", "contact_loss_fraction", "head_z_m",
                  "uplift_m", "support_x_m", "speed_kmh")


def check_result(value, name: str = "result") -> None:
    """A :class:`warpcat.result.Result` (or an object with its recorded channels)."""
    missing = [f for f in _RESULT_FIELDS if not hasattr(value, f)]
    if missing:
        raise _bad(name, value if isinstance(value, (str, numbers.Number, type(None))) else type(value).__name__,
                   f"a warpcat Result (from warpcat.simulate); this has no {', '.join(missing[:3])}")


def check_mapping(value, name: str, allow_path: bool = False) -> None:
    """None, a dict (or, where allowed, a path)."""
    if value is None or isinstance(value, Mapping) or (allow_path and _is_path(value)):
        return
    raise _bad(name, value, "None or a dict" + (" or the path of a TOML file" if allow_path else ""))

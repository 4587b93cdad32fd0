"""The Python API checks its arguments like the CLI (warpcat.api_checks): random bad values of each
argument of simulate, statics, evaluate and run_sweep raise warpcat.InputError naming that argument,
before any work (the engine never runs here: the checks come first)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import warpcat
from warpcat.sweep import run_sweep

FAST = settings(max_examples=30, deadline=None)

#: values that are no case, no speed, no path ...: a bool, a dict, None, numbers, junk strings, objects
junk = st.one_of(st.booleans(), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2), st.none(),
                 st.just(object()), st.complex_numbers(allow_nan=False, max_magnitude=10), st.binary(max_size=3))
not_a_number = st.text(max_size=6).filter(lambda t: not _is_float(t))
bad_speed = st.one_of(st.booleans(), st.none(), not_a_number, st.dictionaries(st.text(max_size=2), st.integers()),
                      st.just(object()), st.floats(max_value=0.0), st.sampled_from([math.nan, math.inf, -math.inf]),
                      st.integers(max_value=0))


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def raises_naming(field: str, call, *args, **kwargs) -> warpcat.InputError:
    with pytest.raises(warpcat.InputError) as info:
        call(*args, **kwargs)
    assert info.value.field == field or info.value.field.startswith(field + "["), (field, str(info.value))
    assert info.value.file == "<api>" and field in str(info.value)
    return info.value


@pytest.fixture(scope="module")
def case():
    return warpcat.load_case("benchmark-55m")


@FAST
@given(value=junk.filter(lambda v: v is not None))
def test_simulate_and_statics_refuse_what_is_no_case(value):
    raises_naming("cases_or_case", warpcat.simulate, value)
    raises_naming("case", warpcat.statics, value)


@FAST
@given(speed=bad_speed)
def test_simulate_refuses_a_bad_speed(case, speed):
    if speed is None:  # None keeps the case's own speed: allowed
        return
    e = raises_naming("speed_kmh", warpcat.simulate, case, speed)
    assert "speed > 0" in e.allowed


@FAST
@given(n=st.integers(2, 4), given_n=st.integers(0, 6), bad_at=st.one_of(st.none(), st.integers(0, 3)),
       bad=bad_speed.filter(lambda v: v is not None))
def test_simulate_refuses_a_speed_list_of_the_wrong_length_or_with_a_bad_element(case, n, given_n, bad_at, bad):
    speeds = [300.0] * given_n
    if bad_at is not None and bad_at < given_n:
        speeds[bad_at] = bad
    elif given_n == n:
        return  # a good call: it would run the engine
    e = raises_naming("speed_kmh", warpcat.simulate, [case] * n, speeds)
    assert e.field == "speed_kmh" or e.field == f"speed_kmh[{bad_at}]"


@FAST
@given(progress=st.one_of(st.booleans(), st.integers(), st.text(max_size=3), st.floats(allow_nan=False)))
def test_simulate_refuses_a_progress_that_cannot_be_called(case, progress):
    raises_naming("progress", warpcat.simulate, case, progress=progress)


@FAST
@given(name=st.sampled_from(["threads", "layout", "solver", "device", "options"]), value=junk)
def test_simulate_refuses_bad_settings(case, name, value):
    if value is None and name in ("threads", "layout", "options"):
        return
    raises_naming(name, warpcat.simulate, case, **{name: value})


def test_simulate_refuses_an_empty_batch_and_a_list_with_junk(case):
    raises_naming("cases_or_case", warpcat.simulate, [])
    raises_naming("cases_or_case[1]", warpcat.simulate, [case, 3])
    raises_naming("threads", warpcat.simulate, case, threads=0)
    raises_naming("speed_kmh", warpcat.simulate, [case, case], np.array([[300.0, 300.0]]))
    with pytest.raises(warpcat.InputError) as info:  # an unknown name: load_case's message, naming it
        warpcat.statics("no-such-case")
    assert info.value.field == "case" and "shipped cases" in info.value.allowed


@FAST
@given(name=st.sampled_from(["result", "window", "lowpass_hz", "filter_order", "criteria"]),
       value=st.one_of(junk, st.floats(max_value=0.0), st.integers(max_value=0), st.just([1]), st.just((3, 2)),
                       st.just(math.nan)))
def test_evaluate_refuses_bad_arguments(name, value):
    class Fake:  # has every channel: only the argument under test is wrong
        time_s = sample_rate_hz = head_x_m = contact_force_N = contact_loss_fraction = head_z_m = None
        uplift_m = support_x_m = speed_kmh = None

    if value is None and name != "result":
        return
    if name == "criteria" and (isinstance(value, dict)):
        return
    kwargs = {"result": Fake(), name: value}
    raises_naming(name, warpcat.evaluate, **kwargs)


@FAST
@given(name=st.sampled_from(["spec_or_path", "out_dir", "device", "resume", "overwrite", "timeseries", "progress",
                             "workers", "resources", "client"]),
       value=st.one_of(junk, st.just(""), st.integers(-2, 0), st.just("  ")))
def test_run_sweep_refuses_bad_arguments(tmp_path_factory, name, value):
    if value is None and name in ("timeseries", "workers", "resources", "client"):
        return
    if isinstance(value, dict) and name == "resources":
        return
    if isinstance(value, bool) and name in ("resume", "overwrite", "timeseries", "progress"):
        return
    if name == "client" and isinstance(value, (bytes, object)) and not isinstance(value, (bool, int, float, dict,
                                                                                       str, complex)):
        return  # any object may be a Client: the cluster tells
    out = tmp_path_factory.mktemp("sweep") / "out"
    kwargs = {"spec_or_path": "quickstart", "out_dir": out, name: value}
    raises_naming(name, run_sweep, **kwargs)
    assert not out.exists()  # refused before anything was written

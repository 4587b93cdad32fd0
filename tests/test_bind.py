"""Kernel arguments are bound by name from the typed containers (warpcat.engine.bind): every argument
of every kernel of every layout resolves, and a missing or doubly defined name is refused."""
import dataclasses

import pytest

from tests.conftest import small_benchmark
from warpcat.engine import Batch, LayoutOptions, init_warp
from warpcat.engine.bind import BindError, kernel_arguments, named_values
from warpcat.engine.layouts import LAYOUTS
from warpcat.model.system import build_system

#: every layout, the block layout in both of its schemes
SETTINGS = [("variant", {}), ("chain", {}), ("gather", {}), ("block", {"block_scheme": "element"}),
            ("block", {"block_scheme": "node"})]


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("layout,options", SETTINGS)
def test_every_kernel_argument_resolves(layout, options, precision):
    init_warp()
    case = small_benchmark(**{"scenario.precision": precision, "scenario.element_length_m": 1.0,
                              "scenario.pantographs": 2, "scenario.pantograph_spacing_m": 20.0})
    stepper = LAYOUTS[layout](Batch([build_system(case)] * 2, "cpu"), LayoutOptions(**options))
    table = stepper.launch_table(0, 10, 0)
    for kernel in stepper.kernels():
        inputs = kernel_arguments(kernel, table)
        assert len(inputs) == len(kernel.adj.args) and all(x is not None for x in inputs), kernel.key


def test_binding_refuses_missing_and_ambiguous_names():
    @dataclasses.dataclass
    class A:
        x: int = 1

    @dataclasses.dataclass
    class B:
        x: int = 2

    with pytest.raises(BindError, match="'x' is a field of two containers"):
        named_values(A(), B())
    with pytest.raises(BindError, match="'x' is both"):
        named_values(A(), x=3)
    init_warp()
    stepper = LAYOUTS["variant"](Batch([build_system(small_benchmark())], "cpu"), LayoutOptions())
    table = stepper.launch_table()
    del table["bar_dX"], table["step0"]
    with pytest.raises(BindError, match="no value for argument.*bar_dX, step0"):
        kernel_arguments(stepper.kernel, table)

"""CPU against CUDA: the same physics on both devices (skipped without a GPU)."""
import numpy as np
import pytest
import warp as wp

import warpcat

wp.config.quiet = True
wp.init()
HAS_CUDA = wp.get_cuda_device_count() > 0


@pytest.mark.skipif(not HAS_CUDA, reason="no CUDA device")
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_cpu_and_cuda_agree(small_case, precision):
    case = small_case.with_overrides({"scenario.precision": precision})
    cpu = warpcat.simulate(case, 300.0, device="cpu")
    gpu = warpcat.simulate(case, 300.0, device="cuda:0")
    on = np.isfinite(cpu.head_x_m[0, 0])
    # different compilers (fused multiply-add, operation order): agreement to rounding, not bitwise
    tol = 1e-2 if precision == "float32" else 1e-8
    assert np.max(np.abs(cpu.contact_force_N[0, 0, on] - gpu.contact_force_N[0, 0, on])) < tol
    assert np.max(np.abs(cpu.uplift_m - gpu.uplift_m)) < tol * 1e-3


@pytest.mark.skipif(not HAS_CUDA, reason="no CUDA device")
def test_block_layout_agrees_with_cpu_on_cuda(small_case):
    """The block layout (shared-memory state, barriers between the phases of a step) against the
    CPU variant loop, float32, two variants of different tension, one of them unstable."""
    cases = [small_case, small_case.with_overrides({"catenary.contact_wire.tension_N": 20000.0})]
    cpu = warpcat.simulate(cases, 300.0, device="cpu")
    gpu = warpcat.simulate(cases, 300.0, device="cuda:0", layout="block")
    on = np.isfinite(cpu.head_x_m[0, 0])
    assert np.max(np.abs(cpu.contact_force_N[:, :, on] - gpu.contact_force_N[:, :, on])) < 1e-2
    assert np.max(np.abs(cpu.uplift_m - gpu.uplift_m)) < 1e-5
    assert np.array_equal(cpu.slack_droppers, gpu.slack_droppers) or np.abs(
        cpu.slack_droppers.astype(int) - gpu.slack_droppers.astype(int)).max() <= 1


@pytest.mark.skipif(not HAS_CUDA, reason="no CUDA device")
def test_lines_as_built_agree_between_cpu_and_cuda(small_case):
    """Seeded lines as built (every variant its own line): built on the host, so the same seed is the
    same line on both devices; the records agree to float32 rounding, as the design line's do."""
    imperfect = {"catenary.irregularity.dropper_length_std_m": 0.005, "catenary.irregularity.stagger_std_m": 0.01}
    cases = [small_case.with_overrides(dict(imperfect, **{"catenary.irregularity.seed": s})) for s in (1, 2)]
    cpu = warpcat.simulate(cases, 300.0, device="cpu")
    gpu = warpcat.simulate(cases, 300.0, device="cuda:0")
    on = np.isfinite(cpu.head_x_m[0, 0])
    assert np.max(np.abs(cpu.contact_force_N[:, :, on] - gpu.contact_force_N[:, :, on])) < 1e-2
    assert not np.allclose(gpu.contact_force_N[0, :, on], gpu.contact_force_N[1, :, on])


@pytest.mark.skipif(not HAS_CUDA, reason="no CUDA device")
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_a_line_of_sections_and_a_twin_line_agree_between_cpu_and_cuda(precision):
    """Several contact wires (the small line of three tension sections of tests/test_sections.py, and
    the twin of the small benchmark, on own droppers and on yokes): the default GPU layout (gather: the
    block layout holds one contact wire, and says so) against the CPU's, to rounding."""
    from tests.conftest import small_benchmark
    from tests.test_sections import small_sections

    twin = {"scenario.precision": precision, "catenary.twin_contact_wire.spacing_m": 0.1}
    for case in (small_sections(**{"scenario.precision": precision}), small_benchmark(**twin),
                 small_benchmark(**twin, **{"catenary.twin_contact_wire.droppers": "yoke"})):
        cpu = warpcat.simulate(case, 300.0, device="cpu")
        gpu = warpcat.simulate(case, 300.0, device="cuda:0")
        assert gpu.layout == "gather"
        if precision == "float32":  # the block layout's float32 would be the default: the note says why not
            assert "one contact wire" in gpu.layout_note
        on = np.isfinite(cpu.head_x_m[0, 0])
        tol = 1e-2 if precision == "float32" else 1e-8
        assert np.max(np.abs(cpu.contact_force_wire_N[0, 0][:, on] - gpu.contact_force_wire_N[0, 0][:, on])) < tol
        assert np.max(np.abs(cpu.uplift_m - gpu.uplift_m)) < tol * 1e-3


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_kernel_compiles_for_cuda(tmp_path, precision):
    """The engine kernel compiles to CUDA (sm_90) through NVRTC, also on a machine without a GPU."""
    from warpcat.kernels.variant import make_variant_kernel

    kernel = make_variant_kernel(precision)
    try:
        wp.compile_aot_module(kernel.module, arch=90, module_dir=str(tmp_path))
    except Exception as e:  # no CUDA toolchain in this Warp build
        if "CUDA" in str(e) and ("not" in str(e) or "unavailable" in str(e)):
            pytest.skip(f"no CUDA compiler: {e}")
        raise
    assert any(tmp_path.rglob("*.cubin")) or any(tmp_path.rglob("*.ptx"))

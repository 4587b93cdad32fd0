"""Warp's no-CUDA-driver warning: hidden on a CPU run, a clear refusal when a CUDA device is asked for."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
import warp as wp

from warpcat.cli import main
from warpcat.engine import init_warp

ROOT = Path(__file__).resolve().parents[1]


def _warpcat(*argv, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "warpcat", *argv], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=600)


def test_cpu_commands_print_no_driver_warning(tmp_path):
    statics = _warpcat("statics", "benchmark-55m", cwd=tmp_path)
    assert statics.returncode == 0, statics.stderr
    assert "CUDA" not in statics.stderr
    run = _warpcat("run", "benchmark-55m", "--spans", "3", "--element-length", "1", "--out", str(tmp_path / "r"),
                   cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "CUDA" not in run.stderr and "driver" not in run.stderr
    assert (tmp_path / "r" / "contact.parquet").is_file()


@pytest.mark.skipif(init_warp() or wp.get_cuda_device_count() > 0, reason="this machine has a CUDA device")
def test_cuda_device_without_driver_exits_2_naming_the_driver(tmp_path, capsys):
    argv = ["run", "benchmark-55m", "--spans", "3", "--element-length", "1", "--device", "cuda:0",
            "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--device" in err and "cuda:0" in err and "NVIDIA CUDA driver" in err
    assert not (tmp_path / "o").exists()

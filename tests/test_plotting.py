"""warpcat plot: the PNG files, the command line and what the pictures show."""
import numpy as np
import pytest
from PIL import Image

import warpcat
from tests.conftest import small_benchmark
from warpcat.analysis.evaluate import filter_on_line
from warpcat.cli import main
from warpcat.errors import InputError
from warpcat.plotting import (
    DPI,
    FIGSIZE_IN,
    FILE_NAMES,
    contact_force_data,
    contact_force_figure,
    default_support,
    head_trajectory_data,
    plot_result,
    uplift_data,
)

PNG_SIZE = (round(FIGSIZE_IN[0] * DPI), round(FIGSIZE_IN[1] * DPI))  # (width, height) [px]


@pytest.fixture(scope="module")
def case():
    return small_benchmark()


@pytest.fixture(scope="module")
def result(case):
    return warpcat.simulate(case)


@pytest.fixture(scope="module")
def stats(result):
    return warpcat.evaluate(result).iloc[0]


@pytest.fixture(scope="module")
def written(result, tmp_path_factory):
    out = tmp_path_factory.mktemp("plots")
    return out, plot_result(result, out)


def test_plot_result_writes_three_valid_pngs(written):
    out, paths = written
    assert [p.name for p in paths] == list(FILE_NAMES)
    for p in paths:
        assert p.parent == out and p.is_file()
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert 10_000 < p.stat().st_size < 2_000_000  # a drawn picture, not an empty canvas
        with Image.open(p) as im:
            assert im.size == PNG_SIZE
            a = np.asarray(im.convert("L"))
        assert a.std() > 10  # not a blank page
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_filtered_curve_is_the_statistics_filter(case, result, stats):
    data = contact_force_data(result)
    (tr,) = data.pantographs
    hx, f = result.head_x_m[0, 0], result.contact_force_N[0, 0]
    on = np.isfinite(hx)
    ref = filter_on_line(f, hx, result.sample_rate_hz, case.evaluation.lowpass_hz, case.evaluation.filter_order)
    np.testing.assert_array_equal(tr.x_m, hx[on])
    np.testing.assert_array_equal(tr.raw_N, f[on])
    np.testing.assert_allclose(tr.filtered_N, ref[on], rtol=0, atol=1e-9)
    # the window's statistics of the drawn curve are evaluate()'s
    w = tr.filtered_N[tr.in_window]
    assert w.size == stats["n_samples_window"]
    assert w.mean() == pytest.approx(stats["mean_N"], rel=1e-12)
    assert w.mean() + 3 * w.std() == pytest.approx(stats["stat_max_N"], rel=1e-12)
    assert data.window_x_m == (55.0, 110.0) and (data.limit_max_N, data.limit_min_N) == (350.0, 0.0)
    # and the figure draws exactly these data
    fig = contact_force_figure(data)
    (line,) = [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == "filtered-0"]
    np.testing.assert_array_equal(line.get_xdata(), tr.x_m)
    np.testing.assert_array_equal(line.get_ydata(), tr.filtered_N)


def test_lowpass_override_changes_the_curve(result):
    a = contact_force_data(result).pantographs[0].filtered_N
    b = contact_force_data(result, lowpass_hz=5.0)
    assert b.lowpass_hz == 5.0
    assert np.std(np.diff(b.pantographs[0].filtered_N)) < np.std(np.diff(a))


def test_uplift_and_head_data(result, stats):
    up = uplift_data(result)
    # window = span 2 = supports 1..2 (x = 55 .. 110 m); both are equally near its middle: the first
    assert up.support == default_support(result.support_x_m, (55.0, 110.0)) == 1 and up.in_window
    np.testing.assert_allclose(up.uplift_mm, 1e3 * result.uplift_m[0, 1])
    assert up.max_uplift_mm == pytest.approx(1e3 * result.uplift_m[0, 1].max())
    # the head passes x = 55 m at (55 - 0) / (320 / 3.6) s
    (t_pass,) = up.pass_time_s
    assert t_pass == pytest.approx(55.0 / (320 / 3.6), abs=1e-3)
    assert uplift_data(result, support=3).support_x_m == 165.0
    hd = head_trajectory_data(result)
    (h,) = hd.pantographs
    # the evaluation takes the range of the absolute head height, recorded in float32 (this case's
    # precision): the two ranges agree to its resolution, 2 ulp of the height
    resolution_mm = 2e3 * float(np.spacing(np.float32(np.nanmax(result.head_z_m))))
    assert h.max_mm - h.min_mm == pytest.approx(stats["vertical_range_mm"], abs=resolution_mm)
    assert abs(h.dz_mm[0]) < 1.0  # starts at its static height


def test_bad_support_and_variant_raise_input_error(result, tmp_path):
    with pytest.raises(InputError, match="support"):
        plot_result(result, tmp_path, support=4)
    with pytest.raises(InputError, match="variant"):
        plot_result(result, tmp_path, variant=1)
    assert not list(tmp_path.iterdir())


def test_cli_plot_writes_three_files(tmp_path, capsys):
    out = tmp_path / "plots"
    argv = ["plot", "benchmark-55m", "--speed", "250", "--element-length", "1.0", "--support", "5",
            "--out", str(out)]
    assert main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FILE_NAMES)
    cap = capsys.readouterr()
    for name in FILE_NAMES:
        assert name in cap.out
    assert "steps" in cap.err  # the progress line


def test_cli_plot_bad_support_exits_2(tmp_path, capsys):
    out = tmp_path / "plots"
    assert main(["plot", "benchmark-55m", "--support", "11", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--support" in err and "11" in err and "0 .. 10" in err and "Traceback" not in err
    assert not out.exists()

"""A report of an incomplete sweep or of one with failed variants says so, with the numbers: on the page's
first line, in every figure's title and on the first line ``warpcat report`` prints."""
import json
import shutil

import pytest

import warpcat.report.html as report_html
from warpcat.cli import main
from warpcat.report import make_report
from warpcat.report.caveat import caveat, stamp
from warpcat.report.data import load_sweep_dir
from warpcat.sweep.store import summary_part

from .conftest import TINY_SWEEP

# three batches of one variant; 600 km/h is above the contact wire's wave speed: that variant fails
SPEC = TINY_SWEEP + """[execution]
max_batch_size = 1
[[axes]]
path = "scenario.speed_kmh"
values = [200.0, 250.0, 600.0]
"""


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("caveat")
    (d / "s.toml").write_text(SPEC)
    assert main(["sweep", str(d / "s.toml"), "--out", str(d / "out"), "--quiet"]) == 0
    return d / "out"


def _interrupted(sweep_dir, to):
    """A copy of ``sweep_dir`` as an interrupted sweep leaves it: batch 1 not done, its part not written."""
    shutil.copytree(sweep_dir, to)
    man = json.loads((to / "manifest.json").read_text())
    man["complete"] = False
    man["batches"][1]["done"] = False
    (to / "manifest.json").write_text(json.dumps(man))
    summary_part(to, 1).unlink()
    return to


def test_caveat_counts_failed_and_missing_variants(sweep_dir, tmp_path):
    assert caveat(load_sweep_dir(sweep_dir)) == "1 FAILED VARIANT (status not ok)"
    part = _interrupted(sweep_dir, tmp_path / "part")
    assert caveat(load_sweep_dir(part)) == ("INCOMPLETE SWEEP: 2 of 3 variants (2 of 3 batches); "
                                            "1 FAILED VARIANT (status not ok)")


def test_report_says_it_first_and_in_every_figure(sweep_dir, tmp_path, monkeypatch, capsys):
    part = _interrupted(sweep_dir, tmp_path / "part")
    titles = []
    original = report_html._png_bytes

    def spy(fig):
        png = original(fig)
        sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
        titles.append(sup or fig.axes[0].get_title())
        return png

    monkeypatch.setattr(report_html, "_png_bytes", spy)
    capsys.readouterr()
    assert main(["report", str(part), "--out", str(tmp_path / "r")]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    expected = caveat(load_sweep_dir(part))
    assert first == f"warning: {expected}"
    assert titles and all(t.startswith(expected) for t in titles), titles
    page = (tmp_path / "r" / "index.html").read_text()
    body = page[page.index("<body>") + len("<body>"):].lstrip()
    assert body.startswith(f'<p class="note" id="caveat"><b>{expected}</b></p>')
    assert f"({expected})</title>" in page


def test_a_complete_sweep_without_failures_has_no_caveat(sweep_dir, tmp_path):
    from warpcat.report.data import SweepData

    sd = load_sweep_dir(sweep_dir)
    ok = SweepData(**{**sd.__dict__, "summary": sd.summary[sd.summary["status"] == "ok"]})
    ok.manifest = {**sd.manifest, "n_variants": int(ok.summary["variant"].nunique())}
    assert caveat(ok) == ""
    paths = make_report(sweep_dir, tmp_path / "r")
    assert 'id="caveat"' in paths[-1].read_text()  # this sweep has its failed variant


def test_stamp_leads_the_title():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    ax.set_title("statistics")
    stamp(fig, "INCOMPLETE")
    assert ax.get_title() == "INCOMPLETE\nstatistics"
    fig.suptitle("all")
    stamp(fig, "X")
    assert fig._suptitle.get_text() == "X\nall"
    empty = Figure()
    stamp(empty, "")
    assert empty._suptitle is None

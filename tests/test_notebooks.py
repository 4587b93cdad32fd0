"""The notebooks in notebooks/: stored without outputs, and each one runs from top to bottom.

Every notebook is executed with nbclient on the ``python3`` kernel, in the notebooks folder, with its
small sweep made in a cache shared by all the tests of this file (``WARPCAT_NOTEBOOK_CACHE`` under
pytest's tmp_path_factory) and its figures written to ``WARPCAT_FIGURE_DIR``; a failing cell fails
the test. The last test makes a ``warpcat report`` of the sweeps the notebooks made (reused from the
cache, or made there when this test runs alone).
"""
import json
import os
import sys
import time
from pathlib import Path

import pytest

NB_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("[0-9][0-9]_*.ipynb"))
#: PNG files each notebook must write
FIGURES = {
    "01_quickstart": {"contact_force.png", "uplift.png"},
    "02_speed_tension": {"contours.png", "heatmaps.png", "design_space.png", "lines.png"},
    "03_validation": {"en50318.png", "wuguang.png", "wuguang_uplift.png"},
    "04_sensitivity": {"src.png", "partial_dependence.png", "sobol.png"},
    "05_double_pantograph": {"front_rear.png", "rear_minus_front.png", "heatmaps_rear.png"},
    "06_tolerances": {"pass_probability.png", "probability_vs_speed.png", "fan.png"},
    "07_uncertainty": {"wuguang_bands.png", "en50318_bands.png", "drivers.png"},
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_the_notebooks_are_there():
    assert [p.stem for p in NOTEBOOKS] == sorted(FIGURES)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebooks_are_stored_without_outputs(path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code, path
    for c in code:
        assert c.get("outputs") == [], f"{path.name}: a code cell has stored outputs (strip them)"
        assert c.get("execution_count") is None, f"{path.name}: a code cell has an execution count"
    # the first code cell holds the parameters (tag "parameters"), with the sweep directory where one is read
    first = code[0]
    assert "parameters" in first["metadata"].get("tags", []), path.name
    src = "".join(first["source"])
    if path.stem in ("02_speed_tension", "04_sensitivity", "05_double_pantograph", "06_tolerances"):
        assert "WARPCAT_SWEEP_DIR" in src


@pytest.fixture(scope="session")
def notebook_cache(tmp_path_factory):
    """The cache of the notebooks' small sweeps, shared by every test of this file."""
    return tmp_path_factory.mktemp("notebook_cache")


@pytest.fixture
def notebook_env(notebook_cache, tmp_path, monkeypatch):
    figures = tmp_path / "figures"
    monkeypatch.setenv("WARPCAT_NOTEBOOK_CACHE", str(notebook_cache))
    monkeypatch.setenv("WARPCAT_FIGURE_DIR", str(figures))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    for name in ("WARPCAT_SWEEP_DIR", "WARPCAT_VALIDATION_JSON", "WARPCAT_FULL", "WARPCAT_CASE",
                 "WARPCAT_SPEED_KMH", "WARPCAT_DEVICE", "WARPCAT_SOBOL_SWEEP_DIR", "WARPCAT_UNCERTAINTY_JSON",
                 "WARPCAT_UNC_SAMPLES", "WARPCAT_UNC_METHOD"):
        monkeypatch.delenv(name, raising=False)
    return figures


def _execute(path: Path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=600,
                                     resources={"metadata": {"path": str(NB_DIR)}})
    t0 = time.perf_counter()
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as e:
        pytest.fail(f"{path.name}: a cell failed:\n{e}", pytrace=False)
    return nb, time.perf_counter() - t0


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, notebook_env):
    nb, wall = _execute(path)
    print(f"{path.name}: {wall:.1f} s", file=sys.stderr)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= len(FIGURES[path.stem]), "the figures are displayed in the notebook"
    written = {p.name for p in (notebook_env / path.stem).glob("*.png")}
    assert FIGURES[path.stem] <= written, f"missing figures: {FIGURES[path.stem] - written}"
    for name in FIGURES[path.stem]:
        data = (notebook_env / path.stem / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 5000, name
    # the notebook file itself is unchanged (still without outputs)
    stored = json.loads(path.read_text(encoding="utf-8"))
    assert all(c.get("outputs", []) == [] for c in stored["cells"] if c["cell_type"] == "code")


def test_validation_notebook_reads_validate_json(notebook_env, tmp_path, monkeypatch):
    """03_validation with VALIDATION_JSON: the files of `warpcat validate --json` (here of shortened lines)."""
    import warpcat
    from warpcat.validate import rows_as_json, validate_en50318, validate_wuguang

    files = []
    for name, fn, over in (
            ("en50318-2002", validate_en50318, {"catenary.spans": 4, "evaluation.analysis_spans": [2, 3]}),
            ("wuguang", validate_wuguang, {"catenary.spans": 5, "evaluation.analysis_spans": [2, 4]})):
        case = warpcat.load_case(name).with_overrides({**over, "scenario.element_length_m": 1.0})
        f = tmp_path / f"{name}.json"
        f.write_text(json.dumps(rows_as_json(fn(case))))
        files.append(str(f))
    monkeypatch.setenv("WARPCAT_VALIDATION_JSON", os.pathsep.join(files))
    nb, _wall = _execute(NB_DIR / "03_validation.ipynb")
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert f"read from {os.pathsep.join(files)}" in text and "checks pass" in text
    assert FIGURES["03_validation"] <= {p.name for p in (notebook_env / "03_validation").glob("*.png")}


def test_report_of_the_notebook_sweeps(notebook_cache, tmp_path, monkeypatch):
    """warpcat report on the sweeps of notebooks 02, 04, 05 and 06 (a grid, a random design, two pantographs,
    replicates)."""
    monkeypatch.setenv("WARPCAT_NOTEBOOK_CACHE", str(notebook_cache))
    monkeypatch.syspath_prepend(str(NB_DIR))
    import _data
    from warpcat.report import make_report

    expected = {"speed_tension": {"heatmaps.png", "design_space.png", "pass_rates.png"},
                "pantograph_lhs": {"src.png", "pass_rates.png"},
                "double_pantograph": {"heatmaps_01.png", "heatmaps_02.png", "design_space_02.png", "pass_rates.png"},
                "tolerances": {"pass_probability.png", "replicates_fan.png", "pass_rates.png", "replicates.csv"}}
    for name, files in expected.items():
        sweep = _data.sweep_dir(name)
        paths = make_report(sweep, tmp_path / name)
        assert files <= {p.name for p in paths}, (name, [p.name for p in paths])
        page = (tmp_path / name / "index.html").read_text(encoding="utf-8")
        assert page.count("data:image/png;base64,") == len([p for p in paths if p.suffix == ".png"])
        assert "criteria pass rates" in page.lower() and "<table" in page
        assert os.path.getsize(tmp_path / name / "index.html") > 20000


def test_uncertainty_notebook_reads_uncertainty_json(notebook_env, tmp_path, monkeypatch):
    """07_uncertainty with UNCERTAINTY_JSON: the files of `warpcat validate --uncertainty --json` (here of
    shortened lines and 8 samples, so still called illustrative)."""
    import warpcat
    from warpcat.uncertainty import uncertainty, uncertainty_as_json

    files = []
    for name, over in (("en50318-2002", {"catenary.spans": 4, "evaluation.analysis_spans": [2, 3]}),
                       ("wuguang", {"catenary.spans": 5, "evaluation.analysis_spans": [2, 4]})):
        case = warpcat.load_case(name).with_overrides({**over, "scenario.element_length_m": 1.0})
        f = tmp_path / f"{name}.json"
        f.write_text(json.dumps(uncertainty_as_json(uncertainty(case, samples=8, top=99))))
        files.append(str(f))
    monkeypatch.setenv("WARPCAT_UNCERTAINTY_JSON", os.pathsep.join(files))
    nb, _wall = _execute(NB_DIR / "07_uncertainty.ipynb")
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert f"read from {os.pathsep.join(files)}" in text and "ILLUSTRATIVE" in text
    assert "standard deviation (rear, CATMOS): reference 40.5 is" in text
    assert FIGURES["07_uncertainty"] <= {p.name for p in (notebook_env / "07_uncertainty").glob("*.png")}

"""Regenerate tests/golden/validations.json: the statistics of the three shipped validations.

    cd <repository root>
    PYTHONPATH=. python tests/golden/make_golden.py          # about 2 minutes on 2 cores

It runs ``warpcat validate CASE --json FILE`` (the CLI's own code path: CPU, the case's own
precision, mesh and time step) for en50318-2002, benchmark-55m and wuguang, and keeps, per case,
speed and pantograph, the statistics of the 0-20 Hz contact force over the analysis window: Fm, sigma,
Fm+3sigma, Fm-3sigma, the actual maximum and minimum, and the largest uplift at the supports in the
window. It records the versions (warpcat, Warp, NumPy, Python), the git commit and whether the
package had uncommitted changes, the machine and the time of each run.

When to regenerate: only when a change of the physics or of the evaluation is intended (a model
fix, a new default, a corrected case value), never to make tests/test_validation.py pass after an
unexplained drift. The commit that changes validations.json must say in its message why the values
moved and by how much (the failing test prints each statistic, golden and new). A refactoring of
the engine, kernels or layouts must leave the file as it is: the test's tolerances cover rounding
on another CPU, not a change of the model.
"""
from __future__ import annotations

import json
import platform
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import warp as wp  # noqa: E402

import warpcat  # noqa: E402
from warpcat.cli import main  # noqa: E402
from warpcat.validate import STATS  # noqa: E402

CASES = ("en50318-2002", "benchmark-55m", "wuguang")
#: the pinned statistics: evaluate() column -> label of the validate rows
PINNED = {col: label for _, col, _, label in STATS if col != "loss_of_contact_percent"}
OUT = Path(__file__).resolve().parent / "validations.json"


def statistics(rows: list[dict]) -> dict:
    """{speed: {pantograph: {column: value}}} from the rows of ``warpcat validate --json``."""
    by_label = {label: col for col, label in PINNED.items()}
    out: dict = {}
    for r in rows:
        col = by_label.get(r["statistic"])
        if col is None:          # loss of contact, the uplift against the line measurements
            continue
        slot = out.setdefault(f"{r['speed_kmh']:g}", {}).setdefault(r["pantograph"], {})
        assert col not in slot, r
        slot[col] = r["value"]
    for speed, pantos in out.items():
        for panto, values in pantos.items():
            missing = set(PINNED) - set(values)
            assert not missing, (speed, panto, missing)
    return out


def _git(*args) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout.strip()


def main_() -> int:
    assert Path(warpcat.__file__).resolve().is_relative_to(ROOT), (warpcat.__file__, ROOT)
    golden = {
        "about": "statistics of `warpcat validate CASE` (CPU); see tests/golden/make_golden.py and "
                 "tests/test_validation.py. Columns as in warpcat.evaluate(): mean_N = Fm, std_N = sigma, "
                 "stat_max_N = Fm+3sigma, stat_min_N = Fm-3sigma, actual_max_N, actual_min_N, "
                 "max_uplift_mm = largest uplift at the supports in the analysis window.",
        "made_with": {
            "warpcat": warpcat.__version__, "warp": wp.config.version, "numpy": np.__version__,
            "python": platform.python_version(), "git_commit": _git("rev-parse", "HEAD"),
            "package_uncommitted_changes": bool(_git("status", "--porcelain", "--", "warpcat")),
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "date_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        },
        "cases": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for name in CASES:
            case = warpcat.load_case(name)
            path = Path(tmp) / f"{name}.json"
            t0 = time.perf_counter()
            code = main(["validate", name, "--json", str(path)])
            wall = time.perf_counter() - t0
            rows = json.loads(path.read_text())
            golden["cases"][name] = {
                "precision": case.scenario.precision, "element_length_m": case.scenario.element_length_m,
                "exit_code": code, "wall_s": round(wall, 1), "statistics": statistics(rows)}
            print(f"{name}: exit {code}, {wall:.0f} s", flush=True)
    OUT.write_text(json.dumps(golden, indent=1) + "\n")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main_())

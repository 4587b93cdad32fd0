"""Helpers of the notebooks in this folder: where their data and figures go, and the small sweeps
they make for themselves when no sweep directory is given.

Environment variables (all optional):

* ``WARPCAT_SWEEP_DIR``: a sweep directory (``warpcat sweep SPEC --out DIR``) for the notebook to
  read instead of its own small sweep; the notebooks read it in their parameter cell;
* ``WARPCAT_NOTEBOOK_CACHE``: where the small sweeps are made and kept (default ``out/notebooks``
  of the repository, which git ignores); a sweep is reused while its spec is unchanged;
* ``WARPCAT_FIGURE_DIR``: where the figures are saved as PNG (default ``<cache>/figures``), one
  folder per notebook.
"""
from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Optional

NB_DIR = Path(__file__).resolve().parent
ROOT = NB_DIR.parent
SPECS = NB_DIR / "specs"

__all__ = ["NB_DIR", "ROOT", "SPECS", "cache_dir", "figure_dir", "sweep_dir", "show"]


def cache_dir() -> Path:
    """The folder of the notebooks' own sweeps (``WARPCAT_NOTEBOOK_CACHE``, default ``out/notebooks``)."""
    d = os.environ.get("WARPCAT_NOTEBOOK_CACHE")
    return Path(d) if d else ROOT / "out" / "notebooks"


def figure_dir(notebook: str) -> Path:
    """The folder of one notebook's PNG files (``WARPCAT_FIGURE_DIR``/notebook, default
    ``<cache>/figures/notebook``)."""
    d = os.environ.get("WARPCAT_FIGURE_DIR")
    return (Path(d) if d else cache_dir() / "figures") / notebook


def sweep_dir(spec_name: str, given: Optional[str] = None, progress: bool = False) -> Path:
    """The sweep directory a notebook reads.

    given: a sweep directory (the notebook's ``SWEEP_DIR`` parameter): checked and returned as it is.
    Otherwise the small sweep ``notebooks/specs/<spec_name>.toml`` is run into
    ``<cache>/sweeps/<spec_name>-<spec hash>`` unless it is complete there already (an incomplete one is
    resumed), so the notebooks, and the tests that run them, make each small sweep once.
    """
    from warpcat.report import load_sweep_dir
    from warpcat.sweep import load_sweep, read_manifest, run_sweep

    if given:
        return load_sweep_dir(given).path  # InputError when it is not a sweep directory
    spec = load_sweep(SPECS / f"{spec_name}.toml")
    out = cache_dir() / "sweeps" / f"{spec_name}-{spec.sha256[:12]}"
    if (out / "manifest.json").is_file():
        man = read_manifest(out)
        if man.get("complete") and man.get("spec_sha256") == spec.sha256:
            print(f"reusing the sweep in {out} ({man.get('n_variants')} variants)")
            return out
        print(f"resuming the sweep in {out}")
        run_sweep(spec, out, resume=True, progress=progress)
    else:
        print(f"running {spec.n_variants} variants of {spec.source} into {out} ...")
        run_sweep(spec, out, overwrite=True, progress=progress)
    return out


def show(fig, name: str, notebook: str) -> Path:
    """Save ``fig`` as ``<figure_dir(notebook)>/<name>.png`` (atomically) and display it in the notebook.

    Works for pyplot figures and for the Agg figures of :mod:`warpcat.report` and
    :mod:`warpcat.plotting`; a pyplot figure is closed so that it is not drawn twice.
    """
    from warpcat.io.atomic import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    path = figure_dir(notebook) / f"{name}.png"
    atomic_write_bytes(path, buf.getvalue())
    try:
        import matplotlib.pyplot as plt

        plt.close(fig)
    except Exception:  # pragma: no cover (no pyplot)
        pass
    try:
        from IPython.display import Image, display

        display(Image(data=buf.getvalue(), format="png"))
    except ImportError:  # pragma: no cover (outside IPython)
        pass
    print(f"saved {path}")
    return path

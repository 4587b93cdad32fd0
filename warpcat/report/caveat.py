"""What a report must say first when its sweep is not all there: an incomplete sweep (batches not yet
run) or failed variants (status other than "ok"), with their numbers. The page puts it on its first
line, every figure in its title (:func:`stamp`), ``warpcat report`` on the first line it prints."""
from __future__ import annotations

from contextvars import ContextVar

__all__ = ["caveat", "stamp", "CAVEAT"]

#: the caveat of the report being made (set by :func:`warpcat.report.make_report` while it draws)
CAVEAT: ContextVar[str] = ContextVar("warpcat_report_caveat", default="")


def caveat(sd) -> str:
    """The caveat of a :class:`~warpcat.report.data.SweepData`, "" for a complete sweep without failures,
    e.g. ``INCOMPLETE SWEEP: 2 of 4 variants (1 of 2 batches); 1 FAILED VARIANT (status not ok)``."""
    m = sd.manifest
    summary = sd.summary
    n_variants = int(m.get("n_variants") or len(sd.variants))
    evaluated = int(summary["variant"].nunique())
    batches = m.get("batches") or []
    parts = []
    if m.get("complete") is False or evaluated < n_variants:
        done = sum(1 for b in batches if b.get("done"))
        of_batches = f" ({done} of {len(batches)} batches)" if batches else ""
        parts.append(f"INCOMPLETE SWEEP: {evaluated} of {n_variants} variants{of_batches}")
    failed = int(summary.loc[summary["status"] != "ok", "variant"].nunique())
    if failed:
        parts.append(f"{failed} FAILED VARIANT{'S' if failed > 1 else ''} (status not ok)")
    return "; ".join(parts)


def stamp(fig, text: str) -> None:
    """Put ``text`` on the first line of ``fig``'s title: before its suptitle, else before the first axes'
    title, else as a suptitle. Nothing for an empty ``text``."""
    if not text:
        return
    sup = getattr(fig, "_suptitle", None)
    if sup is not None and sup.get_text():
        sup.set_text(f"{text}\n{sup.get_text()}")
    elif fig.axes:
        ax = fig.axes[0]
        ax.set_title(f"{text}\n{ax.get_title()}" if ax.get_title() else text)
    else:
        fig.suptitle(text)

"""``warpcat compare A B [--figure FILE.png]``: two results (run or sweep directories, or a run against a
validation JSON) side by side with their differences (:mod:`warpcat.compare`); for two runs, an overlay
of the contact force."""
from __future__ import annotations

from warpcat.cli.common import COMMAND_LINE, add_overwrite, output_file
from warpcat.errors import InputError


def cmd_compare(args) -> int:
    from warpcat.compare import compare, contact_overlay_figure, format_comparison, load_side

    a, b = load_side(args.a, "A"), load_side(args.b, "B")
    figure = output_file(args, "figure")  # refused or unwritable: before the work
    if figure is not None and not (a.kind == b.kind == "run" and a.contact is not None and b.contact is not None):
        raise InputError(COMMAND_LINE, "--figure", args.figure,
                         f"only for two run directories with contact.parquet (A is a {a.kind}, B a {b.kind})")
    print(format_comparison(a, b, compare(a, b)))
    if figure is not None:
        from warpcat.io.atomic import atomic_write_with

        fig = contact_overlay_figure(a, b)
        atomic_write_with(figure, lambda tmp: fig.savefig(tmp, format="png"))
        print(f"wrote {figure}")
    return 0


def add_parser(sub) -> None:
    """Register the ``compare`` subcommand on the argparse subparsers ``sub``."""
    p = sub.add_parser("compare", help="two run or sweep directories (or a run and a validation JSON) side by side")
    p.add_argument("a", metavar="A", help="run directory, sweep directory or validation JSON")
    p.add_argument("b", metavar="B", help="run directory, sweep directory or validation JSON (differences are B - A)")
    p.add_argument("--figure", metavar="FILE.png", help="overlay of the contact force of two runs (PNG)")
    add_overwrite(p, "the figure")
    p.set_defaults(func=cmd_compare)

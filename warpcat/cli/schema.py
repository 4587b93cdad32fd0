"""``warpcat schema [SECTION]``: the case-file reference (every section and key, its unit, type, range,
default and meaning), generated from the schema; ``docs/case_reference.md`` is its output."""
from __future__ import annotations

from warpcat.cli.common import flags_for


def cmd_schema(args) -> int:
    from warpcat.spec.reference import case_reference_markdown

    with flags_for(section="SECTION"):
        text = case_reference_markdown(args.section)
    print(text, end="")
    return 0


def add_parser(sub) -> None:
    """Register the ``schema`` subcommand on the argparse subparsers ``sub``."""
    s = sub.add_parser("schema", help="the case-file reference: every section and key (Markdown)")
    s.add_argument("section", nargs="?", metavar="SECTION",
                   help="one section, a dotted path such as catenary.droppers (default: the whole reference)")
    s.set_defaults(func=cmd_schema)
